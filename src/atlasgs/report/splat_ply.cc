#include "atlasgs/report/splat_ply.h"

#include <torch/torch.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>

#include "atlasgs/model/anchor_model.h"
#include "atlasgs/model/surfel_model.h"
#include "atlasgs/scene/dataset_readers.h"
#include "atlasgs/train/training_run.h"
#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;
namespace {

torch::serialize::InputArchive OpenCheckpoint(const fs::path& path) {
  torch::serialize::InputArchive a;
  try {
    a.load_from(path.string());
  } catch (const c10::Error&) {
    throw Error(StrCat(path.string(), ": not a readable atlasgs checkpoint"));
  }
  return a;
}

// Appends decoded (activated) surfels: means [M,3], scales [M,2], unit quats [M,4], opacity [M],
// rgb [M,3] -> DC only.
void AppendDecoded(const DecodedSurfels& d, SplatCloud* out) {
  const torch::Tensor means = d.means.to(torch::kFloat32).contiguous();
  const torch::Tensor scales = d.scales.to(torch::kFloat32).contiguous();
  const torch::Tensor quats = d.quats.to(torch::kFloat32).contiguous();
  // Opacities are in (0, 1) by construction (tanh > 0 selection); clamp so the logit stays finite.
  const torch::Tensor opacity = d.opacities.to(torch::kFloat32).clamp(1e-6, 1 - 1e-6).contiguous();
  const torch::Tensor rgb = d.colors.to(torch::kFloat32).contiguous();
  const int64_t m = means.size(0);
  const float* p = means.data_ptr<float>();
  const float* s = scales.data_ptr<float>();
  const float* q = quats.data_ptr<float>();
  const float* o = opacity.data_ptr<float>();
  const float* c = rgb.data_ptr<float>();
  for (int64_t i = 0; i < m; ++i) {
    out->positions.emplace_back(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
    out->sh_dc.emplace_back((c[3 * i] - 0.5f) / float(kShC0), (c[3 * i + 1] - 0.5f) / float(kShC0),
                            (c[3 * i + 2] - 0.5f) / float(kShC0));
    out->opacity_logit.push_back(std::log(o[i] / (1 - o[i])));
    const float l0 = std::log(s[2 * i]), l1 = std::log(s[2 * i + 1]);
    out->log_scales.emplace_back(l0, l1, FlatThirdLogScale(l0, l1));
    out->rotations.emplace_back(q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]);
  }
}

void FillNormals(SplatCloud* s) {
  s->normals.clear();
  for (const Eigen::Vector4f& r : s->rotations) {
    const float w = r[0], x = r[1], y = r[2], z = r[3];
    // Third column of R(q).
    s->normals.emplace_back(2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y));
  }
}

}  // namespace

void SplatExportOptions::Validate() const {
  ATLASGS_CHECK(anchors_per_chunk > 0, "anchors_per_chunk must be > 0");
}

float FlatThirdLogScale(float log_s0, float log_s1) {
  return std::max(std::log(1e-4f) + std::max(log_s0, log_s1), std::log(1e-7f));
}

