atlasgs_add_library(NAME train TORCH
  SRCS losses.cc train_options.cc train_presets.cc
  DEPS atlasgs_model)
atlasgs_add_test(NAME train SRCS losses_test.cc train_options_test.cc)
