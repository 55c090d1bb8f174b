// Synthetic tests of the mesh readers and writers: exact round trips, folder handling, natural
// order, format details, and clear errors.
#include "transfer/mesh_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/testing/testing.h"
#include "transfer/mesh_test_util.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::MakeWavyGrid;
using testing::TempDir;

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

const std::uint8_t* Bytes(const std::string& s) {
  return reinterpret_cast<const std::uint8_t*>(s.data());
}

// Throws-with-message check: the InputError's text must contain every fragment.
template <typename F>
void ExpectInputError(F&& f, const std::vector<std::string>& fragments) {
  try {
    f();
    ADD_FAILURE() << "expected an InputError";
  } catch (const InputError& e) {
    for (const std::string& fragment : fragments) EXPECT_THAT(e.what(), HasSubstr(fragment));
  }
}

double MaxAbsDifference(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b) {
  EXPECT_EQ(a.cols(), b.cols());
  if (a.cols() != b.cols()) return 1e300;
  return a.cols() == 0 ? 0.0 : (a - b).cwiseAbs().maxCoeff();
}

TEST(NaturalLessTest, NumbersCompareByValue) {
  EXPECT_TRUE(NaturalLess("2.obj", "10.obj"));
  EXPECT_FALSE(NaturalLess("10.obj", "2.obj"));
  EXPECT_TRUE(NaturalLess("frame9.ply", "frame10.ply"));
  EXPECT_TRUE(NaturalLess("a.obj", "b.obj"));
  EXPECT_TRUE(NaturalLess("0009.obj", "0010.obj"));
  EXPECT_TRUE(NaturalLess("horse", "horse1"));
  // Equal under the natural order, still a strict total order.
  EXPECT_NE(NaturalLess("01.obj", "1.obj"), NaturalLess("1.obj", "01.obj"));
  EXPECT_FALSE(NaturalLess("1.obj", "1.obj"));
  std::vector<std::string> names = {"10.obj", "1.obj", "2.obj", "b1.obj", "a20.obj", "a3.obj"};
  std::sort(names.begin(), names.end(), NaturalLess);
  EXPECT_EQ(names,
            (std::vector<std::string>{"1.obj", "2.obj", "10.obj", "a3.obj", "a20.obj", "b1.obj"}));
}

TEST(MeshFormatTest, Names) {
  EXPECT_EQ(MeshFormatFromPath("a/b/Horse.GLB"), MeshFormat::kGltf);
  EXPECT_EQ(MeshFormatFromPath("x.gltf"), MeshFormat::kGltf);
  EXPECT_EQ(MeshFormatFromPath("x.pc2"), MeshFormat::kPc2);
  EXPECT_EQ(MeshFormatFromPath("x.Obj"), MeshFormat::kObj);
  EXPECT_EQ(MeshFormatFromPath("x.stl"), std::nullopt);
  EXPECT_EQ(MeshFormatFromPath("folder"), std::nullopt);
  for (MeshFormat f : {MeshFormat::kObj, MeshFormat::kPly, MeshFormat::kOff, MeshFormat::kGltf,
                       MeshFormat::kPc2}) {
    EXPECT_EQ(MeshFormatFromName(MeshFormatName(f)), f);
  }
}

TEST(MeshReadOptionsTest, Check) {
  EXPECT_EQ(MeshReadOptions{}.Check(), "");
  MeshReadOptions options;
  options.rate_hz = -1;
  EXPECT_NE(options.Check(), "");
  options = {};
  options.base_mesh = "rest.pc2";
  EXPECT_NE(options.Check(), "");
  MeshWriteOptions write;
  write.default_rate_hz = 0;
  EXPECT_NE(write.Check(), "");
}

// ---- single files -------------------------------------------------------------------------

class SingleFileTest : public ::testing::TestWithParam<std::string> {};

