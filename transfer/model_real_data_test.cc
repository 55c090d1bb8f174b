// The back end on the Sumner horse (skips without ../shared/data): 6-frame blocks held out,
// 16 farthest-point markers, frames 1-24; the model file's size and load time.
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include <gtest/gtest.h>

#include "tests/testing/testing.h"
#include "transfer/heldout.h"
#include "transfer/mesh_io.h"
#include "transfer/model.h"
#include "transfer/model_heldout.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

const MeshSequence* Horse() {
  static std::unique_ptr<testing::TempDir> dir;
  static std::unique_ptr<MeshSequence> horse;
  static bool done = false;
  if (!done) {
    done = true;
    const fs::path archive = testing::SharedDataPath("sumner-horse-gallop/horse-gallop-obj.tar.xz");
    const fs::path reference = testing::SharedDataPath("sumner-horse-gallop/horse-gallop-reference.obj");
    if (!archive.empty() && !reference.empty()) {
      dir = std::make_unique<testing::TempDir>();
      const std::string command = std::string("\"") + MESHSTEER_CMAKE_COMMAND + "\" -E chdir \"" +
                                  dir->path().string() + "\" \"" + MESHSTEER_CMAKE_COMMAND +
                                  "\" -E tar xf \"" + archive.string() + "\"";
      if (std::system(command.c_str()) == 0) {
        MeshReadOptions options;
        options.base_mesh = reference.string();
        horse = std::make_unique<MeshSequence>(ReadMeshSequence((dir->path() / "horse-gallop").string(), options));
      }
    }
  }
  return horse.get();
}

TEST(ModelRealDataTest, BlocksOfSixBeatGlobalRidge) {
  MESHSTEER_REQUIRE_SHARED_DATA(archive, "sumner-horse-gallop/horse-gallop-obj.tar.xz");
  const MeshSequence* horse = Horse();
  ASSERT_NE(horse, nullptr);
  HeldOutOptions options;
  ASSERT_TRUE(ParseHeldOutProtocol("block6", &options));
  options.first_frame = 1;
  options.last_frame = 24;
  const std::vector<int> markers = FarthestPointSampling({}, *horse->rest);
  const HeldOutResult method = RunHeldOut(options, *horse, markers, ModelHeldOutMethod({}));
  const HeldOutResult ridge = RunHeldOut(options, *horse, markers, GlobalRidgeMethod());
  std::printf("block6: method %.4f RMS%%, global ridge %.4f RMS%%\n", method.metrics.rms_percent,
              ridge.metrics.rms_percent);
  EXPECT_LT(method.metrics.rms_percent, 0.95 * ridge.metrics.rms_percent);
  EXPECT_LT(method.metrics.rms_percent, 0.80);  // measured 0.70-0.74 (docs/transfer.md)
}

TEST(ModelRealDataTest, ModelFileIsSmallAndLoadsFast) {
  MESHSTEER_REQUIRE_SHARED_DATA(archive, "sumner-horse-gallop/horse-gallop-obj.tar.xz");
  const MeshSequence* horse = Horse();
  ASSERT_NE(horse, nullptr);
  const std::vector<int> vertices = FarthestPointSampling({}, *horse->rest);
  MarkerSpec spec;
  spec.vertices = vertices;
  for (size_t k = 0; k < vertices.size(); ++k) spec.names.push_back("m" + std::to_string(k));
  std::vector<Eigen::Matrix3Xd> markers;
  for (const auto& f : horse->frames) {
    Eigen::Matrix3Xd m(3, vertices.size());
    for (size_t k = 0; k < vertices.size(); ++k) m.col(k) = f.col(vertices[k]);
    markers.push_back(m);
  }
  TrainOptions train;
  train.synchronized = true;
  TrainReport report;
  const Model model = TrainModelFromFrames(train, horse->topology, *horse->rest, horse->frames, markers, spec, &report);
  std::printf("%s", report.Format().c_str());
  // Speed targets (analysis <= 10 s, load <= 0.5 s) live in transfer_model_benchmark, not here:
  // these machines are noisy and sanitizer builds are several times slower.
  std::printf("analysis %.2f s\n", report.time_s);
  testing::TempDir dir;
  const std::string path = (dir / "horse.msm").string();
  SaveModel(path, model);
  EXPECT_LT(fs::file_size(path), 50u * 1000 * 1000);
  const auto start = std::chrono::steady_clock::now();
  const Model loaded = LoadModel(path);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("model load %.4f s\n", seconds);
  const Eigen::Matrix3Xd a = model.SynthesizeFrame(model.synthesis, true, markers[3], &markers[4]);
  const Eigen::Matrix3Xd b = loaded.SynthesizeFrame(loaded.synthesis, true, markers[3], &markers[4]);
  EXPECT_EQ((a - b).cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace
}  // namespace meshsteer
