#include "atlasgs/capture/scannet_sens.h"

#include <zlib.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include "atlasgs/util/error.h"
#include "atlasgs/util/npy.h"  // WriteFileBytesAtomic

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

constexpr uint32_t kSensVersion = 4;
// No ScanNet sensor name is longer; a larger count is a damaged header, not a name to allocate for.
constexpr uint64_t kMaxSensorName = 4096;
// No RGB-D sensor records more; a larger side is a damaged header (and a JPEG claiming it would make
// the decoder allocate gigabytes before it finds the data missing).
constexpr int kMaxSide = 8192;

// Sequential little-endian reads with the file's remaining size checked before every allocation.
class HeaderReader {
 public:
  HeaderReader(std::ifstream& in, const fs::path& path, uint64_t file_size)
      : in_(in), path_(path), size_(file_size) {}

  void Bytes(void* out, uint64_t n, const char* what) {
    ATLASGS_CHECK(n <= size_ - at_, path_.string(), ": .sens file ends inside ", what, " (byte ", at_, " of ",
                  size_, "; truncated file?)");
    in_.read(static_cast<char*>(out), static_cast<std::streamsize>(n));
    ATLASGS_CHECK(in_.good(), path_.string(), ": read error in ", what);
    at_ += n;
  }
  template <typename T>
  T Get(const char* what) {
    T v;
    Bytes(&v, sizeof(T), what);
    return v;
  }
  Eigen::Matrix4d Matrix(const char* what) {
    float m[16];
    Bytes(m, sizeof(m), what);
    Eigen::Matrix4d out;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) out(r, c) = m[4 * r + c];
    return out;
  }
  void Skip(uint64_t n, const char* what) {
    ATLASGS_CHECK(n <= size_ - at_, path_.string(), ": .sens file ends inside ", what, " (", n,
                  " bytes declared at byte ", at_, ", ", size_ - at_, " left; truncated file?)");
    at_ += n;
    in_.seekg(static_cast<std::streamoff>(at_));
  }
  uint64_t at() const { return at_; }
  uint64_t left() const { return size_ - at_; }

 private:
  std::ifstream& in_;
  const fs::path& path_;
  uint64_t size_, at_ = 0;
};

void AppendBytes(std::vector<uint8_t>* out, const void* data, size_t n) {
  const auto* p = static_cast<const uint8_t*>(data);
  out->insert(out->end(), p, p + n);
}
template <typename T>
void Append(std::vector<uint8_t>* out, T v) {
  AppendBytes(out, &v, sizeof(T));
}
void AppendMatrix(std::vector<uint8_t>* out, const Eigen::Matrix4d& m) {
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) Append(out, static_cast<float>(m(r, c)));
}

}  // namespace

bool SensFrameRecord::HasValidPose() const {
  return camera_to_world.allFinite() && std::abs(camera_to_world(3, 3) - 1.0) < 1e-3;
}

