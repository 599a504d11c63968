// NumPy .npy and .npz (zip of .npy, stored or deflated) reading and writing.
#pragma once

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "atlasgs/util/file_io.h"  // WriteFileBytesAtomic, for the writers of npy files

namespace atlasgs {

// A dense array as NumPy stores it. Data is always kept in C (row-major) order: Fortran-ordered
// files are transposed on read.
struct NpyArray {
  std::vector<int64_t> shape;
  std::string dtype;           // NumPy descr without byte-order char: "f4", "f8", "u1", "i4", "b1", ...
  std::vector<uint8_t> bytes;  // little-endian element data

  int64_t NumElements() const;
  size_t ElementSize() const;
  // Values converted to float/double, whatever the stored numeric type.
  std::vector<float> ToFloat() const;
  std::vector<double> ToDouble() const;

  static NpyArray FromFloat(std::vector<int64_t> shape, const float* data);
  static NpyArray FromDouble(std::vector<int64_t> shape, const double* data);
  static NpyArray FromUint8(std::vector<int64_t> shape, const uint8_t* data);
};

// `source` names the file in error messages.
NpyArray ParseNpy(const std::vector<uint8_t>& buffer, const std::string& source);
std::vector<uint8_t> SerializeNpy(const NpyArray& array);

NpyArray ReadNpy(const std::filesystem::path& path);
void WriteNpy(const std::filesystem::path& path, const NpyArray& array);

// Keys are array names without the ".npy" suffix.
std::map<std::string, NpyArray> ReadNpz(const std::filesystem::path& path);
void WriteNpz(const std::filesystem::path& path, const std::map<std::string, NpyArray>& arrays,
              bool compress = true);

std::vector<uint8_t> ReadFileBytes(const std::filesystem::path& path);

}  // namespace atlasgs
