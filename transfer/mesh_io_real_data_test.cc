// Real data (../shared/data; every test skips cleanly without it): the Sumner horse gallop
// (48 OBJ frames, unpacked from its .tar.xz into a temporary folder) and the three.js
// Horse.glb. Facts checked are those of shared/data/README.md. OpenMesh (an independent
// reader) cross-checks the OBJ/PLY files we read and write.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "core/error.h"
#include "tests/testing/testing.h"
#include "transfer/mesh_io.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::TempDir;

constexpr char kHorseArchive[] = "sumner-horse-gallop/horse-gallop-obj.tar.xz";
constexpr char kHorseReference[] = "sumner-horse-gallop/horse-gallop-reference.obj";
constexpr char kThreeHorse[] = "threejs-horse-morph/Horse.glb";

// The horse-gallop folder, unpacked once per test program (removed at exit); empty if the
// archive is absent or cannot be unpacked.
const fs::path& HorseFolder() {
  static std::unique_ptr<TempDir> dir;
  static fs::path folder;
  static bool done = false;
  if (!done) {
    done = true;
    const fs::path archive = testing::SharedDataPath(kHorseArchive);
    if (!archive.empty()) {
      dir = std::make_unique<TempDir>();
      const std::string command = std::string("\"") + MESHSTEER_CMAKE_COMMAND + "\" -E chdir \"" +
                                  dir->path().string() + "\" \"" + MESHSTEER_CMAKE_COMMAND +
                                  "\" -E tar xf \"" + archive.string() + "\"";
      if (std::system(command.c_str()) == 0 && fs::is_directory(dir->path() / "horse-gallop")) {
        folder = dir->path() / "horse-gallop";
      }
    }
  }
  return folder;
}

#define REQUIRE_HORSE_FOLDER(var)                                  \
  MESHSTEER_REQUIRE_SHARED_DATA(var##_reference, kHorseReference); \
  MESHSTEER_REQUIRE_SHARED_DATA(var##_archive, kHorseArchive);     \
  const fs::path var = HorseFolder();                              \
  ASSERT_FALSE(var.empty()) << "could not unpack " << var##_archive << " with cmake -E tar"

const MeshSequence& Horse() {
  static const MeshSequence sequence = [] {
    MeshReadOptions options;
    options.base_mesh = testing::SharedDataPath(kHorseReference).string();
    return ReadMeshSequence(HorseFolder().string(), options);
  }();
  return sequence;
}

double MaxAbsDifference(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b) {
  if (a.cols() != b.cols()) return 1e300;
  return (a - b).cwiseAbs().maxCoeff();
}

// Max over frames of the largest coordinate difference.
double MaxSequenceDifference(const MeshSequence& a, const MeshSequence& b) {
  EXPECT_EQ(a.num_frames(), b.num_frames());
  double worst = 0;
  for (int f = 0; f < std::min(a.num_frames(), b.num_frames()); ++f) {
    worst = std::max(worst, MaxAbsDifference(a.frames[f], b.frames[f]));
  }
  return worst;
}

TEST(SumnerHorseTest, LoadsWithTheDocumentedFacts) {
  REQUIRE_HORSE_FOLDER(folder);
  const MeshSequence& horse = Horse();
  EXPECT_EQ(horse.num_frames(), 48);
  EXPECT_EQ(horse.num_vertices(), 8431);
  EXPECT_EQ(horse.topology.num_faces(), 16843);
  EXPECT_TRUE(horse.topology.IsTriangleMesh());
  EXPECT_EQ(horse.frame_names.front(), "0001");
  EXPECT_EQ(horse.frame_names.back(), "0048");
  // The 24-frame cycle repeats: these pairs are bit-identical.
  for (int f : {12, 13, 24}) {
    EXPECT_EQ(horse.frames[f - 1], horse.frames[f + 24 - 1]) << "frames " << f << "/" << f + 24;
  }
  EXPECT_NE(horse.frames[0], horse.frames[1]);
  ASSERT_TRUE(horse.rest.has_value());
  const double diagonal = BoundingBoxDiagonal(*horse.rest);
  std::cout << "Sumner horse: " << horse.num_frames() << " frames, " << horse.num_vertices()
            << " vertices, " << horse.topology.num_faces() << " triangles, rest bbox diagonal "
            << diagonal << "\n";
  EXPECT_NEAR(diagonal, 2.3377, 5e-5);
}

// OpenMesh with double-precision points, as an independent reader.
struct DoubleTraits : public OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
};
using OpenMeshPoly = OpenMesh::PolyMesh_ArrayKernelT<DoubleTraits>;

void ExpectOpenMeshAgrees(const fs::path& file, const MeshTopology& topology,
                          const Eigen::Matrix3Xd& positions, double tolerance) {
  OpenMeshPoly mesh;
  ASSERT_TRUE(OpenMesh::IO::read_mesh(mesh, file.string())) << file;
  ASSERT_EQ(static_cast<int>(mesh.n_vertices()), positions.cols()) << file;
  ASSERT_EQ(static_cast<int>(mesh.n_faces()), topology.num_faces()) << file;
  double worst = 0;
  for (const auto vh : mesh.vertices()) {
    const auto p = mesh.point(vh);
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(p[c] - positions(c, vh.idx())));
  }
  EXPECT_LE(worst, tolerance) << file;
  int mismatched = 0;
  for (const auto fh : mesh.faces()) {
    std::vector<int> ids;
    for (const auto vh : mesh.fv_range(fh)) ids.push_back(vh.idx());
    const int f = fh.idx();
    // OpenMesh may start a face at another corner: compare as cyclic sequences.
    bool same = static_cast<int>(ids.size()) == topology.FaceSize(f);
    if (same) {
      const int n = topology.FaceSize(f);
      same = false;
      for (int s = 0; s < n && !same; ++s) {
        bool all = true;
        for (int k = 0; k < n && all; ++k) all = ids[(k + s) % n] == topology.FaceVertex(f, k);
        same = all;
      }
    }
    if (!same) ++mismatched;
  }
  EXPECT_EQ(mismatched, 0) << file;
}

