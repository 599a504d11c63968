#include "atlasgs/train/sky.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <vector>

#include "atlasgs/train/losses.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/log.h"

namespace atlasgs {
namespace {
constexpr const char* kParam = "sky/sh";
constexpr double kC0 = 0.28209479177387814;

// Pixels of `candidate` ([H*W] row-major) connected (4-neighbourhood) to a border pixel of `seed`.
std::vector<uint8_t> ReachingBorder(const std::vector<uint8_t>& candidate, const std::vector<uint8_t>& seed, int w,
                                    int h) {
  std::vector<uint8_t> out(candidate.size(), 0);
  std::vector<int> stack;
  auto visit = [&](int i) {
    if (candidate[i] && !out[i]) out[i] = 1, stack.push_back(i);
  };
  auto visit_seed = [&](int x, int y) {
    if (seed[y * w + x]) visit(y * w + x);
  };
  for (int x = 0; x < w; ++x) visit_seed(x, 0), visit_seed(x, h - 1);
  for (int y = 0; y < h; ++y) visit_seed(0, y), visit_seed(w - 1, y);
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    const int x = i % w, y = i / w;
    if (x > 0) visit(i - 1);
    if (x + 1 < w) visit(i + 1);
    if (y > 0) visit(i - w);
    if (y + 1 < h) visit(i + w);
  }
  return out;
}

std::vector<uint8_t> ToBytes(const torch::Tensor& mask) {
  const torch::Tensor c = mask.to(torch::kUInt8).contiguous();
  return std::vector<uint8_t>(c.data_ptr<uint8_t>(), c.data_ptr<uint8_t>() + c.numel());
}

}  // namespace

Eigen::Vector3d CameraUp(const std::vector<Frame>& frames) {
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  Eigen::Vector3d up_sum = Eigen::Vector3d::Zero();
  for (const Frame& f : frames) {
    const Eigen::Matrix3d world_from_cam = f.camera.cam_from_world.rotation.transpose();
    scatter += world_from_cam.col(0) * world_from_cam.col(0).transpose();
    up_sum -= world_from_cam.col(1);
  }
  if (frames.empty()) return Eigen::Vector3d::UnitZ();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  Eigen::Vector3d up = eig.eigenvectors().col(0);  // least spread of the image x axes
  // Image x axes spanning only a line (one viewing direction): the plane's normal is not defined.
  if (eig.eigenvalues()(1) < 1e-3 * eig.eigenvalues()(2)) up = up_sum;
  if (up.dot(up_sum) < 0) up = -up;
  return up.norm() > 1e-9 ? Eigen::Vector3d(up.normalized()) : Eigen::Vector3d::UnitZ();
}

torch::Tensor PixelRayDirections(const Camera& camera) {
  const Intrinsics& k = camera.intrinsics;
  // The camera-frame points at unit depth: the rays (x, y, 1) through the pixel centres, [H,W,3].
  const torch::Tensor cam = DepthToCameraPoints(torch::ones({k.height, k.width}, torch::kFloat64), k);
  const Eigen::Matrix3d& r = camera.cam_from_world.rotation;  // world = r^T cam: row vectors times r
  const torch::Tensor rt = torch::from_blob(const_cast<double*>(r.data()), {3, 3}, torch::kFloat64).clone();
  // Eigen is column-major: the blob read row-major is r^T, and cam (as rows) . r = (r^T cam)^T.
  const torch::Tensor world = torch::matmul(cam, rt.transpose(0, 1));
  return (world / world.norm(2, -1, true)).to(torch::kFloat32);
}

