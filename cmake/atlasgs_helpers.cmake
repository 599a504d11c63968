# One precompiled header for <torch/torch.h>, shared by every target that includes torch: a torch
# translation unit costs ~40-60 s on 2 cores without it.
add_library(atlasgs_torch_pch STATIC ${PROJECT_SOURCE_DIR}/cmake/torch_pch.cc)
target_link_libraries(atlasgs_torch_pch PUBLIC torch Eigen3::Eigen OpenMP::OpenMP_CXX)
target_compile_options(atlasgs_torch_pch PUBLIC -Wall -Wno-sign-compare -Wno-unused-parameter)
target_precompile_headers(atlasgs_torch_pch PRIVATE <torch/torch.h> <Eigen/Core> <Eigen/Geometry>
                          <vector> <string> <memory> <functional>)

# Executables reuse the library PCH, which is built with -fPIC; compile them with -fPIC (not -fPIE)
# so that the PCH stays valid for them.
function(atlasgs_executable_pch target)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE OFF)
  target_compile_options(${target} PRIVATE -fPIC)
  target_precompile_headers(${target} REUSE_FROM atlasgs_torch_pch)
endfunction()

# atlasgs_add_library(NAME <module> SRCS ... DEPS ... [TORCH])
# Defines target atlasgs_<module>. TORCH: the module's sources include torch (reuses the PCH).
function(atlasgs_add_library)
  cmake_parse_arguments(A "TORCH" "NAME" "SRCS;DEPS" ${ARGN})
  set(target atlasgs_${A_NAME})
  add_library(${target} STATIC ${A_SRCS})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${target} PUBLIC atlasgs_torch_pch ${A_DEPS})
  if(A_TORCH)
    target_precompile_headers(${target} REUSE_FROM atlasgs_torch_pch)
  endif()
endfunction()

# atlasgs_add_test(NAME <module> SRCS ... DEPS ...)
# One gtest binary per module; every TEST becomes its own CTest entry named <module>.<Suite>.<Test>.
function(atlasgs_add_test)
  if(NOT ATLASGS_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(A "" "NAME" "SRCS;DEPS" ${ARGN})
  set(target atlasgs_${A_NAME}_tests)
  add_executable(${target} ${A_SRCS})
  target_link_libraries(${target} PRIVATE atlasgs_${A_NAME} ${A_DEPS} GTest::gtest GTest::gtest_main)
  atlasgs_executable_pch(${target})
  target_compile_definitions(${target} PRIVATE ATLASGS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(${target} TEST_PREFIX "${A_NAME}." DISCOVERY_TIMEOUT 120
                       PROPERTIES TIMEOUT 600)
endfunction()
