#include "atlasgs/scene/colmap_io.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>

#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

// COLMAP's model ids (src/colmap/sensor/models.h) and parameter counts.
struct ModelInfo {
  int id;
  const char* name;
  int num_params;
};
constexpr ModelInfo kModels[] = {
    {0, "SIMPLE_PINHOLE", 3}, {1, "PINHOLE", 4},        {2, "SIMPLE_RADIAL", 4},
    {3, "RADIAL", 5},         {4, "OPENCV", 8},         {5, "OPENCV_FISHEYE", 8},
    {6, "FULL_OPENCV", 12},   {7, "FOV", 5},            {8, "SIMPLE_RADIAL_FISHEYE", 4},
    {9, "RADIAL_FISHEYE", 5}, {10, "THIN_PRISM_FISHEYE", 12}, {11, "RAD_TAN_THIN_PRISM_FISHEYE", 16},
};

const ModelInfo* ModelById(int id) {
  for (const auto& m : kModels)
    if (m.id == id) return &m;
  return nullptr;
}
const ModelInfo* ModelByName(const std::string& name) {
  for (const auto& m : kModels)
    if (name == m.name) return &m;
  return nullptr;
}

// Bounds-checked little-endian reader over a whole file.
class BinaryReader {
 public:
  explicit BinaryReader(const fs::path& path) : path_(path.string()), bytes_(ReadFileBytes(path)) {}
  template <typename T>
  T Read() {
    ATLASGS_CHECK(pos_ + sizeof(T) <= bytes_.size(), path_, ": truncated file (needed ", sizeof(T),
                  " more bytes at offset ", pos_, ", file has ", bytes_.size(), ")");
    T v;
    std::memcpy(&v, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string ReadCString() {
    std::string s;
    while (true) {
      ATLASGS_CHECK(pos_ < bytes_.size(), path_, ": truncated file (unterminated string)");
      char c = static_cast<char>(bytes_[pos_++]);
      if (c == '\0') break;
      s += c;
    }
    return s;
  }
  // Guards against absurd element counts from corrupt headers before allocating.
  void CheckRemaining(uint64_t count, size_t element_size, const char* what) {
    ATLASGS_CHECK(count <= (bytes_.size() - pos_) / element_size, path_, ": truncated file (", what,
                  " count ", count, " exceeds remaining data)");
  }
  bool AtEnd() const { return pos_ == bytes_.size(); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::vector<uint8_t> bytes_;
  size_t pos_ = 0;
};

class BinaryWriter {
 public:
  template <typename T>
  void Write(const T& v) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    bytes_.insert(bytes_.end(), p, p + sizeof(T));
  }
  void WriteCString(const std::string& s) {
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0);
  }
  void Save(const fs::path& path) { WriteFileBytesAtomic(path, bytes_); }

 private:
  std::vector<uint8_t> bytes_;
};

// Text files: lines, '#' comments skipped; each data line parsed with an istringstream.
std::vector<std::pair<int, std::string>> ReadDataLines(const fs::path& path) {
  std::ifstream in(path);
  ATLASGS_CHECK(in.good(), path.string(), ": cannot open file");
  std::vector<std::pair<int, std::string>> lines;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') {
      // images.txt has an empty POINTS2D line for images without keypoints: keep it.
      if (first == std::string::npos) lines.emplace_back(number, "");
      continue;
    }
    lines.emplace_back(number, line);
  }
  return lines;
}

[[noreturn]] void ParseFail(const fs::path& path, int line, const std::string& what) {
  throw Error(StrCat(path.string(), ":", line, ": ", what));
}

void CheckCameraParams(const ColmapCamera& cam, const std::string& source) {
  const int n = ColmapCameraModelNumParams(cam.model);
  ATLASGS_CHECK(n >= 0, source, ": unknown camera model '", cam.model, "' for camera ", cam.camera_id);
  ATLASGS_CHECK(static_cast<int>(cam.params.size()) == n, source, ": camera ", cam.camera_id, " (",
                cam.model, ") has ", cam.params.size(), " parameters, expected ", n);
}

// A pose that cannot be a camera (a NaN from a broken export, a zero quaternion) would otherwise
// train on NaN or on an arbitrary rotation.
void CheckPose(const std::string& source, const ColmapImage& img) {
  ATLASGS_CHECK(img.qvec.allFinite() && img.tvec.allFinite() && img.qvec.norm() > 1e-9, source, ": image ",
                img.image_id, " ('", img.name, "') has a zero or non-finite pose (qvec ", img.qvec.transpose(),
                ", tvec ", img.tvec.transpose(), ")");
}

