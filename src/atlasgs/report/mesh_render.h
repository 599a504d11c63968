// Small CPU mesh renderer for the report: a z-buffer triangle rasteriser (near-plane clipping,
// perspective-correct vertex colours, Lambert shading with a light at the camera), and the
// distance of mesh vertices to a reference mesh for error colouring.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "atlasgs/scene/camera.h"
#include "atlasgs/scene/ply_io.h"
#include "atlasgs/util/image_io.h"

namespace atlasgs {

struct MeshRenderOptions {
  Eigen::Vector3f background{1.0f, 1.0f, 1.0f};
  Eigen::Vector3f default_color{0.75f, 0.75f, 0.75f};  // when there are no vertex colours
  float ambient = 0.3f;         // shade = ambient + (1 - ambient) |n . view ray|
  double near_plane = 0.02;     // metres; triangles are clipped against z = near_plane
  bool cull_back_faces = false; // drop faces whose winding normal points away from the camera
};

struct MeshRender {
  ImageU8 image;              // RGB8, width x height of the camera
  std::vector<float> depth;   // z per pixel, row-major; 0 = background
  std::vector<int> face;      // triangle index per pixel; -1 = background
};

// Renders `mesh` at `camera` (pixel (i, j) sampled at its centre (i + 0.5, j + 0.5)). `colors`: one
// RGB in [0, 1] per vertex, or empty for default_color. Multi-threaded over image row bands.
MeshRender RenderMesh(const TriangleMesh& mesh, const std::vector<Eigen::Vector3f>& colors, const Camera& camera,
                      const MeshRenderOptions& options = {});

// Exact distance from each point to the surface of `reference` (Open3D RaycastingScene).
std::vector<double> DistanceToMesh(const std::vector<Eigen::Vector3d>& points, const TriangleMesh& reference);

// Error colour map on [0, 1]: dark blue (0) -> cyan -> green -> yellow -> red (1); clamped.
Eigen::Vector3f ErrorColor(double t);

}  // namespace atlasgs
