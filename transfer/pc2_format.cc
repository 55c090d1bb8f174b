// PC2 point caches (the Blender / 3ds Max "POINTCACHE2" format).
//
// Layout, little endian: char[12] "POINTCACHE2\0"; int32 version (= 1); int32 numPoints;
// float32 startFrame; float32 sampleRate (step between samples, in frames); int32 numSamples;
// then numSamples x numPoints x (float32 x, y, z). The file size must be exactly
// 32 + 12 * numPoints * numSamples.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include "core/error.h"
#include "transfer/mesh_io.h"
#include "transfer/mesh_io_internal.h"

namespace meshsteer {
namespace {

constexpr char kMagic[12] = {'P', 'O', 'I', 'N', 'T', 'C', 'A', 'C', 'H', 'E', '2', '\0'};
constexpr std::size_t kHeaderSize = 32;

std::uint32_t LoadU32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
std::int32_t LoadI32(const std::uint8_t* p) { return static_cast<std::int32_t>(LoadU32(p)); }
float LoadF32(const std::uint8_t* p) {
  const std::uint32_t u = LoadU32(p);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

void AppendU32(std::string* out, std::uint32_t u) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((u >> (8 * i)) & 0xff));
}
void AppendF32(std::string* out, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  AppendU32(out, u);
}

std::string FormatNumber(double value) {
  std::string s;
  internal::AppendShortestDouble(&s, value);
  return s;
}

}  // namespace

MeshSequence ParsePc2(const std::uint8_t* data, std::size_t size, const std::string& name,
                      const MeshTopology* topology) {
  if (size < kHeaderSize) {
    ThrowInputError(
        name, AtByte(size),
        "file of " + std::to_string(size) + " bytes is shorter than the 32-byte PC2 header");
  }
  if (std::memcmp(data, kMagic, sizeof(kMagic)) != 0) {
    ThrowInputError(name, AtByte(0), "not a PC2 file (expected \"POINTCACHE2\\0\")");
  }
  const std::int32_t version = LoadI32(data + 12);
  const std::int32_t num_points = LoadI32(data + 16);
  const float start_frame = LoadF32(data + 20);
  const float sample_rate = LoadF32(data + 24);
  const std::int32_t num_samples = LoadI32(data + 28);
  if (version != 1) {
    ThrowInputError(name, AtByte(12), "PC2 version " + std::to_string(version) + ", expected 1");
  }
  if (num_points <= 0) {
    ThrowInputError(name, AtByte(16),
                    "numPoints is " + std::to_string(num_points) + ", expected at least 1");
  }
  if (num_samples <= 0) {
    ThrowInputError(name, AtByte(28),
                    "numSamples is " + std::to_string(num_samples) + ", expected at least 1");
  }
  if (!std::isfinite(start_frame) || !std::isfinite(sample_rate)) {
    ThrowInputError(name, AtByte(20), "startFrame or sampleRate is not finite");
  }
  // Both counts are < 2^31, so the product fits in 64 bits with room to spare.
  const std::uint64_t expected = kHeaderSize + 12ull * static_cast<std::uint64_t>(num_points) *
                                                   static_cast<std::uint64_t>(num_samples);
  if (expected != size) {
    ThrowInputError(name, AtByte(kHeaderSize),
                    "header says " + std::to_string(num_samples) + " samples of " +
                        std::to_string(num_points) + " points, i.e. " + std::to_string(expected) +
                        " bytes, but the file has " + std::to_string(size));
  }
  if (topology != nullptr && topology->MaxVertexIndex() >= num_points) {
    ThrowInputError(name, AtByte(16),
                    std::to_string(num_points) + " points, but the base mesh's faces use vertex " +
                        std::to_string(topology->MaxVertexIndex()) + " (0-based)");
  }
  MeshSequence sequence;
  if (topology != nullptr) sequence.topology = *topology;
  sequence.frames.resize(static_cast<std::size_t>(num_samples));
  const std::uint8_t* p = data + kHeaderSize;
  for (int s = 0; s < num_samples; ++s) {
    Eigen::Matrix3Xd& frame = sequence.frames[s];
    frame.resize(3, num_points);
    for (int v = 0; v < num_points; ++v) {
      for (int c = 0; c < 3; ++c, p += 4) {
        const float value = LoadF32(p);
        if (!std::isfinite(value)) {
          ThrowInputError(name, AtByte(p - data),
                          AtFrame(s + 1) + ", vertex " + std::to_string(v) +
                              " (0-based): non-finite coordinate");
        }
        frame(c, v) = value;
      }
    }
  }
  sequence.description = "PC2 point cache: " + std::to_string(num_points) + " points, " +
                         std::to_string(num_samples) + " samples, startFrame " +
                         FormatNumber(start_frame) + ", sampleRate " + FormatNumber(sample_rate) +
                         " frames per sample" +
                         (topology ? "" : "; no faces (PC2 holds none: give a base mesh)");
  return sequence;
}

std::string FormatPc2(const MeshSequence& sequence) {
  const int n = sequence.num_vertices();
  std::string out;
  out.reserve(kHeaderSize + 12ull * n * sequence.frames.size());
  out.append(kMagic, sizeof(kMagic));
  AppendU32(&out, 1);
  AppendU32(&out, static_cast<std::uint32_t>(n));
  AppendF32(&out, 0.0f);  // startFrame
  AppendF32(&out, 1.0f);  // sampleRate: one sample per frame
  AppendU32(&out, static_cast<std::uint32_t>(sequence.frames.size()));
  for (int f = 0; f < sequence.num_frames(); ++f) {
    const Eigen::Matrix3Xd& frame = sequence.frames[f];
    for (Eigen::Index v = 0; v < frame.cols(); ++v) {
      for (int c = 0; c < 3; ++c) {
        if (!(std::abs(frame(c, v)) <= std::numeric_limits<float>::max())) {
          ThrowInputError("PC2 output", AtFrame(f + 1),
                          "coordinate " + FormatNumber(frame(c, v)) + " exceeds float32 range");
        }
        AppendF32(&out, static_cast<float>(frame(c, v)));
      }
    }
  }
  return out;
}

}  // namespace meshsteer