void CheckCrossReferences(const ColmapModel& m, const std::string& source) {
  // COLMAP's image names are unique; two poses for one file would train one image from two places.
  std::map<std::string, uint32_t> id_of_name;
  for (const auto& [id, img] : m.images) {
    ATLASGS_CHECK(m.cameras.count(img.camera_id), source, ": image ", id, " ('", img.name,
                  "') refers to missing camera ", img.camera_id);
    const auto [seen, fresh] = id_of_name.emplace(img.name, id);
    ATLASGS_CHECK(fresh, source, ": images ", seen->second, " and ", id, " are both named '", img.name, "'");
  }
  for (const auto& [id, pt] : m.points3D) {
    for (const auto& t : pt.track) {
      auto it = m.images.find(t.image_id);
      ATLASGS_CHECK(it != m.images.end(), source, ": point3D ", id, " track refers to missing image ",
                    t.image_id);
      ATLASGS_CHECK(t.point2D_idx < it->second.xys.size(), source, ": point3D ", id,
                    " track refers to keypoint ", t.point2D_idx, " of image ", t.image_id, " which has only ",
                    it->second.xys.size());
    }
  }
}

}  // namespace

int ColmapCameraModelNumParams(const std::string& model) {
  const ModelInfo* m = ModelByName(model);
  return m ? m->num_params : -1;
}

Intrinsics ColmapCameraToIntrinsics(const ColmapCamera& cam, const std::string& source) {
  Intrinsics k;
  k.width = static_cast<int>(cam.width);
  k.height = static_cast<int>(cam.height);
  if (cam.model == "PINHOLE") {
    k.fx = cam.params.at(0);
    k.fy = cam.params.at(1);
    k.cx = cam.params.at(2);
    k.cy = cam.params.at(3);
  } else if (cam.model == "SIMPLE_PINHOLE") {
    k.fx = k.fy = cam.params.at(0);
    k.cx = cam.params.at(1);
    k.cy = cam.params.at(2);
  } else {
    throw Error(StrCat(source, ": camera ", cam.camera_id, " uses the distorted model ", cam.model,
                       "; atlasgs needs undistorted images with a PINHOLE or SIMPLE_PINHOLE camera. Run "
                       "`colmap image_undistorter` first and point atlasgs at its output."));
  }
  ATLASGS_CHECK(k.IsValid() && std::isfinite(k.fx) && std::isfinite(k.fy) && std::isfinite(k.cx) && std::isfinite(k.cy),
                source, ": camera ", cam.camera_id, " has invalid size or focal length");
  return k;
}

ColmapModel ReadColmapModelBinary(const fs::path& dir) {
  ColmapModel model;
  {
    BinaryReader r(dir / "cameras.bin");
    const uint64_t n = r.Read<uint64_t>();
    r.CheckRemaining(n, 24, "camera");
    for (uint64_t i = 0; i < n; ++i) {
      ColmapCamera cam;
      cam.camera_id = r.Read<uint32_t>();
      const int model_id = r.Read<int32_t>();
      const ModelInfo* info = ModelById(model_id);
      ATLASGS_CHECK(info, r.path(), ": unknown camera model id ", model_id);
      cam.model = info->name;
      cam.width = r.Read<uint64_t>();
      cam.height = r.Read<uint64_t>();
      for (int p = 0; p < info->num_params; ++p) cam.params.push_back(r.Read<double>());
      model.cameras[cam.camera_id] = cam;
    }
  }
  {
    BinaryReader r(dir / "images.bin");
    const uint64_t n = r.Read<uint64_t>();
    r.CheckRemaining(n, 64, "image");
    for (uint64_t i = 0; i < n; ++i) {
      ColmapImage img;
      img.image_id = r.Read<uint32_t>();
      for (int k = 0; k < 4; ++k) img.qvec[k] = r.Read<double>();
      for (int k = 0; k < 3; ++k) img.tvec[k] = r.Read<double>();
      img.camera_id = r.Read<uint32_t>();
      img.name = r.ReadCString();
      const uint64_t np = r.Read<uint64_t>();
      r.CheckRemaining(np, 24, "point2D");
      img.xys.resize(np);
      img.point3D_ids.resize(np);
      for (uint64_t p = 0; p < np; ++p) {
        img.xys[p].x() = r.Read<double>();
        img.xys[p].y() = r.Read<double>();
        const uint64_t id = r.Read<uint64_t>();
        img.point3D_ids[p] = id == std::numeric_limits<uint64_t>::max() ? -1 : static_cast<int64_t>(id);
      }
      CheckPose((dir / "images.bin").string(), img);
      model.images[img.image_id] = std::move(img);
    }
  }
  {
    BinaryReader r(dir / "points3D.bin");
    const uint64_t n = r.Read<uint64_t>();
    r.CheckRemaining(n, 43, "point3D");
    for (uint64_t i = 0; i < n; ++i) {
      ColmapPoint3D pt;
      pt.point3D_id = r.Read<uint64_t>();
      for (int k = 0; k < 3; ++k) pt.xyz[k] = r.Read<double>();
      for (int k = 0; k < 3; ++k) pt.rgb[k] = r.Read<uint8_t>();
      pt.error = r.Read<double>();
      const uint64_t nt = r.Read<uint64_t>();
      r.CheckRemaining(nt, 8, "track");
      pt.track.resize(nt);
      for (auto& t : pt.track) {
        t.image_id = r.Read<uint32_t>();
        t.point2D_idx = r.Read<uint32_t>();
      }
      model.points3D[pt.point3D_id] = std::move(pt);
    }
  }
  for (const auto& [id, cam] : model.cameras) CheckCameraParams(cam, (dir / "cameras.bin").string());
  CheckCrossReferences(model, dir.string());
  return model;
}

