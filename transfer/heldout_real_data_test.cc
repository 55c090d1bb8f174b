// DESIGN.md's reference baseline figures on the Sumner horse (frames 1-24, 16 markers by
// Euclidean farthest-point sampling on the rest mesh from the vertex nearest its centroid).
// Skips without ../shared/data. The archive is unpacked with `cmake -E tar xf` into a temporary
// folder (never into the source tree). The figures asserted here are the ones measured and
// written in docs/evaluation.md; DESIGN.md's figures are printed beside them.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/testing/testing.h"
#include "transfer/heldout.h"
#include "transfer/mesh_io.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

constexpr char kHorseArchive[] = "sumner-horse-gallop/horse-gallop-obj.tar.xz";
constexpr char kHorseReference[] = "sumner-horse-gallop/horse-gallop-reference.obj";

// Tolerance on the deterministic (noiseless) figures, in RMS% / KG% units: they depend only
// on double arithmetic (Eigen's eigen solver and SVD), so they agree to far better than this.
constexpr double kExactTolerance = 0.002;
// The noisy figure also depends on std::normal_distribution, whose algorithm the C++ standard
// leaves to the library (measured with libstdc++ / GCC 12); another library gives another
// draw, and draws spread by about +-0.04 RMS% (docs/evaluation.md).
constexpr double kNoiseTolerance = 0.06;

// The horse-gallop sequence with the reference mesh as rest pose, unpacked once per program;
// nullptr if the archive is absent or cannot be unpacked.
const MeshSequence* Horse() {
  static std::unique_ptr<TempDir> dir;
  static std::unique_ptr<MeshSequence> horse;
  static bool done = false;
  if (!done) {
    done = true;
    const fs::path archive = testing::SharedDataPath(kHorseArchive);
    const fs::path reference = testing::SharedDataPath(kHorseReference);
    if (!archive.empty() && !reference.empty()) {
      dir = std::make_unique<TempDir>();
      const std::string command = std::string("\"") + MESHSTEER_CMAKE_COMMAND + "\" -E chdir \"" +
                                  dir->path().string() + "\" \"" + MESHSTEER_CMAKE_COMMAND +
                                  "\" -E tar xf \"" + archive.string() + "\"";
      if (std::system(command.c_str()) == 0 && fs::is_directory(dir->path() / "horse-gallop")) {
        MeshReadOptions options;
        options.base_mesh = reference.string();
        horse = std::make_unique<MeshSequence>(
            ReadMeshSequence((dir->path() / "horse-gallop").string(), options));
      }
    }
  }
  return horse.get();
}

