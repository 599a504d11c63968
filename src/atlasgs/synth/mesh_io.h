// Writing the GT mesh (Open3D PLY) and the initial point cloud PLY the reference trainer expects.
#pragma once

#include <filesystem>

#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/synth/geometry.h"

namespace atlasgs {

// Triangles in world metres, vertex colours = mean material albedo (Open3D WriteTriangleMesh).
void WriteSynthMeshPly(const std::filesystem::path& path, const SynthScene& scene);
// Binary little-endian PLY with float x y z nx ny nz and uchar red green blue, as 3DGS's storePly.
void WritePointsPly(const std::filesystem::path& path, const ColmapModel& model);

}  // namespace atlasgs
