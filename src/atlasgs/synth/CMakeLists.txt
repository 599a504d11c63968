atlasgs_add_library(NAME synth
  SRCS options.cc geometry.cc texture.cc raycaster.cc trajectory.cc render.cc priors.cc sfm.cc mesh_io.cc
       observable.cc image_noise.cc lighting.cc low_texture.cc colmap_sfm.cc dataset.cc
  DEPS atlasgs_sfm atlasgs_scene atlasgs_util embree Open3D::Open3D nlohmann_json::nlohmann_json)
atlasgs_add_test(NAME synth SRCS geometry_test.cc raycaster_test.cc priors_test.cc dataset_test.cc monosdf_export_test.cc
     observable_test.cc image_noise_test.cc realism_test.cc colmap_sfm_test.cc)
