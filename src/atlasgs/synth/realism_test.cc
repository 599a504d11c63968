// Rendering realism: soft lighting, `--texture low` with posters, `--realism high` datasets (that the
// default render stays what it was: raycaster_test.cc, SynthRender.DefaultRenderIsUnchanged).
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <omp.h>

#include <cmath>
#include <fstream>
#include <random>

#include "atlasgs/synth/dataset.h"
#include "atlasgs/synth/geometry.h"
#include "atlasgs/synth/image_noise.h"
#include "atlasgs/synth/lighting.h"
#include "atlasgs/synth/low_texture.h"
#include "atlasgs/synth/noise.h"
#include "atlasgs/synth/raycaster.h"
#include "atlasgs/synth/render.h"
#include "atlasgs/synth/texture.h"
#include "atlasgs/synth/trajectory.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {

namespace fs = std::filesystem;
using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

// A floor point: the hit of a ray cast straight down from local (xy, z_from).
struct SurfacePoint {
  int face = -1;
  Vec3 local, world;
};
SurfacePoint FloorBelow(const SynthScene& scene, const RayCaster& caster, const Vec2& xy, double z_from) {
  const Vec3 o = scene.world_from_local * Vec3(xy.x(), xy.y(), z_from);
  const Vec3 d = scene.world_from_local.rotation * Vec3(0, 0, -1);
  const RayHit hit = caster.Intersect(o, d);
  SurfacePoint p;
  if (!hit.Hit()) return p;
  p.face = hit.face;
  p.world = o + hit.t * d;
  p.local = scene.world_from_local.Inverse() * p.world;
  return p;
}

// Soft / simple irradiance at a point, the soft one averaged over many shading samples (its expectation).
double SoftOverSimple(const SynthScene& scene, const RayCaster& caster, const SurfacePoint& p, const Vec3& eye_local) {
  const SoftLightingModel model;
  const double simple = SynthIrradiance(scene, p.face, p.local, eye_local);
  double soft = 0;
  const int n = 256;
  for (int i = 0; i < n; ++i)
    soft += SynthIrradianceSoft(scene, caster, model, p.face, p.world, p.local, eye_local, synth_noise::Hash(9, i),
                                i % 4, 4);
  return soft / n / simple;
}

double FootprintDistance(const SolidBox& b, const Vec2& xy) {
  const Vec3 q = b.ToBoxFrame(Vec3(xy.x(), xy.y(), 0));
  return std::hypot(std::max(0.0, std::abs(q.x()) - b.hx), std::max(0.0, std::abs(q.y()) - b.hy));
}

double DistanceToWalls(const std::vector<Vec2>& poly, const Vec2& x) {
  double d = 1e30;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec2 p = poly[i], e = (poly[(i + 1) % poly.size()] - p).normalized();
    d = std::min(d, (x - p).dot(Vec2(-e.y(), e.x())));
  }
  return d;
}

