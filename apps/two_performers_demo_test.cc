// `meshsteer demo --two-performers` (issue 7, the paper's Figure 1): two synthetic people walking
// one behind the other steer the procedural horse, the front one's feet its forelegs and the
// rear one's its hind legs. No ground truth exists, so the test checks what the demo promises:
// the files, one steered frame per marker frame, and plausibility figures of a horse that
// neither explodes nor tears apart (bounds from the measured run, docs/end-to-end.md).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <regex>
#include <sstream>

#include "tests/testing/testing.h"
#include "transfer/marker_spec.h"
#include "transfer/mesh_io.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(TwoPerformersDemo, StepsTheHorseWithTwoPeopleAndReportsPlausibility) {
  testing::TempDir dir;
  const fs::path out = dir.path() / "demo";
  const testing::ProgramResult r = testing::RunProgram(
      dir.path(), std::string("'") + MESHSTEER_BINARY + "' demo --two-performers -o '" +
                      out.string() + "'");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"horse_two_performers.msm", "horse_two_performers.glb",
                        "horse_two_performers_c.glb", "contact_sheet.png", "summary.txt",
                        "two_performers_spec.yaml", "scenes/gallop/mesh/000060.obj",
                        "scenes/performers-a/markers.csv", "scenes/performers-b/markers.csv",
                        "scenes/performers-b/mesh/000120.obj", "scenes/performers-c/markers.csv"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  // Not part 1 / 2 / 3 of the plain demo.
  EXPECT_FALSE(fs::exists(out / "tube.glb"));
  // The spec names the performers' markers at the horse's own marker vertices.
  const MarkerSpec spec = ReadMarkerSpec((out / "two_performers_spec.yaml").string());
  const MarkerSpec horse = ReadMarkerSpec((out / "scenes/gallop/marker_spec.yaml").string());
  auto vertex = [](const MarkerSpec& s, const std::string& name) {
    for (std::size_t k = 0; k < s.names.size(); ++k) {
      if (s.names[k] == name) return s.vertices[k];
    }
    return -1;
  };
  EXPECT_EQ(spec.num_markers(), 7);
  EXPECT_EQ(vertex(spec, "front_foot_l"), vertex(horse, "hoof_fl"));
  EXPECT_EQ(vertex(spec, "front_foot_r"), vertex(horse, "hoof_fr"));
  EXPECT_EQ(vertex(spec, "rear_foot_l"), vertex(horse, "hoof_hl"));
  EXPECT_EQ(vertex(spec, "rear_foot_r"), vertex(horse, "hoof_hr"));
  EXPECT_EQ(vertex(spec, "front_upper_back"), vertex(horse, "withers"));
  EXPECT_EQ(vertex(spec, "rear_pelvis"), vertex(horse, "sacrum"));
  // One horse frame per marker frame of take B, all finite.
  const MeshSequence steered = ReadMeshSequence((out / "horse_two_performers.glb").string());
  const MeshSequence gallop = ReadMeshSequence((out / "scenes/gallop/mesh").string());
  EXPECT_EQ(steered.num_frames(), 120);
  EXPECT_EQ(steered.num_vertices(), gallop.num_vertices());
  for (const Eigen::Matrix3Xd& f : steered.frames) ASSERT_TRUE(f.allFinite());
  // The plausibility row of take B (same spacing as the training take; measured 8.4 / 10.8 %,
  // seams 30.3 %, jitter 0.99 % of d): | take | mean / max (frame N) | seams | jitter |.
  // Take C (another spacing) is printed too but not bounded: its horse drops its head to the
  // floor, which these edge figures hardly see (docs/end-to-end.md).
  const std::string summary = Slurp(out / "summary.txt");
  const std::regex row(R"(\| two performers, take B[^|]*\| ([0-9.]+) / ([0-9.]+) )"
                       R"(\(frame [0-9]+\) \| ([0-9.]+) \| ([0-9.]+) \|)");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(summary, m, row)) << summary;
  const double mean_edge = std::stod(m[1]), max_edge = std::stod(m[2]);
  const double seams = std::stod(m[3]), jitter = std::stod(m[4]);
  EXPECT_GT(mean_edge, 0.0);
  EXPECT_LE(mean_edge, max_edge);
  EXPECT_LT(mean_edge, 15.0) << summary;
  EXPECT_LT(max_edge, 25.0) << summary;
  EXPECT_LT(seams, 60.0) << summary;
  EXPECT_LT(jitter, 2.0) << summary;
  EXPECT_NE(summary.find("the horse's gallop itself"), std::string::npos) << summary;
}

}  // namespace
}  // namespace meshsteer
