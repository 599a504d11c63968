atlasgs_add_library(NAME atlanta TORCH
  SRCS plane_ransac.cc structure_estimation.cc structure_losses.cc structure_refit.cc structure_stats.cc
       wall_planes.cc floor_refine.cc
  DEPS atlasgs_scene)
atlasgs_add_test(NAME atlanta
  SRCS plane_ransac_test.cc structure_estimation_test.cc structure_losses_test.cc structure_refit_test.cc
       structure_stats_test.cc wall_planes_test.cc floor_refine_test.cc
  DEPS atlasgs_synth)