torch::Tensor SurfelsOverSky(const torch::Tensor& means, const Camera& camera, const torch::Tensor& sky) {
  torch::NoGradGuard no_grad;
  const Intrinsics& k = camera.intrinsics;
  const Eigen::Matrix3d& r = camera.cam_from_world.rotation;
  const Eigen::Vector3d& t = camera.cam_from_world.translation;
  const torch::Tensor rt = torch::from_blob(const_cast<double*>(r.data()), {3, 3}, torch::kFloat64).clone();
  const torch::Tensor tt = torch::tensor({t.x(), t.y(), t.z()}, torch::kFloat64);
  const torch::Tensor cam = torch::matmul(means.detach().to(torch::kFloat64), rt) + tt;  // rows: (r m + t)^T
  const torch::Tensor z = cam.select(1, 2);
  const torch::Tensor px = torch::floor(cam.select(1, 0) / z.clamp_min(1e-9) * k.fx + k.cx).to(torch::kInt64);
  const torch::Tensor py = torch::floor(cam.select(1, 1) / z.clamp_min(1e-9) * k.fy + k.cy).to(torch::kInt64);
  const torch::Tensor inside = (z > 1e-9) & (px >= 0) & (px < k.width) & (py >= 0) & (py < k.height);
  const torch::Tensor index = torch::where(inside, py * k.width + px, torch::zeros_like(px));
  return inside & (sky.reshape({-1}).index_select(0, index) > 0);
}

torch::Tensor ShBasisDegree2(const torch::Tensor& d) {
  const torch::Tensor x = d.select(-1, 0), y = d.select(-1, 1), z = d.select(-1, 2);
  constexpr double c1 = 0.4886025119029199;
  const double c2[5] = {1.0925484305920792, -1.0925484305920792, 0.31539156525252005, -1.0925484305920792,
                        0.5462742152960396};
  return torch::stack({torch::full_like(x, kC0), -c1 * y, c1 * z, -c1 * x, c2[0] * x * y, c2[1] * y * z,
                       c2[2] * (2 * z * z - x * x - y * y), c2[3] * x * z, c2[4] * (x * x - y * y)},
                      -1);
}

torch::Tensor DetectSky(const Frame& frame, const Eigen::Vector3d& up, const SkyOptions& options) {
  const int w = frame.camera.intrinsics.width, h = frame.camera.intrinsics.height;
  if (!frame.HasDepth()) return torch::zeros({h, w});
  const Eigen::Vector3f upf = up.cast<float>();
  const torch::Tensor up_t = torch::tensor({upf.x(), upf.y(), upf.z()});
  const torch::Tensor elevation = torch::matmul(PixelRayDirections(frame.camera), up_t);  // sin of the angle
  // No depth at all (0, NaN, +inf in the file); a surface beyond the depth cap is not sky.
  torch::Tensor candidate = frame.Depth() <= 0;
  if (frame.HasDepthFar()) candidate = candidate & (frame.DepthFar() <= 0);
  if (frame.HasSemantics()) {
    const torch::Tensor p = frame.SemanticProb();
    const torch::Tensor horizontal = (p.select(-1, kFloor) > 0.5) | (p.select(-1, kCeiling) > 0.5);
    candidate = candidate & ~(horizontal & (frame.SemanticConf() > 0.5));
  }
  if (frame.HasMask()) candidate = candidate & (frame.Mask() > 0);
  // Seeded above the horizon; grown through all candidates (an elevated camera of a bounded scene
  // sees sky below the horizontal past the last facade).
  const torch::Tensor above = elevation > std::sin(options.min_elevation_deg * M_PI / 180);
  std::vector<uint8_t> sky = ReachingBorder(ToBytes(candidate), ToBytes(candidate & above), w, h);
  int64_t count = 0;
  for (uint8_t s : sky) count += s;
  if (count < options.min_fraction * w * h) return torch::zeros({h, w});
  return torch::from_blob(sky.data(), {h, w}, torch::kUInt8).to(torch::kFloat32);
}

std::vector<torch::Tensor> SkyMasks(const Dataset& dataset, const SkyOptions& options) {
  std::vector<torch::Tensor> masks;
  if (!options.enabled) return masks;
  const Eigen::Vector3d up = CameraUp(dataset.frames);
  masks.resize(dataset.frames.size());
  for (size_t i = 0; i < dataset.frames.size(); ++i) {
    const Frame& f = dataset.frames[i];
    if (f.HasSky()) {
      masks[i] = (f.Sky() > 0).to(torch::kFloat32);
    } else if (options.detect) {
      const torch::Tensor detected = DetectSky(f, up, options);
      if (detected.sum().item<double>() > 0) masks[i] = detected;
    }
  }
  return masks;
}

