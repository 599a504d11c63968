// End-to-end: generate small datasets, read them back from disk with the project's readers and
// Open3D, and check them against the GT mesh.
#include "atlasgs/synth/dataset.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/io/TriangleMeshIO.h>

#include <cmath>
#include <unistd.h>

#include <fstream>

#include "atlasgs/scene/colmap_io.h"
#include "atlasgs/synth/geometry.h"
#include "atlasgs/synth/observable.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {

namespace fs = std::filesystem;
using Vec3 = Eigen::Vector3d;

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5).
Vec3 ClosestOnTriangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

struct Frame {
  std::string name;
  Intrinsics k;
  Rigid3 cam_from_world;
};

struct Dataset {
  fs::path dir;
  SynthOptions options;
  SynthSummary summary;
  open3d::geometry::TriangleMesh mesh;    // gt/mesh.ply: the observable surface
  std::vector<uint8_t> face_labels;       // gt/mesh_labels.npy
  open3d::geometry::TriangleMesh rendered;  // the triangles the renderer casts rays against
  std::vector<uint8_t> rendered_labels;
  std::vector<Frame> frames;
};

const Dataset& Generate(SynthSceneType type) {
  static Dataset room, street;
  Dataset& d = type == SynthSceneType::kRoom ? room : street;
  if (!d.dir.empty()) return d;
  // One folder per process: CTest runs the tests of this binary as parallel processes.
  d.dir = fs::temp_directory_path() / "atlasgs_tests" /
          ((type == SynthSceneType::kRoom ? "synth_room_" : "synth_street_") + std::to_string(::getpid()));
  fs::remove_all(d.dir);
  d.options.scene = type;
  d.options.num_views = 6;
  d.options.width = 128;
  d.options.height = 96;
  d.options.seed = 4;
  d.options.sfm_candidates_per_view = 300;
  d.summary = GenerateDataset(d.options, d.dir);
  EXPECT_TRUE(open3d::io::ReadTriangleMesh((d.dir / "gt/mesh.ply").string(), d.mesh));
  const NpyArray labels = ReadNpy(d.dir / "gt/mesh_labels.npy");
  EXPECT_EQ(labels.dtype, "u1");
  d.face_labels = labels.bytes;
  const SynthScene scene = BuildScene(type, d.options.seed, d.options.tilt_gravity);
  d.rendered.vertices_ = scene.vertices;
  d.rendered.triangles_ = scene.triangles;
  d.rendered_labels = scene.face_labels;
  std::ifstream in(d.dir / "gt/cameras.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  for (const auto& f : j.at("frames")) {
    Frame fr;
    fr.name = f.at("name");
    fr.k = {f.at("width"), f.at("height"), f.at("fx"), f.at("fy"), f.at("cx"), f.at("cy")};
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m(r, c) = f.at("cam_from_world")[r][c];
    fr.cam_from_world = Rigid3::FromMatrix(m);
    d.frames.push_back(fr);
  }
  return d;
}

std::string Stem(const std::string& name) { return name.substr(0, name.size() - 4); }

// Nearest faces of the mesh to p: distance and the faces within `tol` of the minimum.
double NearestFaces(const open3d::geometry::TriangleMesh& mesh, const Vec3& p, double tol, std::vector<int>* faces) {
  double best = 1e30;
  std::vector<double> dist(mesh.triangles_.size());
  for (size_t f = 0; f < mesh.triangles_.size(); ++f) {
    const auto& t = mesh.triangles_[f];
    dist[f] = (ClosestOnTriangle(p, mesh.vertices_[t[0]], mesh.vertices_[t[1]], mesh.vertices_[t[2]]) - p).norm();
    best = std::min(best, dist[f]);
  }
  faces->clear();
  for (size_t f = 0; f < dist.size(); ++f)
    if (dist[f] <= best + tol) faces->push_back(static_cast<int>(f));
  return best;
}

class SynthDatasetTest : public ::testing::TestWithParam<SynthSceneType> {};

