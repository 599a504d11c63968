// Labelled triangle meshes of the synthetic Atlanta-world scenes.
//
// A scene is built in a "local" frame (z up, floor at z = 0, metres) and then moved by a seeded random
// rigid transform `world_from_local` so that gravity is not axis-aligned downstream. `vertices`,
// `face_normals`, and the cameras are in world coordinates; textures and lights are evaluated in the
// local frame (materials are parameterised there).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

#include "atlasgs/scene/camera.h"
#include "atlasgs/synth/options.h"

namespace atlasgs {

// Semantic classes, in the trainer's order.
enum SemanticLabel : uint8_t { kLabelWall = 0, kLabelFloor = 1, kLabelCeiling = 2, kLabelOther = 3, kLabelNone = 255 };

enum class MaterialKind { kPlain, kPlanks, kTiles, kFabric, kChecker, kFacade, kAsphalt };

// A printed picture on a wall (`--texture low`): a region of the wall material's texture, framed.
struct Poster {
  double u0 = 0, u1 = 0, v0 = 0, v1 = 0;  // extent in the face's (u, v) coordinates, metres
  Eigen::Vector3d colors[3];              // palette of the picture (linear RGB)
  uint64_t seed = 0;
};

struct Material {
  MaterialKind kind = MaterialKind::kPlain;
  Eigen::Vector3d color_a{0.8, 0.8, 0.8};  // linear RGB albedo
  Eigen::Vector3d color_b{0.5, 0.5, 0.5};
  double scale = 1.0;  // pattern period in metres (planks width, tile size, ...)
  uint64_t seed = 0;
  // kPlain paint: relative amplitudes of the noise at ~0.25 m and of the fine one at paint_fine_freq
  // lattice cells per metre (synth/low_texture.h lowers them), and the posters on it.
  double paint_coarse = 0.02, paint_fine = 0.01, paint_fine_freq = 50;
  std::vector<Poster> posters;
};

struct SynthLight {
  Eigen::Vector3d position_local = Eigen::Vector3d::Zero();  // or the direction towards the light
  double intensity = 1.0;
  bool directional = false;
};

// A solid box of the scene (furniture piece, building), in the local frame: footprint centred at `c`
// with half sizes hx along (cos yaw, sin yaw) and hy along the perpendicular, from z0 to z1.
struct SolidBox {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  double hx = 0, hy = 0, yaw = 0, z0 = 0, z1 = 0;
  // (u along the box's x axis, v across it, z) of a local-frame point.
  Eigen::Vector3d ToBoxFrame(const Eigen::Vector3d& p_local) const;
  // Strictly inside (local frame).
  bool Contains(const Eigen::Vector3d& p_local) const;
};

struct SynthScene {
  SynthSceneType type = SynthSceneType::kRoom;
  // Mesh (world frame). Planar patches have their own vertices (no sharing across creases).
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<Eigen::Vector3d> face_normals;  // unit, world frame, as wound (walls point inwards)
  std::vector<uint8_t> face_labels;           // SemanticLabel
  std::vector<int> face_materials;            // index into materials
  std::vector<int> face_parts;                // 0.. per wall / furniture piece / building (for tests)
  // Texture axes per face in the local frame: (u, v) = (x_local . face_u, x_local . face_v).
  std::vector<Eigen::Vector3d> face_u, face_v;
  std::vector<Material> materials;
  std::vector<SynthLight> lights;
  double ambient = 0.3;
  Eigen::Vector3d sky_color{0.55, 0.7, 0.95};

  Rigid3 world_from_local;
  // Atlanta structure in world: floor n.x = floor_offset, ceiling n.x = ceiling_offset (0 if none).
  Eigen::Vector3d up_in_world{0, 0, 1};
  double floor_offset = 0, ceiling_offset = 0;
  bool has_ceiling = true;
  double ceiling_height = 0;  // local z of the ceiling (room)

  // Layout facts the trajectory needs (local frame).
  std::vector<Eigen::Vector2d> floor_polygon;  // room: CCW, convex; street: plaza outline
  int num_walls = 0;                           // room: wall i has face_parts == i
  int num_pieces = 0;                          // furniture pieces / buildings
  // Every box added to the mesh, as a solid (local frame). With the room's enclosure (outside the
  // floor polygon, below the floor, above the ceiling) and the street's ground (below z = 0) they tell
  // which space is not free (synth/observable.h).
  std::vector<SolidBox> solids;

  int NumFaces() const { return static_cast<int>(triangles.size()); }
};

// Room: convex irregular polygon (6 walls, at least two corners far from 90 degrees), floor,
// ceiling at ~2.7 m, 5-8 furniture pieces (textured), 4 ceiling lights. Tilted by the seed.
SynthScene BuildRoomScene(uint64_t seed, bool tilt_gravity = true);
// Street: ground plane, 6-10 box buildings around a plaza whose facades face many directions, sun.
SynthScene BuildStreetScene(uint64_t seed, bool tilt_gravity = true);
SynthScene BuildScene(SynthSceneType type, uint64_t seed, bool tilt_gravity = true);

// Interior angles (degrees) of a polygon, one per vertex.
std::vector<double> PolygonInteriorAnglesDeg(const std::vector<Eigen::Vector2d>& polygon);

}  // namespace atlasgs
