#include "atlasgs/scene/dataset.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <vector>

#include <ATen/Parallel.h>

#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {

AtlantaStructure ReadStructureFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  ATLASGS_CHECK(in.good(), path.string(), ": cannot open structure file");
  double v[5];
  for (int i = 0; i < 5; ++i)
    ATLASGS_CHECK(static_cast<bool>(in >> v[i]), path.string(),
                  ": expected 5 numbers 'nx ny nz d_f d_c', found ", i);
  AtlantaStructure s;
  s.gravity_normal = Eigen::Vector3d(v[0], v[1], v[2]);
  const double norm = s.gravity_normal.norm();
  ATLASGS_CHECK(norm > 1e-9 && std::isfinite(norm), path.string(), ": gravity normal is zero or not finite");
  // The reference stores the raw (unnormalised) learnable vector; offsets are relative to the unit normal.
  s.gravity_normal /= norm;
  s.floor_offset = v[3];
  s.ceiling_offset = v[4];
  s.has_ceiling = v[4] != 0.0;
  return s;
}

void WriteStructureFile(const std::filesystem::path& path, const AtlantaStructure& s) {
  std::ostringstream out;
  out << std::setprecision(10) << s.gravity_normal.x() << " " << s.gravity_normal.y() << " "
      << s.gravity_normal.z() << " " << s.floor_offset << " " << (s.has_ceiling ? s.ceiling_offset : 0.0)
      << "\n";
  WriteTextFileDurable(path, out.str());
}

