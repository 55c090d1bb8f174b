// OBJ, PLY and OFF: single polygon meshes, parsed and written by meshsteer itself (see mesh_io.h
// for why not OpenMesh). Every count read from a header is checked against the bytes that
// follow before anything is allocated.
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "core/error.h"
#include "transfer/mesh_io.h"
#include "transfer/mesh_io_internal.h"

namespace meshsteer {
namespace {

constexpr long long kMaxCount = std::numeric_limits<int>::max();

inline bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }
inline bool IsSpaceOrNewline(char c) { return IsSpace(c) || c == '\n'; }

// Parses a whole token as a double (a leading '+' is allowed). False if it is not a number.
bool ParseDouble(std::string_view token, double* value) {
  const char* begin = token.data();
  const char* end = begin + token.size();
  if (begin < end && *begin == '+') ++begin;
  if (begin == end) return false;
  const auto result = std::from_chars(begin, end, *value, std::chars_format::general);
  if (result.ec == std::errc::result_out_of_range) {
    // Over- or underflow: treat overflow as infinite (rejected later as non-finite), underflow
    // as 0. from_chars leaves *value untouched here, so decide from the exponent sign.
    const std::string_view rest(begin, end - begin);
    const auto e = rest.find_first_of("eE");
    const bool negative_exponent =
        e != std::string_view::npos && e + 1 < rest.size() && rest[e + 1] == '-';
    *value = negative_exponent ? 0.0 : std::numeric_limits<double>::infinity();
    return result.ptr == end;
  }
  return result.ec == std::errc() && result.ptr == end;
}

// Parses a whole token as an integer (a leading '+' is allowed).
bool ParseInt(std::string_view token, long long* value) {
  const char* begin = token.data();
  const char* end = begin + token.size();
  if (begin < end && *begin == '+') ++begin;
  if (begin == end) return false;
  const auto result = std::from_chars(begin, end, *value);
  return result.ec == std::errc() && result.ptr == end;
}

// Splits [begin, end) at whitespace; returns the next token and advances *pos.
std::string_view NextToken(const char** pos, const char* end) {
  const char* p = *pos;
  while (p < end && IsSpace(*p)) ++p;
  const char* start = p;
  while (p < end && !IsSpace(*p)) ++p;
  *pos = p;
  return std::string_view(start, p - start);
}

std::string Quoted(std::string_view token) { return "'" + internal::Excerpt(token) + "'"; }

void FinishMesh(const std::vector<double>& xyz, MeshTopology topology, const std::string& name,
                PolygonMesh* mesh) {
  const Eigen::Index n = static_cast<Eigen::Index>(xyz.size() / 3);
  if (n == 0) ThrowInputError(name, "", "no vertices");
  mesh->positions = Eigen::Map<const Eigen::Matrix3Xd>(xyz.data(), 3, n);
  mesh->topology = std::move(topology);
  ValidateTopology(mesh->topology, static_cast<int>(n), name, "");
  const int bad = FirstNonFiniteColumn(mesh->positions);
  if (bad >= 0) {
    ThrowInputError(name, "vertex " + std::to_string(bad + 1),
                    "non-finite coordinate (NaN or infinity)");
  }
}

// ------------------------------------------------------------------------------------------
// OBJ

}  // namespace