SensReader::SensReader(const fs::path& path) : path_(path) {
  ATLASGS_CHECK(fs::is_regular_file(path), path.string(), ": .sens file not found");
  file_.open(path, std::ios::binary);
  ATLASGS_CHECK(file_.is_open(), path.string(), ": cannot open .sens file");
  HeaderReader r(file_, path_, fs::file_size(path));
  const auto version = r.Get<uint32_t>("the version");
  ATLASGS_CHECK(version == kSensVersion, path.string(), ": .sens version ", version, ", expected ", kSensVersion,
                " (ScanNet's SensReader format)");
  const auto name_len = r.Get<uint64_t>("the sensor name length");
  ATLASGS_CHECK(name_len <= kMaxSensorName, path.string(), ": .sens sensor name of ", name_len,
                " bytes (damaged header?)");
  header_.sensor_name.resize(name_len);
  r.Bytes(header_.sensor_name.data(), name_len, "the sensor name");
  header_.intrinsic_color = r.Matrix("the colour intrinsics");
  header_.extrinsic_color = r.Matrix("the colour extrinsics");
  header_.intrinsic_depth = r.Matrix("the depth intrinsics");
  header_.extrinsic_depth = r.Matrix("the depth extrinsics");
  const auto color_type = r.Get<int32_t>("the colour compression");
  const auto depth_type = r.Get<int32_t>("the depth compression");
  ATLASGS_CHECK(color_type >= 0 && color_type <= 2, path.string(), ": unknown .sens colour compression ",
                color_type, " (0 raw, 1 PNG, 2 JPEG)");
  ATLASGS_CHECK(depth_type == 0 || depth_type == 1, path.string(), ": .sens depth compression ", depth_type,
                depth_type == 2 ? " (OCCI) is not supported" : " is unknown", " (0 raw, 1 zlib are read)");
  header_.color_compression = static_cast<SensColorCompression>(color_type);
  header_.depth_compression = static_cast<SensDepthCompression>(depth_type);
  uint32_t dims[4];
  for (uint32_t& d : dims) d = r.Get<uint32_t>("the image sizes");
  for (uint32_t d : dims)
    ATLASGS_CHECK(d > 0 && d <= kMaxSide, path.string(), ": .sens image size ", dims[0], " x ", dims[1],
                  " (colour), ", dims[2], " x ", dims[3], " (depth) is out of range");
  header_.color_width = static_cast<int>(dims[0]);
  header_.color_height = static_cast<int>(dims[1]);
  header_.depth_width = static_cast<int>(dims[2]);
  header_.depth_height = static_cast<int>(dims[3]);
  header_.depth_shift = r.Get<float>("the depth shift");
  ATLASGS_CHECK(std::isfinite(header_.depth_shift) && header_.depth_shift > 0, path.string(),
                ": .sens depth shift ", header_.depth_shift, " (units per metre) must be positive");
  for (const Eigen::Matrix4d* k : {&header_.intrinsic_color, &header_.intrinsic_depth})
    ATLASGS_CHECK(k->allFinite() && (*k)(0, 0) > 0 && (*k)(1, 1) > 0, path.string(),
                  ": .sens intrinsics with a non-positive or non-finite focal length");
  const auto count = r.Get<uint64_t>("the frame count");
  // A frame takes at least 112 bytes (pose, timestamps, sizes): a larger count is a damaged header.
  constexpr uint64_t kFrameHeader = 16 * 4 + 4 * 8;
  ATLASGS_CHECK(count <= r.left() / kFrameHeader, path.string(), ": .sens header claims ", count,
                " frames, more than its ", r.left(), " remaining bytes can hold");
  frames_.reserve(count);
  for (uint64_t i = 0; i < count; ++i) {
    SensFrameRecord f;
    f.camera_to_world = r.Matrix("a frame's pose");
    f.timestamp_color = r.Get<uint64_t>("a frame's timestamps");
    f.timestamp_depth = r.Get<uint64_t>("a frame's timestamps");
    f.color_bytes = r.Get<uint64_t>("a frame's colour size");
    f.depth_bytes = r.Get<uint64_t>("a frame's depth size");
    f.color_offset = r.at();
    r.Skip(f.color_bytes, StrCat("frame ", i, "'s colour").c_str());
    f.depth_offset = r.at();
    r.Skip(f.depth_bytes, StrCat("frame ", i, "'s depth").c_str());
    frames_.push_back(f);
  }
}

std::vector<uint8_t> SensReader::ReadAt(uint64_t offset, uint64_t bytes) {
  std::vector<uint8_t> out(bytes);
  file_.clear();
  file_.seekg(static_cast<std::streamoff>(offset));
  file_.read(reinterpret_cast<char*>(out.data()), static_cast<std::streamsize>(bytes));
  ATLASGS_CHECK(file_.good(), path_.string(), ": read error at byte ", offset);
  return out;
}

std::vector<uint8_t> SensReader::ColorBytes(size_t frame) {
  ATLASGS_CHECK(frame < frames_.size(), path_.string(), ": no frame ", frame, " (", frames_.size(), " frames)");
  return ReadAt(frames_[frame].color_offset, frames_[frame].color_bytes);
}

ImageU8 SensReader::Color(size_t frame, std::vector<uint8_t>* stored) {
  std::vector<uint8_t> bytes = ColorBytes(frame);
  const std::string source = StrCat(path_.string(), " frame ", frame, " colour");
  const int w = header_.color_width, h = header_.color_height;
  if (header_.color_compression == SensColorCompression::kRaw) {
    ATLASGS_CHECK(bytes.size() == static_cast<size_t>(w) * h * 3, source, ": ", bytes.size(),
                  " bytes of raw RGB, expected ", w, " x ", h, " x 3");
    if (stored) *stored = bytes;
    return ImageU8{w, h, 3, std::move(bytes)};
  }
  // The size the image declares must be the header's, checked before it is decoded.
  ImageU8 img = DecodeImage(bytes, source, 3, w, h);
  if (stored) *stored = std::move(bytes);
  return img;
}