TEST(SumnerHorseTest, OpenMeshReadsTheSameAndReadsOurOutput) {
  REQUIRE_HORSE_FOLDER(folder);
  const MeshSequence& horse = Horse();
  // OpenMesh 9.0's readers parse coordinates as float even into double points: agreement is
  // to float precision (|x| < 1.3, so 2^-23 * 1.3 < 2e-7).
  constexpr double kFloat = 2e-7;
  ExpectOpenMeshAgrees(folder / "0001.obj", horse.topology, horse.frames[0], kFloat);
  TempDir dir;
  MeshSequence two = horse;
  two.frames.resize(2);
  two.frame_names.clear();
  WriteMeshSequence((dir / "obj").string(), two, MeshFormat::kObj);
  ExpectOpenMeshAgrees(dir / "obj" / "000002.obj", horse.topology, horse.frames[1], kFloat);
  WriteMeshSequence((dir / "ply").string(), two, MeshFormat::kPly);
  ExpectOpenMeshAgrees(dir / "ply" / "000002.ply", horse.topology, horse.frames[1], kFloat);
  WriteMeshSequence((dir / "off").string(), two, MeshFormat::kOff);
  ExpectOpenMeshAgrees(dir / "off" / "000002.off", horse.topology, horse.frames[1], kFloat);
}

