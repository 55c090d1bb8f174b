// Bad input: truncated, mutated and hostile files of every format. Each reader must either
// succeed (with a valid result) or throw InputError; never crash, hang, or throw anything else.
// The corpus is made here from small synthetic files and, when ../shared/data is present, from
// real ones (never copied into the repository).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/testing/testing.h"
#include "transfer/mesh_io.h"
#include "transfer/mesh_test_util.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;
using testing::BrokenFile;
using ::testing::HasSubstr;
using testing::MakeBrokenVariants;
using testing::MakeWavyGrid;
using testing::TempDir;

using Reader = std::function<void(const std::vector<std::uint8_t>&, const std::string&)>;

std::vector<std::uint8_t> ToBytes(const std::string& s) {
  return std::vector<std::uint8_t>(s.begin(), s.end());
}

// Runs `reader` on every broken variant of `valid`; returns how many were rejected.
int RunCorpus(const std::vector<std::uint8_t>& valid, const Reader& reader, int mutations,
              const std::string& label) {
  int rejected = 0;
  const std::vector<BrokenFile> corpus = MakeBrokenVariants(valid, mutations, testing::TestSeed());
  for (const BrokenFile& broken : corpus) {
    const std::string name = label + " (" + broken.label + ")";
    try {
      reader(broken.bytes, name);
    } catch (const InputError& e) {
      ++rejected;
      EXPECT_THAT(e.what(), HasSubstr(label)) << "the error must name the file";
    } catch (const std::exception& e) {
      ADD_FAILURE() << name << ": threw a non-InputError: " << e.what();
    }
  }
  EXPECT_GT(rejected, 0) << label << ": no variant was rejected (corpus too weak?)";
  return rejected;
}

void ReadObj(const std::vector<std::uint8_t>& b, const std::string& n) {
  ParseObj(b.data(), b.size(), n);
}
void ReadPly(const std::vector<std::uint8_t>& b, const std::string& n) {
  ParsePly(b.data(), b.size(), n);
}
void ReadOff(const std::vector<std::uint8_t>& b, const std::string& n) {
  ParseOff(b.data(), b.size(), n);
}
void ReadGltf(const std::vector<std::uint8_t>& b, const std::string& n) {
  ParseGltf(b.data(), b.size(), n);
  MeshReadOptions options;
  options.gltf_sample_rate_hz = 100;
  options.gltf_weld_vertices = true;
  ParseGltf(b.data(), b.size(), n, options);
}
void ReadPc2(const std::vector<std::uint8_t>& b, const std::string& n) {
  ParsePc2(b.data(), b.size(), n);
}

TEST(BadInputTest, SyntheticCorpus) {
  const MeshSequence grid = MakeWavyGrid(3, 3, 4);
  const Eigen::Matrix3Xd& p = grid.frames[1];
  RunCorpus(ToBytes(FormatObj(grid.topology, p)), ReadObj, 300, "grid.obj");
  RunCorpus(ToBytes(FormatPly(grid.topology, p, true)), ReadPly, 300, "grid-binary.ply");
  RunCorpus(ToBytes(FormatPly(grid.topology, p, false)), ReadPly, 300, "grid-ascii.ply");
  RunCorpus(ToBytes(FormatOff(grid.topology, p)), ReadOff, 300, "grid.off");
  RunCorpus(ToBytes(FormatGltf(grid, true, 30.0)), ReadGltf, 400, "grid.glb");
  RunCorpus(ToBytes(FormatGltf(grid, false, 30.0)), ReadGltf, 400, "grid.gltf");
  RunCorpus(ToBytes(FormatPc2(grid)), ReadPc2, 300, "grid.pc2");
}