SkyBackground::SkyBackground(const SkyOptions& options, const Dataset& dataset,
                             const std::vector<torch::Tensor>& masks, const std::vector<int>& train_frames)
    : options_(options) {
  if (!options_.enabled || masks.empty()) return;
  Eigen::Vector3d color_sum = Eigen::Vector3d::Zero();
  double pixels = 0, total = 0;
  int frames = 0;
  for (int f : train_frames) {
    const Frame& frame = dataset.frames[f];
    total += static_cast<double>(frame.camera.intrinsics.width) * frame.camera.intrinsics.height;
    if (!masks[f].defined()) continue;
    const torch::Tensor m = masks[f];
    const double n = m.sum().item<double>();
    if (n == 0) continue;
    ++frames;
    pixels += n;
    const torch::Tensor c = (frame.Image() * m.unsqueeze(-1)).reshape({-1, 3}).sum(0).to(torch::kFloat64);
    color_sum += Eigen::Vector3d(c[0].item<double>(), c[1].item<double>(), c[2].item<double>());
  }
  if (frames == 0) return;
  active_ = true;
  const Eigen::Vector3d mean = color_sum / pixels;
  torch::Tensor sh = torch::zeros({9, 3});
  for (int k = 0; k < 3; ++k) sh[0][k] = mean[k] / kC0;
  params_.Add(kParam, sh, options_.lr.At(0));
  summary_ = StrCat("sky in ", frames, "/", train_frames.size(), " training frames (", 100.0 * pixels / total,
                    " % of their pixels), mean colour (", mean.x(), ", ", mean.y(), ", ", mean.z(), ")");
}

torch::Tensor SkyBackground::Environment(const Camera& camera) const {
  ATLASGS_CHECK(active_, "the sky background is not active");
  return torch::matmul(ShBasisDegree2(PixelRayDirections(camera)), params_.Param(kParam));
}

torch::Tensor SkyBackground::Composite(const torch::Tensor& color, const torch::Tensor& alpha,
                                       const Camera& camera) const {
  if (!active_) return color;
  return color + (1 - alpha).unsqueeze(-1) * Environment(camera);
}

torch::Tensor SkyBackground::OpacityLoss(const torch::Tensor& alpha, const torch::Tensor& sky) {
  const torch::Tensor n = sky.sum();
  return (alpha * sky).sum() / n.clamp_min(1);
}

void SkyBackground::Prepare(double progress) {
  if (active_) params_.SetLr(kParam, options_.lr.At(progress));
}

void SkyBackground::Save(torch::serialize::OutputArchive& archive) const {
  if (active_) params_.Save(archive);
}

void SkyBackground::Load(torch::serialize::InputArchive& archive) {
  const bool saved = Adam::Saved(archive, kParam);
  if (!active_) {
    // Opened without the priors that find the sky (a run opened for its mesh or report): the
    // checkpoint's environment still renders behind the surfels, as it did in training.
    if (!saved || !options_.enabled) return;
    params_.Add(kParam, torch::zeros({9, 3}), options_.lr.At(0));
    active_ = true;
    summary_ = "sky from the checkpoint";
  }
  if (!saved) {
    LogWarning("the checkpoint has no sky environment colour; it starts at the sky's mean colour");
    return;
  }
  params_.Load(archive);
  const torch::Tensor& sh = params_.Param(kParam);
  ATLASGS_CHECK(sh.dim() == 2 && sh.size(0) == 9 && sh.size(1) == 3 && sh.scalar_type() == torch::kFloat32,
                "checkpoint: the sky environment must be a float [9, 3] tensor, got ", sh.sizes(), " ",
                sh.scalar_type());
}

}  // namespace atlasgs