TEST_P(SynthDatasetTest, LayoutIsComplete) {
  const Dataset& d = Generate(GetParam());
  ASSERT_EQ(d.frames.size(), 6u);
  for (const Frame& f : d.frames) {
    const std::string stem = Stem(f.name);
    EXPECT_EQ(stem.size(), 6u);
    const ImageU8 img = ReadImage(d.dir / "images" / f.name);
    EXPECT_EQ(img.width, 128);
    EXPECT_EQ(img.height, 96);
    EXPECT_EQ(img.channels, 3);
    const NpyArray depth = ReadNpy(d.dir / "depths" / (stem + ".npy"));
    EXPECT_EQ(depth.dtype, "f4");
    EXPECT_EQ(depth.shape, (std::vector<int64_t>{96, 128}));
    const auto sem = ReadNpz(d.dir / "semantics" / (stem + ".npz"));
    EXPECT_EQ(sem.at("probabilities").shape, (std::vector<int64_t>{96, 128, 4}));
    EXPECT_EQ(sem.at("confidence").shape, (std::vector<int64_t>{96, 128}));
    EXPECT_EQ(ReadNpy(d.dir / "gt/normal" / (stem + ".npy")).shape, (std::vector<int64_t>{96, 128, 3}));
    // Normal prior PNG: decoded as the reference does, it faces the camera.
    const ImageU8 npng = ReadImage(d.dir / "normals" / f.name, 3);
    const std::vector<float> gt_depth = ReadNpy(d.dir / "gt/depth" / (stem + ".npy")).ToFloat();
    int facing = 0, valid = 0;
    for (int y = 0; y < 96; ++y)
      for (int x = 0; x < 128; ++x) {
        if (gt_depth[y * 128 + x] <= 0) continue;
        Vec3 n;
        for (int c = 0; c < 3; ++c) n[c] = -(2.0 * npng.at(x, y, c) / 255.0 - 1.0);
        const Vec3 ray((x + 0.5 - f.k.cx) / f.k.fx, (y + 0.5 - f.k.cy) / f.k.fy, 1);
        facing += n.normalized().dot(ray.normalized()) < 0.01;  // 8-bit quantisation at grazing angles
        ++valid;
      }
    EXPECT_EQ(facing, valid);
  }
  EXPECT_TRUE(fs::exists(d.dir / "sparse/points3D.ply"));
  EXPECT_FALSE(fs::exists(d.dir / "sparse/structure_normal.txt"));
  std::ifstream in(d.dir / "gt/scene.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("has_ceiling").get<bool>(), GetParam() == SynthSceneType::kRoom);
  EXPECT_EQ(j.at("prior_noise").get<std::string>(), "default");
}

TEST_P(SynthDatasetTest, GtDepthBackProjectsOntoTheMeshAndNormalsMatchFaces) {
  const Dataset& d = Generate(GetParam());
  ASSERT_EQ(d.face_labels.size(), d.mesh.triangles_.size());
  ASSERT_GT(d.mesh.triangles_.size(), 0u);
  // Every seen point is on the rendered triangles (exactly) and near the observable GT mesh: a camera
  // can look a little into a slot narrower than the clearance (synth/observable.h), not further.
  double worst = 0, worst_angle = 0, worst_observable = 0;
  int checked = 0, label_mismatch = 0;
  std::vector<int> faces;
  for (const Frame& f : d.frames) {
    const std::string stem = Stem(f.name);
    const std::vector<float> depth = ReadNpy(d.dir / "gt/depth" / (stem + ".npy")).ToFloat();
    const std::vector<float> normal = ReadNpy(d.dir / "gt/normal" / (stem + ".npy")).ToFloat();
    const ImageU8 sem = ReadImage(d.dir / "gt/semantic" / f.name, 1);
    const Rigid3 world_from_cam = f.cam_from_world.Inverse();
    for (int y = 0; y < f.k.height; y += 2)
      for (int x = 0; x < f.k.width; x += 2) {
        const size_t p = static_cast<size_t>(y) * f.k.width + x;
        const uint8_t label = sem.at(x, y, 0);
        if (depth[p] == 0) {
          EXPECT_EQ(label, 255);
          EXPECT_EQ(normal[3 * p], 0.f);
          continue;
        }
        const double z = depth[p];
        const Vec3 x_cam((x + 0.5 - f.k.cx) / f.k.fx * z, (y + 0.5 - f.k.cy) / f.k.fy * z, z);
        const Vec3 x_world = world_from_cam * x_cam;
        if (x % 8 == 0 && y % 8 == 0) {
          std::vector<int> unused;
          worst_observable = std::max(worst_observable, NearestFaces(d.mesh, x_world, 0, &unused));
        }
        const double dist = NearestFaces(d.rendered, x_world, 1e-4, &faces);
        worst = std::max(worst, dist);
        // The GT normal is the normal of one of the touching faces (camera frame, facing the camera).
        const Vec3 n_gt(normal[3 * p], normal[3 * p + 1], normal[3 * p + 2]);
        double best_angle = 180;
        bool label_ok = false;
        for (int fi : faces) {
          const auto& t = d.rendered.triangles_[fi];
          Vec3 n = (d.rendered.vertices_[t[1]] - d.rendered.vertices_[t[0]])
                       .cross(d.rendered.vertices_[t[2]] - d.rendered.vertices_[t[0]])
                       .normalized();
          n = f.cam_from_world.rotation * n;
          if (n.dot(x_cam) > 0) n = -n;
          best_angle = std::min(best_angle, std::acos(std::clamp(n.dot(n_gt.normalized()), -1.0, 1.0)) * 180 / M_PI);
          label_ok |= d.rendered_labels[fi] == label;
        }
        EXPECT_NEAR(n_gt.norm(), 1.0, 1e-5);
        worst_angle = std::max(worst_angle, best_angle);
        label_mismatch += !label_ok;
        ++checked;
      }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_LE(worst, 1e-3) << "back-projected GT depth must land on the rendered mesh";
  EXPECT_LT(worst_observable, ObservableOptions().clearance) << "and near gt/mesh.ply";
  EXPECT_LT(worst, 1e-4);  // in fact float32 depth rounding only
  EXPECT_LT(worst_angle, 0.05);
  EXPECT_EQ(label_mismatch, 0);
}

TEST_P(SynthDatasetTest, LabelFractionsAreSane) {
  const Dataset& d = Generate(GetParam());
  int64_t counts[5] = {0, 0, 0, 0, 0}, total = 0;
  for (const Frame& f : d.frames) {
    const ImageU8 sem = ReadImage(d.dir / "gt/semantic" / f.name, 1);
    for (uint8_t l : sem.pixels) {
      ASSERT_TRUE(l <= 3 || l == 255);
      ++counts[l == 255 ? 4 : l];
      ++total;
    }
  }
  auto frac = [&](int i) { return static_cast<double>(counts[i]) / total; };
  if (GetParam() == SynthSceneType::kRoom) {
    EXPECT_GT(frac(0), 0.2);    // walls
    EXPECT_GT(frac(1), 0.05);   // floor
    EXPECT_GT(frac(2), 0.03);   // ceiling
    EXPECT_GT(frac(3), 0.02);   // furniture
    EXPECT_EQ(counts[4], 0);    // closed room
  } else {
    EXPECT_EQ(counts[2], 0);    // no ceiling
    EXPECT_GT(frac(0), 0.1);    // facades
    EXPECT_GT(frac(1), 0.1);    // ground
    EXPECT_GT(frac(4), 0.02);   // sky
  }
}

TEST_P(SynthDatasetTest, StructureMatchesTheMeshFloorAndCeiling) {
  const Dataset& d = Generate(GetParam());
  std::ifstream in(d.dir / "gt/structure.txt");
  double s[5];
  for (double& v : s) ASSERT_TRUE(in >> v);
  const Vec3 n(s[0], s[1], s[2]);
  EXPECT_NEAR(n.norm(), 1.0, 1e-9);
  EXPECT_LT(n.cwiseAbs().maxCoeff(), 0.999);  // gravity is not axis-aligned
  int floor_faces = 0, ceiling_faces = 0;
  for (size_t f = 0; f < d.face_labels.size(); ++f) {
    const auto& t = d.mesh.triangles_[f];
    for (int k = 0; k < 3; ++k) {
      const double h = n.dot(d.mesh.vertices_[t[k]]);
      if (d.face_labels[f] == kLabelFloor) {
        EXPECT_NEAR(h, s[3], 1e-6);
      }
      if (d.face_labels[f] == kLabelCeiling) {
        EXPECT_NEAR(h, s[4], 1e-6);
      }
      // Nothing lies below the floor (n points up); nothing above the ceiling.
      EXPECT_GE(h, s[3] - 1e-6);
      if (GetParam() == SynthSceneType::kRoom) {
        EXPECT_LE(h, s[4] + 1e-6);
      }
    }
    floor_faces += d.face_labels[f] == kLabelFloor;
    ceiling_faces += d.face_labels[f] == kLabelCeiling;
  }
  EXPECT_GT(floor_faces, 0);
  if (GetParam() == SynthSceneType::kRoom) {
    EXPECT_GT(ceiling_faces, 0);
    EXPECT_GT(s[4] - s[3], 2.5);
  } else {
    EXPECT_EQ(ceiling_faces, 0);
    EXPECT_EQ(s[4], 0.0);
  }
  // Camera heights are plausible: room cameras between floor and ceiling, street ones above ground.
  for (const Frame& f : d.frames) {
    const double h = n.dot(f.cam_from_world.Inverse().translation) - s[3];
    EXPECT_GT(h, 1.0);
    if (GetParam() == SynthSceneType::kRoom) {
      EXPECT_LT(h, s[4] - s[3]);
    }
  }
}

TEST_P(SynthDatasetTest, ColmapPointsReprojectIntoTheImagesThatTrackThem) {
  const Dataset& d = Generate(GetParam());
  const ColmapModel bin = ReadColmapModelBinary(d.dir / "sparse");
  const ColmapModel txt = ReadColmapModelText(d.dir / "sparse");
  ASSERT_EQ(bin.points3D.size(), txt.points3D.size());
  ASSERT_EQ(bin.images.size(), 6u);
  ASSERT_EQ(bin.cameras.size(), 1u);
  EXPECT_EQ(bin.cameras.at(1).model, "PINHOLE");
  const Intrinsics k = ColmapCameraToIntrinsics(bin.cameras.at(1), "test");
  ASSERT_GT(bin.points3D.size(), 200u);
  // Poses agree with gt/cameras.json.
  for (const auto& [id, img] : bin.images) {
    const Frame& f = d.frames.at(id - 1);
    EXPECT_EQ(img.name, f.name);
    EXPECT_LT((img.CamFromWorld().Matrix() - f.cam_from_world.Matrix()).cwiseAbs().maxCoeff(), 1e-9);
  }
  int good = 0;
  std::vector<int> faces;
  int per_label[4] = {0, 0, 0, 0};
  for (const auto& [id, p] : bin.points3D) {
    EXPECT_GE(id, 1u);
    ASSERT_GE(p.track.size(), 2u);
    EXPECT_NEAR(p.xyz.x(), txt.points3D.at(id).xyz.x(), 1e-6);
    double max_err = 0, sum_err = 0;
    for (const auto& el : p.track) {
      const ColmapImage& img = bin.images.at(el.image_id);
      ASSERT_LT(el.point2D_idx, img.xys.size());
      EXPECT_EQ(img.point3D_ids[el.point2D_idx], static_cast<int64_t>(id));
      Camera cam{k, img.CamFromWorld()};
      const Vec3 proj = cam.Project(p.xyz);
      const double e = proj.z() > 0 ? (proj.head<2>() - img.xys[el.point2D_idx]).norm() : 1e3;
      max_err = std::max(max_err, e);
      sum_err += e;
    }
    EXPECT_NEAR(p.error, sum_err / p.track.size(), 1e-3);
    // Inliers: reproject within a few pixels everywhere and lie within 5 cm of the surface (noise is
    // 1 cm RMS); ~2 % are outliers moved 0.1-0.5 m away.
    const double dist = NearestFaces(d.mesh, p.xyz, 0, &faces);
    if (max_err < 4.0 && dist < 0.05) {
      ++good;
      ++per_label[d.face_labels[faces[0]]];
    }
  }
  EXPECT_GT(good, 0.94 * bin.points3D.size());
  EXPECT_LT(good, bin.points3D.size());  // there are outliers
  if (GetParam() == SynthSceneType::kRoom) {
    // Texture-driven density: per unit of image area, the textured floor gets far more points than
    // the plain walls.
    const auto& f = d.summary.label_fractions;
    const double wall_density = per_label[kLabelWall] / f[kLabelWall];
    const double floor_density = per_label[kLabelFloor] / f[kLabelFloor];
    EXPECT_GT(floor_density, 2.0 * wall_density) << per_label[0] << " wall, " << per_label[1] << " floor";
    EXPECT_GT(per_label[kLabelCeiling], 0);
  }
}

TEST_P(SynthDatasetTest, ImagesAreLitAndTextureIsWhereItShouldBe) {
  const Dataset& d = Generate(GetParam());
  double grad_sum[4] = {0, 0, 0, 0}, grad_n[4] = {0, 0, 0, 0};
  int darkest = 255;
  for (const Frame& f : d.frames) {
    const ImageU8 img = ReadImage(d.dir / "images" / f.name, 3);
    const ImageU8 sem = ReadImage(d.dir / "gt/semantic" / f.name, 1);
    auto lum = [&](int x, int y) {
      return 0.299 * img.at(x, y, 0) + 0.587 * img.at(x, y, 1) + 0.114 * img.at(x, y, 2);
    };
    for (int y = 1; y + 1 < img.height; ++y)
      for (int x = 1; x + 1 < img.width; ++x) {
        darkest = std::min(darkest, static_cast<int>(lum(x, y)));
        const uint8_t l = sem.at(x, y, 0);
        if (l > 3) continue;
        bool interior = true;  // away from label boundaries, so only texture counts
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) interior &= sem.at(x + dx, y + dy, 0) == l;
        if (!interior) continue;
        grad_sum[l] += std::hypot(lum(x + 1, y) - lum(x - 1, y), lum(x, y + 1) - lum(x, y - 1));
        grad_n[l] += 1;
      }
  }
  EXPECT_GT(darkest, 10) << "no region is black";
  ASSERT_GT(grad_n[kLabelWall], 0);
  ASSERT_GT(grad_n[kLabelFloor], 0);
  const double wall = grad_sum[kLabelWall] / grad_n[kLabelWall];
  const double floor = grad_sum[kLabelFloor] / grad_n[kLabelFloor];
  if (GetParam() == SynthSceneType::kRoom) {
    // Textured floor, low-texture (faint noise only) walls and ceiling.
    EXPECT_GT(floor, 4 * wall) << "floor " << floor << ", wall " << wall;
    EXPECT_LT(wall, 3.0);
    ASSERT_GT(grad_n[kLabelCeiling], 0);
    EXPECT_LT(grad_sum[kLabelCeiling] / grad_n[kLabelCeiling], 3.0);
  } else {
    EXPECT_GT(wall, 4.0);  // window-like facade texture
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, SynthDatasetTest, ::testing::Values(SynthSceneType::kRoom, SynthSceneType::kStreet),
                         [](const auto& info) { return ToString(info.param); });

TEST(SynthDataset, DeterministicForASeedAndExactWithoutPriorNoise) {
  const fs::path dir = MakeTestDir();
  SynthOptions o;
  o.num_views = 2;
  o.width = 40;
  o.height = 30;
  o.seed = 7;
  o.prior_noise = PriorNoiseLevel::kNone;
  GenerateDataset(o, dir / "a");
  GenerateDataset(o, dir / "b");
  for (const char* file : {"images/000001.png", "depths/000000.npy", "normals/000001.png", "semantics/000000.npz",
                           "sparse/points3D.bin", "sparse/images.txt", "gt/mesh.ply", "gt/structure.txt"})
    EXPECT_EQ(ReadFileBytes(dir / "a" / file), ReadFileBytes(dir / "b" / file)) << file;
  // Priors equal GT exactly.
  EXPECT_EQ(ReadNpy(dir / "a/depths/000001.npy").bytes, ReadNpy(dir / "a/gt/depth/000001.npy").bytes);
  const auto sem = ReadNpz(dir / "a/semantics/000001.npz");
  const std::vector<float> prob = sem.at("probabilities").ToFloat(), conf = sem.at("confidence").ToFloat();
  const ImageU8 gt = ReadImage(dir / "a/gt/semantic/000001.png", 1);
  for (size_t p = 0; p < gt.pixels.size(); ++p) {
    ASSERT_EQ(prob[4 * p + gt.pixels[p]], 1.f);
    ASSERT_EQ(conf[p], 1.f);
  }
  // A different seed gives a different scene.
  o.seed = 8;
  GenerateDataset(o, dir / "c");
  EXPECT_NE(ReadFileBytes(dir / "a/gt/structure.txt"), ReadFileBytes(dir / "c/gt/structure.txt"));
}

// The track cap keeps the same points, leaves every track within the cap as it was, and cuts a
// longer one to its reference view and the views nearest to it in the sequence.
TEST(SynthDataset, SfmTracksAreCutToTheViewsNearestInTheSequence) {
  const fs::path dir = MakeTestDir();
  SynthOptions o;
  o.num_views = 16;
  o.width = 64;
  o.height = 48;
  o.aa_grid = 1;
  o.sfm_max_track_length = 1000;
  GenerateDataset(o, dir / "all");
  o.sfm_max_track_length = 4;
  GenerateDataset(o, dir / "cut");
  const ColmapModel all = ReadColmapModel(dir / "all" / "sparse");
  const ColmapModel cut = ReadColmapModel(dir / "cut" / "sparse");
  ASSERT_EQ(all.points3D.size(), cut.points3D.size());
  int long_tracks = 0;
  for (const auto& [id, p] : all.points3D) {
    const ColmapPoint3D& q = cut.points3D.at(id);
    ASSERT_EQ(p.xyz, q.xyz);
    std::vector<uint32_t> a, c;
    for (const auto& t : p.track) a.push_back(t.image_id);
    for (const auto& t : q.track) c.push_back(t.image_id);
    if (a.size() <= 4) {
      ASSERT_EQ(a, c) << "point " << id;
      continue;
    }
    ++long_tracks;
    ASSERT_EQ(c.size(), 4u) << "point " << id;
    ASSERT_EQ(c.front(), a.front()) << "point " << id;  // the reference view stays first
    const auto offset = [&](uint32_t image) { return std::abs(int(image) - int(a.front())); };
    int kept_max = 0, dropped_min = 1 << 30;
    for (size_t i = 1; i < c.size(); ++i) kept_max = std::max(kept_max, offset(c[i]));
    for (size_t i = 1; i < a.size(); ++i)
      if (std::find(c.begin(), c.end(), a[i]) == c.end()) dropped_min = std::min(dropped_min, offset(a[i]));
    ASSERT_LE(kept_max, dropped_min) << "point " << id;
    ASSERT_TRUE(std::is_sorted(c.begin() + 1, c.end())) << "point " << id;
  }
  EXPECT_GT(long_tracks, 50);  // the cut was exercised
}

}  // namespace
}  // namespace atlasgs
