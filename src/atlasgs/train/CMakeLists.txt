atlasgs_add_library(NAME train TORCH
  SRCS losses.cc fused_losses.cc sfm_depth.cc depth_anchoring.cc geometric_labels.cc exposure.cc sky.cc train_options.cc train_presets.cc view_render.cc model_driver.cc structure_prior.cc checkpoint_store.cc
       structure_diagnostics.cc trainer.cc training_run.cc render_views.cc
  DEPS atlasgs_model atlasgs_raster atlasgs_atlanta)
atlasgs_add_test(NAME train SRCS losses_test.cc sfm_depth_test.cc depth_anchoring_test.cc geometric_labels_test.cc exposure_test.cc sky_test.cc train_options_test.cc trainer_test.cc
  structure_diagnostics_test.cc checkpoint_store_test.cc DEPS atlasgs_synth)