namespace {
// Fixed-point storage of the frame maps: value = code / scale.
torch::Tensor Quantise(const torch::Tensor& t, double lo, double hi, double scale, torch::Dtype dtype) {
  if (!t.defined()) return {};
  ATLASGS_CHECK(t.is_floating_point(), "frame map: expected a float tensor, got ", t.scalar_type());
  return (t.to(torch::kFloat64).nan_to_num(0.0, hi, lo).clamp(lo, hi) * scale).round().to(dtype).contiguous();
}
torch::Tensor Dequantise(const torch::Tensor& t, float scale) {
  if (!t.defined()) return {};
  return t.to(torch::kFloat32).div_(scale);
}
torch::Tensor StoreFlag(const torch::Tensor& t) {
  if (!t.defined()) return {};
  return (t > 0).to(torch::kUInt8).contiguous();
}
torch::Tensor LoadFlag(const torch::Tensor& t) { return t.defined() ? t.to(torch::kFloat32) : torch::Tensor(); }

// Depth as IEEE half: relative rounding error <= 2^-11 (2.4 mm at 5 m, 1.5 cm at 60 m), far below a
// monocular prior's own error. Finite values beyond the half range become its maximum; NaN and inf
// are kept as they are (the readers have already made them invalid; a caller that sets them gets them).
constexpr double kHalfMax = 65504.0;
torch::Tensor StoreDepth(const torch::Tensor& t) {
  if (!t.defined()) return {};
  ATLASGS_CHECK(t.is_floating_point(), "frame depth: expected a float tensor, got ", t.scalar_type());
  const torch::Tensor f = t.to(torch::kFloat32);
  return torch::where(torch::isfinite(f), f.clamp(-kHalfMax, kHalfMax), f).to(torch::kHalf).contiguous();
}

// Normals as two int16 of the octahedral map (the unit sphere folded onto the square |u| + |v| <= 1,
// the lower hemisphere unfolded into the corners): within 1e-4 rad of the input direction (the
// test's bound over 307,200 random unit normals), 4 bytes instead of 12. Only directions are kept;
// a zero or non-finite vector is stored as the code (kZeroCode, kZeroCode), which no direction
// uses, and comes back as zero.
constexpr int16_t kZeroCode = -32768;
constexpr double kOctScale = 32767.0;
torch::Tensor StoreNormal(const torch::Tensor& n) {
  if (!n.defined()) return {};
  ATLASGS_CHECK(n.is_floating_point() && n.dim() >= 1 && n.size(-1) == 3, "frame normal: expected a float [..., 3] tensor");
  torch::Tensor v = n.to(torch::kFloat64).contiguous();
  const torch::Tensor l1 = v.abs().sum(-1, true);
  const torch::Tensor valid = (l1 > 1e-12) & torch::isfinite(l1);
  v = torch::where(valid, v / l1.clamp_min(1e-12), torch::zeros_like(v));
  torch::Tensor x = v.select(-1, 0), y = v.select(-1, 1);
  const torch::Tensor lower = v.select(-1, 2) < 0;
  auto sign = [](const torch::Tensor& a) { return torch::where(a >= 0, torch::ones_like(a), -torch::ones_like(a)); };
  const torch::Tensor fx = (1 - y.abs()) * sign(x), fy = (1 - x.abs()) * sign(y);
  x = torch::where(lower, fx, x);
  y = torch::where(lower, fy, y);
  const torch::Tensor code = Quantise(torch::stack({x, y}, -1), -1, 1, kOctScale, torch::kInt16);
  return torch::where(valid, code, torch::full_like(code, kZeroCode)).contiguous();
}
// One code (x, y) back to the unit vector: unfold the corner (z < 0) towards the axes, normalise.
inline void DecodeNormal(const int16_t* code, float* n) {
  if (code[0] == kZeroCode) {
    n[0] = n[1] = n[2] = 0;
    return;
  }
  float x = float(code[0]) / float(kOctScale), y = float(code[1]) / float(kOctScale);
  const float z = 1 - std::abs(x) - std::abs(y);
  const float t = std::max(-z, 0.0f);  // folded corner: move x and y back towards the axes
  x -= x >= 0 ? t : -t;
  y -= y >= 0 ? t : -t;
  const float norm = std::max(std::sqrt(x * x + y * y + z * z), 1e-12f);
  n[0] = x / norm;
  n[1] = y / norm;
  n[2] = z / norm;
}
// One parallel pass (the training loop decodes the view's prior every step; as torch ops it took
// 15 passes over the image, 1.2 ms at 384x288).
torch::Tensor LoadNormal(const torch::Tensor& code_in) {
  if (!code_in.defined()) return {};
  const torch::Tensor code = code_in.contiguous();
  ATLASGS_CHECK(code.scalar_type() == torch::kInt16 && code.dim() >= 1 && code.size(-1) == 2,
                "frame normal: the stored code is not an int16 [..., 2] tensor");
  std::vector<int64_t> sizes = code.sizes().vec();
  sizes.back() = 3;
  torch::Tensor n = torch::empty(sizes, torch::kFloat32);
  const int16_t* in = code.data_ptr<int16_t>();
  float* out = n.data_ptr<float>();
  at::parallel_for(0, code.numel() / 2, 1 << 14, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) DecodeNormal(in + 2 * i, out + 3 * i);
  });
  return n;
}
int64_t Bytes(const torch::Tensor& t) { return t.defined() ? t.numel() * int64_t(t.element_size()) : 0; }
}  // namespace

torch::Tensor Frame::Image() const { return Dequantise(image_, 255.0f); }
torch::Tensor Frame::Depth() const { return depth_.defined() ? depth_.to(torch::kFloat32) : torch::Tensor(); }
torch::Tensor Frame::DepthFar() const { return LoadFlag(depth_far_); }
torch::Tensor Frame::Normal() const { return LoadNormal(normal_); }
torch::Tensor Frame::SemanticProb() const { return Dequantise(semantic_prob_, 255.0f); }
torch::Tensor Frame::SemanticConf() const { return Dequantise(semantic_conf_, 255.0f); }
torch::Tensor Frame::Mask() const { return LoadFlag(mask_); }
torch::Tensor Frame::Sky() const { return LoadFlag(sky_); }
Eigen::Vector3f Frame::RgbAt(int x, int y) const {
  ATLASGS_CHECK(image_.defined() && x >= 0 && y >= 0 && x < image_.size(1) && y < image_.size(0), "frame ", name,
                ": no pixel (", x, ", ", y, ") in its image");
  const uint8_t* p = image_.data_ptr<uint8_t>() + (int64_t(y) * image_.size(1) + x) * 3;
  return Eigen::Vector3f(float(p[0]), float(p[1]), float(p[2])) / 255.0f;
}