PolygonMesh ParseObj(const std::uint8_t* data, std::size_t size, const std::string& name) {
  const char* p = internal::AsChars(data);
  const char* const end = p + size;
  std::vector<double> xyz;
  MeshTopology topology;
  std::vector<int> face;
  long long line = 0;
  long long num_vertices = 0;
  while (p < end) {
    ++line;
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', end - p));
    if (eol == nullptr) eol = end;
    const char* q = p;
    const std::string_view keyword = NextToken(&q, eol);
    if (keyword == "v") {
      double c[3];
      for (double& value : c) {
        const std::string_view token = NextToken(&q, eol);
        if (token.empty()) {
          ThrowInputError(name, AtLine(line), "vertex with fewer than 3 coordinates");
        }
        if (!ParseDouble(token, &value)) {
          ThrowInputError(name, AtLine(line), "expected a coordinate, found " + Quoted(token));
        }
        if (!std::isfinite(value)) {
          ThrowInputError(name, AtLine(line), "non-finite coordinate " + Quoted(token));
        }
      }
      // Anything after x y z (w, or r g b vertex colours) is ignored.
      if (num_vertices >= kMaxCount) ThrowInputError(name, AtLine(line), "too many vertices");
      xyz.insert(xyz.end(), c, c + 3);
      ++num_vertices;
    } else if (keyword == "f") {
      face.clear();
      for (std::string_view token = NextToken(&q, eol); !token.empty();
           token = NextToken(&q, eol)) {
        // "i", "i/t", "i//n", "i/t/n": only the position index i is used.
        const std::string_view index_text = token.substr(0, token.find('/'));
        long long index = 0;
        if (!ParseInt(index_text, &index)) {
          ThrowInputError(name, AtLine(line), "expected a vertex index, found " + Quoted(token));
        }
        if (index > 0 && index <= num_vertices) {
          face.push_back(static_cast<int>(index - 1));
        } else if (index < 0 && -index <= num_vertices) {
          face.push_back(static_cast<int>(num_vertices + index));
        } else {
          ThrowInputError(name, AtLine(line),
                          "vertex index " + std::to_string(index) + " refers to no vertex (" +
                              std::to_string(num_vertices) + " defined so far; OBJ is 1-based)");
        }
        if (topology.face_vertices.size() + face.size() >= static_cast<std::size_t>(kMaxCount)) {
          ThrowInputError(name, AtLine(line), "too many face vertices");
        }
      }
      if (face.size() < 3) {
        ThrowInputError(
            name, AtLine(line),
            "face with " + std::to_string(face.size()) + " vertices, expected at least 3");
      }
      topology.AddFace(face.data(), static_cast<int>(face.size()));
    }
    // Everything else (comments, vt, vn, g, o, s, usemtl, mtllib, l, p, ...) is ignored.
    p = eol + 1;
  }
  PolygonMesh mesh;
  FinishMesh(xyz, std::move(topology), name, &mesh);
  return mesh;
}

// ------------------------------------------------------------------------------------------
// OFF

namespace {

// Line reader for OFF: skips blank lines and '#' comments, keeps line numbers.
class OffLines {
 public:
  OffLines(const char* begin, const char* end) : p_(begin), end_(end) {}
  // Next non-empty line with its comment removed; false at the end of the data.
  bool Next(const char** begin, const char** end) {
    while (p_ < end_) {
      ++line_;
      const char* eol = static_cast<const char*>(std::memchr(p_, '\n', end_ - p_));
      if (eol == nullptr) eol = end_;
      const char* b = p_;
      const char* hash = static_cast<const char*>(std::memchr(b, '#', eol - b));
      const char* e = hash ? hash : eol;
      p_ = eol + (eol < end_ ? 1 : 0);
      const char* t = b;
      while (t < e && IsSpace(*t)) ++t;
      if (t < e) {
        *begin = b;
        *end = e;
        return true;
      }
    }
    return false;
  }
  long long line() const { return line_; }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }

 private:
  const char* p_;
  const char* end_;
  long long line_ = 0;
};

}  // namespace

