atlasgs_add_library(NAME raster TORCH
  SRCS kernels/rasterizer.cc kernels/tile_kernels_generic.cc kernels/tile_kernels_avx2.cc
       kernels/tile_kernels_avx512.cc
       reference_rasterizer.cc synthetic_surfels.cc render.cc raster_benchmark.cc
  DEPS atlasgs_scene)
atlasgs_add_test(NAME raster
  SRCS kernels/rasterizer_test.cc kernels/gradient_test.cc render_test.cc)
# The SIMD helpers pass vector types by value between inline functions; the ABI note is moot.
target_compile_options(atlasgs_raster PRIVATE -Wno-psabi)
if(TARGET atlasgs_raster_tests)
  target_compile_options(atlasgs_raster_tests PRIVATE -Wno-psabi)
endif()
# AVX2 and AVX-512 builds of the tile kernels, chosen at run time (kernels/tile_kernels.h). Without the PCH: it
# was compiled for the baseline ISA.
set_source_files_properties(kernels/tile_kernels_avx2.cc PROPERTIES
  COMPILE_OPTIONS "-mavx2;-mfma" SKIP_PRECOMPILE_HEADERS ON)
set_source_files_properties(kernels/tile_kernels_avx512.cc PROPERTIES
  COMPILE_OPTIONS "-mavx2;-mfma;-mavx512f;-mavx512vl;-mavx512dq;-mavx512bw" SKIP_PRECOMPILE_HEADERS ON)
