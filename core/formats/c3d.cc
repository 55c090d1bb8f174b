// C3D reader and writer, written from the public specification (https://www.c3d.org/).
//
// A C3D file is a sequence of 512-byte blocks, numbered from 1:
//   block 1      header: 16-bit words (1-based word numbers as in the specification):
//                  word 1   byte 1 = first parameter block, byte 2 = 0x50 (the C3D key)
//                  word 2   number of 3D points per frame
//                  word 3   analog values per frame (channels x samples per frame)
//                  word 4/5 first / last frame number (1-based)
//                  word 7-8 POINT:SCALE (float)
//                  word 9   first block of the data section
//                  word 10  analog samples per frame and channel
//                  word 11-12 frame rate (float)
//   block P      parameter section: bytes 3 = number of blocks, 4 = processor type
//                (84 Intel, 85 DEC, 86 SGI/MIPS), then group and parameter records, each with a
//                signed 16-bit pointer to the next record (0 = last).
//   block D...   data: each frame holds, for each point, x, y, z and a residual word (int16
//                times POINT:SCALE when the scale is > 0, else already scaled 32-bit floats),
//                then the frame's analog samples.
// Integers and floats are in the processor's format: Intel little-endian IEEE, SGI/MIPS
// big-endian IEEE, DEC little-endian 16-bit words with VAX F-floating floats.
#include "core/formats/c3d.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <system_error>
#include <utility>

#include "core/atomic_file.h"
#include "core/error.h"

namespace meshsteer {
namespace {

constexpr std::uint64_t kBlockBytes = 512;
constexpr std::uint8_t kC3dKey = 0x50;
constexpr int kIntelCode = 84;
constexpr int kDecCode = 85;
constexpr int kMipsCode = 86;

// Header byte offsets (0-based) of the words used.
constexpr std::uint64_t kHeaderPoints = 2;
constexpr std::uint64_t kHeaderAnalogValues = 4;
constexpr std::uint64_t kHeaderFirstFrame = 6;
constexpr std::uint64_t kHeaderLastFrame = 8;
constexpr std::uint64_t kHeaderScale = 12;
constexpr std::uint64_t kHeaderDataStart = 16;
constexpr std::uint64_t kHeaderAnalogSamples = 18;
constexpr std::uint64_t kHeaderRate = 20;

std::string Hex(unsigned value) {
  std::ostringstream s;
  s << "0x" << std::hex << value;
  return s.str();
}

std::string FormatNumber(double value) {
  std::ostringstream s;
  s << value;
  return s.str();
}

// ---------------------------------------------------------------------------------------------
// Value decoding. `p` points at 2 (16-bit) or 4 (float) readable bytes.

std::uint16_t DecodeU16(const std::uint8_t* p, C3dProcessor processor) {
  if (processor == C3dProcessor::kMips) return static_cast<std::uint16_t>(p[0] << 8 | p[1]);
  return static_cast<std::uint16_t>(p[1] << 8 | p[0]);
}

int DecodeI16(const std::uint8_t* p, C3dProcessor processor) {
  const int u = DecodeU16(p, processor);
  return u >= 0x8000 ? u - 0x10000 : u;
}

double DecodeF32(const std::uint8_t* p, C3dProcessor processor) {
  switch (processor) {
    case C3dProcessor::kIntel:
    case C3dProcessor::kMips: {
      const bool big = processor == C3dProcessor::kMips;
      std::uint32_t bits = 0;
      for (int i = 0; i < 4; ++i) bits |= std::uint32_t{p[big ? 3 - i : i]} << (8 * i);
      float value;
      std::memcpy(&value, &bits, sizeof(value));
      return value;
    }
    case C3dProcessor::kDec: {
      // VAX F-floating: two little-endian 16-bit words. The first holds the sign (bit 15), an
      // 8-bit exponent (bits 7-14, excess 128) and the top 7 fraction bits; the second holds
      // the low 16 fraction bits. With a hidden leading bit the value is
      // 0.1f x 2^(e - 128) (binary) = (1 + f / 2^23) x 2^(e - 129): the IEEE value of the
      // word-swapped bits divided by 4. e = 0 is zero with the sign clear and a "reserved
      // operand" (no number) with it set, read here as NaN.
      const std::uint32_t high = std::uint32_t{p[1]} << 8 | p[0];
      const std::uint32_t low = std::uint32_t{p[3]} << 8 | p[2];
      const bool negative = (high & 0x8000u) != 0;
      const int exponent = static_cast<int>((high >> 7) & 0xffu);
      const std::uint32_t fraction = (high & 0x7fu) << 16 | low;
      if (exponent == 0) return negative ? std::numeric_limits<double>::quiet_NaN() : 0.0;
      const double magnitude = std::ldexp(1.0 + fraction / 8388608.0, exponent - 129);
      return negative ? -magnitude : magnitude;
    }
  }
  return std::numeric_limits<double>::quiet_NaN();
}

// ---------------------------------------------------------------------------------------------
// A bounded reader over the file bytes: every access is checked against the file size and a
// failure names the file and the byte offset.
class ByteReader {
 public:
  ByteReader(const std::uint8_t* data, std::size_t size, const std::string& name)
      : data_(data), size_(size), name_(name) {}

