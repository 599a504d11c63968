# Two libraries: atlasgs_mesh_fusion (TSDF fusion, cluster filtering, Open3D conversion; no model, so
# `eval` can use it for re-fusion culling) and atlasgs_mesh (extraction from a trained run).
atlasgs_add_library(NAME mesh_fusion TORCH
  SRCS open3d_mesh.cc tsdf_fusion.cc cluster_filter.cc
  DEPS atlasgs_scene atlasgs_util Open3D::Open3D)
atlasgs_add_library(NAME mesh TORCH
  SRCS extract_mesh.cc
  DEPS atlasgs_mesh_fusion atlasgs_train)
atlasgs_add_test(NAME mesh SRCS tsdf_fusion_test.cc cluster_filter_test.cc extract_mesh_test.cc DEPS atlasgs_synth)