PolygonMesh ParseOff(const std::uint8_t* data, std::size_t size, const std::string& name) {
  OffLines lines(internal::AsChars(data), internal::AsChars(data) + size);
  const char* b = nullptr;
  const char* e = nullptr;
  if (!lines.Next(&b, &e)) ThrowInputError(name, "", "empty file, expected an OFF header");
  std::string_view header = NextToken(&b, e);
  // [ST][C][N][4][n]OFF; 4-D and n-D variants are not meshes in 3-D.
  std::string_view prefix = header;
  if (prefix.size() < 3 || prefix.substr(prefix.size() - 3) != "OFF") {
    ThrowInputError(name, AtLine(lines.line()), "expected an OFF header, found " + Quoted(header));
  }
  prefix.remove_suffix(3);
  if (prefix.substr(0, 2) == "ST") prefix.remove_prefix(2);
  if (!prefix.empty() && prefix.front() == 'C') prefix.remove_prefix(1);
  if (!prefix.empty() && prefix.front() == 'N') prefix.remove_prefix(1);
  if (!prefix.empty()) {
    ThrowInputError(name, AtLine(lines.line()),
                    "unsupported OFF variant " + Quoted(header) + " (only [ST][C][N]OFF, 3-D)");
  }
  std::string_view token = NextToken(&b, e);
  if (token == "BINARY") ThrowInputError(name, AtLine(lines.line()), "binary OFF is not supported");
  if (token.empty()) {
    if (!lines.Next(&b, &e)) ThrowInputError(name, "", "missing vertex and face counts");
    token = NextToken(&b, e);
  }
  long long counts[3] = {0, 0, 0};
  for (int i = 0; i < 3; ++i) {
    if (i > 0) token = NextToken(&b, e);
    if (token.empty() && i == 2) break;  // the edge count is often omitted
    if (!ParseInt(token, &counts[i]) || counts[i] < 0 || counts[i] > kMaxCount) {
      ThrowInputError(name, AtLine(lines.line()),
                      "expected vertex, face and edge counts, found " + Quoted(token));
    }
  }
  const long long nv = counts[0];
  const long long nf = counts[1];
  // Smallest possible vertex line "0 0 0\n" and face line "3 0 0 0\n" (the last without '\n').
  if (nv * 6 + nf * 8 > static_cast<long long>(lines.remaining()) + 1) {
    ThrowInputError(name, AtLine(lines.line()),
                    "header says " + std::to_string(nv) + " vertices and " + std::to_string(nf) +
                        " faces, but only " + std::to_string(lines.remaining()) + " bytes follow");
  }
  std::vector<double> xyz;
  xyz.reserve(static_cast<std::size_t>(3 * nv));
  for (long long v = 0; v < nv; ++v) {
    if (!lines.Next(&b, &e)) {
      ThrowInputError(
          name, AtLine(lines.line()),
          "file ends after " + std::to_string(v) + " of " + std::to_string(nv) + " vertices");
    }
    for (int c = 0; c < 3; ++c) {
      const std::string_view t = NextToken(&b, e);
      double value = 0.0;
      if (t.empty())
        ThrowInputError(name, AtLine(lines.line()), "vertex with fewer than 3 coordinates");
      if (!ParseDouble(t, &value)) {
        ThrowInputError(name, AtLine(lines.line()), "expected a coordinate, found " + Quoted(t));
      }
      if (!std::isfinite(value)) {
        ThrowInputError(name, AtLine(lines.line()), "non-finite coordinate " + Quoted(t));
      }
      xyz.push_back(value);
    }
  }
  MeshTopology topology;
  topology.face_offsets.reserve(static_cast<std::size_t>(nf + 1));
  std::vector<int> face;
  for (long long f = 0; f < nf; ++f) {
    if (!lines.Next(&b, &e)) {
      ThrowInputError(
          name, AtLine(lines.line()),
          "file ends after " + std::to_string(f) + " of " + std::to_string(nf) + " faces");
    }
    long long n = 0;
    const std::string_view t = NextToken(&b, e);
    if (!ParseInt(t, &n) || n < 3 || n > (e - b) / 2 + 1) {
      ThrowInputError(name, AtLine(lines.line()),
                      "expected a face size >= 3 and its indices, found " + Quoted(t));
    }
    face.clear();
    for (long long k = 0; k < n; ++k) {
      const std::string_view it = NextToken(&b, e);
      long long index = 0;
      if (!ParseInt(it, &index) || index < 0 || index >= nv) {
        ThrowInputError(
            name, AtLine(lines.line()),
            "expected a vertex index in [0, " + std::to_string(nv) + "), found " + Quoted(it));
      }
      face.push_back(static_cast<int>(index));
    }
    if (topology.face_vertices.size() + face.size() >= static_cast<std::size_t>(kMaxCount)) {
      ThrowInputError(name, AtLine(lines.line()), "too many face vertices");
    }
    // Anything after the indices (a face colour) is ignored.
    topology.AddFace(face.data(), static_cast<int>(face.size()));
  }
  PolygonMesh mesh;
  FinishMesh(xyz, std::move(topology), name, &mesh);
  return mesh;
}

// ------------------------------------------------------------------------------------------
// PLY

