#include "atlasgs/scene/ply_reader.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <sstream>

#include "atlasgs/util/error.h"

namespace atlasgs {
namespace {

enum class Format { kAscii, kLittle, kBig };
enum class Type { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

struct Property {
  std::string name;
  Type type = Type::kFloat32;
  bool list = false;
  Type count_type = Type::kUint8;  // lists only
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Property> properties;
};

bool ParseType(const std::string& t, Type* out) {
  static const std::pair<const char*, Type> kTypes[] = {
      {"char", Type::kInt8},    {"int8", Type::kInt8},     {"uchar", Type::kUint8},  {"uint8", Type::kUint8},
      {"short", Type::kInt16},  {"int16", Type::kInt16},   {"ushort", Type::kUint16}, {"uint16", Type::kUint16},
      {"int", Type::kInt32},    {"int32", Type::kInt32},   {"uint", Type::kUint32},  {"uint32", Type::kUint32},
      {"float", Type::kFloat32}, {"float32", Type::kFloat32}, {"double", Type::kFloat64}, {"float64", Type::kFloat64}};
  for (const auto& [name, type] : kTypes)
    if (t == name) return *out = type, true;
  return false;
}

size_t SizeOf(Type t) {
  switch (t) {
    case Type::kInt8: case Type::kUint8: return 1;
    case Type::kInt16: case Type::kUint16: return 2;
    case Type::kInt32: case Type::kUint32: case Type::kFloat32: return 4;
    case Type::kFloat64: return 8;
  }
  return 0;
}

bool IsFloat(Type t) { return t == Type::kFloat32 || t == Type::kFloat64; }

// The largest value of an unsigned integer type (colour scaling); 1 for floats.
double ColorScale(Type t) {
  switch (t) {
    case Type::kUint8: case Type::kInt8: return 255.0;
    case Type::kUint16: case Type::kInt16: return 65535.0;
    case Type::kUint32: case Type::kInt32: return 4294967295.0;
    default: return 1.0;
  }
}

// Reads values of the body in order, binary or ascii, never past its end.
class BodyReader {
 public:
  BodyReader(const std::vector<uint8_t>& bytes, size_t offset, Format format, const std::string& source)
      : b_(bytes), at_(offset), format_(format), source_(source) {}

  size_t Remaining() const { return b_.size() - at_; }

  double Read(Type t) {
    if (format_ == Format::kAscii) return ReadToken(t);
    const size_t n = SizeOf(t);
    ATLASGS_CHECK(Remaining() >= n, source_, ": truncated PLY body (", Element(), " ", record_, ")");
    uint8_t raw[8];
    std::memcpy(raw, b_.data() + at_, n);
    at_ += n;
    if (format_ == Format::kBig) std::reverse(raw, raw + n);
    switch (t) {
      case Type::kInt8: { int8_t v; std::memcpy(&v, raw, 1); return v; }
      case Type::kUint8: return raw[0];
      case Type::kInt16: { int16_t v; std::memcpy(&v, raw, 2); return v; }
      case Type::kUint16: { uint16_t v; std::memcpy(&v, raw, 2); return v; }
      case Type::kInt32: { int32_t v; std::memcpy(&v, raw, 4); return v; }
      case Type::kUint32: { uint32_t v; std::memcpy(&v, raw, 4); return v; }
      case Type::kFloat32: { float v; std::memcpy(&v, raw, 4); return v; }
      case Type::kFloat64: { double v; std::memcpy(&v, raw, 8); return v; }
    }
    return 0;
  }

  void Where(const std::string* element, uint64_t record) { element_ = element, record_ = record; }

 private:
  std::string Element() const { return element_ ? *element_ : std::string(); }

  double ReadToken(Type t) {
    while (at_ < b_.size() && std::isspace(b_[at_])) ++at_;
    size_t end = at_;
    while (end < b_.size() && !std::isspace(b_[end])) ++end;
    ATLASGS_CHECK(end > at_, source_, ": truncated PLY body (", Element(), " ", record_, ")");
    ATLASGS_CHECK(end - at_ < 64, source_, ": malformed PLY value in ", Element(), " ", record_);
    char text[64];
    std::memcpy(text, b_.data() + at_, end - at_);
    text[end - at_] = '\0';
    at_ = end;
    char* stop = nullptr;
    const double v = std::strtod(text, &stop);
    ATLASGS_CHECK(stop && *stop == '\0', source_, ": malformed PLY value '", text, "' in ", Element(), " ", record_);
    ATLASGS_CHECK(IsFloat(t) || (std::isfinite(v) && v == std::floor(v)), source_, ": PLY value '", text,
                  "' of ", Element(), " ", record_, " is not an integer");
    return v;
  }

