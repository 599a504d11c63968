// `atlasgs synth <out> --scene room|street ...`: synthetic Atlanta-world dataset with exact GT.
#include <iostream>

#include "atlasgs/cli/command.h"
#include "atlasgs/synth/dataset.h"

namespace atlasgs {
namespace {
CommandRunner Setup(CLI::App& app) {
  auto* sub = app.add_subcommand("synth", "Generate a synthetic Atlanta-world dataset with exact ground truth");
  struct Args {
    std::string out, scene = "room", prior_noise = "default", realism = "none", image_noise = "none",
                texture = "default", lighting = "simple", sfm = "simulated", colmap_matcher = "exhaustive", trajectory = "loop";
    SynthOptions options;
  };
  auto args = std::make_shared<Args>();
  sub->add_option("out", args->out, "Output dataset folder")->required();
  sub->add_option("--scene", args->scene, "room | street")->capture_default_str();
  sub->add_option("--views", args->options.num_views, "Number of views")->capture_default_str();
  sub->add_option("--width", args->options.width, "Image width")->capture_default_str();
  sub->add_option("--height", args->options.height, "Image height")->capture_default_str();
  sub->add_option("--seed", args->options.seed, "Random seed (output is deterministic for a seed)")
      ->capture_default_str();
  sub->add_option("--prior-noise", args->prior_noise, "none | default | strong")->capture_default_str();
  sub->add_option("--aa", args->options.aa_grid, "Anti-aliasing: aa x aa rays per pixel")->capture_default_str();
  sub->add_option("--realism", args->realism,
                  "none | high (= --image-noise realistic --texture low --lighting soft --sfm colmap --trajectory handheld; "
                  "those flags override it)")
      ->capture_default_str();
  auto* image_noise = sub->add_option("--image-noise", args->image_noise,
                                      "none | realistic: camera model (exposure, white balance, vignetting, blur, "
                                      "sensor noise, filmic tone curve)")
                          ->capture_default_str();
  auto* texture = sub->add_option("--texture", args->texture, "default | low: plain plaster walls and ceiling, posters")
                      ->capture_default_str();
  auto* lighting = sub->add_option("--lighting", args->lighting,
                                   "simple | soft: area lights with soft shadows, ambient occlusion")
                       ->capture_default_str();
  auto* sfm = sub->add_option("--sfm", args->sfm,
                              "simulated | colmap: SfM points triangulated by COLMAP from the rendered images at the "
                              "known poses (sparse on plain surfaces, outliers kept; needs Debian's colmap)")
                  ->capture_default_str();
  auto* trajectory = sub->add_option("--trajectory", args->trajectory,
                                     "loop | handheld: room cameras also face walls from close by and look up at "
                                     "the ceiling, as a handheld scan")
                         ->capture_default_str();
  sub->add_option("--colmap-matcher", args->colmap_matcher, "exhaustive | sequential (with --sfm colmap)")
      ->capture_default_str();
  sub->add_option("--colmap-threads", args->options.colmap.num_threads, "COLMAP threads (-1 = all cores)")
      ->capture_default_str();
  return [args, image_noise, texture, lighting, sfm, trajectory] {
    SynthOptions options = args->options;
    options.scene = ParseSynthSceneType(args->scene);
    options.prior_noise = ParsePriorNoiseLevel(args->prior_noise);
    options.ApplyRealism(ParseRealismLevel(args->realism));
    if (image_noise->count() > 0) options.image_noise = ParseImageNoiseLevel(args->image_noise);
    if (texture->count() > 0) options.texture = ParseTextureDetail(args->texture);
    if (lighting->count() > 0) options.lighting = ParseLightingMode(args->lighting);
    if (sfm->count() > 0) options.sfm = ParseSfmSource(args->sfm);
    if (trajectory->count() > 0) options.trajectory = ParseTrajectoryKind(args->trajectory);
    options.colmap.matcher = ParseSfmMatcher(args->colmap_matcher);
    // GenerateDataset logs the effective settings ("synth: realism high: image noise realistic, ...").
    const SynthSummary s = GenerateDataset(options, args->out);
    std::cout << "synth: " << s.num_views << " views, " << s.num_faces << " triangles (GT: observable "
              << s.gt_area << " of " << s.rendered_area << " m^2, " << s.num_gt_faces << " triangles), " << s.sfm.points
              << " SfM points; views " << s.views_seconds << " s (ray casting " << s.render_seconds
              << " s summed over views), SfM " << s.sfm_seconds << " s, total " << s.total_seconds << " s\n";
    return 0;
  };
}
const CommandRegistration kRegistration{"synth", &Setup};
}  // namespace
}  // namespace atlasgs