namespace {

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool PlyTypeFromName(std::string_view name, PlyType* type) {
  static const std::pair<const char*, PlyType> kNames[] = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  for (const auto& [n, t] : kNames) {
    if (name == n) {
      *type = t;
      return true;
    }
  }
  return false;
}

int PlyTypeSize(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 1;
}

bool PlyTypeIsFloat(PlyType type) { return type == PlyType::kFloat32 || type == PlyType::kFloat64; }

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;  // the entries' type for a list
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  long long count = 0;
  std::vector<PlyProperty> properties;
};

enum class PlyEncoding { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

// Reads PLY values from the body: binary (with bounds checks) or ASCII tokens.
class PlyReader {
 public:
  PlyReader(const char* begin, const char* body, const char* end, PlyEncoding encoding,
            long long header_lines, const std::string& name)
      : begin_(begin),
        p_(body),
        end_(end),
        encoding_(encoding),
        line_(header_lines + 1),
        name_(name) {}

  // Where the reader is, for error messages.
  std::string Where() const {
    return encoding_ == PlyEncoding::kAscii ? AtLine(line_) : AtByte(p_ - begin_);
  }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }

  double ReadNumber(PlyType type) {
    if (encoding_ == PlyEncoding::kAscii) return ReadAsciiNumber(type);
    const int size = PlyTypeSize(type);
    if (end_ - p_ < size) {
      ThrowInputError(name_, Where(), "file ends inside the data (truncated?)");
    }
    unsigned char b[8];
    std::memcpy(b, p_, size);
    p_ += size;
    const bool swap = (encoding_ == PlyEncoding::kBinaryBigEndian);
    if (swap) std::reverse(b, b + size);  // to little endian
    // Assemble little-endian bytes portably.
    std::uint64_t u = 0;
    for (int i = size - 1; i >= 0; --i) u = (u << 8) | b[i];
    switch (type) {
      case PlyType::kInt8:
        return static_cast<std::int8_t>(u);
      case PlyType::kUint8:
        return static_cast<std::uint8_t>(u);
      case PlyType::kInt16:
        return static_cast<std::int16_t>(u);
      case PlyType::kUint16:
        return static_cast<std::uint16_t>(u);
      case PlyType::kInt32:
        return static_cast<std::int32_t>(u);
      case PlyType::kUint32:
        return static_cast<std::uint32_t>(u);
      case PlyType::kFloat32: {
        const std::uint32_t u32 = static_cast<std::uint32_t>(u);
        float f;
        std::memcpy(&f, &u32, 4);
        return f;
      }
      case PlyType::kFloat64: {
        double d;
        std::memcpy(&d, &u, 8);
        return d;
      }
    }
    return 0.0;
  }

  // An integer value (list count or index); InputError if not integral or out of range.
  long long ReadInteger(PlyType type, const char* what) {
    const std::string where = Where();
    const double value = ReadNumber(type);
    if (!(value >= -2147483648.0 && value <= 4294967295.0) || value != std::floor(value)) {
      ThrowInputError(name_, where, std::string("expected an integer ") + what);
    }
    return static_cast<long long>(value);
  }

 private:
  double ReadAsciiNumber(PlyType type) {
    while (p_ < end_ && IsSpaceOrNewline(*p_)) {
      if (*p_ == '\n') ++line_;
      ++p_;
    }
    const char* start = p_;
    while (p_ < end_ && !IsSpaceOrNewline(*p_)) ++p_;
    const std::string_view token(start, p_ - start);
    if (token.empty()) ThrowInputError(name_, Where(), "file ends inside the data (truncated?)");
    if (PlyTypeIsFloat(type)) {
      double value = 0.0;
      if (!ParseDouble(token, &value)) {
        ThrowInputError(name_, Where(), "expected a number, found " + Quoted(token));
      }
      return value;
    }
    long long value = 0;
    if (!ParseInt(token, &value)) {
      ThrowInputError(name_, Where(), "expected an integer, found " + Quoted(token));
    }
    return static_cast<double>(value);
  }

  const char* begin_;
  const char* p_;
  const char* end_;
  PlyEncoding encoding_;
  long long line_;
  const std::string& name_;
};

}  // namespace