  void set_processor(C3dProcessor processor) { processor_ = processor; }
  C3dProcessor processor() const { return processor_; }
  std::uint64_t size() const { return size_; }
  const std::uint8_t* data() const { return data_; }

  [[noreturn]] void Fail(std::uint64_t offset, const std::string& message) const {
    ThrowInputError(name_, AtByte(offset), message);
  }

  // True if the bytes [offset, offset + count) lie inside the file.
  bool Has(std::uint64_t offset, std::uint64_t count) const {
    return offset <= size_ && count <= size_ - offset;
  }
  void Require(std::uint64_t offset, std::uint64_t count, const std::string& what) const {
    if (!Has(offset, count)) {
      Fail(offset,
           what + " extends past the end of the file (" + std::to_string(size_) + " bytes)");
    }
  }

  std::uint8_t U8(std::uint64_t offset, const std::string& what) const {
    Require(offset, 1, what);
    return data_[offset];
  }
  int I8(std::uint64_t offset, const std::string& what) const {
    const int u = U8(offset, what);
    return u >= 0x80 ? u - 0x100 : u;
  }
  std::uint16_t U16(std::uint64_t offset, const std::string& what) const {
    Require(offset, 2, what);
    return DecodeU16(data_ + offset, processor_);
  }
  int I16(std::uint64_t offset, const std::string& what) const {
    Require(offset, 2, what);
    return DecodeI16(data_ + offset, processor_);
  }
  double F32(std::uint64_t offset, const std::string& what) const {
    Require(offset, 4, what);
    return DecodeF32(data_ + offset, processor_);
  }
  std::string Text(std::uint64_t offset, std::uint64_t count, const std::string& what) const {
    Require(offset, count, what);
    return std::string(reinterpret_cast<const char*>(data_ + offset), count);
  }

 private:
  const std::uint8_t* data_;
  std::uint64_t size_;
  const std::string& name_;
  C3dProcessor processor_ = C3dProcessor::kIntel;
};

// Trims spaces and NULs at both ends.
std::string Trim(const std::string& s) {
  const auto is_pad = [](char c) { return c == ' ' || c == '\0'; };
  std::size_t begin = 0;
  std::size_t end = s.size();
  while (begin < end && is_pad(s[begin])) ++begin;
  while (end > begin && is_pad(s[end - 1])) --end;
  return s.substr(begin, end - begin);
}

std::string ToUpper(std::string s) {
  for (char& c : s) {
    if (c >= 'a' && c <= 'z') c = static_cast<char>(c - 'a' + 'A');
  }
  return s;
}

std::string ToLower(std::string s) {
  for (char& c : s) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return s;
}

// ---------------------------------------------------------------------------------------------
// Parameter section.

struct Parameter {
  std::string group;                // upper case
  std::string name;                 // upper case
  std::uint64_t record_offset = 0;  // start of the record in the file
  int type = 0;                     // -1 char, 1 byte, 2 int16, 4 float (others: unusable)
  std::vector<int> dims;            // empty for a scalar
  std::uint64_t data_offset = 0;    // first data byte in the file
  std::uint64_t count = 0;          // number of elements (product of dims; 1 for a scalar)

  std::string FullName() const { return group + ":" + name; }
};

class ParameterSection {
 public:
  // Parses the records of the section whose 4-byte header starts at byte `start`.
  ParameterSection(const ByteReader& in, std::uint64_t start) : in_(in) { Parse(start); }

  const Parameter* Find(const std::string& group, const std::string& name) const {
    const auto it = params_.find(group + ":" + name);
    return it == params_.end() ? nullptr : &it->second;
  }

  // The first element of a numeric parameter; nullopt if absent or empty. Int16 values are
  // read unsigned when `unsigned16` (counts beyond 32767).
  std::optional<double> Number(const std::string& group, const std::string& name,
                               bool unsigned16 = false) const {
    const Parameter* p = Find(group, name);
    if (p == nullptr || p->count == 0) return std::nullopt;
    switch (p->type) {
      case 1:
        return in_.U8(p->data_offset, "parameter " + p->FullName());
      case 2:
        return unsigned16 ? in_.U16(p->data_offset, "parameter " + p->FullName())
                          : in_.I16(p->data_offset, "parameter " + p->FullName());
      case 4:
        return in_.F32(p->data_offset, "parameter " + p->FullName());
      case -1:
        in_.Fail(p->record_offset, "parameter " + p->FullName() + " holds text, expected a number");
      default:
        in_.Fail(p->record_offset, "parameter " + p->FullName() + " has element size " +
                                       std::to_string(p->type) + " (expected -1, 1, 2 or 4)");
    }
  }

  // The strings of a text parameter: the first dimension is the string length, the others
  // count the strings. Strings are returned untrimmed.
  std::vector<std::string> Strings(const Parameter& p) const {
    if (p.type != -1) {
      in_.Fail(p.record_offset, "parameter " + p.FullName() + " should hold text (element size " +
                                    std::to_string(p.type) + ", expected -1)");
    }
    const std::uint64_t length = p.dims.empty() ? 1 : static_cast<std::uint64_t>(p.dims[0]);
    const std::uint64_t n = length == 0 ? 0 : p.count / length;
    std::vector<std::string> out;
    out.reserve(n);
    for (std::uint64_t i = 0; i < n; ++i) {
      out.push_back(in_.Text(p.data_offset + i * length, length, "parameter " + p.FullName()));
    }
    return out;
  }