TEST(SynthRealism, SoftLightingDarkensUnderADeskAndBesideAWardrobeButNotInTheOpen) {
  int desks = 0, wardrobes = 0, opens = 0;
  const Vec3 eye_offset(0.4, 0.3, 1.4);  // a camera above the floor, 1.4 m up
  for (uint64_t seed = 0; seed < 12; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const SynthScene scene = BuildRoomScene(seed);
    const RayCaster caster(scene.vertices, scene.triangles);
    for (const SolidBox& b : scene.solids) {
      if (b.z0 > 0.6 && b.hx > 0.3) {  // a desk's top slab (legs are thin): the floor under its centre
        const SurfacePoint p = FloorBelow(scene, caster, b.c, 0.3);
        ASSERT_GE(p.face, 0);
        ASSERT_EQ(scene.face_labels[p.face], kLabelFloor);
        const double ratio = SoftOverSimple(scene, caster, p, p.local + eye_offset);
        EXPECT_LT(ratio, 0.65);
        ++desks;
      }
      if (b.z0 == 0 && b.z1 > 1.5) {  // a wardrobe: the floor 5 cm in front of it
        // It stands against a wall along its x axis; of its two y sides the front is farther from the walls.
        const Vec2 y_axis(-std::sin(b.yaw), std::cos(b.yaw));
        Vec2 front = b.c + (b.hy + 0.05) * y_axis;
        const Vec2 back = b.c - (b.hy + 0.05) * y_axis;
        if (DistanceToWalls(scene.floor_polygon, back) > DistanceToWalls(scene.floor_polygon, front)) front = back;
        const SurfacePoint p = FloorBelow(scene, caster, front, 0.5);
        ASSERT_GE(p.face, 0);
        ASSERT_EQ(scene.face_labels[p.face], kLabelFloor);
        const Vec2 out = (front - b.c).normalized();  // the camera stands in front of it
        const double ratio = SoftOverSimple(scene, caster, p, p.local + Vec3(out.x(), out.y(), 1.4));
        EXPECT_LT(ratio, 0.85);
        ++wardrobes;
      }
    }
    // The most open floor point of a grid (0.65-0.92 m from everything in these rooms): only grazing AO
    // rays reach an obstacle within the AO distance, all lights are in view: about the same.
    Vec2 open(0, 0);
    double clearance = -1;
    for (double x = -3; x <= 3; x += 0.1)
      for (double y = -3; y <= 3; y += 0.1) {
        double c = DistanceToWalls(scene.floor_polygon, Vec2(x, y));
        for (const SolidBox& b : scene.solids) c = std::min(c, FootprintDistance(b, Vec2(x, y)));
        if (c > clearance) clearance = c, open = Vec2(x, y);
      }
    if (clearance < 0.6) continue;
    const SurfacePoint p = FloorBelow(scene, caster, open, 0.5);
    ASSERT_GE(p.face, 0);
    const double ratio = SoftOverSimple(scene, caster, p, p.local + eye_offset);
    EXPECT_NEAR(ratio, 1.0, 0.1);
    ++opens;
  }
  EXPECT_GE(desks, 2);
  EXPECT_GE(wardrobes, 4);
  EXPECT_GE(opens, 6);
}

TEST(SynthRealism, TheSunCastsShadowsOnTheStreet) {
  const SynthScene scene = BuildStreetScene(3);
  const RayCaster caster(scene.vertices, scene.triangles);
  const Vec3 sun = scene.lights[0].position_local;
  const Vec2 sun_xy = sun.head<2>().normalized();
  // Ground beside the first building, on its side away from the sun.
  const SolidBox& b = scene.solids[0];  // the street's solids are its buildings
  ASSERT_GT(b.z1, 5.0);
  const Vec2 ax(std::cos(b.yaw), std::sin(b.yaw)), ay(-std::sin(b.yaw), std::cos(b.yaw));
  const Vec2 sides[4] = {ax, -ax, ay, -ay};
  const double half[4] = {b.hx, b.hx, b.hy, b.hy};
  int away = 0;
  for (int i = 1; i < 4; ++i)
    if (sides[i].dot(sun_xy) < sides[away].dot(sun_xy)) away = i;
  const Vec2 shadowed = b.c + (half[away] + 0.5) * sides[away];
  const Vec3 eye(0, 0, 1.7);
  const SurfacePoint p_shadow = FloorBelow(scene, caster, shadowed, 1.0);
  ASSERT_GE(p_shadow.face, 0);
  EXPECT_LT(SoftOverSimple(scene, caster, p_shadow, eye), 0.5);
  // The plaza: a point whose sun ray is free (the plaza is >= 16 m across, the AO distance 4 m).
  int tested = 0;
  for (const Vec2& xy : {Vec2(0, 0), Vec2(5, 0), Vec2(-5, 0), Vec2(0, 5), Vec2(0, -5)}) {
    const SurfacePoint p = FloorBelow(scene, caster, xy, 1.0);
    ASSERT_GE(p.face, 0);
    if (caster.Occluded(p.world + 1e-3 * scene.up_in_world, scene.world_from_local.rotation * sun, 1e9)) continue;
    EXPECT_NEAR(SoftOverSimple(scene, caster, p, eye + Vec3(1, 0, 0)), 1.0, 0.02);
    ++tested;
    break;
  }
  EXPECT_EQ(tested, 1);
}

