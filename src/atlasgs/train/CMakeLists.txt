atlasgs_add_library(NAME train TORCH
  SRCS losses.cc
  DEPS atlasgs_model)
atlasgs_add_test(NAME train SRCS losses_test.cc)