ColmapModel ReadColmapModelText(const fs::path& dir) {
  ColmapModel model;
  {
    const fs::path path = dir / "cameras.txt";
    for (const auto& [ln, line] : ReadDataLines(path)) {
      if (line.empty()) continue;
      std::istringstream s(line);
      ColmapCamera cam;
      if (!(s >> cam.camera_id >> cam.model >> cam.width >> cam.height))
        ParseFail(path, ln, "expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]");
      double p;
      while (s >> p) cam.params.push_back(p);
      CheckCameraParams(cam, StrCat(path.string(), ":", ln));
      model.cameras[cam.camera_id] = cam;
    }
  }
  {
    const fs::path path = dir / "images.txt";
    auto lines = ReadDataLines(path);
    // Drop blank lines that are not a POINTS2D line (i.e. blank lines before an image line).
    size_t i = 0;
    while (i < lines.size()) {
      if (lines[i].second.empty()) {
        ++i;
        continue;
      }
      const auto& [ln, line] = lines[i];
      std::istringstream s(line);
      ColmapImage img;
      if (!(s >> img.image_id >> img.qvec[0] >> img.qvec[1] >> img.qvec[2] >> img.qvec[3] >> img.tvec[0] >>
            img.tvec[1] >> img.tvec[2] >> img.camera_id >> img.name))
        ParseFail(path, ln, "expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
      ++i;
      if (i < lines.size()) {
        std::istringstream ps(lines[i].second);
        double x, y;
        int64_t id;
        while (ps >> x >> y >> id) {
          img.xys.emplace_back(x, y);
          img.point3D_ids.push_back(id);
        }
        if (!ps.eof()) ParseFail(path, lines[i].first, "expected POINTS2D[] as (X, Y, POINT3D_ID)");
        ++i;
      }
      CheckPose(path.string(), img);
      model.images[img.image_id] = std::move(img);
    }
  }
  {
    const fs::path path = dir / "points3D.txt";
    for (const auto& [ln, line] : ReadDataLines(path)) {
      if (line.empty()) continue;
      std::istringstream s(line);
      ColmapPoint3D pt;
      int r, g, b;
      if (!(s >> pt.point3D_id >> pt.xyz[0] >> pt.xyz[1] >> pt.xyz[2] >> r >> g >> b >> pt.error))
        ParseFail(path, ln, "expected POINT3D_ID X Y Z R G B ERROR TRACK[]");
      pt.rgb = Eigen::Matrix<uint8_t, 3, 1>(r, g, b);
      ColmapTrackElement t;
      while (s >> t.image_id >> t.point2D_idx) pt.track.push_back(t);
      if (!s.eof()) ParseFail(path, ln, "malformed track (expected IMAGE_ID POINT2D_IDX pairs)");
      model.points3D[pt.point3D_id] = std::move(pt);
    }
  }
  CheckCrossReferences(model, dir.string());
  return model;
}

ColmapModel ReadColmapModel(const fs::path& dir) {
  ATLASGS_CHECK(fs::is_directory(dir), dir.string(), ": COLMAP model directory not found");
  const bool has_bin = fs::exists(dir / "cameras.bin") && fs::exists(dir / "images.bin");
  const bool has_txt = fs::exists(dir / "cameras.txt") && fs::exists(dir / "images.txt");
  if (has_bin) {
    ATLASGS_CHECK(fs::exists(dir / "points3D.bin"), (dir / "points3D.bin").string(), ": file not found");
    return ReadColmapModelBinary(dir);
  }
  if (has_txt) {
    ATLASGS_CHECK(fs::exists(dir / "points3D.txt"), (dir / "points3D.txt").string(), ": file not found");
    return ReadColmapModelText(dir);
  }
  throw Error(StrCat(dir.string(), ": no COLMAP model (expected cameras/images/points3D .bin or .txt)"));
}

void WriteColmapModelBinary(const fs::path& dir, const ColmapModel& model) {
  CreateFolders(dir);
  {
    BinaryWriter w;
    w.Write<uint64_t>(model.cameras.size());
    for (const auto& [id, cam] : model.cameras) {
      const ModelInfo* info = ModelByName(cam.model);
      ATLASGS_CHECK(info, "cannot write unknown camera model '", cam.model, "'");
      w.Write<uint32_t>(cam.camera_id);
      w.Write<int32_t>(info->id);
      w.Write<uint64_t>(cam.width);
      w.Write<uint64_t>(cam.height);
      for (double p : cam.params) w.Write<double>(p);
    }
    w.Save(dir / "cameras.bin");
  }
  {
    BinaryWriter w;
    w.Write<uint64_t>(model.images.size());
    for (const auto& [id, img] : model.images) {
      w.Write<uint32_t>(img.image_id);
      for (int k = 0; k < 4; ++k) w.Write<double>(img.qvec[k]);
      for (int k = 0; k < 3; ++k) w.Write<double>(img.tvec[k]);
      w.Write<uint32_t>(img.camera_id);
      w.WriteCString(img.name);
      w.Write<uint64_t>(img.xys.size());
      for (size_t p = 0; p < img.xys.size(); ++p) {
        w.Write<double>(img.xys[p].x());
        w.Write<double>(img.xys[p].y());
        const int64_t id3 = img.point3D_ids[p];
        w.Write<uint64_t>(id3 < 0 ? std::numeric_limits<uint64_t>::max() : static_cast<uint64_t>(id3));
      }
    }
    w.Save(dir / "images.bin");
  }
  {
    BinaryWriter w;
    w.Write<uint64_t>(model.points3D.size());
    for (const auto& [id, pt] : model.points3D) {
      w.Write<uint64_t>(pt.point3D_id);
      for (int k = 0; k < 3; ++k) w.Write<double>(pt.xyz[k]);
      for (int k = 0; k < 3; ++k) w.Write<uint8_t>(pt.rgb[k]);
      w.Write<double>(pt.error);
      w.Write<uint64_t>(pt.track.size());
      for (const auto& t : pt.track) {
        w.Write<uint32_t>(t.image_id);
        w.Write<uint32_t>(t.point2D_idx);
      }
    }
    w.Save(dir / "points3D.bin");
  }
}

namespace {
void SaveText(const fs::path& path, const std::string& text) {
  WriteFileBytesAtomic(path, std::vector<uint8_t>(text.begin(), text.end()));
}
}  // namespace

void WriteColmapModelText(const fs::path& dir, const ColmapModel& model) {
  CreateFolders(dir);
  {
    std::ostringstream s;
    s << std::setprecision(17);
    s << "# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
      << "# Number of cameras: " << model.cameras.size() << "\n";
    for (const auto& [id, cam] : model.cameras) {
      s << cam.camera_id << " " << cam.model << " " << cam.width << " " << cam.height;
      for (double p : cam.params) s << " " << p;
      s << "\n";
    }
    SaveText(dir / "cameras.txt", s.str());
  }
  {
    std::ostringstream s;
    s << std::setprecision(17);
    s << "# Image list with two lines of data per image:\n"
      << "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
      << "# Number of images: " << model.images.size() << "\n";
    for (const auto& [id, img] : model.images) {
      s << img.image_id;
      for (int k = 0; k < 4; ++k) s << " " << img.qvec[k];
      for (int k = 0; k < 3; ++k) s << " " << img.tvec[k];
      s << " " << img.camera_id << " " << img.name << "\n";
      for (size_t p = 0; p < img.xys.size(); ++p) {
        if (p) s << " ";
        s << img.xys[p].x() << " " << img.xys[p].y() << " " << img.point3D_ids[p];
      }
      s << "\n";
    }
    SaveText(dir / "images.txt", s.str());
  }
  {
    std::ostringstream s;
    s << std::setprecision(17);
    s << "# 3D point list with one line of data per point:\n"
      << "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
      << "# Number of points: " << model.points3D.size() << "\n";
    for (const auto& [id, pt] : model.points3D) {
      s << pt.point3D_id << " " << pt.xyz[0] << " " << pt.xyz[1] << " " << pt.xyz[2] << " " << int(pt.rgb[0])
        << " " << int(pt.rgb[1]) << " " << int(pt.rgb[2]) << " " << pt.error;
      for (const auto& t : pt.track) s << " " << t.image_id << " " << t.point2D_idx;
      s << "\n";
    }
    SaveText(dir / "points3D.txt", s.str());
  }
}

}  // namespace atlasgs