TEST(BadInputTest, RealFilesCorpus) {
  MESHSTEER_REQUIRE_SHARED_DATA(glb, "threejs-horse-morph/Horse.glb");
  RunCorpus(testing::ReadFileBytes(glb), ReadGltf, 200, "Horse.glb");
  MESHSTEER_REQUIRE_SHARED_DATA(obj, "sumner-horse-gallop/horse-gallop-reference.obj");
  RunCorpus(testing::ReadFileBytes(obj), ReadObj, 40, "horse-gallop-reference.obj");
}

template <typename F>
void ExpectInputError(F&& f, const std::vector<std::string>& fragments) {
  try {
    f();
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    for (const std::string& fragment : fragments) EXPECT_THAT(e.what(), HasSubstr(fragment));
  }
}

TEST(BadInputTest, HostileCountsAreRefusedBeforeAllocating) {
  const std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 2000000000\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n0000";
  ExpectInputError(
      [&] { ParsePly(reinterpret_cast<const std::uint8_t*>(ply.data()), ply.size(), "h.ply"); },
      {"h.ply", "more data than"});
  const std::string list =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uint int vertex_indices\n"
      "end_header\n000000000000\xff\xff\xff\x7f";
  ExpectInputError(
      [&] { ParsePly(reinterpret_cast<const std::uint8_t*>(list.data()), list.size(), "l.ply"); },
      {"l.ply", "byte", "does not fit"});
  std::string pc2("POINTCACHE2\0", 12);
  for (std::uint32_t v : {1u, 0x7fffffffu, 0u, 0x3f800000u, 0x7fffffffu}) {
    for (int i = 0; i < 4; ++i) pc2.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  }
  ExpectInputError(
      [&] { ParsePc2(reinterpret_cast<const std::uint8_t*>(pc2.data()), pc2.size(), "h.pc2"); },
      {"h.pc2", "but the file has 32"});
  // A glTF accessor claiming billions of elements in a small buffer.
  const MeshSequence grid = MakeWavyGrid(2, 2, 2);
  std::string gltf = FormatGltf(grid, false, 30.0);
  const std::string key = "\"count\":9,";
  const auto at = gltf.find(key);
  ASSERT_NE(at, std::string::npos);
  gltf.replace(at, key.size(), "\"count\":4000000000,");
  ExpectInputError(
      [&] { ParseGltf(reinterpret_cast<const std::uint8_t*>(gltf.data()), gltf.size(), "h.gltf"); },
      {"h.gltf", "accessor"});
}

// Found by transfer_mesh_fuzz: a GLB whose length field is below the header size made the JSON
// chunk bound wrap around (unsigned) and the depth check read past the buffer.
TEST(BadInputTest, GlbLengthBelowHeaderSize) {
  const MeshSequence grid = MakeWavyGrid(2, 2, 2);
  std::string glb = FormatGltf(grid, true, 30.0);
  glb[8] = 0;  // length = 0
  glb[9] = glb[10] = glb[11] = 0;
  ExpectInputError(
      [&] {
        ParseGltf(reinterpret_cast<const std::uint8_t*>(glb.data()), glb.size(), "short.glb");
      },
      {"short.glb", "byte 8", "less than the 20-byte header"});
}

// A few bytes of JSON must not expand to gigabytes: long resampled animations, many empty
// morph targets, many primitives sharing one accessor.
TEST(BadInputTest, GltfExpansionIsBounded) {
  MeshSequence grid = MakeWavyGrid(2, 2, 2);
  grid.rate_hz = 0;
  const std::string glb = FormatGltf(grid, true, 1e-6);  // keyframes 1e6 s apart
  MeshReadOptions options;
  options.gltf_sample_rate_hz = 1000;
  ExpectInputError(
      [&] {
        ParseGltf(reinterpret_cast<const std::uint8_t*>(glb.data()), glb.size(), "long.glb",
                  options);
      },
      {"long.glb", "too"});
  std::string many = FormatGltf(grid, false, 30.0);
  const std::string key = "\"targets\":[";
  const auto at = many.find(key);
  ASSERT_NE(at, std::string::npos);
  std::string empty_targets;
  for (int i = 0; i < 200000; ++i) empty_targets += "{},";
  many.insert(at + key.size(), empty_targets);
  MeshReadOptions small;
  small.max_sequence_coordinates = 1 << 20;
  ExpectInputError(
      [&] {
        ParseGltf(reinterpret_cast<const std::uint8_t*>(many.data()), many.size(), "many.gltf",
                  small);
      },
      {"many.gltf", "max_sequence_coordinates"});
}