 private:
  void Parse(std::uint64_t start) {
    const std::uint64_t blocks = in_.U8(start + 2, "parameter section header");
    // The declared section; 0 blocks (never valid) is read as "up to the end of the file".
    const std::uint64_t end =
        blocks == 0 ? in_.size()
                    : std::min<std::uint64_t>(in_.size(), start + blocks * kBlockBytes);
    std::map<int, std::string> groups;  // group id (positive) -> name
    std::vector<std::pair<int, Parameter>> params;
    std::uint64_t pos = start + 4;
    // Every step moves `pos` forward by at least 3 bytes and stays below `end`, so the loop
    // ends within the file size.
    while (pos + 2 <= end) {
      const int name_length_signed = in_.I8(pos, "parameter record");  // < 0: locked
      if (name_length_signed == 0) break;                              // end of the list
      const int id = in_.I8(pos + 1, "parameter record");
      const std::uint64_t name_length = static_cast<std::uint64_t>(std::abs(name_length_signed));
      const std::string name =
          ToUpper(Trim(in_.Text(pos + 2, name_length, "name of the parameter record")));
      const std::uint64_t pointer_offset = pos + 2 + name_length;
      const int next = in_.I16(pointer_offset, "parameter record '" + name + "'");
      if (next < 0) {
        in_.Fail(pointer_offset, "the pointer to the next parameter record after '" + name +
                                     "' points backwards (" + std::to_string(next) + " bytes)");
      }
      if (id < 0) {
        groups.emplace(-id, name);
      } else if (id > 0) {
        params.emplace_back(id, ReadParameterBody(pos, pointer_offset, name, id, groups));
      }
      // (id 0 is neither a group nor a parameter: skipped.)
      if (next == 0) break;
      const std::uint64_t next_pos = pointer_offset + static_cast<std::uint64_t>(next);
      if (next_pos >= end) break;  // points outside the section: the list ends (see c3d.h)
      pos = next_pos;
    }
    for (auto& [id, p] : params) {
      const auto g = groups.find(id);
      if (g == groups.end()) continue;  // a parameter of no group: unusable
      p.group = g->second;
      params_.emplace(p.FullName(), std::move(p));  // the first of duplicates wins
    }
  }

  Parameter ReadParameterBody(std::uint64_t record_offset, std::uint64_t pointer_offset,
                              const std::string& name, int id,
                              const std::map<int, std::string>& groups) const {
    const auto g = groups.find(id);
    const std::string label =
        "parameter " + (g != groups.end() ? g->second : "(group " + std::to_string(id) + ")") +
        ":" + name;
    Parameter p;
    p.name = name;
    p.record_offset = record_offset;
    p.type = in_.I8(pointer_offset + 2, label);
    const int num_dims = in_.U8(pointer_offset + 3, label);
    in_.Require(pointer_offset + 4, static_cast<std::uint64_t>(num_dims), label);
    p.count = 1;
    for (int d = 0; d < num_dims; ++d) {
      const int dim = in_.U8(pointer_offset + 4 + d, label);
      p.dims.push_back(dim);
      // The product stays below 2 x file size here, so it cannot overflow.
      p.count =
          std::min<std::uint64_t>(p.count * static_cast<std::uint64_t>(dim), 2 * in_.size() + 1);
    }
    p.data_offset = pointer_offset + 4 + static_cast<std::uint64_t>(num_dims);
    const int element_bytes = std::abs(p.type);
    if (element_bytes == 1 || element_bytes == 2 || element_bytes == 4) {
      in_.Require(p.data_offset, p.count * static_cast<std::uint64_t>(element_bytes), label);
    }
    return p;
  }

