atlasgs_add_library(NAME model TORCH
  SRCS adam.cc anchor_model.cc fused_decode.cc anchor_growth.cc frustum.cc surfel_model.cc
  DEPS atlasgs_scene)
atlasgs_add_test(NAME model SRCS adam_test.cc anchor_model_test.cc fused_decode_test.cc anchor_growth_test.cc surfel_model_test.cc)
# The Adam update's loop vectorises only where sqrt need not set errno (never read here). Without
# the PCH: it was compiled with other options.
set_source_files_properties(adam.cc PROPERTIES COMPILE_OPTIONS "-fno-math-errno" SKIP_PRECOMPILE_HEADERS ON)
