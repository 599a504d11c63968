atlasgs_add_library(NAME scene TORCH
  SRCS camera.cc look_at.cc colmap_io.cc dataset.cc frame_priors.cc atlasgs_reader.cc monosdf_reader.cc dataset_readers.cc
       ply_io.cc ply_reader.cc point_filter.cc prior_import.cc coco_panoptic.cc
  DEPS atlasgs_util Open3D::Open3D)
atlasgs_add_test(NAME scene SRCS camera_test.cc colmap_io_test.cc dataset_test.cc dataset_readers_test.cc ply_io_test.cc point_filter_test.cc
                                prior_import_test.cc)