std::vector<uint16_t> SensReader::DepthUnits(size_t frame) {
  ATLASGS_CHECK(frame < frames_.size(), path_.string(), ": no frame ", frame, " (", frames_.size(), " frames)");
  const std::vector<uint8_t> bytes = ReadAt(frames_[frame].depth_offset, frames_[frame].depth_bytes);
  const size_t n = static_cast<size_t>(header_.depth_width) * header_.depth_height;
  const std::string source = StrCat(path_.string(), " frame ", frame, " depth");
  if (header_.depth_compression == SensDepthCompression::kRawU16) {
    ATLASGS_CHECK(bytes.size() == 2 * n, source, ": ", bytes.size(), " bytes, expected ", 2 * n);
    std::vector<uint16_t> depth(n);
    std::memcpy(depth.data(), bytes.data(), 2 * n);
    return depth;
  }
  // zlib inflates at most ~1032:1: a stream too short for the header's image size is refused before
  // the image is allocated (a damaged header would otherwise cost up to 128 MB per frame).
  ATLASGS_CHECK(2 * n <= 1032 * bytes.size() + 4096, source, ": ", bytes.size(), " zlib bytes cannot inflate to ",
                header_.depth_width, " x ", header_.depth_height, " 16-bit depths (truncated or damaged)");
  std::vector<uint16_t> depth(n);
  uLongf out_len = static_cast<uLongf>(2 * n);
  const int rc = uncompress(reinterpret_cast<Bytef*>(depth.data()), &out_len, bytes.data(),
                            static_cast<uLong>(bytes.size()));
  ATLASGS_CHECK(rc == Z_OK && out_len == 2 * n, source, ": zlib stream does not inflate to ", header_.depth_width,
                " x ", header_.depth_height, " 16-bit depths (",
                rc == Z_OK ? StrCat(out_len, " bytes") : StrCat("zlib error ", rc), ")");
  return depth;
}

void WriteSensFile(const fs::path& path, const SensHeader& h, const std::vector<SensFrameData>& frames) {
  ATLASGS_CHECK(h.depth_compression != SensDepthCompression::kOcci, path.string(),
                ": WriteSensFile writes raw or zlib depth only");
  std::vector<uint8_t> out;
  Append(&out, kSensVersion);
  Append(&out, static_cast<uint64_t>(h.sensor_name.size()));
  AppendBytes(&out, h.sensor_name.data(), h.sensor_name.size());
  for (const Eigen::Matrix4d* m : {&h.intrinsic_color, &h.extrinsic_color, &h.intrinsic_depth, &h.extrinsic_depth})
    AppendMatrix(&out, *m);
  Append(&out, static_cast<int32_t>(h.color_compression));
  Append(&out, static_cast<int32_t>(h.depth_compression));
  for (int d : {h.color_width, h.color_height, h.depth_width, h.depth_height}) Append(&out, static_cast<uint32_t>(d));
  Append(&out, h.depth_shift);
  Append(&out, static_cast<uint64_t>(frames.size()));
  const size_t n = static_cast<size_t>(h.depth_width) * h.depth_height;
  for (size_t i = 0; i < frames.size(); ++i) {
    const SensFrameData& f = frames[i];
    ATLASGS_CHECK(f.depth.size() == n, path.string(), ": frame ", i, " has ", f.depth.size(), " depths, expected ", n);
    std::vector<uint8_t> depth(2 * n);
    std::memcpy(depth.data(), f.depth.data(), 2 * n);
    if (h.depth_compression == SensDepthCompression::kZlibU16) {
      uLongf len = compressBound(static_cast<uLong>(depth.size()));
      std::vector<uint8_t> z(len);
      ATLASGS_CHECK(compress(z.data(), &len, depth.data(), static_cast<uLong>(depth.size())) == Z_OK, path.string(),
                    ": zlib failed on frame ", i);
      z.resize(len);
      depth.swap(z);
    }
    AppendMatrix(&out, f.camera_to_world);
    Append(&out, f.timestamp_color);
    Append(&out, f.timestamp_depth);
    Append(&out, static_cast<uint64_t>(f.color.size()));
    Append(&out, static_cast<uint64_t>(depth.size()));
    AppendBytes(&out, f.color.data(), f.color.size());
    AppendBytes(&out, depth.data(), depth.size());
  }
  Append(&out, uint64_t{0});  // no IMU frames
  WriteFileBytesAtomic(path, out);
}

}  // namespace atlasgs
