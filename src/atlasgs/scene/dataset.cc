#include "atlasgs/scene/dataset.h"

#include <fstream>
#include <iomanip>
#include <sstream>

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
