atlasgs_add_library(NAME raster TORCH
  SRCS kernels/rasterizer.cc reference_rasterizer.cc synthetic_surfels.cc render.cc
  DEPS atlasgs_scene)
atlasgs_add_test(NAME raster
  SRCS kernels/rasterizer_test.cc kernels/gradient_test.cc render_test.cc)
