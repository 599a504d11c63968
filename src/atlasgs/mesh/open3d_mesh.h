// Conversion between atlasgs::TriangleMesh and Open3D's mesh (copies).
#pragma once

#include <memory>

#include "atlasgs/scene/ply_io.h"

namespace open3d::geometry {
class TriangleMesh;
}

namespace atlasgs {

std::shared_ptr<open3d::geometry::TriangleMesh> ToOpen3D(const TriangleMesh& mesh);
TriangleMesh FromOpen3D(const open3d::geometry::TriangleMesh& mesh);

}  // namespace atlasgs
