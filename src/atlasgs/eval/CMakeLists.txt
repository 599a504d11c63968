# Geometry metrics and the evaluation protocols. Needs no model: scene + util + Open3D, the model-free
# TSDF fusion of atlasgs_mesh_fusion (re-fusion culling) and synth's Embree RayCaster (depth rendering).
atlasgs_add_library(NAME eval TORCH
  SRCS labels.cc mesh_metrics.cc culling.cc protocol.cc
  DEPS atlasgs_mesh_fusion atlasgs_synth atlasgs_scene atlasgs_util Open3D::Open3D nlohmann_json::nlohmann_json)
atlasgs_add_test(NAME eval SRCS labels_test.cc mesh_metrics_test.cc culling_test.cc protocol_test.cc tsdf_reproduction_test.cc)