float Frame::DepthAt(int x, int y) const {
  ATLASGS_CHECK(depth_.defined() && x >= 0 && y >= 0 && x < depth_.size(1) && y < depth_.size(0), "frame ", name,
                ": no pixel (", x, ", ", y, ") in its depth prior");
  return static_cast<float>(depth_.data_ptr<at::Half>()[int64_t(y) * depth_.size(1) + x]);
}

Eigen::Vector4f Frame::SemanticProbAt(int x, int y) const {
  ATLASGS_CHECK(semantic_prob_.defined() && x >= 0 && y >= 0 && x < semantic_prob_.size(1) &&
                    y < semantic_prob_.size(0),
                "frame ", name, ": no pixel (", x, ", ", y, ") in its semantic probabilities");
  const uint8_t* p = semantic_prob_.data_ptr<uint8_t>() + (int64_t(y) * semantic_prob_.size(1) + x) * kNumSemanticClasses;
  return Eigen::Vector4f(float(p[0]), float(p[1]), float(p[2]), float(p[3])) / 255.0f;
}

void Frame::SetImage(const torch::Tensor& rgb) { image_ = Quantise(rgb, 0, 1, 255, torch::kUInt8); }
void Frame::SetDepth(const torch::Tensor& depth) { depth_ = StoreDepth(depth); }
void Frame::SetDepthFar(const torch::Tensor& far) { depth_far_ = StoreFlag(far); }
void Frame::SetNormal(const torch::Tensor& normal) { normal_ = StoreNormal(normal); }
void Frame::SetSemantics(const torch::Tensor& prob, const torch::Tensor& conf) {
  ATLASGS_CHECK(prob.defined() == conf.defined(), "frame ", name, ": semantic probabilities and confidence go together");
  semantic_prob_ = Quantise(prob, 0, 1, 255, torch::kUInt8);
  semantic_conf_ = Quantise(conf, 0, 1, 255, torch::kUInt8);
}
void Frame::SetMask(const torch::Tensor& mask) { mask_ = StoreFlag(mask); }
void Frame::SetSky(const torch::Tensor& sky) { sky_ = StoreFlag(sky); }

int64_t Frame::MapBytes() const {
  return Bytes(image_) + Bytes(depth_) + Bytes(normal_) + Bytes(semantic_prob_) + Bytes(semantic_conf_) +
         Bytes(depth_far_) + Bytes(mask_) + Bytes(sky_);
}

const char* LayoutName(DatasetLayout layout) {
  switch (layout) {
    case DatasetLayout::kAtlasGS: return "atlasgs";
    case DatasetLayout::kMonoSDF: return "monosdf";
    case DatasetLayout::kColmap: return "colmap";
  }
  return "?";
}

int Dataset::NumWithDepth() const {
  int n = 0;
  for (const auto& f : frames) n += f.HasDepth();
  return n;
}
int Dataset::NumWithNormal() const {
  int n = 0;
  for (const auto& f : frames) n += f.HasNormal();
  return n;
}
int Dataset::NumWithSemantics() const {
  int n = 0;
  for (const auto& f : frames) n += f.HasSemantics();
  return n;
}

Eigen::Vector3d Dataset::CameraCentroid() const {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& f : frames) c += f.camera.Center();
  return frames.empty() ? c : Eigen::Vector3d(c / static_cast<double>(frames.size()));
}

double Dataset::CameraExtent() const {
  const Eigen::Vector3d c = CameraCentroid();
  double r = 0;
  for (const auto& f : frames) r = std::max(r, (f.camera.Center() - c).norm());
  return 1.1 * r;
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> Dataset::PointBounds() const {
  if (points.xyz.empty()) return {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d lo = points.xyz[0], hi = points.xyz[0];
  for (const auto& p : points.xyz) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return {lo, hi};
}

}  // namespace atlasgs
