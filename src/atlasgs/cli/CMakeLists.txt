# The `atlasgs` executable: main.cc plus one <name>_command.cc per subcommand. Each command file
# registers itself (see command.h), so adding a command touches no shared file.
file(GLOB ATLASGS_COMMAND_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_command.cc)
add_executable(atlasgs main.cc command.cc ${ATLASGS_COMMAND_SRCS})
target_include_directories(atlasgs PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(atlasgs PRIVATE CLI11::CLI11)
foreach(module ${ATLASGS_MODULES})
  if(TARGET atlasgs_${module})
    target_link_libraries(atlasgs PRIVATE atlasgs_${module})
  endif()
endforeach()
atlasgs_executable_pch(atlasgs)
set_target_properties(atlasgs PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

if(ATLASGS_BUILD_TESTS)
  add_test(NAME cli.ErrorsAndHappyPath COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:atlasgs>)
endif()