TEST_P(SingleFileTest, RoundTripIsExactAndKeepsPolygons) {
  TempDir dir;
  const MeshSequence grid = MakeWavyGrid();
  PolygonMesh mesh{grid.topology, grid.frames[3]};
  const fs::path path = dir / ("mesh." + GetParam());
  WriteMesh(path.string(), mesh);
  const PolygonMesh back = ReadMesh(path.string());
  EXPECT_EQ(back.topology, mesh.topology);
  EXPECT_EQ(back.positions, mesh.positions);  // bit-exact
  // Not overwritten unless asked.
  ExpectInputError([&] { WriteMesh(path.string(), mesh); }, {"exists"});
  MeshWriteOptions overwrite;
  overwrite.overwrite = true;
  EXPECT_NO_THROW(WriteMesh(path.string(), mesh, std::nullopt, overwrite));
  // As a one-frame sequence.
  const MeshSequence sequence = ReadMeshSequence(path.string());
  EXPECT_EQ(sequence.num_frames(), 1);
  EXPECT_EQ(sequence.frame_names, std::vector<std::string>{"mesh"});
}

INSTANTIATE_TEST_SUITE_P(Formats, SingleFileTest, ::testing::Values("obj", "ply", "off"));

TEST(PlyTest, AsciiRoundTripIsExact) {
  const MeshSequence grid = MakeWavyGrid();
  const std::string text = FormatPly(grid.topology, grid.frames[1], /*binary=*/false);
  const PolygonMesh back = ParsePly(Bytes(text), text.size(), "grid.ply");
  EXPECT_EQ(back.topology, grid.topology);
  EXPECT_EQ(back.positions, grid.frames[1]);
}

TEST(PlyTest, BigEndianExtraPropertiesAndElements) {
  // Two triangles; vertex has float x y z, a uchar colour and a double confidence; an 'edge'
  // element and a face 'flags' property must be skipped.
  std::string ply =
      "ply\r\nformat binary_big_endian 1.0\r\ncomment test\r\nelement vertex 4\r\n"
      "property float x\r\nproperty float y\r\nproperty float z\r\nproperty uchar red\r\n"
      "property double confidence\r\nelement face 2\r\nproperty uchar flags\r\n"
      "property list uchar uint vertex_indices\r\nelement edge 1\r\nproperty int vertex1\r\n"
      "property int vertex2\r\nend_header\n";
  auto be32 = [&](std::uint32_t u) {
    for (int i = 3; i >= 0; --i) ply.push_back(static_cast<char>((u >> (8 * i)) & 0xff));
  };
  auto bef = [&](float f) {
    std::uint32_t u;
    std::memcpy(&u, &f, 4);
    be32(u);
  };
  auto bed = [&](double d) {
    std::uint64_t u;
    std::memcpy(&u, &d, 8);
    for (int i = 7; i >= 0; --i) ply.push_back(static_cast<char>((u >> (8 * i)) & 0xff));
  };
  const float xyz[4][3] = {{0, 0, 0}, {1.5f, 0, 0}, {0, 2.25f, 0}, {1, 1, -0.125f}};
  for (const auto& v : xyz) {
    bef(v[0]);
    bef(v[1]);
    bef(v[2]);
    ply.push_back('\x07');
    bed(0.5);
  }
  for (const auto& f : {std::array<std::uint32_t, 3>{0, 1, 2}, {1, 3, 2}}) {
    ply.push_back('\x01');  // flags
    ply.push_back('\x03');
    for (std::uint32_t i : f) be32(i);
  }
  be32(0);
  be32(1);
  const PolygonMesh mesh = ParsePly(Bytes(ply), ply.size(), "be.ply");
  ASSERT_EQ(mesh.positions.cols(), 4);
  EXPECT_EQ(mesh.positions(1, 2), 2.25);
  EXPECT_EQ(mesh.positions(2, 3), -0.125);
  EXPECT_EQ(mesh.topology.Triangles(), (Eigen::Matrix3Xi(3, 2) << 0, 1, 1, 3, 2, 2).finished());
}

