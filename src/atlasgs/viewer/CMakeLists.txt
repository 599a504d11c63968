# `atlasgs view`: an offline viewer page of a run (three.js + Spark, bundled by esbuild from web/,
# whose npm packages `./run setup` installs from web/package-lock.json), and its browser test.
set(ATLASGS_VIEWER_WEB ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(ATLASGS_ESBUILD ${ATLASGS_VIEWER_WEB}/node_modules/.bin/esbuild)
if(NOT EXISTS ${ATLASGS_ESBUILD})
  message(FATAL_ERROR "viewer: ${ATLASGS_ESBUILD} not found; install the viewer's npm packages with "
                      "`./run setup` (npm ci in ${ATLASGS_VIEWER_WEB})")
endif()
enable_language(ASM)
set(ATLASGS_VIEWER_BUNDLE ${CMAKE_CURRENT_BINARY_DIR}/atlasgs-viewer.js)
set(ATLASGS_VIEWER_HTML ${ATLASGS_VIEWER_WEB}/index.html)
add_custom_command(
  OUTPUT ${ATLASGS_VIEWER_BUNDLE}
  COMMAND ${ATLASGS_ESBUILD} ${ATLASGS_VIEWER_WEB}/main.js --bundle --format=iife --minify --legal-comments=eof
          --target=es2020 --log-level=error --outfile=${ATLASGS_VIEWER_BUNDLE}
  DEPENDS ${ATLASGS_VIEWER_WEB}/main.js ${ATLASGS_VIEWER_WEB}/package-lock.json
  WORKING_DIRECTORY ${ATLASGS_VIEWER_WEB}
  COMMENT "esbuild: viewer page script (three.js + Spark)")
configure_file(viewer_assets.S.in ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.S @ONLY)
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.S PROPERTIES
                            OBJECT_DEPENDS "${ATLASGS_VIEWER_BUNDLE};${ATLASGS_VIEWER_HTML}")
add_custom_target(atlasgs_viewer_bundle DEPENDS ${ATLASGS_VIEWER_BUNDLE})

atlasgs_add_library(NAME viewer TORCH
  SRCS splat_records.cc viewer_assets.cc viewer_page.cc ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.S
  DEPS atlasgs_report Open3D::Open3D nlohmann_json::nlohmann_json)
add_dependencies(atlasgs_viewer atlasgs_viewer_bundle)
atlasgs_add_test(NAME viewer SRCS viewer_test.cc DEPS atlasgs_synth)
if(ATLASGS_BUILD_TESTS)
  add_test(NAME viewer.BrowserShowsMeshAndSplats
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.sh $<TARGET_FILE:atlasgs>)
  set_tests_properties(viewer.BrowserShowsMeshAndSplats PROPERTIES TIMEOUT 600)
endif()