PolygonMesh ParsePly(const std::uint8_t* data, std::size_t size, const std::string& name) {
  const char* const begin = internal::AsChars(data);
  const char* const end = begin + size;
  const char* p = begin;
  long long line = 0;
  // Header lines.
  auto next_line = [&](std::string_view* text) {
    if (p >= end) return false;
    ++line;
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', end - p));
    if (eol == nullptr) {
      ThrowInputError(name, AtLine(line), "header ends without 'end_header'");
    }
    const char* e = eol;
    if (e > p && e[-1] == '\r') --e;
    *text = std::string_view(p, e - p);
    p = eol + 1;
    return true;
  };
  std::string_view text;
  if (!next_line(&text) || text != "ply") {
    ThrowInputError(name, AtLine(1), "not a PLY file (expected 'ply' on the first line)");
  }
  std::optional<PlyEncoding> encoding;
  std::vector<PlyElement> elements;
  bool header_done = false;
  while (next_line(&text)) {
    const char* q = text.data();
    const char* e = q + text.size();
    const std::string_view keyword = NextToken(&q, e);
    if (keyword == "end_header") {
      header_done = true;
      break;
    }
    if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "format") {
      const std::string_view f = NextToken(&q, e);
      if (f == "ascii") {
        encoding = PlyEncoding::kAscii;
      } else if (f == "binary_little_endian") {
        encoding = PlyEncoding::kBinaryLittleEndian;
      } else if (f == "binary_big_endian") {
        encoding = PlyEncoding::kBinaryBigEndian;
      } else {
        ThrowInputError(name, AtLine(line), "unknown PLY format " + Quoted(f));
      }
    } else if (keyword == "element") {
      PlyElement element;
      element.name = std::string(NextToken(&q, e));
      const std::string_view count = NextToken(&q, e);
      if (element.name.empty() || !ParseInt(count, &element.count) || element.count < 0 ||
          element.count > kMaxCount) {
        ThrowInputError(name, AtLine(line), "expected 'element NAME COUNT', found " + Quoted(text));
      }
      elements.push_back(std::move(element));
    } else if (keyword == "property") {
      if (elements.empty()) ThrowInputError(name, AtLine(line), "property before any element");
      PlyProperty property;
      std::string_view type = NextToken(&q, e);
      if (type == "list") {
        property.is_list = true;
        if (!PlyTypeFromName(NextToken(&q, e), &property.count_type) ||
            PlyTypeIsFloat(property.count_type)) {
          ThrowInputError(name, AtLine(line), "bad list count type in " + Quoted(text));
        }
        type = NextToken(&q, e);
      }
      if (!PlyTypeFromName(type, &property.type)) {
        ThrowInputError(name, AtLine(line), "unknown property type in " + Quoted(text));
      }
      property.name = std::string(NextToken(&q, e));
      if (property.name.empty()) ThrowInputError(name, AtLine(line), "property without a name");
      elements.back().properties.push_back(std::move(property));
    } else {
      ThrowInputError(name, AtLine(line), "unknown header line " + Quoted(text));
    }
  }
  if (!header_done) ThrowInputError(name, AtLine(line), "header ends without 'end_header'");
  if (!encoding) ThrowInputError(name, "header", "no 'format' line");

  // Which element and properties hold what we need.
  int vertex_element = -1;
  int face_element = -1;
  for (int i = 0; i < static_cast<int>(elements.size()); ++i) {
    if (elements[i].name == "vertex" && vertex_element < 0) vertex_element = i;
    if (elements[i].name == "face" && face_element < 0) face_element = i;
  }
  if (vertex_element < 0) ThrowInputError(name, "header", "no 'vertex' element");
  int xyz_property[3] = {-1, -1, -1};
  {
    const auto& props = elements[vertex_element].properties;
    for (int k = 0; k < static_cast<int>(props.size()); ++k) {
      for (int c = 0; c < 3; ++c) {
        if (props[k].name == std::string(1, static_cast<char>('x' + c)) && !props[k].is_list &&
            xyz_property[c] < 0) {
          xyz_property[c] = k;
        }
      }
    }
    if (xyz_property[0] < 0 || xyz_property[1] < 0 || xyz_property[2] < 0) {
      ThrowInputError(name, "header", "vertex element lacks scalar x, y and z properties");
    }
  }
  int index_property = -1;
  if (face_element >= 0) {
    const auto& props = elements[face_element].properties;
    for (int k = 0; k < static_cast<int>(props.size()); ++k) {
      if (props[k].is_list &&
          (props[k].name == "vertex_indices" || props[k].name == "vertex_index")) {
        index_property = k;
        break;
      }
    }
    if (index_property < 0) {
      ThrowInputError(name, "header", "face element lacks a 'vertex_indices' list");
    }
    if (PlyTypeIsFloat(props[index_property].type)) {
      ThrowInputError(name, "header", "face vertex indices are not of an integer type");
    }
  }

  // The smallest size every element can have must fit in what follows the header.
  {
    long double needed = 0;
    for (const PlyElement& element : elements) {
      long long per = 0;
      for (const PlyProperty& property : element.properties) {
        per += (*encoding == PlyEncoding::kAscii)
                   ? 2
                   : PlyTypeSize(property.is_list ? property.count_type : property.type);
      }
      needed += static_cast<long double>(per) * element.count;
    }
    // ASCII: the last value needs no separator.
    if (needed > static_cast<long double>(end - p) + 1) {
      ThrowInputError(name, AtByte(p - begin),
                      "header declares more data than the " + std::to_string(end - p) +
                          " bytes that follow (truncated?)");
    }
  }

  PlyReader reader(begin, p, end, *encoding, line, name);
  std::vector<double> xyz;
  MeshTopology topology;
  std::vector<int> face;
  for (int i = 0; i < static_cast<int>(elements.size()); ++i) {
    const PlyElement& element = elements[i];
    if (i == vertex_element) xyz.reserve(static_cast<std::size_t>(3 * element.count));
    if (i == face_element)
      topology.face_offsets.reserve(static_cast<std::size_t>(element.count) + 1);
    for (long long r = 0; r < element.count; ++r) {
      double c[3] = {0, 0, 0};
      for (int k = 0; k < static_cast<int>(element.properties.size()); ++k) {
        const PlyProperty& property = element.properties[k];
        if (!property.is_list) {
          const double value = reader.ReadNumber(property.type);
          if (i == vertex_element) {
            for (int a = 0; a < 3; ++a) {
              if (k == xyz_property[a]) c[a] = value;
            }
          }
          continue;
        }
        const std::string where = reader.Where();
        const long long n = reader.ReadInteger(property.count_type, "list size");
        const long long min_entry =
            (*encoding == PlyEncoding::kAscii) ? 2 : PlyTypeSize(property.type);
        if (n < 0 || n * min_entry > static_cast<long long>(reader.remaining()) + 1) {
          ThrowInputError(name, where,
                          "list of " + std::to_string(n) + " entries does not fit in the file");
        }
        const bool is_face = (i == face_element && k == index_property);
        if (is_face) {
          if (n < 3) {
            ThrowInputError(name, where,
                            element.name + " " + std::to_string(r + 1) + " has " +
                                std::to_string(n) + " vertices, expected at least 3");
          }
          face.clear();
        }
        for (long long j = 0; j < n; ++j) {
          if (is_face) {
            const std::string at = reader.Where();
            const long long index = reader.ReadInteger(property.type, "vertex index");
            if (index < 0 || index >= elements[vertex_element].count) {
              ThrowInputError(name, at,
                              "vertex index " + std::to_string(index) + " out of range [0, " +
                                  std::to_string(elements[vertex_element].count) + ")");
            }
            face.push_back(static_cast<int>(index));
          } else {
            reader.ReadNumber(property.type);
          }
        }
        if (is_face) {
          if (topology.face_vertices.size() + face.size() >= static_cast<std::size_t>(kMaxCount)) {
            ThrowInputError(name, where, "too many face vertices");
          }
          topology.AddFace(face.data(), static_cast<int>(face.size()));
        }
      }
      if (i == vertex_element) {
        if (!std::isfinite(c[0]) || !std::isfinite(c[1]) || !std::isfinite(c[2])) {
          ThrowInputError(name, reader.Where(),
                          "vertex " + std::to_string(r + 1) + " has a non-finite coordinate");
        }
        xyz.insert(xyz.end(), c, c + 3);
      }
    }
  }
  // Trailing bytes after the last element are ignored (some writers pad).
  PolygonMesh mesh;
  FinishMesh(xyz, std::move(topology), name, &mesh);
  return mesh;
}