TEST(ObjTest, IndexFormsCommentsAndIgnoredLines) {
  const std::string obj =
      "# comment\nmtllib x.mtl\no thing\nv 0 0 0\nv 1 0 0 1.0\nv 0 1 0 0.5 0.5 0.5\n"
      "vt 0 0\nvt 1 0\nvn 0 0 1\ng group\nusemtl m\ns off\n"
      "f 1/1/1 2/2/1 3//1\nv +1 1 0\r\nf -4 -2 -1\nl 1 2\n";
  const PolygonMesh mesh = ParseObj(Bytes(obj), obj.size(), "forms.obj");
  EXPECT_EQ(mesh.positions.cols(), 4);
  EXPECT_EQ(mesh.topology.num_faces(), 2);
  EXPECT_EQ(mesh.topology.FaceVertex(1, 0), 0);
  EXPECT_EQ(mesh.topology.FaceVertex(1, 1), 2);
  EXPECT_EQ(mesh.topology.FaceVertex(1, 2), 3);
  EXPECT_EQ(mesh.positions(0, 3), 1.0);
}

TEST(ObjTest, ErrorsNameTheLine) {
  auto parse = [](const std::string& text) {
    return [text] { ParseObj(Bytes(text), text.size(), "bad.obj"); };
  };
  ExpectInputError(parse("v 0 0 0\nv 1 0 0\nf 1 2\n"), {"bad.obj", "line 3", "2 vertices"});
  ExpectInputError(parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"), {"line 4", "index 4"});
  ExpectInputError(parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n"), {"line 4", "index 0"});
  ExpectInputError(parse("v 0 0\n"), {"line 1", "fewer than 3"});
  ExpectInputError(parse("v 0 x 0\n"), {"line 1", "'x'"});
  ExpectInputError(parse("\n\nv 0 nan 0\n"), {"line 3", "non-finite"});
  ExpectInputError(parse("v 0 1e999 0\n"), {"line 1", "non-finite"});
  ExpectInputError(parse("v 0 inf 0\n"), {"line 1", "non-finite"});
  ExpectInputError(parse("# nothing\n"), {"no vertices"});
  ExpectInputError(parse("v 0 0 0\nf 1 1 a\n"), {"line 2", "'a'"});
}

TEST(OffTest, VariantsAndComments) {
  const std::string off =
      "# leading comment\nCOFF 4 2 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255 # c\n\n"
      "0 1 0 0 0 255 255\n1 1 0 9 9 9 9\n3 0 1 2 1 0 0\n4 1 3 2 0\n";
  const PolygonMesh mesh = ParseOff(Bytes(off), off.size(), "c.off");
  EXPECT_EQ(mesh.positions.cols(), 4);
  EXPECT_EQ(mesh.topology.num_faces(), 2);
  EXPECT_EQ(mesh.topology.FaceSize(1), 4);
  ExpectInputError(
      [] {
        const std::string text = "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n";
        ParseOff(Bytes(text), text.size(), "range.off");
      },
      {"range.off", "line 6", "[0, 3)"});
  ExpectInputError(
      [] {
        const std::string text = "4OFF\n";
        ParseOff(Bytes(text), text.size(), "4d.off");
      },
      {"unsupported OFF variant"});
  ExpectInputError(
      [] {
        const std::string text = "OFF\n100000000 1 0\n0 0 0\n";
        ParseOff(Bytes(text), text.size(), "huge.off");
      },
      {"huge.off", "bytes follow"});
}

// ---- folders ------------------------------------------------------------------------------

class FolderTest : public ::testing::TestWithParam<MeshFormat> {};

TEST_P(FolderTest, RoundTripIsExact) {
  TempDir dir;
  const MeshSequence grid = MakeWavyGrid(4, 3, 12);
  const fs::path out = dir / "frames";
  WriteMeshSequence(out.string(), grid, GetParam());
  const std::string ext = "." + MeshFormatName(GetParam());
  EXPECT_TRUE(fs::exists(out / ("000001" + ext)));
  EXPECT_TRUE(fs::exists(out / ("000012" + ext)));
  MeshReadOptions options;
  options.rate_hz = 25;
  const MeshSequence back = ReadMeshSequence(out.string(), options);
  ASSERT_EQ(back.num_frames(), 12);
  EXPECT_EQ(back.topology, grid.topology);
  for (int f = 0; f < 12; ++f) EXPECT_EQ(back.frames[f], grid.frames[f]) << "frame " << f;
  EXPECT_EQ(back.frame_names.front(), "000001");
  EXPECT_EQ(back.rate_hz, 25.0);
  EXPECT_FALSE(back.rest.has_value());
  // Nothing but the folder was created (no temporary siblings left).
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST_P(FolderTest, ReplacesOnlyItsOwnOutput) {
  TempDir dir;
  const MeshSequence grid = MakeWavyGrid(2, 2, 3);
  const fs::path out = dir / "frames";
  WriteMeshSequence(out.string(), grid, GetParam());
  ExpectInputError([&] { WriteMeshSequence(out.string(), grid, GetParam()); }, {"not empty"});
  MeshWriteOptions overwrite;
  overwrite.overwrite = true;
  const MeshSequence shorter = MakeWavyGrid(2, 2, 2);
  WriteMeshSequence(out.string(), shorter, GetParam(), overwrite);
  EXPECT_EQ(ReadMeshSequence(out.string()).num_frames(), 2);  // old frame 3 is gone
  WriteText(out / "notes.txt", "mine");
  ExpectInputError([&] { WriteMeshSequence(out.string(), grid, GetParam(), overwrite); },
                   {"notes.txt", "not replacing"});
  EXPECT_TRUE(fs::exists(out / "notes.txt"));
}

INSTANTIATE_TEST_SUITE_P(Formats, FolderTest,
                         ::testing::Values(MeshFormat::kObj, MeshFormat::kPly, MeshFormat::kOff),
                         [](const auto& info) { return MeshFormatName(info.param); });

TEST(FolderReadTest, NaturalOrder) {
  TempDir dir;
  const MeshSequence grid = MakeWavyGrid(2, 2, 1);
  for (int i : {10, 2, 1, 33}) {
    PolygonMesh mesh{grid.topology, grid.frames[0]};
    mesh.positions.row(0).array() += i;
    WriteMesh((dir / (std::to_string(i) + ".obj")).string(), mesh);
  }
  WriteText(dir / ".hidden.obj", "garbage");  // hidden files are ignored
  WriteText(dir / "readme.txt", "not a frame");
  const MeshSequence sequence = ReadMeshSequence(dir.path().string());
  ASSERT_EQ(sequence.num_frames(), 4);
  EXPECT_EQ(sequence.frame_names, (std::vector<std::string>{"1", "2", "10", "33"}));
  EXPECT_NEAR(sequence.frames[2](0, 0) - grid.frames[0](0, 0), 10.0, 1e-12);
}

TEST(FolderReadTest, MixedTopologyNamesTheFile) {
  TempDir dir;
  const MeshSequence grid = MakeWavyGrid(2, 2, 3);
  WriteMeshSequence((dir / "seq").string(), grid, MeshFormat::kObj);
  // Frame 3 with one face changed.
  PolygonMesh changed{grid.topology, grid.frames[2]};
  std::swap(changed.topology.face_vertices[1], changed.topology.face_vertices[2]);
  MeshWriteOptions overwrite;
  overwrite.overwrite = true;
  WriteMesh((dir / "seq" / "000003.obj").string(), changed, std::nullopt, overwrite);
  ExpectInputError([&] { ReadMeshSequence((dir / "seq").string()); },
                   {"000003.obj", "frame 3", "face 1", "as in 000001.obj"});
  // Frame 2 with one vertex fewer.
  PolygonMesh fewer{MeshTopology{}, grid.frames[1].leftCols(8)};
  WriteMesh((dir / "seq" / "000002.obj").string(), fewer, std::nullopt, overwrite);
  ExpectInputError([&] { ReadMeshSequence((dir / "seq").string()); },
                   {"000002.obj", "8 vertices, expected 9"});
}

TEST(FolderReadTest, EmptyAndMixedFolders) {
  TempDir dir;
  ExpectInputError([&] { ReadMeshSequence(dir.path().string()); }, {"no .obj"});
  const MeshSequence grid = MakeWavyGrid(2, 2, 1);
  WriteMesh((dir / "a.obj").string(), {grid.topology, grid.frames[0]});
  WriteMesh((dir / "b.ply").string(), {grid.topology, grid.frames[0]});
  ExpectInputError([&] { ReadMeshSequence(dir.path().string()); }, {"several formats", "1 obj"});
  MeshReadOptions options;
  options.format = MeshFormat::kPly;
  EXPECT_EQ(ReadMeshSequence(dir.path().string(), options).num_frames(), 1);
  ExpectInputError([&] { ReadMeshSequence((dir / "missing").string()); }, {"no such file"});
}

TEST(FolderReadTest, BaseMeshGivesRestPoseAndMustMatch) {
  TempDir dir;
  const MeshSequence grid = MakeWavyGrid(3, 2, 4);
  WriteMeshSequence((dir / "seq").string(), grid, MeshFormat::kPly);
  PolygonMesh rest{grid.topology, grid.frames[0] * 2.0};
  WriteMesh((dir / "rest.obj").string(), rest);
  MeshReadOptions options;
  options.base_mesh = (dir / "rest.obj").string();
  const MeshSequence sequence = ReadMeshSequence((dir / "seq").string(), options);
  ASSERT_TRUE(sequence.rest.has_value());
  EXPECT_EQ(*sequence.rest, rest.positions);
  EXPECT_EQ(&sequence.RestOrFirstFrame(), &*sequence.rest);
  // A base mesh with different faces is refused.
  PolygonMesh other = rest;
  other.topology.face_vertices[0] = 5;
  WriteMesh((dir / "other.obj").string(), other);
  options.base_mesh = (dir / "other.obj").string();
  ExpectInputError([&] { ReadMeshSequence((dir / "seq").string(), options); },
                   {"other.obj", "face 1"});
}

// ---- glTF ---------------------------------------------------------------------------------

TEST(GltfTest, GlbRoundTripWithinFloatPrecision) {
  TempDir dir;
  const MeshSequence grid = MakeWavyGrid(5, 4, 9);
  for (const char* name : {"grid.glb", "grid.gltf"}) {
    const fs::path path = dir / name;
    WriteMeshSequence(path.string(), grid, MeshFormat::kGltf);
    const MeshSequence back = ReadMeshSequence(path.string());
    ASSERT_EQ(back.num_frames(), grid.num_frames()) << name;
    EXPECT_EQ(back.topology.Triangles(), grid.topology.Triangles());
    EXPECT_TRUE(back.topology.IsTriangleMesh());
    EXPECT_EQ(back.rate_hz, 25.0);
    for (int f = 0; f < grid.num_frames(); ++f) {
      EXPECT_LT(MaxAbsDifference(back.frames[f], grid.frames[f]), 1e-7) << name << " frame " << f;
    }
    ASSERT_TRUE(back.rest.has_value());
    EXPECT_LT(MaxAbsDifference(*back.rest, grid.frames[0]), 1e-7);
    EXPECT_THAT(back.description, HasSubstr("9 morph targets"));
  }
}

TEST(GltfTest, RestPoseIsTheBaseMesh) {
  MeshSequence grid = MakeWavyGrid(3, 3, 4);
  grid.rest = grid.frames[0];
  grid.rest->row(2).setZero();
  grid.frame_names = {"a", "b", "c", "d"};
  const std::string glb = FormatGltf(grid, true, 30.0);
  const MeshSequence back = ParseGltf(Bytes(glb), glb.size(), "rest.glb");
  ASSERT_TRUE(back.rest.has_value());
  EXPECT_LT(MaxAbsDifference(*back.rest, *grid.rest), 1e-7);
  for (int f = 0; f < 4; ++f) EXPECT_LT(MaxAbsDifference(back.frames[f], grid.frames[f]), 1e-7);
  // Without its animation, the same file gives one frame per morph target, named.
  MeshReadOptions no_animation;
  no_animation.gltf_animation = -1;
  const MeshSequence targets = ParseGltf(Bytes(glb), glb.size(), "rest.glb", no_animation);
  EXPECT_EQ(targets.frame_names, grid.frame_names);
  EXPECT_EQ(targets.rate_hz, 0.0);
  for (int f = 0; f < 4; ++f) EXPECT_LT(MaxAbsDifference(targets.frames[f], grid.frames[f]), 1e-7);
}

TEST(GltfTest, UnknownRateUsesTheDefault) {
  MeshSequence grid = MakeWavyGrid(2, 2, 3);
  grid.rate_hz = 0;
  const std::string glb = FormatGltf(grid, true, 60.0);
  EXPECT_EQ(ParseGltf(Bytes(glb), glb.size(), "x.glb").rate_hz, 60.0);
}

TEST(GltfTest, ResamplingInterpolatesLinearly) {
  const MeshSequence grid = MakeWavyGrid(3, 2, 4);  // keyframes at 0, 0.04, 0.08, 0.12 s
  const std::string glb = FormatGltf(grid, true, 30.0);
  MeshReadOptions options;
  options.gltf_sample_rate_hz = 50;  // twice the frame rate
  const MeshSequence fine = ParseGltf(Bytes(glb), glb.size(), "x.glb", options);
  ASSERT_EQ(fine.num_frames(), 7);
  EXPECT_EQ(fine.rate_hz, 50.0);
  EXPECT_LT(MaxAbsDifference(fine.frames[2], grid.frames[1]), 1e-6);
  EXPECT_LT(MaxAbsDifference(fine.frames[3], 0.5 * (grid.frames[1] + grid.frames[2])), 1e-6);
}

// Edits our own glTF JSON output.
std::string EditGltfJson(const MeshSequence& sequence,
                         const std::function<void(nlohmann::json*)>& edit) {
  nlohmann::json json = nlohmann::json::parse(FormatGltf(sequence, false, 30.0));
  edit(&json);
  return json.dump();
}

TEST(GltfTest, NodeTransformIsApplied) {
  const MeshSequence grid = MakeWavyGrid(2, 2, 2);
  const std::string text = EditGltfJson(grid, [](nlohmann::json* j) {
    (*j)["nodes"][0]["translation"] = {1.0, 2.0, 3.0};
    (*j)["nodes"][0]["scale"] = {2.0, 2.0, 2.0};
  });
  const MeshSequence back = ParseGltf(Bytes(text), text.size(), "moved.gltf");
  const Eigen::Matrix3Xd expected =
      (2.0 * grid.frames[1]).colwise() + Eigen::Vector3d(1.0, 2.0, 3.0);
  EXPECT_LT(MaxAbsDifference(back.frames[1], expected), 1e-6);
}

TEST(GltfTest, StepAndCubicSplineSamplers) {
  const MeshSequence grid = MakeWavyGrid(2, 2, 3);
  const std::string step = EditGltfJson(grid, [](nlohmann::json* j) {
    (*j)["animations"][0]["samplers"][0]["interpolation"] = "STEP";
  });
  MeshReadOptions options;
  options.gltf_sample_rate_hz = 50;
  const MeshSequence stepped = ParseGltf(Bytes(step), step.size(), "step.gltf", options);
  ASSERT_EQ(stepped.num_frames(), 5);
  EXPECT_LT(MaxAbsDifference(stepped.frames[1], grid.frames[0]), 1e-6);
  const std::string bad = EditGltfJson(grid, [](nlohmann::json* j) {
    (*j)["animations"][0]["samplers"][0]["interpolation"] = "CUBICSPLINE";
  });
  // CUBICSPLINE needs 3 values per target and keyframe: our 1-per-key output is refused.
  ExpectInputError([&] { ParseGltf(Bytes(bad), bad.size(), "cubic.gltf"); },
                   {"cubic.gltf", "expected 27"});
}

TEST(GltfTest, WeldMergesDuplicatedVertices) {
  // Duplicate every vertex of a grid (as glTF exporters do for flat shading).
  const MeshSequence grid = MakeWavyGrid(2, 2, 3);
  MeshSequence doubled;
  const int n = grid.num_vertices();
  for (const Eigen::Matrix3Xd& frame : grid.frames) {
    Eigen::Matrix3Xd d(3, 2 * n);
    d << frame, frame;
    doubled.frames.push_back(d);
  }
  for (int f = 0; f < grid.topology.num_faces(); ++f) {
    std::vector<int> face(grid.topology.FaceBegin(f),
                          grid.topology.FaceBegin(f) + grid.topology.FaceSize(f));
    if (f % 2 == 1) {
      for (int& v : face) v += n;
    }
    doubled.topology.AddFace(face.data(), static_cast<int>(face.size()));
  }
  doubled.rate_hz = 25;
  const std::string glb = FormatGltf(doubled, true, 30.0);
  MeshReadOptions weld;
  weld.gltf_weld_vertices = true;
  const MeshSequence welded = ParseGltf(Bytes(glb), glb.size(), "dup.glb", weld);
  EXPECT_EQ(welded.num_vertices(), n);
  EXPECT_EQ(welded.topology.Triangles(), grid.topology.Triangles());
  EXPECT_LT(MaxAbsDifference(welded.frames[2], grid.frames[2]), 1e-7);
  EXPECT_THAT(welded.description, HasSubstr("18 vertices (9 distinct positions, welded to 9)"));
}

TEST(GltfTest, ExternalBuffers) {
  TempDir dir;
  const MeshSequence grid = MakeWavyGrid(2, 2, 2);
  // Move the embedded buffer to grid.bin.
  std::string bin;
  const std::string text = EditGltfJson(grid, [&](nlohmann::json* j) {
    const std::string uri = (*j)["buffers"][0]["uri"];
    const std::string b64 = uri.substr(uri.find(',') + 1);
    // Decode the base64 data URI.
    static const std::string kTable =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::uint32_t acc = 0;
    int bits = 0;
    for (char c : b64) {
      if (c == '=') break;
      acc = (acc << 6) | static_cast<std::uint32_t>(kTable.find(c));
      bits += 6;
      if (bits >= 8) {
        bits -= 8;
        bin.push_back(static_cast<char>((acc >> bits) & 0xff));
      }
    }
    (*j)["buffers"][0]["uri"] = "grid.bin";
  });
  WriteText(dir / "grid.gltf", text);
  WriteText(dir / "grid.bin", bin);
  const MeshSequence back = ReadMeshSequence((dir / "grid.gltf").string());
  EXPECT_LT(MaxAbsDifference(back.frames[1], grid.frames[1]), 1e-7);
  // From memory there is no folder to find grid.bin in.
  ExpectInputError([&] { ParseGltf(Bytes(text), text.size(), "mem.gltf"); },
                   {"mem.gltf", "refused"});
}

TEST(GltfTest, PointSetWithoutFaces) {
  MeshSequence points = MakeWavyGrid(2, 2, 2);
  points.topology.Clear();
  const std::string glb = FormatGltf(points, true, 30.0);
  const MeshSequence back = ParseGltf(Bytes(glb), glb.size(), "points.glb");
  EXPECT_TRUE(back.topology.empty());
  EXPECT_LT(MaxAbsDifference(back.frames[1], points.frames[1]), 1e-7);
}

TEST(GltfTest, DeepJsonIsRefused) {
  const std::string text =
      "{\"asset\":{\"version\":\"2.0\"},\"extras\":" + std::string(100000, '[') +
      std::string(100000, ']') + "}";
  ExpectInputError([&] { ParseGltf(Bytes(text), text.size(), "deep.gltf"); },
                   {"deep.gltf", "nested deeper"});
}

// ---- PC2 ----------------------------------------------------------------------------------

TEST(Pc2Test, RoundTripWithBaseMesh) {
  TempDir dir;
  const MeshSequence grid = MakeWavyGrid(4, 4, 6);
  WriteMeshSequence((dir / "grid.pc2").string(), grid, MeshFormat::kPc2);
  EXPECT_EQ(fs::file_size(dir / "grid.pc2"), 32u + 12u * 25u * 6u);
  WriteMesh((dir / "base.obj").string(), {grid.topology, grid.frames[0]});
  MeshReadOptions options;
  options.base_mesh = (dir / "base.obj").string();
  options.rate_hz = 25;
  const MeshSequence back = ReadMeshSequence((dir / "grid.pc2").string(), options);
  EXPECT_EQ(back.topology, grid.topology);
  EXPECT_EQ(back.rate_hz, 25.0);
  ASSERT_EQ(back.num_frames(), 6);
  for (int f = 0; f < 6; ++f) EXPECT_LT(MaxAbsDifference(back.frames[f], grid.frames[f]), 1e-7);
  // Without a base mesh: a point set, and the description says so.
  const MeshSequence points = ReadMeshSequence((dir / "grid.pc2").string());
  EXPECT_TRUE(points.topology.empty());
  EXPECT_THAT(points.description, HasSubstr("no faces"));
  // A base mesh of another size is refused.
  const MeshSequence small = MakeWavyGrid(2, 2, 1);
  WriteMesh((dir / "small.obj").string(), {small.topology, small.frames[0]});
  options.base_mesh = (dir / "small.obj").string();
  ExpectInputError([&] { ReadMeshSequence((dir / "grid.pc2").string(), options); },
                   {"small.obj", "9 vertices", "25"});
}

TEST(Pc2Test, HeaderIsCheckedAgainstTheFileSize) {
  const MeshSequence grid = MakeWavyGrid(2, 2, 2);
  std::string pc2 = FormatPc2(grid);
  pc2[16] = '\xff';  // numPoints = 255 + ...
  ExpectInputError([&] { ParsePc2(Bytes(pc2), pc2.size(), "bad.pc2"); },
                   {"bad.pc2", "byte 32", "but the file has"});
  std::string truncated = FormatPc2(grid).substr(0, 40);
  ExpectInputError([&] { ParsePc2(Bytes(truncated), truncated.size(), "t.pc2"); }, {"t.pc2"});
  std::string nan = FormatPc2(grid);
  const float q = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&nan[32 + 12 * 9 + 4], &q, 4);  // frame 2, vertex 0, y
  ExpectInputError([&] { ParsePc2(Bytes(nan), nan.size(), "nan.pc2"); },
                   {"nan.pc2", "byte 144", "frame 2, vertex 0"});
}

TEST(WriteTest, InvalidSequenceLeavesNothingBehind) {
  TempDir dir;
  MeshSequence grid = MakeWavyGrid(2, 2, 3);
  grid.frames[1](0, 0) = std::nan("");
  for (MeshFormat format : {MeshFormat::kObj, MeshFormat::kGltf, MeshFormat::kPc2}) {
    ExpectInputError([&] { WriteMeshSequence((dir / "out").string(), grid, format); }, {"frame 2"});
  }
  MeshSequence huge = MakeWavyGrid(2, 2, 3);
  huge.frames[2](1, 1) = 1e300;  // fine for OBJ, not for float32 formats
  ExpectInputError([&] { WriteMeshSequence((dir / "out.pc2").string(), huge, MeshFormat::kPc2); },
                   {"frame 3", "float32"});
  ExpectInputError([&] { WriteMeshSequence((dir / "out.glb").string(), huge, MeshFormat::kGltf); },
                   {"frame 3", "float32"});
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

}  // namespace
}  // namespace meshsteer
