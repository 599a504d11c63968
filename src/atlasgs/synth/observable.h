// The observable surface of a synthetic scene: what gt/mesh.ply holds and the evaluation compares to.
//
// The rendered mesh contains surfaces no capture can see because solids touch or nearly touch them:
// the floor under a wardrobe or a building, a wardrobe's back 2 cm from the wall and the wall behind
// it, the top of a desk leg under the slab, the seat under a sofa's backrest. A scanned GT mesh (the
// Replica meshes of the paper's evaluation) has none of these, so counting them penalises completeness
// for surface that does not exist to a camera. On the synth room they were 25 % of the GT area.
//
// A surface point is observable when the point `clearance` in front of it (along the face normal as
// wound: walls inwards, boxes outwards, floor up) is free space. Faces are bisected along their longest
// edge only where that test can change within the face, down to `resolution`; the leaves are kept or
// dropped by their centroid, so the boundary of what is kept is exact to within `resolution`.
#pragma once

#include <Eigen/Core>

#include "atlasgs/synth/geometry.h"

namespace atlasgs {

struct ObservableOptions {
  double clearance = 0.03;   // metres of free space a surface needs in front of it
  double resolution = 0.02;  // metres: longest edge of the triangles along the kept region's boundary
  void Validate() const;
};

// Not free space: inside one of `scene.solids`, below the floor (z < 0), and in a room also above the
// ceiling or outside the floor polygon. `p_local` is in the scene's local frame.
bool IsSolid(const SynthScene& scene, const Eigen::Vector3d& p_local);

// `scene` with its mesh (vertices, triangles and every per-face array) replaced by the observable part.
// Faces are split only near solids; vertices are not shared between faces.
SynthScene ObservableSurface(const SynthScene& scene, const ObservableOptions& options = {});

// Total triangle area of the scene's mesh, m^2.
double SurfaceArea(const SynthScene& scene);

}  // namespace atlasgs
