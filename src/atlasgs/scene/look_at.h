// A camera placed by where it is and what it looks at.
#pragma once

#include <Eigen/Core>

#include "atlasgs/scene/camera.h"

namespace atlasgs {

// Camera looking from `eye` at `target` with world `up` (OpenCV axes: x right, y down, z forward).
Camera LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, const Eigen::Vector3d& up,
              const Intrinsics& k);

}  // namespace atlasgs