  const ByteReader& in_;
  std::map<std::string, Parameter> params_;  // key "GROUP:NAME"
};

// ---------------------------------------------------------------------------------------------
// Labels and units.

// Marker names from the labels: trimmed, control characters replaced, empty ones "M<number>",
// repeated ones suffixed "_2", "_3", ...
std::vector<std::string> MakeMarkerNames(const std::vector<std::string>& labels, int num_points) {
  std::vector<std::string> names;
  names.reserve(static_cast<std::size_t>(num_points));
  std::set<std::string> used;
  std::map<std::string, int> next_suffix;  // per base name, the first suffix not yet tried
  for (int m = 0; m < num_points; ++m) {
    std::string base =
        m < static_cast<int>(labels.size()) ? Trim(labels[static_cast<std::size_t>(m)]) : "";
    for (char& c : base) {
      const unsigned char u = static_cast<unsigned char>(c);
      if (u < 0x20 || u == 0x7f) c = '_';
    }
    if (base.empty()) {
      char buffer[16];
      std::snprintf(buffer, sizeof(buffer), "M%03d", m + 1);
      base = buffer;
    }
    std::string name = base;
    if (used.count(name) != 0) {
      // Suffixes are tried in order per base and never twice, so all the tries of all markers
      // together stay below twice the number of markers (thousands of equal labels are cheap).
      int& k = next_suffix.emplace(base, 2).first->second;
      do {
        name = base + "_" + std::to_string(k++);
      } while (used.count(name) != 0);
    }
    used.insert(name);
    names.push_back(std::move(name));
  }
  return names;
}

// Metres per unit of POINT:UNITS, or nullopt if unknown.
std::optional<double> MetresPerUnit(const std::string& units) {
  const std::string u = ToLower(units);
  if (u == "mm") return 0.001;
  if (u == "cm") return 0.01;
  if (u == "dm") return 0.1;
  if (u == "m") return 1.0;
  if (u == "in") return 0.0254;
  return std::nullopt;
}

bool IsPositiveFinite(double v) { return std::isfinite(v) && v > 0; }

}  // namespace

const char* C3dProcessorName(C3dProcessor processor) {
  switch (processor) {
    case C3dProcessor::kIntel:
      return "Intel";
    case C3dProcessor::kDec:
      return "DEC";
    case C3dProcessor::kMips:
      return "SGI/MIPS";
  }
  return "?";
}

MarkerTrajectories ParseC3d(const std::uint8_t* data, std::size_t size, const std::string& name,
                            C3dInfo* info) {
  ByteReader in(data, size, name);

  // --- Header block and processor type.
  if (size < kBlockBytes) {
    in.Fail(size,
            "the file ends inside the 512-byte C3D header (" + std::to_string(size) + " bytes)");
  }
  const std::uint8_t key = in.U8(1, "header");
  if (key != kC3dKey) {
    in.Fail(1, "not a C3D file: the key byte is " + Hex(key) + ", expected " + Hex(kC3dKey));
  }
  const std::uint64_t parameter_block = in.U8(0, "header");
  if (parameter_block < 2) {
    in.Fail(0, "the parameter section starts at block " + std::to_string(parameter_block) +
                   " (expected 2 or later: block 1 is the header)");
  }
  const std::uint64_t parameter_start = (parameter_block - 1) * kBlockBytes;
  in.Require(parameter_start, 4,
             "parameter section header (block " + std::to_string(parameter_block) + ")");
  const int processor_code = in.U8(parameter_start + 3, "parameter section header");
  C3dProcessor processor;
  switch (processor_code) {
    case kIntelCode:
      processor = C3dProcessor::kIntel;
      break;
    case kDecCode:
      processor = C3dProcessor::kDec;
      break;
    case kMipsCode:
      processor = C3dProcessor::kMips;
      break;
    default:
      in.Fail(parameter_start + 3, "unknown processor type " + std::to_string(processor_code) +
                                       " (expected 84 Intel, 85 DEC or 86 SGI/MIPS)");
  }
  in.set_processor(processor);

  const std::uint64_t header_points = in.U16(kHeaderPoints, "header");
  const std::uint64_t header_analog_values = in.U16(kHeaderAnalogValues, "header");
  const std::uint64_t first_frame = in.U16(kHeaderFirstFrame, "header");
  const std::uint64_t last_frame = in.U16(kHeaderLastFrame, "header");
  const double header_scale = in.F32(kHeaderScale, "header");
  const std::uint64_t header_data_start = in.U16(kHeaderDataStart, "header");
  const std::uint64_t header_analog_samples = in.U16(kHeaderAnalogSamples, "header");
  const double header_rate = in.F32(kHeaderRate, "header");

  const ParameterSection params(in, parameter_start);

  // --- Points per frame.
  const std::uint64_t num_points = header_points;
  if (const auto used = params.Number("POINT", "USED", /*unsigned16=*/true)) {
    if (*used != static_cast<double>(header_points)) {
      in.Fail(kHeaderPoints, "the header holds " + std::to_string(header_points) +
                                 " points per frame but POINT:USED is " + FormatNumber(*used));
    }
  }

  // --- Frame rate.
  double rate = 0.0;
  if (const auto r = params.Number("POINT", "RATE")) rate = *r;
  if (!IsPositiveFinite(rate)) rate = header_rate;
  if (!IsPositiveFinite(rate)) {
    in.Fail(kHeaderRate,
            "no valid frame rate (POINT:RATE and header rate " + FormatNumber(header_rate) + ")");
  }

  // --- Scale: its sign says integer (> 0) or float (< 0) storage.
  double scale = header_scale;
  if (const auto s = params.Number("POINT", "SCALE")) {
    if (std::isfinite(*s) && *s != 0.0) {
      if (std::isfinite(header_scale) && header_scale != 0.0 && (*s < 0) != (header_scale < 0)) {
        in.Fail(kHeaderScale, "the header scale " + FormatNumber(header_scale) +
                                  " and POINT:SCALE " + FormatNumber(*s) +
                                  " disagree on integer or float storage");
      }
      scale = *s;
    }
  }
  if (!std::isfinite(scale) || scale == 0.0) {
    in.Fail(kHeaderScale, "no valid point scale (POINT:SCALE and header scale " +
                              FormatNumber(header_scale) + ")");
  }
  const bool float_data = scale < 0;
  const std::uint64_t word_bytes = float_data ? 4 : 2;

  // --- Analog values per frame (skipped).
  std::uint64_t analog_values = header_analog_values;
  std::uint64_t analog_channels = 0;
  std::uint64_t analog_samples = header_analog_samples;
  if (const auto used = params.Number("ANALOG", "USED", /*unsigned16=*/true)) {
    analog_channels = static_cast<std::uint64_t>(*used);
    std::uint64_t from_params = 0;
    if (analog_channels > 0) {
      if (const auto analog_rate = params.Number("ANALOG", "RATE");
          analog_rate && IsPositiveFinite(*analog_rate)) {
        const double ratio = *analog_rate / rate;
        const double rounded = std::round(ratio);
        if (!(rounded >= 1 && rounded <= 65535 && std::abs(ratio - rounded) <= 1e-3 * rounded)) {
          in.Fail(params.Find("ANALOG", "RATE")->record_offset,
                  "ANALOG:RATE " + FormatNumber(*analog_rate) +
                      " Hz is not a whole multiple of the point rate " + FormatNumber(rate) +
                      " Hz");
        }
        analog_samples = static_cast<std::uint64_t>(rounded);
      }
      from_params = analog_channels * analog_samples;
    }
    if (from_params != header_analog_values) {
      in.Fail(kHeaderAnalogValues, "the header holds " + std::to_string(header_analog_values) +
                                       " analog values per frame but ANALOG:USED (" +
                                       std::to_string(analog_channels) + ") x samples per frame (" +
                                       std::to_string(analog_samples) + ") is " +
                                       std::to_string(from_params));
    }
  } else if (header_analog_values > 0) {
    analog_channels = header_analog_samples > 0 ? header_analog_values / header_analog_samples : 0;
  }
  if (analog_values == 0) analog_samples = 0;

  // --- Data section.
  std::uint64_t data_start_block = header_data_start;
  if (const auto ds = params.Number("POINT", "DATA_START", /*unsigned16=*/true)) {
    if (*ds != static_cast<double>(header_data_start)) {
      in.Fail(kHeaderDataStart, "the header puts the data at block " +
                                    std::to_string(header_data_start) +
                                    " but POINT:DATA_START is " + FormatNumber(*ds));
    }
  }
  if (data_start_block <= parameter_block) {
    in.Fail(kHeaderDataStart, "the data section (block " + std::to_string(data_start_block) +
                                  ") must come after the parameter section (block " +
                                  std::to_string(parameter_block) + ")");
  }
  const std::uint64_t data_offset = (data_start_block - 1) * kBlockBytes;
  if (data_offset > in.size()) {
    in.Fail(kHeaderDataStart, "the data section starts at byte " + std::to_string(data_offset) +
                                  " (block " + std::to_string(data_start_block) +
                                  "), past the end of the file (" + std::to_string(in.size()) +
                                  " bytes)");
  }
  const std::uint64_t frame_bytes = (num_points * 4 + analog_values) * word_bytes;
  const std::uint64_t available = in.size() - data_offset;
  constexpr std::uint64_t kMaxEmptyFrames = 65536;  // the most a 16-bit header range holds
  const auto fits = [&](std::uint64_t n) {
    return frame_bytes == 0 ? n <= kMaxEmptyFrames : n <= available / frame_bytes;
  };

  // --- Frame count: header, or POINT:FRAMES when larger (16-bit header overflow).
  std::optional<std::uint64_t> header_frames;
  if (last_frame + 1 >= first_frame) header_frames = last_frame + 1 - first_frame;
  std::optional<std::uint64_t> param_frames;
  if (const auto f = params.Number("POINT", "FRAMES", /*unsigned16=*/true)) {
    if (!(*f >= 0 && *f <= 2147483647.0 && *f == std::floor(*f))) {
      in.Fail(params.Find("POINT", "FRAMES")->record_offset,
              "POINT:FRAMES is " + FormatNumber(*f) + ", not a frame count");
    }
    param_frames = static_cast<std::uint64_t>(*f);
  }
  std::uint64_t num_frames = 0;
  if (param_frames && header_frames && *param_frames == *header_frames) {
    num_frames = *header_frames;
  } else if (param_frames && (!header_frames || *param_frames > *header_frames) &&
             fits(*param_frames)) {
    num_frames = *param_frames;
  } else if (header_frames) {
    num_frames = *header_frames;
  } else if (param_frames) {
    num_frames = *param_frames;
  } else {
    in.Fail(kHeaderFirstFrame, "the header frame range " + std::to_string(first_frame) + ".." +
                                   std::to_string(last_frame) +
                                   " is empty and there is no POINT:FRAMES");
  }
  if (!fits(num_frames)) {
    const std::uint64_t complete = frame_bytes == 0 ? kMaxEmptyFrames : available / frame_bytes;
    in.Fail(data_offset + complete * frame_bytes,
            "frame " + std::to_string(complete + 1) + " of " + std::to_string(num_frames) + " (" +
                std::to_string(frame_bytes) +
                " bytes per frame) extends past the end of the file (" + std::to_string(in.size()) +
                " bytes)");
  }
  if (num_frames * std::max<std::uint64_t>(num_points, 1) >
      static_cast<std::uint64_t>(std::numeric_limits<int>::max())) {
    in.Fail(kHeaderPoints, std::to_string(num_frames) + " frames x " + std::to_string(num_points) +
                               " points is too many to hold");
  }

  // --- Labels: POINT:LABELS, then LABELS2, LABELS3, ... while they exist.
  std::vector<std::string> labels;
  for (int k = 1; labels.size() < num_points; ++k) {
    const Parameter* p =
        params.Find("POINT", k == 1 ? std::string("LABELS") : "LABELS" + std::to_string(k));
    if (p == nullptr) break;
    for (std::string& s : params.Strings(*p)) labels.push_back(std::move(s));
  }
  std::vector<std::string> names = MakeMarkerNames(labels, static_cast<int>(num_points));

  // --- Units.
  std::string units;
  bool units_stored = false;
  if (const Parameter* p = params.Find("POINT", "UNITS")) {
    const std::vector<std::string> strings = params.Strings(*p);
    units = strings.empty() ? "" : Trim(strings[0]);
    units_stored = true;
  }
  const std::optional<double> known_metres_per_unit = MetresPerUnit(units);
  const double metres_per_unit = known_metres_per_unit.value_or(0.001);

  // --- Point data.
  MarkerTrajectories out(std::move(names), static_cast<int>(num_frames), 0.0);
  out.SetRate(rate, (static_cast<double>(first_frame) - 1.0) / rate);
  const std::uint8_t* base = in.data() + data_offset;
  const double int_factor = scale * metres_per_unit;  // integer data: counts -> metres
  for (std::uint64_t f = 0; f < num_frames; ++f) {
    const std::uint8_t* frame = base + f * frame_bytes;
    for (std::uint64_t m = 0; m < num_points; ++m) {
      const std::uint8_t* p = frame + m * 4 * word_bytes;
      Eigen::Vector3d xyz;
      bool valid;
      if (float_data) {
        const double residual = DecodeF32(p + 12, processor);
        valid = residual >= 0;  // false for NaN too
        xyz << DecodeF32(p, processor), DecodeF32(p + 4, processor), DecodeF32(p + 8, processor);
        xyz *= metres_per_unit;
      } else {
        valid = DecodeI16(p + 6, processor) >= 0;
        xyz << DecodeI16(p, processor), DecodeI16(p + 2, processor), DecodeI16(p + 4, processor);
        xyz *= int_factor;
      }
      if (valid) out.Set(static_cast<int>(f), static_cast<int>(m), xyz);  // non-finite: missing
    }
  }

  std::ostringstream description;
  description << "C3D (" << C3dProcessorName(processor) << ", "
              << (float_data ? "float" : "integer") << "), " << num_points << " markers, " << rate
              << " Hz, units ";
  if (!units_stored) {
    description << "not stored (assumed mm)";
  } else if (!known_metres_per_unit) {
    description << "'" << units << "' unknown (assumed mm)";
  } else {
    description << units;
  }
  out.description = description.str();

  if (info != nullptr) {
    info->processor = processor;
    info->float_data = float_data;
    info->point_scale = std::abs(scale);
    info->units = units;
    info->units_assumed = !known_metres_per_unit.has_value();
    info->rate_hz = rate;
    info->first_frame = static_cast<int>(first_frame);
    info->num_frames = static_cast<int>(num_frames);
    info->num_points = static_cast<int>(num_points);
    info->analog_channels = static_cast<int>(analog_channels);
    info->analog_samples_per_frame = static_cast<int>(analog_samples);
    info->data_start_block = static_cast<int>(data_start_block);
  }
  return out;
}

MarkerTrajectories ReadC3d(const std::string& path, C3dInfo* info) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) ThrowInputError(path, "", "is a folder, not a file");
  std::ifstream file(path, std::ios::binary);
  if (!file) ThrowInputError(path, "", "cannot open the file for reading");
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(file)),
                                        std::istreambuf_iterator<char>());
  if (file.bad()) ThrowInputError(path, "", "read error");
  return ParseC3d(bytes.data(), bytes.size(), path, info);
}

