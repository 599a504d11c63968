// Small CPU mesh renderer for the report: a z-buffer triangle rasteriser (near-plane clipping,
// perspective-correct vertex colours, Lambert shading with a light at the camera), and the
// distance of mesh vertices to a reference mesh for error colouring.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "atlasgs/scene/camera.h"
#include "atlasgs/scene/dataset.h"
#include "atlasgs/scene/look_at.h"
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

// Which way is up in a dataset: the Atlanta gravity normal (floor -> cameras) if it has a structure
// estimate, else the mean camera up (-y); and the mean viewing direction of its cameras.
Eigen::Vector3d SceneUp(const Dataset& dataset);
Eigen::Vector3d MeanViewDirection(const Dataset& dataset);

// The overview of a mesh that the report and the viewer open with: its bounding-box centre seen from
// 50 degrees above the horizon, from behind the cameras' mean horizontal viewing direction, far
// enough for a 55-degree field of view to hold the box.
struct OverviewPose {
  Eigen::Vector3d eye, target, up;
  double fov_rad = 55.0 * 3.14159265358979323846 / 180;
  double radius = 1;  // half the bounding-box diagonal
};
OverviewPose MeshOverview(const std::vector<Eigen::Vector3d>& vertices, const Eigen::Vector3d& up,
                          const Eigen::Vector3d& forward);

// Error colour map on [0, 1]: dark blue (0) -> cyan -> green -> yellow -> red (1); clamped.
Eigen::Vector3f ErrorColor(double t);

}  // namespace atlasgs
