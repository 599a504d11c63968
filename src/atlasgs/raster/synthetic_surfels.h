// Reproducible surfel sets for the rasterizer tests and `atlasgs bench raster` (independent of the
// synth module): random surfels in a camera's frustum, and surfels on the walls, floor and ceiling
// of a box room seen from inside.
#pragma once

#include <cstdint>
#include <vector>

#include "atlasgs/raster/kernels/kernel_types.h"
#include "atlasgs/scene/camera.h"

namespace atlasgs {

// Activated surfel parameters in double, row-major (the layout of raster_kernels::SurfelInputs).
struct SurfelSet {
  int64_t count = 0;
  std::vector<double> means, scales, quats, opacities, colors, semantics;

  void Resize(int64_t n);
  // Typed copy of every array (for the float kernels).
  template <typename S>
  struct Typed {
    std::vector<S> means, scales, quats, opacities, colors, semantics;
    raster_kernels::SurfelInputs<S> View(int64_t count) const {
      return {count,           means.data(),     scales.data(), quats.data(),
              opacities.data(), colors.data(), semantics.data()};
    }
  };
  template <typename S>
  Typed<S> As() const {
    auto cast = [](const std::vector<double>& v) { return std::vector<S>(v.begin(), v.end()); };
    return {cast(means), cast(scales), cast(quats), cast(opacities), cast(colors), cast(semantics)};
  }
};

struct RandomSurfelOptions {
  double min_depth = 1.0, max_depth = 4.0;
  double min_scale = 0.05, max_scale = 0.4;
  double min_opacity = 0.05, max_opacity = 0.95;
  double frustum_margin = 0.2;  // fraction of the image size by which centres may leave the view
};

// n surfels with centres in the frustum of `camera`, random orientation (unnormalised quaternions
// of norm 0.5..2), opacity, colour and softmax semantics.
SurfelSet RandomSurfels(int64_t n, const Camera& camera, uint64_t seed,
                        const RandomSurfelOptions& options = {});

// Camera inside a 6 x 4 x 3 m box room looking at a corner, and n surfels lying on the room's
// faces where they are visible from it, with a screen footprint of about 0.5..2 px sigma.
Camera RoomCamera(int width, int height);
SurfelSet RoomSurfels(int64_t n, const Camera& camera, uint64_t seed);

template <typename S>
raster_kernels::CameraParams<S> ToCameraParams(const Camera& camera,
                                               const double background[3] = nullptr);

}  // namespace atlasgs
