atlasgs_add_library(NAME model TORCH
  SRCS adam.cc anchor_model.cc fused_decode.cc anchor_growth.cc frustum.cc surfel_model.cc
  DEPS atlasgs_scene)
atlasgs_add_test(NAME model SRCS adam_test.cc anchor_model_test.cc fused_decode_test.cc anchor_growth_test.cc surfel_model_test.cc)
