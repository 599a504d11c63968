atlasgs_add_library(NAME bench TORCH
  SRCS train_benchmark.cc
  DEPS atlasgs_train)
atlasgs_add_test(NAME bench SRCS train_benchmark_test.cc DEPS atlasgs_synth)