// ---------------------------------------------------------------------------------------------
// Writer (Intel: little-endian 16-bit words, IEEE floats).

namespace {

void PutU8(std::vector<std::uint8_t>& out, int v) { out.push_back(static_cast<std::uint8_t>(v)); }

void PutU16(std::vector<std::uint8_t>& out, unsigned v) {
  out.push_back(static_cast<std::uint8_t>(v & 0xffu));
  out.push_back(static_cast<std::uint8_t>((v >> 8) & 0xffu));
}

void PutF32(std::vector<std::uint8_t>& out, float v) {
  std::uint32_t bits;
  std::memcpy(&bits, &v, sizeof(bits));
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>((bits >> (8 * i)) & 0xffu));
}

void SetU16(std::vector<std::uint8_t>& out, std::size_t at, unsigned v) {
  out[at] = static_cast<std::uint8_t>(v & 0xffu);
  out[at + 1] = static_cast<std::uint8_t>((v >> 8) & 0xffu);
}

void SetF32(std::vector<std::uint8_t>& out, std::size_t at, float v) {
  std::uint32_t bits;
  std::memcpy(&bits, &v, sizeof(bits));
  for (int i = 0; i < 4; ++i) out[at + i] = static_cast<std::uint8_t>((bits >> (8 * i)) & 0xffu);
}

