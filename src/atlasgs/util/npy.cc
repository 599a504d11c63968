#include "atlasgs/util/npy.h"

#include <zip.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>

#include "atlasgs/util/error.h"
#include "atlasgs/util/file_io.h"

namespace atlasgs {
namespace fs = std::filesystem;

namespace {

// Value of `key` in the header dict, e.g. 'descr': '<f4'. Returns the raw text after the colon.
std::string HeaderField(const std::string& header, const std::string& key, const std::string& source) {
  const std::string quoted = "'" + key + "'";
  size_t pos = header.find(quoted);
  ATLASGS_CHECK(pos != std::string::npos, source, ": npy header has no '", key, "' field");
  pos = header.find(':', pos);
  ATLASGS_CHECK(pos != std::string::npos, source, ": malformed npy header");
  ++pos;
  while (pos < header.size() && header[pos] == ' ') ++pos;
  return header.substr(pos);
}

std::vector<int64_t> ParseShape(const std::string& text, const std::string& source) {
  ATLASGS_CHECK(!text.empty() && text[0] == '(', source, ": malformed npy shape");
  size_t end = text.find(')');
  ATLASGS_CHECK(end != std::string::npos, source, ": malformed npy shape");
  std::vector<int64_t> shape;
  std::string inner = text.substr(1, end - 1);
  size_t i = 0;
  while (i < inner.size()) {
    while (i < inner.size() && (inner[i] == ' ' || inner[i] == ',')) ++i;
    if (i >= inner.size()) break;
    size_t j = i;
    while (j < inner.size() && isdigit(static_cast<unsigned char>(inner[j]))) ++j;
    ATLASGS_CHECK(j > i, source, ": malformed npy shape '", inner, "'");
    // 18 digits fit an int64; a real dimension has far fewer (the element count is checked against
    // the file's size in ParseNpy).
    ATLASGS_CHECK(j - i <= 18, source, ": npy shape dimension too large in '", inner, "'");
    shape.push_back(std::stoll(inner.substr(i, j - i)));
    i = j;
  }
  return shape;
}

template <typename T>
void ConvertAll(const NpyArray& a, T* out) {
  const int64_t n = a.NumElements();
  const uint8_t* p = a.bytes.data();
  auto conv = [&](auto tag) {
    using S = decltype(tag);
    for (int64_t i = 0; i < n; ++i) {
      S v;
      std::memcpy(&v, p + i * sizeof(S), sizeof(S));
      out[i] = static_cast<T>(v);
    }
  };
  const std::string& d = a.dtype;
  if (d == "f4") conv(float{});
  else if (d == "f8") conv(double{});
  else if (d == "f2") {
    for (int64_t i = 0; i < n; ++i) {  // IEEE half -> float
      uint16_t h;
      std::memcpy(&h, p + 2 * i, 2);
      uint32_t sign = (h >> 15) & 1, exp = (h >> 10) & 0x1f, man = h & 0x3ff;
      float f;
      if (exp == 0) f = std::ldexp(static_cast<float>(man), -24);
      else if (exp == 31) f = man ? std::numeric_limits<float>::quiet_NaN() : std::numeric_limits<float>::infinity();
      else f = std::ldexp(static_cast<float>(man | 0x400), static_cast<int>(exp) - 25);
      out[i] = static_cast<T>(sign ? -f : f);
    }
  } else if (d == "u1" || d == "b1") conv(uint8_t{});
  else if (d == "i1") conv(int8_t{});
  else if (d == "u2") conv(uint16_t{});
  else if (d == "i2") conv(int16_t{});
  else if (d == "u4") conv(uint32_t{});
  else if (d == "i4") conv(int32_t{});
  else if (d == "u8") conv(uint64_t{});
  else if (d == "i8") conv(int64_t{});
  else throw Error(StrCat("unsupported npy dtype '", d, "'"));
}

// Bytes per element of the dtypes ConvertAll reads; 0 for any other.
size_t DtypeSize(const std::string& d) {
  static const std::map<std::string, size_t> sizes = {{"f2", 2}, {"f4", 4}, {"f8", 8}, {"u1", 1}, {"b1", 1},
                                                      {"i1", 1}, {"u2", 2}, {"i2", 2}, {"u4", 4}, {"i4", 4},
                                                      {"u8", 8}, {"i8", 8}};
  const auto it = sizes.find(d);
  return it == sizes.end() ? 0 : it->second;
}

// Reverses the axis order of a Fortran-ordered array into C order.
std::vector<uint8_t> FortranToC(const std::vector<uint8_t>& src, const std::vector<int64_t>& shape,
                                size_t elem) {
  const size_t nd = shape.size();
  int64_t n = 1;
  for (auto s : shape) n *= s;
  std::vector<uint8_t> dst(src.size());
  std::vector<int64_t> idx(nd, 0);
  for (int64_t c = 0; c < n; ++c) {
    // idx is the C-order multi-index of element c; Fortran offset uses the first axis fastest.
    int64_t f = 0, stride = 1;
    for (size_t k = 0; k < nd; ++k) {
      f += idx[k] * stride;
      stride *= shape[k];
    }
    std::memcpy(&dst[c * elem], &src[f * elem], elem);
    for (size_t k = nd; k-- > 0;) {
      if (++idx[k] < shape[k]) break;
      idx[k] = 0;
    }
  }
  return dst;
}

}  // namespace

int64_t NpyArray::NumElements() const {
  return std::accumulate(shape.begin(), shape.end(), int64_t{1}, std::multiplies<int64_t>());
}

size_t NpyArray::ElementSize() const { return DtypeSize(dtype); }

std::vector<float> NpyArray::ToFloat() const {
  std::vector<float> out(NumElements());
  ConvertAll(*this, out.data());
  return out;
}

std::vector<double> NpyArray::ToDouble() const {
  std::vector<double> out(NumElements());
  ConvertAll(*this, out.data());
  return out;
}

namespace {
template <typename T>
NpyArray FromTyped(std::vector<int64_t> shape, const T* data, const char* dtype) {
  NpyArray a;
  a.shape = std::move(shape);
  a.dtype = dtype;
  a.bytes.resize(a.NumElements() * sizeof(T));
  if (!a.bytes.empty()) std::memcpy(a.bytes.data(), data, a.bytes.size());
  return a;
}
}  // namespace

NpyArray NpyArray::FromFloat(std::vector<int64_t> shape, const float* data) {
  return FromTyped(std::move(shape), data, "f4");
}
NpyArray NpyArray::FromDouble(std::vector<int64_t> shape, const double* data) {
  return FromTyped(std::move(shape), data, "f8");
}
NpyArray NpyArray::FromUint8(std::vector<int64_t> shape, const uint8_t* data) {
  return FromTyped(std::move(shape), data, "u1");
}

NpyArray ParseNpy(const std::vector<uint8_t>& buf, const std::string& source) {
  static const char kMagic[] = "\x93NUMPY";
  ATLASGS_CHECK(buf.size() >= 10 && std::memcmp(buf.data(), kMagic, 6) == 0, source,
                ": not a .npy file (bad magic)");
  const int major = buf[6];
  size_t header_len, offset;
  if (major == 1) {
    header_len = buf[8] | (buf[9] << 8);
    offset = 10;
  } else {
    ATLASGS_CHECK(buf.size() >= 12, source, ": truncated npy header");
    header_len = buf[8] | (buf[9] << 8) | (buf[10] << 16) | (static_cast<size_t>(buf[11]) << 24);
    offset = 12;
  }
  ATLASGS_CHECK(buf.size() >= offset + header_len, source, ": truncated npy header");
  const std::string header(reinterpret_cast<const char*>(buf.data() + offset), header_len);
  std::string descr = HeaderField(header, "descr", source);
  ATLASGS_CHECK(descr.size() >= 4 && descr[0] == '\'', source, ": malformed npy descr");
  descr = descr.substr(1, descr.find('\'', 1) - 1);
  const char order = descr[0];
  ATLASGS_CHECK(order == '<' || order == '|' || order == '=', source,
                ": big-endian npy data ('", descr, "') is not supported");
  NpyArray a;
  a.dtype = descr.substr(1);
  ATLASGS_CHECK(DtypeSize(a.dtype) > 0, source, ": unsupported npy dtype '", descr, "'");
  const bool fortran = HeaderField(header, "fortran_order", source).rfind("True", 0) == 0;
  a.shape = ParseShape(HeaderField(header, "shape", source), source);
  const size_t data_offset = offset + header_len;
  // The element count, checked against the bytes there are as it grows (no overflow).
  size_t need = a.ElementSize();
  for (const int64_t d : a.shape) {
    const size_t dim = static_cast<size_t>(d);
    ATLASGS_CHECK(dim == 0 || need <= (buf.size() - data_offset) / dim, source, ": truncated npy data (shape ",
                  HeaderField(header, "shape", source).substr(0, 40), " needs more than the ",
                  buf.size() - data_offset, " bytes the file has)");
    need *= dim;
  }
  ATLASGS_CHECK(buf.size() - data_offset >= need, source, ": truncated npy data (expected ", need,
                " bytes, found ", buf.size() - data_offset, ")");
  a.bytes.assign(buf.begin() + data_offset, buf.begin() + data_offset + need);
  if (fortran && a.shape.size() > 1) a.bytes = FortranToC(a.bytes, a.shape, a.ElementSize());
  return a;
}

std::vector<uint8_t> SerializeNpy(const NpyArray& a) {
  std::string shape = "(";
  for (size_t i = 0; i < a.shape.size(); ++i) shape += std::to_string(a.shape[i]) + ",";
  if (a.shape.size() > 1) shape.pop_back();
  shape += ")";
  const std::string order = (a.dtype == "u1" || a.dtype == "b1" || a.dtype == "i1") ? "|" : "<";
  std::string header = "{'descr': '" + order + a.dtype + "', 'fortran_order': False, 'shape': " + shape + ", }";
  // Pad so that the data starts on a 64-byte boundary, ending with '\n' as NumPy does.
  const size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header += '\n';
  std::vector<uint8_t> out = {0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0};
  out.push_back(static_cast<uint8_t>(header.size() & 0xff));
  out.push_back(static_cast<uint8_t>(header.size() >> 8));
  out.insert(out.end(), header.begin(), header.end());
  out.insert(out.end(), a.bytes.begin(), a.bytes.end());
  return out;
}

std::vector<uint8_t> ReadFileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  ATLASGS_CHECK(in.good(), path.string(), ": cannot open file");
  in.seekg(0, std::ios::end);
  std::vector<uint8_t> bytes(static_cast<size_t>(in.tellg()));
  in.seekg(0);
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  ATLASGS_CHECK(in.good() || bytes.empty(), path.string(), ": read error");
  return bytes;
}

