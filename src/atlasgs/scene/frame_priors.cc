#include "atlasgs/scene/frame_priors.h"

#include "atlasgs/scene/dataset.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/image_io.h"

namespace atlasgs {
namespace fs = std::filesystem;
namespace F = torch::nn::functional;

namespace {

std::string ShapeString(const std::vector<int64_t>& shape) {
  std::string s = "(";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + ")";
}

void CheckSize(const fs::path& path, const char* what, int64_t w, int64_t h, int width, int height) {
  ATLASGS_CHECK(w == width && h == height, path.string(), ": ", what, " is ", w, "x", h,
                " but the image is ", width, "x", height, " (priors must have the image's resolution)");
}

torch::Tensor U8ToTensor(const ImageU8& img) {
  return torch::from_blob(const_cast<uint8_t*>(img.pixels.data()), {img.height, img.width, img.channels},
                          torch::kUInt8)
      .clone();
}

// Area resize of a [H,W,C] tensor.
torch::Tensor AreaResize(const torch::Tensor& hwc, int width, int height) {
  auto chw = hwc.permute({2, 0, 1}).unsqueeze(0);
  auto out = F::interpolate(chw, F::InterpolateFuncOptions()
                                     .size(std::vector<int64_t>{height, width})
                                     .mode(torch::kArea));
  return out.squeeze(0).permute({1, 2, 0}).contiguous();
}

}  // namespace

torch::Tensor LoadRgb(const fs::path& path) {
  return U8ToTensor(ReadImage(path, 3)).to(torch::kFloat32) / 255.0f;
}

torch::Tensor NpyToTensor(const NpyArray& array) {
  std::vector<float> v = array.ToFloat();
  return torch::from_blob(v.data(), array.shape, torch::kFloat32).clone();
}

torch::Tensor LoadDepthNpy(const fs::path& path, int width, int height, double max_depth, torch::Tensor* far) {
  NpyArray a = ReadNpy(path);
  std::vector<int64_t> s = a.shape;
  if (s.size() == 3 && s[2] == 1) s = {s[0], s[1]};
  if (s.size() == 3 && s[0] == 1) s = {s[1], s[2]};
  ATLASGS_CHECK(s.size() == 2, path.string(), ": depth prior must have shape (H, W), got ", ShapeString(a.shape));
  CheckSize(path, "depth prior", s[1], s[0], width, height);
  a.shape = s;
  torch::Tensor d = NpyToTensor(a);
  const auto valid = torch::isfinite(d) & (d > 0) & (d < max_depth);
  if (far) *far = (torch::isfinite(d) & (d >= max_depth)).to(torch::kFloat32);
  return torch::where(valid, d, torch::zeros_like(d));
}

torch::Tensor LoadNormals(const fs::path& path, int width, int height, NormalEncoding encoding) {
  torch::Tensor x;  // [H,W,3] in [0,1]
  if (path.extension() == ".npy") {
    NpyArray a = ReadNpy(path);
    ATLASGS_CHECK(a.shape.size() == 3 && (a.shape[0] == 3 || a.shape[2] == 3), path.string(),
                  ": normal prior must have shape (3, H, W) or (H, W, 3), got ", ShapeString(a.shape));
    x = NpyToTensor(a);
    // (3,H,W) is the documented layout; (H,W,3) is accepted too.
    const bool chw = a.shape[0] == 3 && a.shape[1] == height && a.shape[2] == width;
    if (chw) x = x.permute({1, 2, 0}).contiguous();
  } else {
    ImageU8 img = ReadImage(path);
    ATLASGS_CHECK(img.channels >= 3, path.string(), ": normal PNG must be RGB, has ", img.channels, " channel(s)");
    x = U8ToTensor(ReadImage(path, 3)).to(torch::kFloat32) / 255.0f;
  }
  CheckSize(path, "normal prior", x.size(1), x.size(0), width, height);
  torch::Tensor n = 2.0f * x - 1.0f;
  if (encoding == NormalEncoding::kNegatedUnit) n = -n;
  const torch::Tensor norm = n.norm(2, -1, true);
  n = torch::where(norm > 1e-6, n / norm.clamp_min(1e-6), torch::zeros_like(n));
  return n.contiguous();
}

void LoadSemantics(const fs::path& path, int width, int height, torch::Tensor* prob, torch::Tensor* conf,
                   torch::Tensor* sky) {
  constexpr int kSky = kNumSemanticClasses;  // the optional 5th class
  torch::Tensor p;
  if (path.extension() == ".npz") {
    auto arrays = ReadNpz(path);
    ATLASGS_CHECK(arrays.count("probabilities"), path.string(), ": npz has no 'probabilities' array");
    const NpyArray& a = arrays.at("probabilities");
    ATLASGS_CHECK(a.shape.size() == 3 && (a.shape[2] == kNumSemanticClasses || a.shape[2] == kSky + 1), path.string(),
                  ": 'probabilities' must have shape (H, W, 4) [wall, floor, ceiling, other] or (H, W, 5) [..., sky], got ",
                  ShapeString(a.shape));
    CheckSize(path, "'probabilities'", a.shape[1], a.shape[0], width, height);
    p = NpyToTensor(a);
    if (arrays.count("confidence")) {
      const NpyArray& c = arrays.at("confidence");
      ATLASGS_CHECK(c.shape.size() == 2, path.string(), ": 'confidence' must have shape (H, W), got ",
                    ShapeString(c.shape));
      CheckSize(path, "'confidence'", c.shape[1], c.shape[0], width, height);
      *conf = NpyToTensor(c);
    } else {
      *conf = torch::ones({height, width});
    }
    ATLASGS_CHECK(torch::isfinite(p).all().item<bool>() && torch::isfinite(*conf).all().item<bool>(),
                  path.string(), ": semantic probabilities or confidence contain NaN/inf");
  } else {
    ImageU8 img = ReadImage(path, 1);
    CheckSize(path, "semantic label image", img.width, img.height, width, height);
    torch::Tensor labels = U8ToTensor(img).squeeze(-1).to(torch::kLong);
    const torch::Tensor is_void = labels == 255;
    ATLASGS_CHECK(((labels <= kSky) | is_void).all().item<bool>(), path.string(),
                  ": semantic labels must be 0..4 (wall, floor, ceiling, other, sky) or 255 (void)");
    const bool has_sky = (labels == kSky).any().item<bool>();
    labels = torch::where(is_void, torch::full_like(labels, kOther), labels);
    p = F::one_hot(labels, has_sky ? kSky + 1 : kNumSemanticClasses).to(torch::kFloat32);
    *conf = torch::where(is_void, torch::full({height, width}, 0.1f), torch::ones({height, width}));
  }
  if (p.size(2) == kNumSemanticClasses) {
    *prob = p;
    return;
  }
  const torch::Tensor is_sky = p.argmax(2) == kSky;
  *sky = is_sky.to(torch::kFloat32);
  *conf = torch::where(is_sky, torch::zeros_like(*conf), *conf);
  // The structure classes renormalised (uniform where they carry no mass).
  const torch::Tensor four = p.slice(2, 0, kNumSemanticClasses);
  const torch::Tensor total = four.sum(2, true);
  *prob = torch::where(total > 1e-6, four / total.clamp_min(1e-6), torch::full_like(four, 0.25f)).contiguous();
}

torch::Tensor LoadMask(const fs::path& path, int width, int height) {
  torch::Tensor m;
  if (path.extension() == ".npy") {
    NpyArray a = ReadNpy(path);
    std::vector<int64_t> s = a.shape;
    if (s.size() == 3 && s[2] == 1) s.pop_back();
    ATLASGS_CHECK(s.size() == 2, path.string(), ": mask must have shape (H, W), got ", ShapeString(a.shape));
    a.shape = s;
    m = NpyToTensor(a);
  } else {
    m = U8ToTensor(ReadImage(path, 1)).squeeze(-1).to(torch::kFloat32);
  }
  CheckSize(path, "mask", m.size(1), m.size(0), width, height);
  return (m != 0).to(torch::kFloat32);
}

torch::Tensor ResizeImage(const torch::Tensor& hwc, int width, int height) {
  return AreaResize(hwc, width, height);
}

torch::Tensor ResizeDepth(const torch::Tensor& hw, int width, int height) {
  const torch::Tensor valid = (hw > 0).to(torch::kFloat32).unsqueeze(-1);
  const torch::Tensor sum = AreaResize(hw.unsqueeze(-1) * valid, width, height);
  const torch::Tensor cnt = AreaResize(valid, width, height);
  // A low-resolution pixel is valid when at least half of its area had a valid depth.
  return torch::where(cnt >= 0.5, sum / cnt.clamp_min(1e-6), torch::zeros_like(sum)).squeeze(-1);
}

torch::Tensor ResizeNormals(const torch::Tensor& hw3, int width, int height) {
  torch::Tensor n = AreaResize(hw3, width, height);
  const torch::Tensor norm = n.norm(2, -1, true);
  return torch::where(norm > 1e-6, n / norm.clamp_min(1e-6), torch::zeros_like(n));
}

torch::Tensor ResizeProbabilities(const torch::Tensor& hwc, int width, int height) {
  torch::Tensor p = AreaResize(hwc, width, height);
  return p / p.sum(-1, true).clamp_min(1e-8);
}

torch::Tensor ResizeMask(const torch::Tensor& hw, int width, int height) {
  return (AreaResize(hw.unsqueeze(-1), width, height).squeeze(-1) >= 0.5).to(torch::kFloat32);
}

}  // namespace atlasgs