// ------------------------------------------------------------------------------------------
// Writers

namespace {

void AppendInt(std::string* out, long long value) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out->append(buffer, result.ptr);
}

void AppendLittleEndian(std::string* out, std::uint64_t bits, int bytes) {
  for (int i = 0; i < bytes; ++i) out->push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
}

}  // namespace

std::string FormatObj(const MeshTopology& topology, const Eigen::Matrix3Xd& positions) {
  std::string out;
  out.reserve(static_cast<std::size_t>(positions.cols()) * 64 + topology.face_vertices.size() * 8);
  out += "# written by meshsteer\n";
  for (Eigen::Index v = 0; v < positions.cols(); ++v) {
    out += "v";
    for (int c = 0; c < 3; ++c) {
      out += ' ';
      internal::AppendShortestDouble(&out, positions(c, v));
    }
    out += '\n';
  }
  for (int f = 0; f < topology.num_faces(); ++f) {
    out += "f";
    for (int k = 0; k < topology.FaceSize(f); ++k) {
      out += ' ';
      AppendInt(&out, topology.FaceVertex(f, k) + 1LL);
    }
    out += '\n';
  }
  return out;
}

std::string FormatOff(const MeshTopology& topology, const Eigen::Matrix3Xd& positions) {
  std::string out = "OFF\n";
  AppendInt(&out, positions.cols());
  out += ' ';
  AppendInt(&out, topology.num_faces());
  out += " 0\n";
  for (Eigen::Index v = 0; v < positions.cols(); ++v) {
    for (int c = 0; c < 3; ++c) {
      if (c > 0) out += ' ';
      internal::AppendShortestDouble(&out, positions(c, v));
    }
    out += '\n';
  }
  for (int f = 0; f < topology.num_faces(); ++f) {
    AppendInt(&out, topology.FaceSize(f));
    for (int k = 0; k < topology.FaceSize(f); ++k) {
      out += ' ';
      AppendInt(&out, topology.FaceVertex(f, k));
    }
    out += '\n';
  }
  return out;
}