SplatCloud SplatsFromRun(const fs::path& run_dir, const SplatExportOptions& options) {
  options.Validate();
  const TrainRunOptions run = LoadRunConfig(run_dir);
  const fs::path ckpt = LatestCheckpoint(run_dir);
  torch::serialize::InputArchive archive = OpenCheckpoint(ckpt);
  torch::NoGradGuard no_grad;
  SplatCloud out;
  if (run.train.model == "2dgs") {
    SurfelModelOptions so = run.train.surfels;
    so.seed = run.train.seed;
    SurfelModel model(so);
    model.Load(archive);
    const Adam& params = model.params();
    const int64_t n = model.NumSurfels();
    DecodedSurfels d = model.Decode(Eigen::Vector3d::Zero());  // geometry only; colour comes from the SH below
    const torch::Tensor dc = params.Param("features_dc").detach().to(torch::kFloat32).reshape({n, 3}).contiguous();
    out.sh_degree = std::clamp(so.max_sh_degree, 0, 3);
    const int k = out.RestPerChannel();
    // [N,15,3] -> [N,3,k] channel-major, as 3DGS's save_ply flattens features_rest.transpose(1, 2).
    const torch::Tensor rest = params.Param("features_rest").detach().to(torch::kFloat32).slice(1, 0, k)
                                   .transpose(1, 2).contiguous();
    const torch::Tensor logit = params.Param("opacity").detach().to(torch::kFloat32).reshape({n}).contiguous();
    const torch::Tensor log_scales = params.Param("scaling").detach().to(torch::kFloat32).contiguous();
    const torch::Tensor means = d.means.detach().to(torch::kFloat32).contiguous();
    const torch::Tensor quats = d.quats.detach().to(torch::kFloat32).contiguous();
    const float *p = means.data_ptr<float>(), *q = quats.data_ptr<float>(), *c = dc.data_ptr<float>();
    const float *l = logit.data_ptr<float>(), *s = log_scales.data_ptr<float>();
    out.sh_rest.assign(rest.data_ptr<float>(), rest.data_ptr<float>() + rest.numel());
    for (int64_t i = 0; i < n; ++i) {
      out.positions.emplace_back(p[3 * i], p[3 * i + 1], p[3 * i + 2]);
      out.sh_dc.emplace_back(c[3 * i], c[3 * i + 1], c[3 * i + 2]);
      out.opacity_logit.push_back(l[i]);
      out.log_scales.emplace_back(s[2 * i], s[2 * i + 1], FlatThirdLogScale(s[2 * i], s[2 * i + 1]));
      out.rotations.emplace_back(q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]);
    }
  } else {
    AnchorModelOptions ao = run.train.anchor;
    ao.seed = run.train.seed;
    AnchorModel model(ao);
    model.Load(archive);
    Eigen::Vector3d viewpoint;
    if (options.viewpoint) {
      viewpoint = *options.viewpoint;
    } else {
      DatasetOptions dopt;
      dopt.load_images = false;
      dopt.load_priors = false;
      viewpoint = LoadDataset(run.scene, dopt).CameraCentroid();
    }
    for (int64_t first = 0; first < model.NumAnchors(); first += options.anchors_per_chunk) {
      const int64_t last = std::min(model.NumAnchors(), first + options.anchors_per_chunk);
      AppendDecoded(model.Decode(torch::arange(first, last, torch::kInt64), viewpoint), &out);
    }
  }
  if (options.pad_sh_to_degree3 && out.sh_degree < 3) {
    const int k_old = out.RestPerChannel();
    std::vector<float> padded(out.size() * 3 * 15, 0.0f);
    for (size_t i = 0; i < out.size(); ++i)
      for (int c = 0; c < 3; ++c)
        for (int k = 0; k < k_old; ++k) padded[(i * 3 + c) * 15 + k] = out.sh_rest[(i * 3 + c) * k_old + k];
    out.sh_rest = std::move(padded);
    out.sh_degree = 3;
  }
  FillNormals(&out);
  return out;
}

void WriteSplatPly(const fs::path& path, const SplatCloud& s) {
  const size_t n = s.size();
  const int k = s.RestPerChannel();
  ATLASGS_CHECK(s.normals.size() == n && s.sh_dc.size() == n && s.opacity_logit.size() == n &&
                    s.log_scales.size() == n && s.rotations.size() == n && s.sh_rest.size() == n * 3 * size_t(k),
                path.string(), ": inconsistent splat arrays");
  std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(n) + "\n";
  std::vector<std::string> names = {"x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"};
  for (int i = 0; i < 3 * k; ++i) names.push_back("f_rest_" + std::to_string(i));
  for (const char* p : {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"}) names.push_back(p);
  for (const auto& name : names) header += "property float " + name + "\n";
  header += "end_header\n";

  const size_t stride = names.size();
  std::vector<float> row(stride);
  const fs::path tmp = TemporaryPathFor(path);
  {
    std::ofstream f(tmp, std::ios::binary);
    ATLASGS_CHECK(f.good(), tmp.string(), ": cannot open for writing (", std::strerror(errno), ")");
    f.write(header.data(), std::streamsize(header.size()));
    static_assert(sizeof(float) == 4, "PLY float is 32-bit");
    // x86/ARM little-endian hosts write the floats as they are.
    std::vector<float> buffer;
    buffer.reserve(std::min<size_t>(n, 65536) * stride);
    for (size_t i = 0; i < n; ++i) {
      float* r = row.data();
      for (int c = 0; c < 3; ++c) *r++ = s.positions[i][c];
      for (int c = 0; c < 3; ++c) *r++ = s.normals[i][c];
      for (int c = 0; c < 3; ++c) *r++ = s.sh_dc[i][c];
      for (int j = 0; j < 3 * k; ++j) *r++ = s.sh_rest[i * 3 * k + j];
      *r++ = s.opacity_logit[i];
      for (int c = 0; c < 3; ++c) *r++ = s.log_scales[i][c];
      const Eigen::Vector4f q = s.rotations[i].normalized();
      for (int c = 0; c < 4; ++c) *r++ = q[c];
      buffer.insert(buffer.end(), row.begin(), row.end());
      if (buffer.size() >= 65536 * stride || i + 1 == n) {
        f.write(reinterpret_cast<const char*>(buffer.data()), std::streamsize(buffer.size() * sizeof(float)));
        buffer.clear();
      }
    }
    f.flush();
    if (!f.good()) {
      f.close();
      std::error_code ec;
      fs::remove(tmp, ec);  // no partial file beside the previous one
      throw Error(StrCat(tmp.string(), ": write error (disk full or over the file-size limit?)"));
    }
  }
  CommitFile(tmp, path);
}

}  // namespace atlasgs
