// Shared pieces of the libFuzzer harnesses (`./run fuzz`): the readers take file paths, so each input
// is written to a per-process folder under /dev/shm (or $TMPDIR) before the reader runs; inputs that
// stand for several files are framed as parts (PackParts/SplitParts), and the seed generator
// (make_seeds.cc) writes its seeds in the same framing. An atlasgs::Error is the expected answer to
// a malformed input; anything else (a crash, a sanitizer report, another exception, a hang, more than
// the memory limit) is a finding.
#pragma once

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <unistd.h>

namespace atlasgs::fuzz {

// The harness's own scratch folder, created once per process.
inline const std::filesystem::path& ScratchDir() {
  static const std::filesystem::path dir = [] {
    const char* shm = "/dev/shm";
    const char* tmp = std::getenv("TMPDIR");
    std::filesystem::path base = std::filesystem::is_directory(shm) ? shm : (tmp ? tmp : "/tmp");
    std::filesystem::path d = base / ("atlasgs-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline void WriteBytes(const std::filesystem::path& path, const uint8_t* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

inline void WriteBytes(const std::filesystem::path& path, const std::vector<uint8_t>& bytes) {
  WriteBytes(path, bytes.data(), bytes.size());
}

// Parts framing: [u32 little-endian length][bytes] repeated. A length running past the end takes
// what is left; missing parts are empty: every input splits into `count` parts.
inline std::vector<std::vector<uint8_t>> SplitParts(const uint8_t* data, size_t size, size_t count) {
  std::vector<std::vector<uint8_t>> parts(count);
  size_t at = 0;
  for (size_t i = 0; i < count && at < size; ++i) {
    uint32_t len = 0;
    for (int b = 0; b < 4 && at < size; ++b) len |= static_cast<uint32_t>(data[at++]) << (8 * b);
    const size_t n = std::min<size_t>(len, size - at);
    parts[i].assign(data + at, data + at + n);
    at += n;
  }
  return parts;
}

inline std::vector<uint8_t> PackParts(const std::vector<std::vector<uint8_t>>& parts) {
  std::vector<uint8_t> out;
  for (const auto& p : parts) {
    const uint32_t len = static_cast<uint32_t>(p.size());
    for (int b = 0; b < 4; ++b) out.push_back(static_cast<uint8_t>(len >> (8 * b)));
    out.insert(out.end(), p.begin(), p.end());
  }
  return out;
}

}  // namespace atlasgs::fuzz