TEST(SynthRealism, SoftLightingChangesOnlyTheColour) {
  SynthOptions o;
  o.num_views = 6;
  o.width = 48;
  o.height = 36;
  const SynthScene scene = BuildRoomScene(2);
  const RayCaster caster(scene.vertices, scene.triangles);
  const std::vector<Camera> cams = SynthTrajectory(scene, o);
  RenderSettings soft;
  soft.lighting = LightingMode::kSoft;
  const ViewRender a = RenderView(scene, caster, cams[1], RenderSettings(), 5);
  const ViewRender b = RenderView(scene, caster, cams[1], soft, 5);
  EXPECT_EQ(a.depth, b.depth);
  EXPECT_EQ(a.normal, b.normal);
  EXPECT_EQ(a.label, b.label);
  EXPECT_NE(a.rgb.pixels, b.rgb.pixels);
  // Its simply lit companion (for the SfM keypoints) is the simple render.
  EXPECT_TRUE(a.simple_rgb.pixels.empty());
  EXPECT_EQ(b.simple_rgb.pixels, a.rgb.pixels);
  // Soft lighting only removes light (shadows, occlusion) up to its sampling noise.
  double sum_a = 0, sum_b = 0;
  for (size_t i = 0; i < a.linear.size(); ++i) sum_a += a.linear[i], sum_b += b.linear[i];
  EXPECT_LT(sum_b, sum_a);
  EXPECT_GT(sum_b, 0.5 * sum_a);
}

// Relative standard deviation of the albedo's luminance over `count` random points of `face`.
double AlbedoVariation(const SynthScene& scene, int face, int count, bool skip_posters) {
  const Rigid3 local_from_world = scene.world_from_local.Inverse();
  const auto& t = scene.triangles[face];
  const Vec3 a = local_from_world * scene.vertices[t[0]], b = local_from_world * scene.vertices[t[1]],
             c = local_from_world * scene.vertices[t[2]];
  const Material& m = scene.materials[scene.face_materials[face]];
  std::mt19937_64 rng(face);
  std::uniform_real_distribution<double> u01(0, 1);
  double sum = 0, sum2 = 0;
  int n = 0;
  while (n < count) {
    double r1 = u01(rng), r2 = u01(rng);
    if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
    const Vec3 x = a + r1 * (b - a) + r2 * (c - a);
    const double u = x.dot(scene.face_u[face]), v = x.dot(scene.face_v[face]);
    bool in_poster = false;
    for (const Poster& p : m.posters) in_poster |= u >= p.u0 - 0.01 && u <= p.u1 + 0.01 && v >= p.v0 - 0.01 && v <= p.v1 + 0.01;
    if (skip_posters && in_poster) continue;
    const double l = SynthAlbedo(scene, face, x).mean();
    sum += l, sum2 += l * l, ++n;
  }
  const double mean = sum / n;
  return std::sqrt(std::max(0.0, sum2 / n - mean * mean)) / mean;
}