#define REQUIRE_HORSE(var)                                                   \
  MESHSTEER_REQUIRE_SHARED_DATA(var##_archive, kHorseArchive);               \
  MESHSTEER_REQUIRE_SHARED_DATA(var##_reference, kHorseReference);           \
  const MeshSequence* var = Horse();                                         \
  ASSERT_NE(var, nullptr) << "could not unpack or read " << var##_archive

std::vector<int> SixteenMarkers(const MeshSequence& horse) {
  FarthestPointOptions options;  // 16 samples from the vertex nearest the rest centroid
  return FarthestPointSampling(options, *horse.rest);
}

HeldOutOptions Protocol(const std::string& name) {
  HeldOutOptions options;
  EXPECT_TRUE(ParseHeldOutProtocol(name, &options));
  options.first_frame = 1;
  options.last_frame = 24;
  return options;
}

void Report(const std::string& title, const HeldOutResult& nearest, const HeldOutResult& ridge) {
  std::cout << title << "\n"
            << FormatComparisonTable({{"nearest frame", nearest.metrics},
                                      {"global ridge", ridge.metrics}})
            << "analysis s (all folds): nearest " << nearest.analysis_seconds << ", ridge "
            << ridge.analysis_seconds << "; synthesis ms/frame: nearest "
            << nearest.synthesis_ms_per_frame << ", ridge " << ridge.synthesis_ms_per_frame
            << "\n";
}

TEST(SumnerHorseBaselinesTest, MarkersAndDiagonal) {
  REQUIRE_HORSE(horse);
  EXPECT_NEAR(BoundingBoxDiagonal(*horse->rest), 2.3377, 5e-5);
  const std::vector<int> markers = SixteenMarkers(*horse);
  std::cout << "16 FPS markers:";
  for (int v : markers) std::cout << " " << v;
  std::cout << "\n";
  EXPECT_EQ(markers, (std::vector<int>{724, 7507, 3582, 7796, 2074, 6867, 2290, 2845, 346, 8428,
                                       6090, 5594, 5138, 668, 1484, 766}));
}

TEST(SumnerHorseBaselinesTest, LeaveOneOutExactMarkers) {
  REQUIRE_HORSE(horse);
  const std::vector<int> markers = SixteenMarkers(*horse);
  const HeldOutOptions options = Protocol("loo");
  const HeldOutResult nearest = RunHeldOut(options, *horse, markers, NearestFrameMethod());
  const HeldOutResult ridge = RunHeldOut(options, *horse, markers, GlobalRidgeMethod());
  Report("leave-one-out, frames 1-24, 16 FPS markers, exact (DESIGN.md: nearest 1.26, ridge "
         "0.558 / KG 3.3)",
         nearest, ridge);
  EXPECT_NEAR(nearest.metrics.rms_percent, 1.271, kExactTolerance);
  EXPECT_NEAR(ridge.metrics.rms_percent, 0.552, kExactTolerance);
  EXPECT_NEAR(ridge.metrics.kg_percent, 3.281, kExactTolerance);
  // Against DESIGN.md's figures: within 2 % (relative).
  EXPECT_NEAR(nearest.metrics.rms_percent, 1.26, 0.02 * 1.26);
  EXPECT_NEAR(ridge.metrics.rms_percent, 0.558, 0.02 * 0.558);
  EXPECT_NEAR(ridge.metrics.kg_percent, 3.3, 0.02 * 3.3);
}

TEST(SumnerHorseBaselinesTest, SixFrameBlocksExactMarkers) {
  REQUIRE_HORSE(horse);
  const std::vector<int> markers = SixteenMarkers(*horse);
  const HeldOutOptions options = Protocol("block6");
  const HeldOutResult nearest = RunHeldOut(options, *horse, markers, NearestFrameMethod());
  const HeldOutResult ridge = RunHeldOut(options, *horse, markers, GlobalRidgeMethod());
  Report("6-frame blocks, frames 1-24, 16 FPS markers, exact (DESIGN.md: ridge 0.925)", nearest,
         ridge);
  EXPECT_EQ(ridge.num_folds, 4);
  EXPECT_NEAR(ridge.metrics.rms_percent, 0.908, kExactTolerance);
  EXPECT_NEAR(ridge.metrics.rms_percent, 0.925, 0.03 * 0.925);
}

TEST(SumnerHorseBaselinesTest, LeaveOneOutNoisyMarkers) {
  REQUIRE_HORSE(horse);
  const std::vector<int> markers = SixteenMarkers(*horse);
  HeldOutOptions options = Protocol("loo");
  options.noise_percent = 1.0;  // sigma = 1 % of d per coordinate, training and test markers
  options.seed = 1;
  const HeldOutResult nearest = RunHeldOut(options, *horse, markers, NearestFrameMethod());
  const HeldOutResult ridge = RunHeldOut(options, *horse, markers, GlobalRidgeMethod());
  Report("leave-one-out, 16 FPS markers, noise sigma 1 % of d, seed 1 (DESIGN.md: ridge 0.734)",
         nearest, ridge);
  EXPECT_NEAR(ridge.metrics.rms_percent, 0.839, kNoiseTolerance);
}

// The same with sigma = 1/sqrt(3) % of d per coordinate (1 % of d as the RMS length of the 3-D
// noise vector): the reading of "noise 1 % of d" that reproduces DESIGN.md's 0.734 (the mean over
// seeds 1-8 is 0.730, seed 1 gives 0.774; docs/evaluation.md).
TEST(SumnerHorseBaselinesTest, LeaveOneOutNoiseOfThreeDimensionalRmsOnePercent) {
  REQUIRE_HORSE(horse);
  const std::vector<int> markers = SixteenMarkers(*horse);
  HeldOutOptions options = Protocol("loo");
  options.noise_percent = 1.0 / std::sqrt(3.0);
  options.seed = 1;
  const HeldOutResult nearest = RunHeldOut(options, *horse, markers, NearestFrameMethod());
  const HeldOutResult ridge = RunHeldOut(options, *horse, markers, GlobalRidgeMethod());
  Report("leave-one-out, 16 FPS markers, noise sigma 0.577 % of d per coordinate, seed 1", nearest,
         ridge);
  EXPECT_NEAR(ridge.metrics.rms_percent, 0.774, kNoiseTolerance);  // seeds 1-8: 0.674-0.774
}

}  // namespace
}  // namespace meshsteer
