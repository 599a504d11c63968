# libFuzzer harnesses, one per input format (./run fuzz; ATLASGS_FUZZ=ON with clang, its own build
# folder). Every source of the project is compiled with -fsanitize=fuzzer-no-link,address,undefined
# (top-level CMakeLists.txt); the harnesses link libFuzzer's main. The configuration and checkpoint
# harnesses compile the few train sources they exercise instead of linking the whole train module.
set(ATLASGS_TRAIN_DIR ${PROJECT_SOURCE_DIR}/src/atlasgs/train)
set(ATLASGS_CONFIG_SRCS ${ATLASGS_TRAIN_DIR}/train_options.cc ${ATLASGS_TRAIN_DIR}/train_presets.cc)

# atlasgs_fuzz(NAME <harness> SRCS ... DEPS ... [DEFS ...]) -> target atlasgs_fuzz_<harness>
function(atlasgs_fuzz)
  cmake_parse_arguments(A "" "NAME" "SRCS;DEPS;DEFS" ${ARGN})
  set(target atlasgs_fuzz_${A_NAME})
  add_executable(${target} ${A_SRCS})
  target_link_libraries(${target} PRIVATE ${A_DEPS})
  target_compile_definitions(${target} PRIVATE ${A_DEFS})
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  atlasgs_executable_pch(${target})
  list(APPEND ATLASGS_FUZZ_HARNESSES ${A_NAME})
  set(ATLASGS_FUZZ_HARNESSES ${ATLASGS_FUZZ_HARNESSES} PARENT_SCOPE)
endfunction()

atlasgs_fuzz(NAME npy SRCS fuzz_npy.cc DEPS atlasgs_util)
atlasgs_fuzz(NAME npz SRCS fuzz_npz.cc DEPS atlasgs_util)
atlasgs_fuzz(NAME image SRCS fuzz_image.cc DEPS atlasgs_util)
atlasgs_fuzz(NAME colmap_binary SRCS fuzz_colmap.cc DEPS atlasgs_scene)
atlasgs_fuzz(NAME colmap_text SRCS fuzz_colmap.cc DEPS atlasgs_scene DEFS ATLASGS_FUZZ_COLMAP_TEXT)
atlasgs_fuzz(NAME ply_points SRCS fuzz_ply.cc DEPS atlasgs_scene)
atlasgs_fuzz(NAME ply_mesh SRCS fuzz_ply.cc DEPS atlasgs_scene DEFS ATLASGS_FUZZ_PLY_MESH)
atlasgs_fuzz(NAME structure SRCS fuzz_structure.cc DEPS atlasgs_scene)
atlasgs_fuzz(NAME monosdf_cameras SRCS fuzz_monosdf_cameras.cc DEPS atlasgs_scene)
atlasgs_fuzz(NAME panoptic SRCS fuzz_panoptic.cc DEPS atlasgs_scene)
atlasgs_fuzz(NAME sens SRCS fuzz_sens.cc DEPS atlasgs_capture)
atlasgs_fuzz(NAME checkpoint SRCS fuzz_checkpoint.cc ${ATLASGS_TRAIN_DIR}/checkpoint_store.cc DEPS atlasgs_util)
atlasgs_fuzz(NAME config SRCS fuzz_config.cc ${ATLASGS_CONFIG_SRCS} DEPS atlasgs_model)

add_executable(atlasgs_fuzz_seeds make_seeds.cc ${ATLASGS_CONFIG_SRCS})
target_link_libraries(atlasgs_fuzz_seeds PRIVATE atlasgs_model atlasgs_capture)
target_link_options(atlasgs_fuzz_seeds PRIVATE -fsanitize=fuzzer-no-link)
atlasgs_executable_pch(atlasgs_fuzz_seeds)

add_custom_target(atlasgs_fuzz_all)
foreach(h ${ATLASGS_FUZZ_HARNESSES})
  add_dependencies(atlasgs_fuzz_all atlasgs_fuzz_${h})
endforeach()
add_dependencies(atlasgs_fuzz_all atlasgs_fuzz_seeds)
# The harness names, for ./run fuzz.
file(WRITE ${CMAKE_BINARY_DIR}/fuzz_harnesses.txt "${ATLASGS_FUZZ_HARNESSES}\n")