// Builds the records of a parameter section, chained by next pointers.
class ParameterWriter {
 public:
  void Group(int id, const std::string& name, const std::string& description) {
    std::vector<std::uint8_t> r = Start(-id, name);
    Finish(r, description);
  }
  void Int16(int group, const std::string& name, int value, const std::string& description) {
    std::vector<std::uint8_t> r = Start(group, name);
    PutU8(r, 2);
    PutU8(r, 0);
    PutU16(r, static_cast<unsigned>(value) & 0xffffu);
    Finish(r, description);
  }
  void Float(int group, const std::string& name, float value, const std::string& description) {
    std::vector<std::uint8_t> r = Start(group, name);
    PutU8(r, 4);
    PutU8(r, 0);
    PutF32(r, value);
    Finish(r, description);
  }
  // Strings padded with spaces to `length` (1..255), stored as a length x count array.
  void Text(int group, const std::string& name, const std::vector<std::string>& strings,
            std::size_t length, const std::string& description) {
    std::vector<std::uint8_t> r = Start(group, name);
    PutU8(r, -1);
    PutU8(r, 2);
    PutU8(r, static_cast<int>(length));
    PutU8(r, static_cast<int>(strings.size()));
    for (const std::string& s : strings) {
      for (std::size_t i = 0; i < length; ++i) PutU8(r, i < s.size() ? s[i] : ' ');
    }
    Finish(r, description);
  }

