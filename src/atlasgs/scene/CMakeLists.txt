atlasgs_add_library(NAME scene
  SRCS camera.cc colmap_io.cc
  DEPS atlasgs_util)
atlasgs_add_test(NAME scene SRCS camera_test.cc colmap_io_test.cc)
