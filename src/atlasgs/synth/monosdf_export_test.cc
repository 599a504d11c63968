// The MonoSDF reader on a MonoSDF-layout copy of a synth scene: same intrinsics and poses as the
// AtlasGS-layout original (issue: "MonoSDF reader ... reads back with the same intrinsics and poses").
#include <gtest/gtest.h>

#include <fstream>

#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/synth/dataset.h"
#include "atlasgs/util/image_io.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/testing.h"

namespace atlasgs {
namespace {
namespace fs = std::filesystem;

// Writes root/monosdf from the synth scene's gt/cameras.json the way MonoSDF's preprocessing does:
// world_mat = K (integer pixel centres) * cam_from_world, scale_mat = inverse of the normalisation
// s (x - c) with c the centre of the camera bounding box and s = 2 / (max extent + 3).
void ExportMonoSDF(const fs::path& synth, const fs::path& out) {
  fs::create_directories(out);
  std::ifstream in(synth / "gt" / "cameras.json");
  const nlohmann::json cams = nlohmann::json::parse(in);
  std::vector<Eigen::Matrix4d> poses;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = -lo;
  for (const auto& f : cams["frames"]) {
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m(r, c) = f["cam_from_world"][r][c].get<double>();
    poses.push_back(m);
    const Eigen::Vector3d center = -m.topLeftCorner<3, 3>().transpose() * m.topRightCorner<3, 1>();
    lo = lo.cwiseMin(center);
    hi = hi.cwiseMax(center);
  }
  const Eigen::Vector3d c = (lo + hi) / 2;
  const double s = 2.0 / ((hi - lo).maxCoeff() + 3.0);
  Eigen::Matrix<double, 4, 4, Eigen::RowMajor> scale = Eigen::Matrix4d::Identity();
  scale.topLeftCorner<3, 3>() /= s;
  scale.topRightCorner<3, 1>() = c;
  std::map<std::string, NpyArray> npz;
  int i = 0;
  for (const auto& f : cams["frames"]) {
    Eigen::Matrix4d K = Eigen::Matrix4d::Identity();
    K(0, 0) = f["fx"];
    K(1, 1) = f["fy"];
    K(0, 2) = f["cx"].get<double>() - 0.5;  // MonoSDF: integer pixel centres
    K(1, 2) = f["cy"].get<double>() - 0.5;
    Eigen::Matrix<double, 4, 4, Eigen::RowMajor> world = K * poses[i];
    npz["world_mat_" + std::to_string(i)] = NpyArray::FromDouble({4, 4}, world.data());
    npz["scale_mat_" + std::to_string(i)] = NpyArray::FromDouble({4, 4}, scale.data());
    const std::string stem = f["name"].get<std::string>().substr(0, 6);
    fs::copy_file(synth / "images" / f["name"].get<std::string>(), out / (stem + "_rgb.png"));
    fs::copy_file(synth / "gt" / "depth" / (stem + ".npy"), out / (stem + "_depth.npy"));
    const NpyArray n = ReadNpy(synth / "gt" / "normal" / (stem + ".npy"));  // (H,W,3)
    const int64_t h = n.shape[0], w = n.shape[1];
    std::vector<float> v = n.ToFloat(), chw(3 * h * w);
    for (int64_t p = 0; p < h * w; ++p)
      for (int k = 0; k < 3; ++k) chw[k * h * w + p] = (v[p * 3 + k] + 1) / 2;  // n = 2x - 1
    WriteNpy(out / (stem + "_normal.npy"), NpyArray::FromFloat({3, h, w}, chw.data()));
    ++i;
  }
  WriteNpz(out / "cameras.npz", npz);
}

TEST(MonoSDFExport, ReaderRecoversSynthIntrinsicsAndPoses) {
  const auto dir = MakeTestDir();
  SynthOptions o;
  o.num_views = 5;
  o.width = 64;
  o.height = 48;
  o.seed = 11;
  GenerateDataset(o, dir / "synth");
  ExportMonoSDF(dir / "synth", dir / "monosdf");
  const Dataset a = LoadDataset(dir / "synth");
  const Dataset b = LoadDataset(dir / "monosdf");
  ASSERT_EQ(b.layout, DatasetLayout::kMonoSDF);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (size_t i = 0; i < a.frames.size(); ++i) {
    const Intrinsics& ka = a.frames[i].camera.intrinsics;
    const Intrinsics& kb = b.frames[i].camera.intrinsics;
    EXPECT_NEAR(kb.fx, ka.fx, 1e-5 * ka.fx);
    EXPECT_NEAR(kb.fy, ka.fy, 1e-5 * ka.fy);
    EXPECT_NEAR(kb.cx, ka.cx, 1e-5 * ka.cx);
    EXPECT_NEAR(kb.cy, ka.cy, 1e-5 * ka.cy);
    const Eigen::Matrix4d pa = a.frames[i].camera.cam_from_world.Matrix();
    const Eigen::Matrix4d pb = b.frames[i].camera.cam_from_world.Matrix();
    EXPECT_LE((pa - pb).norm(), 1e-5 * pa.norm()) << "frame " << i;
    // Normals decode to the GT camera-facing normals (n = 2x - 1, no sign flip).
    const auto na = a.frames[i].Normal(), nb = b.frames[i].Normal();
    const torch::Tensor valid = nb.norm(2, -1) > 0.5;
    EXPECT_GT((na * nb).sum(-1).masked_select(valid).mean().item<float>(), 0.9f);
  }
}

}  // namespace
}  // namespace atlasgs
