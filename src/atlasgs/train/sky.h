// The sky of outdoor captures: pixels where nothing is (not in the reference, whose COCO mapping
// sends "sky" to the wall class, so that its model fills the sky with wall surfels at whatever depth
// the photometric loss finds; on our synth street 340k anchors grew there, 20-26 m away). Here a
// sky pixel is kept empty instead: a loss drives the rendered opacity there to 0, and a learned
// environment colour (real spherical harmonics of degree 2 over the world ray direction, as the sky
// is at infinity) is composited behind the surfels, colour = rendered + (1 - alpha) env(ray), so
// that the RGB loss does not need surfels to paint the sky. Surfels whose centre falls on a sky pixel
// add nothing to the growth statistics of that view: growth follows surfaces.
//
// Where the sky is: the priors' own sky (Frame::sky: a sky/ mask or a 5th semantic class) wins;
// without it, and with sky.detect, the pixels where the depth prior has no value at all (0, NaN or
// +inf, not a depth beyond the 0 < d < 20 cap: most of a street is further than 20 m) that lie above
// the horizon (or connect to such pixels there), are not labelled floor or ceiling, and reach the
// image border above the horizon. The horizon comes from the poses only (CameraUp), so a resumed run
// finds the same sky.
#pragma once

#include <torch/torch.h>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "atlasgs/model/adam.h"
#include "atlasgs/scene/dataset.h"
#include "atlasgs/train/train_options.h"

namespace atlasgs {

// World up from the cameras: the direction the image x axes are most nearly perpendicular to (level
// cameras, whatever their pitch, have horizontal x axes), on the side of the images' up (-y); the
// images' mean up where all x axes are parallel.
Eigen::Vector3d CameraUp(const std::vector<Frame>& frames);

// [H,W] float {0,1}: the detected sky of a frame (see the file comment); zeros without a depth prior.
torch::Tensor DetectSky(const Frame& frame, const Eigen::Vector3d& up, const SkyOptions& options);

// The sky of every frame: Frame::sky where the priors give it, else detected (sky.detect), else an
// undefined tensor (no sky). Empty when sky.enabled is false.
std::vector<torch::Tensor> SkyMasks(const Dataset& dataset, const SkyOptions& options);

// [M] bool: surfels (world centres [M,3]) in front of `camera` whose centre projects onto a sky pixel.
torch::Tensor SurfelsOverSky(const torch::Tensor& means, const Camera& camera, const torch::Tensor& sky);

// [H,W,9] real SH basis of degree 2 for unit directions [H,W,3] (3DGS's constants and order).
torch::Tensor ShBasisDegree2(const torch::Tensor& dirs);
// [H,W,3] unit world ray directions through the pixel centres of a camera.
torch::Tensor PixelRayDirections(const Camera& camera);

class SkyBackground {
 public:
  SkyBackground() = default;  // inactive
  // Active when some training frame has sky pixels; the environment starts at their mean colour.
  SkyBackground(const SkyOptions& options, const Dataset& dataset, const std::vector<torch::Tensor>& masks,
                const std::vector<int>& train_frames);

  bool active() const { return active_; }
  // [H,W,3] environment colour behind the surfels of `camera`.
  torch::Tensor Environment(const Camera& camera) const;
  // color + (1 - alpha) env; `color` unchanged when inactive.
  torch::Tensor Composite(const torch::Tensor& color, const torch::Tensor& alpha, const Camera& camera) const;
  // Mean rendered opacity over the sky pixels (0 where the mask has none).
  static torch::Tensor OpacityLoss(const torch::Tensor& alpha, const torch::Tensor& sky);

  void Prepare(double progress);
  Adam& params() { return params_; }
  const Adam& params() const { return params_; }
  void Save(torch::serialize::OutputArchive& archive) const;
  // Loads the environment; a checkpoint that has one activates an inactive sky (sky.enabled).
  void Load(torch::serialize::InputArchive& archive);
  std::string Summary() const { return summary_; }

 private:
  SkyOptions options_;
  bool active_ = false;
  Adam params_;  // "sky/sh" [9, 3]
  std::string summary_ = "no sky";
};

}  // namespace atlasgs