  // The whole section (header + records + zero padding to whole blocks).
  std::vector<std::uint8_t> Section() const {
    std::vector<std::uint8_t> out = {1, kC3dKey, 0, static_cast<std::uint8_t>(kIntelCode)};
    for (std::size_t i = 0; i < records_.size(); ++i) {
      std::vector<std::uint8_t> r = records_[i];
      const std::size_t pointer_at =
          2 + static_cast<std::size_t>(std::abs(static_cast<std::int8_t>(r[0])));
      // Next pointer: bytes from the pointer to the next record; 0 ends the list.
      const std::size_t next = i + 1 < records_.size() ? r.size() - pointer_at : 0;
      SetU16(r, pointer_at, static_cast<unsigned>(next));
      out.insert(out.end(), r.begin(), r.end());
    }
    const std::size_t blocks = (out.size() + kBlockBytes - 1) / kBlockBytes;
    out.resize(blocks * kBlockBytes, 0);
    out[2] = static_cast<std::uint8_t>(std::min<std::size_t>(blocks, 255));
    return out;
  }
  std::size_t Blocks() const {
    std::size_t bytes = 4;
    for (const auto& r : records_) bytes += r.size();
    return (bytes + kBlockBytes - 1) / kBlockBytes;
  }

 private:
  static std::vector<std::uint8_t> Start(int id, const std::string& name) {
    std::vector<std::uint8_t> r;
    PutU8(r, static_cast<int>(name.size()));
    PutU8(r, id);
    r.insert(r.end(), name.begin(), name.end());
    PutU16(r, 0);  // next pointer, set by Section()
    return r;
  }
  void Finish(std::vector<std::uint8_t>& r, const std::string& description) {
    PutU8(r, static_cast<int>(description.size()));
    r.insert(r.end(), description.begin(), description.end());
    records_.push_back(std::move(r));
  }

  std::vector<std::vector<std::uint8_t>> records_;
};

}  // namespace