  const std::vector<uint8_t>& b_;
  size_t at_;
  Format format_;
  const std::string& source_;
  const std::string* element_ = nullptr;  // for errors: the element and record being read
  uint64_t record_ = 0;
};

}  // namespace

PlyContents ParsePly(const std::vector<uint8_t>& bytes, const std::string& source) {
  // Header: lines up to "end_header".
  const std::string kEnd = "end_header";
  const std::string head(reinterpret_cast<const char*>(bytes.data()), std::min<size_t>(bytes.size(), 1 << 16));
  ATLASGS_CHECK(head.rfind("ply", 0) == 0, source, ": not a PLY file (no 'ply' magic)");
  size_t end = head.find(kEnd);
  ATLASGS_CHECK(end != std::string::npos, source, ": PLY header without end_header (in its first 64 KiB)");
  size_t body = end + kEnd.size();
  if (body < bytes.size() && bytes[body] == '\r') ++body;
  ATLASGS_CHECK(body < bytes.size() && bytes[body] == '\n', source, ": PLY end_header not followed by a newline");
  ++body;
  std::istringstream lines(head.substr(0, end));
  std::string line;
  std::getline(lines, line);  // "ply"
  Format format = Format::kAscii;
  bool have_format = false;
  std::vector<Element> elements;
  while (std::getline(lines, line)) {
    std::istringstream words(line);
    std::string word;
    if (!(words >> word) || word == "comment" || word == "obj_info") continue;
    if (word == "format") {
      std::string f;
      words >> f;
      if (f == "ascii") format = Format::kAscii;
      else if (f == "binary_little_endian") format = Format::kLittle;
      else if (f == "binary_big_endian") format = Format::kBig;
      else throw Error(StrCat(source, ": unknown PLY format '", f, "'"));
      have_format = true;
    } else if (word == "element") {
      Element e;
      long long count = -1;
      ATLASGS_CHECK(static_cast<bool>(words >> e.name >> count) && count >= 0, source, ": malformed PLY line '", line, "'");
      e.count = static_cast<uint64_t>(count);
      elements.push_back(e);
    } else if (word == "property") {
      ATLASGS_CHECK(!elements.empty(), source, ": PLY property before any element: '", line, "'");
      Property p;
      std::string t;
      ATLASGS_CHECK(static_cast<bool>(words >> t), source, ": malformed PLY line '", line, "'");
      if (t == "list") {
        std::string ct, it;
        ATLASGS_CHECK(static_cast<bool>(words >> ct >> it >> p.name) && ParseType(ct, &p.count_type) &&
                          ParseType(it, &p.type) && !IsFloat(p.count_type),
                      source, ": malformed PLY list property '", line, "'");
        p.list = true;
      } else {
        ATLASGS_CHECK(ParseType(t, &p.type) && static_cast<bool>(words >> p.name), source,
                      ": malformed PLY property '", line, "'");
      }
      elements.back().properties.push_back(p);
    } else {
      throw Error(StrCat(source, ": unknown PLY header line '", line, "'"));
    }
  }
  ATLASGS_CHECK(have_format, source, ": PLY header has no format line");

  PlyContents out;
  BodyReader r(bytes, body, format, source);
  bool seen_vertex = false, seen_face = false;
  for (const Element& e : elements) {
    // Every record takes at least one byte per property (binary: its size; ascii: a character): a
    // count beyond that is a damaged header, and must not size an allocation.
    size_t min_record = 0;
    for (const Property& p : e.properties) min_record += p.list ? SizeOf(p.count_type) : (format == Format::kAscii ? 1 : SizeOf(p.type));
    ATLASGS_CHECK(min_record == 0 || e.count <= r.Remaining() / min_record, source, ": PLY element '", e.name,
                  "' declares ", e.count, " records, more than the ", r.Remaining(), " bytes left hold");
    const bool vertex = e.name == "vertex", face = e.name == "face";
    // Records without properties hold no bytes: nothing to read however many there are (a fuzz-found
    // timeout looped over 10^18 of them).
    if (e.properties.empty()) {
      ATLASGS_CHECK(!vertex, source, ": PLY vertex element without x, y, z properties");
      continue;
    }
    ATLASGS_CHECK(!vertex || !seen_vertex, source, ": PLY header has more than one vertex element");
    ATLASGS_CHECK(!face || !seen_face, source, ": PLY header has more than one face element");
    seen_vertex |= vertex;
    seen_face |= face;
    int x = -1, y = -1, z = -1, red = -1, green = -1, blue = -1, label = -1, indices = -1;
    for (size_t i = 0; i < e.properties.size(); ++i) {
      const std::string& n = e.properties[i].name;
      const int k = static_cast<int>(i);
      if (vertex && !e.properties[i].list) {
        if (n == "x") x = k;
        if (n == "y") y = k;
        if (n == "z") z = k;
        if (n == "red" || n == "r") red = k;
        if (n == "green" || n == "g") green = k;
        if (n == "blue" || n == "b") blue = k;
        if (n == "label") label = k;
      }
      if (face && e.properties[i].list && (n == "vertex_indices" || n == "vertex_index")) indices = k;
    }
    if (vertex) {
      ATLASGS_CHECK(x >= 0 && y >= 0 && z >= 0, source, ": PLY vertex element without x, y, z properties");
      out.vertices.reserve(e.count);
      if (red >= 0 && green >= 0 && blue >= 0) out.colors.reserve(e.count);
      if (label >= 0) out.vertex_labels.reserve(e.count);
    }
    std::vector<double> values(e.properties.size());
    std::vector<int64_t> face_indices;
    for (uint64_t rec = 0; rec < e.count; ++rec) {
      r.Where(&e.name, rec);
      face_indices.clear();
      for (size_t i = 0; i < e.properties.size(); ++i) {
        const Property& p = e.properties[i];
        if (!p.list) {
          values[i] = r.Read(p.type);
          continue;
        }
        const double count = r.Read(p.count_type);
        ATLASGS_CHECK(count >= 0 && count <= static_cast<double>(r.Remaining()), source, ": PLY ", e.name, " ",
                      rec, " has a list of ", count, " items, more than the file holds");
        for (int64_t j = 0; j < static_cast<int64_t>(count); ++j) {
          const double v = r.Read(p.type);
          if (static_cast<int>(i) != indices) continue;
          // Range-checked as a double: casting an out-of-range value would be undefined.
          ATLASGS_CHECK(v >= 0 && v < static_cast<double>(out.vertices.size()), source, ": PLY face ", rec,
                        " refers to vertex ", v, " of ", out.vertices.size());
          face_indices.push_back(static_cast<int64_t>(v));
        }
      }
      if (vertex) {
        const Eigen::Vector3d v(values[x], values[y], values[z]);
        ATLASGS_CHECK(v.allFinite(), source, ": PLY vertex ", rec, " has a non-finite coordinate");
        out.vertices.push_back(v);
        if (red >= 0 && green >= 0 && blue >= 0)
          out.colors.emplace_back(values[red] / ColorScale(e.properties[red].type),
                                  values[green] / ColorScale(e.properties[green].type),
                                  values[blue] / ColorScale(e.properties[blue].type));
        if (label >= 0) {
          ATLASGS_CHECK(std::isfinite(values[label]) && std::abs(values[label]) < 9.0e15, source, ": PLY vertex ",
                        rec, " has the label ", values[label]);
          out.vertex_labels.push_back(static_cast<int64_t>(values[label]));
        }
      }
      if (face && face_indices.size() >= 3) {
        for (size_t j = 1; j + 1 < face_indices.size(); ++j)
          out.triangles.emplace_back(static_cast<int>(face_indices[0]), static_cast<int>(face_indices[j]),
                                     static_cast<int>(face_indices[j + 1]));
      }
    }
  }
  return out;
}

}  // namespace atlasgs