NpyArray ReadNpy(const fs::path& path) { return ParseNpy(ReadFileBytes(path), path.string()); }

void WriteNpy(const fs::path& path, const NpyArray& array) {
  WriteFileBytesAtomic(path, SerializeNpy(array));
}

std::map<std::string, NpyArray> ReadNpz(const fs::path& path) {
  int err = 0;
  zip_t* archive = zip_open(path.c_str(), ZIP_RDONLY, &err);
  if (!archive) {
    ATLASGS_CHECK(fs::exists(path), path.string(), ": file not found");
    throw Error(StrCat(path.string(), ": not a valid .npz (zip) archive (libzip error ", err, ")"));
  }
  std::map<std::string, NpyArray> arrays;
  std::error_code ec;
  const uint64_t file_size = fs::file_size(path, ec);
  try {
    const zip_int64_t n = zip_get_num_entries(archive, 0);
    for (zip_int64_t i = 0; i < n; ++i) {
      zip_stat_t st;
      zip_stat_init(&st);
      ATLASGS_CHECK(zip_stat_index(archive, i, 0, &st) == 0, path.string(), ": corrupt zip entry ", i);
      std::string name = (st.valid & ZIP_STAT_NAME) && st.name ? st.name : "";
      // A stored entry is as large as its compressed bytes, a deflated one at most ~1032 times (the
      // format's limit): a header that claims more is damaged, and must not size an allocation.
      ATLASGS_CHECK((st.valid & ZIP_STAT_SIZE) && (st.valid & ZIP_STAT_COMP_SIZE) &&
                        st.comp_size <= file_size && st.size <= 1032 * st.comp_size + 1024,
                    path.string(), ": corrupt zip entry '", name, "' (", st.size, " bytes from ", st.comp_size,
                    " compressed)");
      std::vector<uint8_t> buf(st.size);
      zip_file_t* f = zip_fopen_index(archive, i, 0);
      ATLASGS_CHECK(f != nullptr, path.string(), ": cannot read entry '", name, "'");
      const zip_int64_t got = zip_fread(f, buf.data(), buf.size());
      zip_fclose(f);
      ATLASGS_CHECK(got == static_cast<zip_int64_t>(st.size), path.string(), ": truncated entry '", name, "'");
      if (name.size() > 4 && name.compare(name.size() - 4, 4, ".npy") == 0) name.resize(name.size() - 4);
      arrays[name] = ParseNpy(buf, path.string() + ":" + name);
    }
  } catch (...) {
    zip_discard(archive);
    throw;
  }
  zip_discard(archive);
  return arrays;
}