TEST(SumnerHorseTest, RoundTrips) {
  REQUIRE_HORSE_FOLDER(folder);
  const MeshSequence& horse = Horse();
  const double diagonal = BoundingBoxDiagonal(*horse.rest);
  TempDir dir;
  // OBJ and PLY folders: exact.
  for (MeshFormat format : {MeshFormat::kObj, MeshFormat::kPly}) {
    const fs::path out = dir / MeshFormatName(format);
    WriteMeshSequence(out.string(), horse, format);
    const MeshSequence back = ReadMeshSequence(out.string());
    EXPECT_EQ(back.topology, horse.topology);
    EXPECT_EQ(MaxSequenceDifference(back, horse), 0.0) << MeshFormatName(format);
  }
  // glTF: float32, within float precision of the coordinates (|x| < 1.3 here).
  {
    const fs::path out = dir / "horse.glb";
    WriteMeshSequence(out.string(), horse, MeshFormat::kGltf);
    const MeshSequence back = ReadMeshSequence(out.string());
    EXPECT_EQ(back.topology, horse.topology);
    const double error = MaxSequenceDifference(back, horse);
    std::cout << "glb round trip: " << fs::file_size(out) << " bytes, max error " << error << " ("
              << 100 * error / diagonal << " % of the diagonal)\n";
    EXPECT_LT(error, 2e-7);
    ASSERT_TRUE(back.rest.has_value());
    EXPECT_LT(MaxAbsDifference(*back.rest, *horse.rest), 2e-7);
  }
  // PC2 with the reference as base mesh.
  {
    const fs::path out = dir / "horse.pc2";
    WriteMeshSequence(out.string(), horse, MeshFormat::kPc2);
    MeshReadOptions options;
    options.base_mesh = testing::SharedDataPath(kHorseReference).string();
    const MeshSequence back = ReadMeshSequence(out.string(), options);
    EXPECT_EQ(back.topology, horse.topology);
    const double error = MaxSequenceDifference(back, horse);
    std::cout << "pc2 round trip: max error " << error << "\n";
    EXPECT_LT(error, 1e-7);
  }
}

TEST(ThreeJsHorseTest, MorphTargetsAndAnimation) {
  MESHSTEER_REQUIRE_SHARED_DATA(glb, kThreeHorse);
  const MeshSequence horse = ReadMeshSequence(glb.string());
  std::cout << "Horse.glb: " << horse.description << "\n";
  EXPECT_EQ(horse.num_vertices(), 796);
  EXPECT_EQ(horse.topology.num_faces(), 984);
  EXPECT_THAT(horse.description, HasSubstr("15 morph targets"));
  EXPECT_THAT(horse.description, HasSubstr("494 distinct positions"));
  // 16 keyframes 0.1 s apart; the loop's last keyframe repeats the first.
  ASSERT_EQ(horse.num_frames(), 16);
  EXPECT_DOUBLE_EQ(horse.rate_hz, 10.0);
  EXPECT_EQ(horse.frames[15], horse.frames[0]);
  EXPECT_NE(horse.frames[1], horse.frames[0]);
  ASSERT_TRUE(horse.rest.has_value());
  std::cout << "Horse.glb rest bbox diagonal " << BoundingBoxDiagonal(*horse.rest) << "\n";

  // Without the animation: one frame per morph target, named.
  MeshReadOptions targets_only;
  targets_only.gltf_animation = -1;
  const MeshSequence targets = ReadMeshSequence(glb.string(), targets_only);
  ASSERT_EQ(targets.num_frames(), 15);
  EXPECT_EQ(targets.frame_names.front(), "horse_A_001");
  for (int f = 0; f < 15; ++f) EXPECT_EQ(targets.frames[f], horse.frames[f]) << f;

  // Welded: the duplicated vertices merge to the distinct positions.
  MeshReadOptions weld;
  weld.gltf_weld_vertices = true;
  const MeshSequence welded = ReadMeshSequence(glb.string(), weld);
  std::cout << "Horse.glb welded: " << welded.num_vertices() << " vertices\n";
  EXPECT_EQ(welded.num_vertices(), 494);
  EXPECT_EQ(welded.topology.num_faces(), 984);

  // Our glb of it reads back the same.
  TempDir dir;
  WriteMeshSequence((dir / "h.glb").string(), horse, MeshFormat::kGltf);
  const MeshSequence back = ReadMeshSequence((dir / "h.glb").string());
  EXPECT_EQ(back.rate_hz, 10.0);
  EXPECT_LT(MaxSequenceDifference(back, horse), 1e-4);  // coordinates up to ~190 units
}

}  // namespace
}  // namespace meshsteer
