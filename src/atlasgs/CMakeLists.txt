# Modules, bottom to top; each depends only on those before it in this list.
set(ATLASGS_MODULES util scene sfm synth raster model atlanta train mesh eval report)
foreach(module ${ATLASGS_MODULES})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
add_subdirectory(cli)