void WriteNpz(const fs::path& path, const std::map<std::string, NpyArray>& arrays, bool compress) {
  const fs::path tmp = path.string() + ".tmp";
  fs::remove(tmp);
  int err = 0;
  zip_t* archive = zip_open(tmp.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
  ATLASGS_CHECK(archive != nullptr, tmp.string(), ": cannot create zip (libzip error ", err, ")");
  std::vector<std::vector<uint8_t>> buffers;  // must outlive zip_close
  buffers.reserve(arrays.size());
  for (const auto& [name, array] : arrays) {
    buffers.push_back(SerializeNpy(array));
    zip_source_t* src = zip_source_buffer(archive, buffers.back().data(), buffers.back().size(), 0);
    const zip_int64_t idx = zip_file_add(archive, (name + ".npy").c_str(), src, ZIP_FL_OVERWRITE);
    if (idx < 0) {
      zip_source_free(src);
      zip_discard(archive);
      throw Error(StrCat(path.string(), ": cannot add '", name, "' to npz"));
    }
    zip_set_file_compression(archive, idx, compress ? ZIP_CM_DEFLATE : ZIP_CM_STORE, 0);
    // Fixed entry time (1980-01-01, the zip epoch) so identical arrays give identical files.
    zip_file_set_mtime(archive, idx, 315532800, 0);
  }
  if (zip_close(archive) != 0) {
    const std::string why = zip_strerror(archive);
    zip_discard(archive);
    std::error_code ec;
    fs::remove(tmp, ec);
    throw Error(StrCat(tmp.string(), ": write error (", why, "; disk full or over the file-size limit?)"));
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  ATLASGS_CHECK(!ec, path.string(), ": cannot replace it (", ec.message(), ")");
}

}  // namespace atlasgs