std::string FormatPly(const MeshTopology& topology, const Eigen::Matrix3Xd& positions,
                      bool binary) {
  int max_face = 0;
  for (int f = 0; f < topology.num_faces(); ++f) {
    max_face = std::max(max_face, topology.FaceSize(f));
  }
  const bool uchar_counts = max_face <= 255;
  std::string out = "ply\n";
  out += binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
  out += "comment written by meshsteer\n";
  out += "element vertex " + std::to_string(positions.cols()) + "\n";
  for (const char* axis : {"x", "y", "z"}) out += std::string("property double ") + axis + "\n";
  if (!topology.empty()) {
    out += "element face " + std::to_string(topology.num_faces()) + "\n";
    out += uchar_counts ? "property list uchar int vertex_indices\n"
                        : "property list int int vertex_indices\n";
  }
  out += "end_header\n";
  for (Eigen::Index v = 0; v < positions.cols(); ++v) {
    for (int c = 0; c < 3; ++c) {
      if (binary) {
        std::uint64_t bits;
        const double value = positions(c, v);
        std::memcpy(&bits, &value, 8);
        AppendLittleEndian(&out, bits, 8);
      } else {
        if (c > 0) out += ' ';
        internal::AppendShortestDouble(&out, positions(c, v));
      }
    }
    if (!binary) out += '\n';
  }
  for (int f = 0; f < topology.num_faces(); ++f) {
    const int n = topology.FaceSize(f);
    if (binary) {
      AppendLittleEndian(&out, static_cast<std::uint32_t>(n), uchar_counts ? 1 : 4);
      for (int k = 0; k < n; ++k) {
        AppendLittleEndian(&out, static_cast<std::uint32_t>(topology.FaceVertex(f, k)), 4);
      }
    } else {
      AppendInt(&out, n);
      for (int k = 0; k < n; ++k) {
        out += ' ';
        AppendInt(&out, topology.FaceVertex(f, k));
      }
      out += '\n';
    }
  }
  return out;
}

}  // namespace meshsteer