TEST(SynthRealism, LowTexturePaintsWallsAndCeilingPlainAndKeepsFloorAndFurnitureTextured) {
  SynthScene def = BuildRoomScene(1);
  SynthScene low = BuildRoomScene(1);
  ApplyLowTexture(&low, 1);
  double wall_low = 0, wall_def = 1e9, floor_low = 1e9, other_low = 1e9;
  for (int f = 0; f < low.NumFaces(); ++f) {
    const uint8_t label = low.face_labels[f];
    if (label == kLabelWall || label == kLabelCeiling) {
      wall_low = std::max(wall_low, AlbedoVariation(low, f, 3000, true));
      wall_def = std::min(wall_def, AlbedoVariation(def, f, 3000, true));
    } else if (label == kLabelFloor) {
      floor_low = std::min(floor_low, AlbedoVariation(low, f, 3000, false));
    } else if (low.materials[low.face_materials[f]].kind != MaterialKind::kPlanks) {
      // Fabric and checker furniture (a wooden side of a few cm may show a single plank tone).
      const double area = (low.vertices[low.triangles[f][1]] - low.vertices[low.triangles[f][0]])
                              .cross(low.vertices[low.triangles[f][2]] - low.vertices[low.triangles[f][0]])
                              .norm();
      if (area > 0.2) other_low = std::min(other_low, AlbedoVariation(low, f, 3000, false));
    }
  }
  // Painted plaster: well below the default paint (which is itself faint).
  EXPECT_LT(wall_low, 0.004);
  EXPECT_GT(wall_def, 2.5 * wall_low);
  EXPECT_GT(floor_low, 0.10);
  EXPECT_GT(other_low, 0.05);
}

TEST(SynthRealism, PostersHangOnFreeWallsAndLeaveGeometryAndLabelsAlone) {
  for (uint64_t seed : {0, 1, 2, 3, 4, 5}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    SynthScene scene = BuildRoomScene(seed);
    const SynthScene def = scene;
    ApplyLowTexture(&scene, seed);
    EXPECT_EQ(scene.vertices, def.vertices);
    EXPECT_EQ(scene.face_labels, def.face_labels);
    EXPECT_EQ(scene.face_materials, def.face_materials);
    int posters = 0;
    for (int f = 0; f < scene.NumFaces(); ++f) {
      const Material& m = scene.materials[scene.face_materials[f]];
      if (m.posters.empty()) continue;
      ASSERT_EQ(scene.face_labels[f], kLabelWall);
      if (f + 1 < scene.NumFaces() && scene.face_materials[f + 1] == scene.face_materials[f]) continue;  // once per wall
      const int k = scene.face_parts[f];
      const Vec2 p = scene.floor_polygon[k], q = scene.floor_polygon[(k + 1) % scene.floor_polygon.size()];
      const Vec2 e = (q - p).normalized();
      for (const Poster& poster : m.posters) {
        ++posters;
        EXPECT_GE(poster.u0, p.dot(e));
        EXPECT_LE(poster.u1, q.dot(e));
        EXPECT_GE(poster.v0, 0.5);
        EXPECT_LE(poster.v1, scene.ceiling_height - 0.2);
        // Its picture differs from the wall paint; no solid stands in front of it.
        const Vec2 xy = p + (0.5 * (poster.u0 + poster.u1) - p.dot(e)) * e;
        const Vec3 centre_local(xy.x(), xy.y(), 0.5 * (poster.v0 + poster.v1));
        int differing = 0;
        for (double du : {-0.1, 0.0, 0.1})
          differing += (SynthAlbedo(scene, f, centre_local + du * Vec3(e.x(), e.y(), 0)) - m.color_a).norm() >
                       0.1 * m.color_a.norm();
        EXPECT_GE(differing, 2);
        for (const SolidBox& box : scene.solids)
          EXPECT_FALSE(box.Contains(centre_local + 0.05 * Vec3(-e.y(), e.x(), 0)));
      }
    }
    EXPECT_GE(posters, 2);
    EXPECT_LE(posters, 4);
  }
}

// A small dataset in `dir`.
fs::path Generate(const fs::path& dir, SynthOptions o) {
  o.num_views = 4;
  o.width = 64;
  o.height = 48;
  o.seed = 3;
  o.sfm_candidates_per_view = 100;
  GenerateDataset(o, dir);
  return dir;
}

std::vector<uint8_t> FileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

nlohmann::json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

