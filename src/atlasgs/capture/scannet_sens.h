// ScanNet's raw RGB-D streams, `<scene>.sens` (ScanNet/SensReader, sensorData.h, version 4), read and
// written. Layout, little-endian throughout:
//   u32 version (4) | u64 n, char[n] sensor name | f32[16] intrinsic_color, extrinsic_color,
//   intrinsic_depth, extrinsic_depth (row-major 4 x 4) | i32 colour compression (0 raw RGB8, 1 PNG,
//   2 JPEG) | i32 depth compression (0 raw u16, 1 zlib u16, 2 OCCI: unsupported) | u32 colour width,
//   height, depth width, height | f32 depth shift (stored units per metre, 1000) | u64 frame count |
//   per frame: f32[16] camera_to_world (OpenCV camera axes), u64 colour and depth timestamps, u64
//   colour and depth byte counts, the colour bytes, the depth bytes | IMU frames (not read).
// The reader indexes the frames once (every size checked against the bytes the file holds) and
// decodes one frame at a time, so a scan of thousands of frames is never held in memory.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "atlasgs/util/image_io.h"

namespace atlasgs {

enum class SensColorCompression : int32_t { kRaw = 0, kPng = 1, kJpeg = 2 };
enum class SensDepthCompression : int32_t { kRawU16 = 0, kZlibU16 = 1, kOcci = 2 };

struct SensHeader {
  std::string sensor_name;
  Eigen::Matrix4d intrinsic_color = Eigen::Matrix4d::Identity(), extrinsic_color = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d intrinsic_depth = Eigen::Matrix4d::Identity(), extrinsic_depth = Eigen::Matrix4d::Identity();
  SensColorCompression color_compression = SensColorCompression::kJpeg;
  SensDepthCompression depth_compression = SensDepthCompression::kZlibU16;
  int color_width = 0, color_height = 0, depth_width = 0, depth_height = 0;
  float depth_shift = 1000.f;
};

struct SensFrameRecord {
  Eigen::Matrix4d camera_to_world = Eigen::Matrix4d::Identity();
  uint64_t timestamp_color = 0, timestamp_depth = 0;
  uint64_t color_offset = 0, color_bytes = 0;  // where the frame's data lie in the file
  uint64_t depth_offset = 0, depth_bytes = 0;
  // ScanNet marks frames its reconstruction lost with -inf (or NaN) poses.
  bool HasValidPose() const;
};

class SensReader {
 public:
  // Reads the header and indexes the frames; throws atlasgs::Error naming the file on anything
  // malformed (wrong version, a size beyond the file, unsupported compression, zero-size images).
  explicit SensReader(const std::filesystem::path& path);

  const SensHeader& header() const { return header_; }
  const std::vector<SensFrameRecord>& frames() const { return frames_; }

  // The frame's colour as stored (JPEG or PNG bytes; raw RGB8 for kRaw).
  std::vector<uint8_t> ColorBytes(size_t frame);
  // Decoded to RGB8 at the header's colour size; `stored`, when given, also gets the bytes as stored.
  ImageU8 Color(size_t frame, std::vector<uint8_t>* stored = nullptr);
  // Depth in stored units (0: no measurement), depth_width x depth_height, row-major.
  std::vector<uint16_t> DepthUnits(size_t frame);

 private:
  std::vector<uint8_t> ReadAt(uint64_t offset, uint64_t bytes);

  std::filesystem::path path_;
  std::ifstream file_;
  SensHeader header_;
  std::vector<SensFrameRecord> frames_;
};

// One frame to write: colour already compressed as the header says (raw: RGB8 bytes), depth in
// stored units.
struct SensFrameData {
  Eigen::Matrix4d camera_to_world = Eigen::Matrix4d::Identity();
  uint64_t timestamp_color = 0, timestamp_depth = 0;
  std::vector<uint8_t> color;
  std::vector<uint16_t> depth;
};

// Writes a version-4 .sens file (depth compressed as the header says; zlib or raw), without IMU
// frames. For tests and for users who make .sens files of their own captures.
void WriteSensFile(const std::filesystem::path& path, const SensHeader& header,
                   const std::vector<SensFrameData>& frames);

}  // namespace atlasgs