TEST(BadInputTest, NonFiniteCoordinatesAreNamed) {
  const MeshSequence grid = MakeWavyGrid(2, 2, 2);
  // Binary PLY with an infinite coordinate in vertex 3.
  Eigen::Matrix3Xd p = grid.frames[0];
  p(2, 2) = std::numeric_limits<double>::infinity();
  const std::string ply = FormatPly(grid.topology, p, true);
  ExpectInputError(
      [&] { ParsePly(reinterpret_cast<const std::uint8_t*>(ply.data()), ply.size(), "inf.ply"); },
      {"inf.ply", "vertex 3", "non-finite"});
  const std::string off = FormatOff(grid.topology, p);
  ExpectInputError(
      [&] { ParseOff(reinterpret_cast<const std::uint8_t*>(off.data()), off.size(), "inf.off"); },
      {"inf.off", "line 5", "non-finite"});
  // glTF: NaN in a morph target's buffer.
  MeshSequence nan_grid = grid;
  std::string glb = FormatGltf(nan_grid, true, 30.0);
  // The BIN chunk starts after the JSON chunk; the base positions come first, then indices,
  // then target 0 (3 x 9 floats). Put a NaN into the first float of target 1.
  std::uint32_t json_length;
  std::memcpy(&json_length, &glb[12], 4);
  const std::size_t bin = 20 + json_length + 8;
  const std::size_t target1 = bin + 9 * 12 + grid.topology.NumTriangles() * 12 + 9 * 12;
  const float q = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&glb[target1], &q, 4);
  ExpectInputError(
      [&] { ParseGltf(reinterpret_cast<const std::uint8_t*>(glb.data()), glb.size(), "nan.glb"); },
      {"nan.glb", "morph target 1", "not finite"});
}

TEST(BadInputTest, BrokenFrameInAFolderIsNamed) {
  TempDir dir;
  const MeshSequence grid = MakeWavyGrid(2, 2, 4);
  for (MeshFormat format : {MeshFormat::kObj, MeshFormat::kPly, MeshFormat::kOff}) {
    const fs::path out = dir / MeshFormatName(format);
    WriteMeshSequence(out.string(), grid, format);
    const fs::path victim = out / ("000003." + MeshFormatName(format));
    std::vector<std::uint8_t> bytes = testing::ReadFileBytes(victim);
    bytes.resize(bytes.size() / 2);
    testing::WriteFileBytes(victim, bytes);
    ExpectInputError([&] { ReadMeshSequence(out.string()); }, {"000003"});
  }
}

TEST(BadInputTest, UnknownAndMissingFiles) {
  TempDir dir;
  ExpectInputError([&] { ReadMeshSequence((dir / "x.stl").string()); }, {"x.stl"});
  testing::WriteFileBytes(dir / "x.stl", {1, 2, 3});
  ExpectInputError([&] { ReadMeshSequence((dir / "x.stl").string()); },
                   {"x.stl", "unknown mesh file extension"});
  testing::WriteFileBytes(dir / "empty.glb", {});
  ExpectInputError([&] { ReadMeshSequence((dir / "empty.glb").string()); }, {"empty.glb"});
  testing::WriteFileBytes(dir / "empty.obj", {});
  ExpectInputError([&] { ReadMeshSequence((dir / "empty.obj").string()); },
                   {"empty.obj", "no vertices"});
}

}  // namespace
}  // namespace meshsteer