void WriteC3d(const std::string& path, const MarkerTrajectories& markers) {
  const double rate = markers.rate_hz();
  if (!(rate > 0)) {
    ThrowInputError(path, "",
                    "C3D needs a uniform frame rate, but these trajectories have per-frame "
                    "timestamps");
  }
  if (!(rate <= std::numeric_limits<float>::max() && static_cast<float>(rate) > 0)) {
    ThrowInputError(
        path, "",
        "the frame rate " + FormatNumber(rate) + " Hz cannot be stored as a 32-bit float");
  }
  const int num_markers = markers.num_markers();
  const int num_frames = markers.num_frames();
  if (num_markers > 65535) {
    ThrowInputError(
        path, "",
        std::to_string(num_markers) + " markers: C3D holds at most 65535 points per frame");
  }
  if (num_frames > (1 << 24)) {
    ThrowInputError(
        path, "", std::to_string(num_frames) + " frames: more than this writer stores (16777216)");
  }
  std::size_t label_length = 1;
  for (int m = 0; m < num_markers; ++m) {
    const std::string& name = markers.name(m);
    if (name.size() > 255) {
      ThrowInputError(path, "marker '" + name.substr(0, 40) + "...'",
                      "names longer than 255 characters cannot be stored in C3D");
    }
    label_length = std::max(label_length, name.size());
  }

  // Frame numbering: keep the first timestamp when it is a whole number of frames.
  int first_frame = 1;
  if (num_frames > 0) {
    const double frames_before = markers.timestamp_s(0) * rate;
    const double rounded = std::round(frames_before);
    if (std::abs(frames_before - rounded) < 1e-6 && rounded >= 0 && rounded + num_frames <= 65535) {
      first_frame = static_cast<int>(rounded) + 1;
    }
  }
  const long last_frame = std::min<long>(65535, first_frame + static_cast<long>(num_frames) - 1);

  // Scale: the largest |coordinate| in mm / 32000 (specification), negative for float data.
  double max_abs_mm = 0.0;
  for (int f = 0; f < num_frames; ++f) {
    for (int m = 0; m < num_markers; ++m) {
      if (markers.valid(f, m)) {
        max_abs_mm = std::max(max_abs_mm, markers.position(f, m).cwiseAbs().maxCoeff() * 1000.0);
      }
    }
  }
  // Coordinates are stored as 32-bit floats in mm.
  if (!(max_abs_mm <= 1e30)) {
    ThrowInputError(
        path, "",
        "a coordinate of " + FormatNumber(max_abs_mm) + " mm cannot be stored as a 32-bit float");
  }
  const float scale =
      max_abs_mm > 0 ? static_cast<float>(-std::max(max_abs_mm / 32000.0, 1e-6)) : -0.1f;

  // Parameters. Labels go 255 (or fewer, to keep a record under 32 KiB) per parameter.
  constexpr int kPoint = 1;
  constexpr int kAnalog = 2;
  const std::size_t per_record = std::min<std::size_t>(255, 32000 / label_length);
  const auto build = [&](int data_start_block) {
    ParameterWriter w;
    w.Group(kPoint, "POINT", "3D point data");
    w.Int16(kPoint, "USED", num_markers, "Number of points per frame");
    if (num_frames <= 32767) {
      w.Int16(kPoint, "FRAMES", num_frames, "Number of frames");
    } else {
      w.Float(kPoint, "FRAMES", static_cast<float>(num_frames), "Number of frames");
    }
    w.Int16(kPoint, "DATA_START", data_start_block, "First block of the data section");
    w.Float(kPoint, "SCALE", scale, "Negative: float data; |scale| for residuals");
    w.Float(kPoint, "RATE", static_cast<float>(rate), "Frame rate in Hz");
    w.Text(kPoint, "UNITS", {"mm"}, 2, "Unit of the coordinates");
    for (std::size_t begin = 0, k = 1; begin < static_cast<std::size_t>(num_markers) || k == 1;
         begin += per_record, ++k) {
      const std::size_t end = std::min<std::size_t>(begin + per_record, num_markers);
      std::vector<std::string> chunk;
      for (std::size_t m = begin; m < end; ++m) chunk.push_back(markers.name(static_cast<int>(m)));
      w.Text(kPoint, k == 1 ? std::string("LABELS") : "LABELS" + std::to_string(k), chunk,
             label_length, "Point labels");
    }
    w.Group(kAnalog, "ANALOG", "Analog data");
    w.Int16(kAnalog, "USED", 0, "Number of analog channels");
    w.Float(kAnalog, "RATE", static_cast<float>(rate), "Analog sample rate in Hz");
    return w;
  };
  const std::size_t parameter_blocks = build(0).Blocks();
  if (parameter_blocks > 255) {
    ThrowInputError(path, "",
                    std::to_string(num_markers) + " markers with names of up to " +
                        std::to_string(label_length) +
                        " characters do not fit in a C3D parameter section");
  }
  const int data_start_block = 2 + static_cast<int>(parameter_blocks);
  const std::vector<std::uint8_t> parameter_section = build(data_start_block).Section();

  std::vector<std::uint8_t> header(kBlockBytes, 0);
  header[0] = 2;  // parameters start at block 2
  header[1] = kC3dKey;
  SetU16(header, kHeaderPoints, static_cast<unsigned>(num_markers));
  SetU16(header, kHeaderAnalogValues, 0);
  SetU16(header, kHeaderFirstFrame, static_cast<unsigned>(first_frame));
  SetU16(header, kHeaderLastFrame, static_cast<unsigned>(last_frame));
  SetU16(header, 10, 0);  // maximum interpolation gap
  SetF32(header, kHeaderScale, scale);
  SetU16(header, kHeaderDataStart, static_cast<unsigned>(data_start_block));
  SetU16(header, kHeaderAnalogSamples, 0);
  SetF32(header, kHeaderRate, static_cast<float>(rate));

  AtomicOutputFile file(path);
  std::ofstream& out = file.stream();
  out.write(reinterpret_cast<const char*>(header.data()),
            static_cast<std::streamsize>(header.size()));
  out.write(reinterpret_cast<const char*>(parameter_section.data()),
            static_cast<std::streamsize>(parameter_section.size()));
  std::vector<std::uint8_t> frame;
  frame.reserve(static_cast<std::size_t>(num_markers) * 16);
  std::uint64_t data_bytes = 0;
  for (int f = 0; f < num_frames; ++f) {
    frame.clear();
    for (int m = 0; m < num_markers; ++m) {
      if (markers.valid(f, m)) {
        const Eigen::Vector3d mm = markers.position(f, m) * 1000.0;
        for (int i = 0; i < 3; ++i) PutF32(frame, static_cast<float>(mm[i]));
        PutF32(frame, 0.0f);  // residual 0: valid, processed
      } else {
        for (int i = 0; i < 3; ++i) PutF32(frame, 0.0f);
        PutF32(frame, -1.0f);  // invalid
      }
    }
    out.write(reinterpret_cast<const char*>(frame.data()),
              static_cast<std::streamsize>(frame.size()));
    data_bytes += frame.size();
  }
  const std::uint64_t padding = (kBlockBytes - data_bytes % kBlockBytes) % kBlockBytes;
  const std::vector<char> zeros(static_cast<std::size_t>(padding), 0);
  out.write(zeros.data(), static_cast<std::streamsize>(zeros.size()));
  file.Commit();
}

}  // namespace meshsteer
