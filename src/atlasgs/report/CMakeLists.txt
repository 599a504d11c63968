# Outputs built on a trained run: Gaussian-splat PLY export, the HTML report (CPU mesh renderer,
# SVG charts) and the ablation driver (train -> mesh -> eval per row).
atlasgs_add_library(NAME report TORCH
  SRCS splat_ply.cc mesh_render.cc svg_chart.cc html_report.cc ablation.cc
  DEPS atlasgs_eval atlasgs_mesh atlasgs_train Open3D::Open3D nlohmann_json::nlohmann_json)
atlasgs_add_test(NAME report SRCS splat_ply_test.cc mesh_render_test.cc report_test.cc ablation_test.cc DEPS atlasgs_synth)