TEST(SynthRealism, HighRealismIsDeterministicForAnyThreadCountAndChangesOnlyTheImages) {
  SynthOptions high;
  high.ApplyRealism(RealismLevel::kHigh);
  EXPECT_EQ(high.image_noise, ImageNoiseLevel::kRealistic);
  EXPECT_EQ(high.texture, TextureDetail::kLow);
  EXPECT_EQ(high.lighting, LightingMode::kSoft);
  EXPECT_EQ(high.sfm, SfmSource::kColmap);
  EXPECT_EQ(high.trajectory, TrajectoryKind::kHandheld);
  high.sfm = SfmSource::kSimulated;  // COLMAP on 4 images of 64x48 finds nothing (synth_colmap_test.cc runs it)
  // The handheld path moves the cameras (its own test, raycaster_test.cc); on the loop everything but the
  // images must stay byte-identical to the default.
  high.trajectory = TrajectoryKind::kLoop;
  const fs::path root = MakeTestDir();
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const fs::path one = Generate(root / "high_1_thread", high);
  omp_set_num_threads(2);
  const fs::path two = Generate(root / "high_2_threads", high);  // views in parallel
  omp_set_num_threads(3);
  const fs::path three = Generate(root / "high_3_threads", high);  // 4 views < 2 x 3: pixels in parallel
  omp_set_num_threads(threads);
  const fs::path def = Generate(root / "default", SynthOptions());
  for (int v = 0; v < 4; ++v) {
    const std::string stem = SynthStem(v);
    const ImageU8 a = ReadImage(one / "images" / (stem + ".png"));
    EXPECT_EQ(a.channels, 3);
    EXPECT_EQ(a.pixels, ReadImage(two / "images" / (stem + ".png")).pixels) << stem;
    EXPECT_EQ(a.pixels, ReadImage(three / "images" / (stem + ".png")).pixels) << stem;
    EXPECT_NE(a.pixels, ReadImage(def / "images" / (stem + ".png")).pixels) << stem;
    // Priors and GT are computed from the GT as before.
    for (const std::string& f : {"depths/" + stem + ".npy", "normals/" + stem + ".png", "gt/depth/" + stem + ".npy",
                                "gt/normal/" + stem + ".npy", "gt/semantic/" + stem + ".png"})
      EXPECT_EQ(FileBytes(one / f), FileBytes(def / f)) << f;
    const auto sem_high = ReadNpz(one / "semantics" / (stem + ".npz"));
    const auto sem_def = ReadNpz(def / "semantics" / (stem + ".npz"));
    EXPECT_EQ(sem_high.at("probabilities").bytes, sem_def.at("probabilities").bytes);
  }
  EXPECT_EQ(FileBytes(one / "gt/mesh.ply"), FileBytes(def / "gt/mesh.ply"));
  EXPECT_EQ(FileBytes(one / "gt/mesh_labels.npy"), FileBytes(def / "gt/mesh_labels.npy"));
  // scene.json records the settings, the model and each frame's exposure; a default dataset's has none.
  const nlohmann::json info = ReadJson(one / "gt/scene.json");
  const nlohmann::json& r = info.at("rendering");
  EXPECT_EQ(r.at("realism"), "high");
  EXPECT_EQ(r.at("image_noise"), "realistic");
  EXPECT_EQ(r.at("texture"), "low");
  EXPECT_EQ(r.at("lighting"), "soft");
  EXPECT_EQ(r.at("sfm"), "simulated");
  EXPECT_EQ(r.at("camera_model").at("noise_a").get<double>(), high.image_noise_model.noise_a);
  ASSERT_EQ(r.at("camera_frames").size(), 4u);
  for (int v = 0; v < 4; ++v)
    EXPECT_EQ(r.at("camera_frames")[v].at("exposure").get<double>(),
              DrawImageNoiseFrame(high.image_noise_model, 3, v).exposure);
  EXPECT_GE(r.at("posters").size(), 2u);
  EXPECT_EQ(ReadJson(one / "gt/scene.json"), ReadJson(two / "gt/scene.json"));
  EXPECT_FALSE(ReadJson(def / "gt/scene.json").contains("rendering"));
}

}  // namespace
}  // namespace atlasgs
