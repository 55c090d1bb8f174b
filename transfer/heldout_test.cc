// Held-out protocols and farthest-point sampling on small synthetic sequences.
#include "transfer/heldout.h"

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"

namespace meshsteer {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

// A 6-vertex strip of 4 triangles whose vertices move linearly with a phase per frame:
// frame f = base + sin(0.3 f) * direction (a single mode, so a linear map from the markers
// predicts every vertex exactly).
MeshSequence Strip(int num_frames) {
  MeshSequence sequence;
  sequence.topology.AddFace({0, 1, 2});
  sequence.topology.AddFace({1, 3, 2});
  sequence.topology.AddFace({2, 3, 4});
  sequence.topology.AddFace({3, 5, 4});
  Eigen::Matrix3Xd base(3, 6);
  base << 0, 1, 0, 1, 0, 1,  //
      0, 0, 1, 1, 2, 2,      //
      0, 0, 0, 0, 0, 0;
  Eigen::Matrix3Xd direction(3, 6);
  direction << 0, 0, 0.1, 0.1, 0.3, 0.3,  //
      0, 0, 0, 0, 0, 0,                   //
      0, 0.05, 0.2, 0.25, 0.4, 0.45;
  sequence.rest = base;
  for (int f = 0; f < num_frames; ++f) {
    sequence.frames.push_back(base + std::sin(0.3 * f) * direction);
    sequence.frame_names.push_back("f" + std::to_string(f + 1));
  }
  return sequence;
}

TEST(FarthestPointSamplingTest, PointsOnALine) {
  Eigen::Matrix3Xd line = Eigen::Matrix3Xd::Zero(3, 11);
  for (int i = 0; i < 11; ++i) line(0, i) = i;  // x = 0 ... 10, centroid at x = 5
  FarthestPointOptions options;
  options.num_samples = 5;
  // From vertex 5 (nearest the centroid): 0 (tied with 10 at distance 5; lowest index wins),
  // then 10, then 2 (2, 3, 7 and 8 are all 2 from the chosen set; lowest index), then 7.
  EXPECT_THAT(FarthestPointSampling(options, line), ElementsAre(5, 0, 10, 2, 7));
  options.start = FarthestPointOptions::Start::kVertex;
  options.start_vertex = 0;
  options.num_samples = 3;
  EXPECT_THAT(FarthestPointSampling(options, line), ElementsAre(0, 10, 5));
  options.num_samples = 12;
  EXPECT_THROW(FarthestPointSampling(options, line), InputError);
  options.num_samples = 2;
  options.start_vertex = 11;
  EXPECT_THROW(FarthestPointSampling(options, line), InputError);
}

TEST(FarthestPointSamplingTest, SamplesAreDistinct) {
  const Eigen::Matrix3Xd points = Eigen::Matrix3Xd::Random(3, 200);
  FarthestPointOptions options;
  options.num_samples = 200;
  const std::vector<int> all = FarthestPointSampling(options, points);
  EXPECT_EQ(std::set<int>(all.begin(), all.end()).size(), 200u);
}

TEST(HeldOutTest, ParsesProtocolsAndRanges) {
  HeldOutOptions options;
  EXPECT_TRUE(ParseHeldOutProtocol("block6", &options));
  EXPECT_EQ(options.protocol, HeldOutProtocol::kBlocks);
  EXPECT_EQ(options.block_size, 6);
  EXPECT_EQ(HeldOutProtocolName(options), "block6");
  EXPECT_TRUE(ParseHeldOutProtocol("loo", &options));
  EXPECT_EQ(HeldOutProtocolName(options), "loo");
  for (const char* bad : {"", "block", "block0", "blockx", "LOO", "block-2"}) {
    EXPECT_FALSE(ParseHeldOutProtocol(bad, &options)) << bad;
  }
  EXPECT_EQ(ParseFrameRange("1-24"), std::make_pair(1, 24));
  EXPECT_EQ(ParseFrameRange("7"), std::make_pair(7, 7));
  for (const char* bad : {"", "0-3", "5-2", "a-3", "1-", "-4", "1-2-3"}) {
    EXPECT_FALSE(ParseFrameRange(bad).has_value()) << bad;
  }
}

// A method that records what it was given and predicts the training mean.
struct Recorder {
  std::vector<std::vector<int>> training_frames;
  std::vector<int> test_block_sizes;
  std::vector<std::vector<Eigen::Matrix3Xd>> training_markers;
};

HeldOutMethod MeanMethod(Recorder* recorder) {
  return [recorder](const TrainingSet& training) -> Predictor {
    recorder->training_frames.push_back(training.frames);
    recorder->training_markers.push_back(training.markers);
    Eigen::Matrix3Xd mean = Eigen::Matrix3Xd::Zero(3, training.meshes[0].cols());
    for (const auto& mesh : training.meshes) mean += mesh;
    mean /= static_cast<double>(training.meshes.size());
    return [recorder, mean](const std::vector<Eigen::Matrix3Xd>& markers) {
      recorder->test_block_sizes.push_back(static_cast<int>(markers.size()));
      return std::vector<Eigen::Matrix3Xd>(markers.size(), mean);
    };
  };
}

TEST(HeldOutTest, LeaveOneOutTrainsOnTheRestOfTheRange) {
  const MeshSequence sequence = Strip(10);
  HeldOutOptions options;
  options.first_frame = 2;
  options.last_frame = 6;
  Recorder recorder;
  const HeldOutResult result = RunHeldOut(options, sequence, {0, 5}, MeanMethod(&recorder));
  EXPECT_EQ(result.protocol, "loo");
  EXPECT_EQ(result.num_folds, 5);
  EXPECT_EQ(result.num_training_frames, 4);
  ASSERT_EQ(recorder.training_frames.size(), 5u);
  // Fold 1 holds out frame 2 (index 1) and trains on frames 3-6 (indices 2-5), never 1 or 7+.
  EXPECT_THAT(recorder.training_frames[0], ElementsAre(2, 3, 4, 5));
  EXPECT_THAT(recorder.training_frames[4], ElementsAre(1, 2, 3, 4));
  EXPECT_THAT(recorder.test_block_sizes, ElementsAre(1, 1, 1, 1, 1));
  ASSERT_EQ(result.truth.num_frames(), 5);
  EXPECT_EQ(result.truth.frame_names.front(), "f2");
  EXPECT_EQ(result.truth.frames[0], sequence.frames[1]);
  EXPECT_EQ(result.metrics.num_frames, 5);
  EXPECT_GT(result.metrics.rms_percent, 0.0);
  // Exact markers: the training markers are the vertices.
  EXPECT_EQ(recorder.training_markers[0][0].col(1), sequence.frames[2].col(5));
}

TEST(HeldOutTest, BlocksPartitionTheRange) {
  const MeshSequence sequence = Strip(14);
  HeldOutOptions options;
  ASSERT_TRUE(ParseHeldOutProtocol("block6", &options));
  Recorder recorder;
  const HeldOutResult result = RunHeldOut(options, sequence, {0, 5}, MeanMethod(&recorder));
  EXPECT_EQ(result.num_folds, 3);
  EXPECT_THAT(recorder.test_block_sizes, ElementsAre(6, 6, 2));
  EXPECT_EQ(recorder.training_frames[0].size(), 8u);
  EXPECT_EQ(recorder.training_frames[0].front(), 6);
  EXPECT_EQ(recorder.training_frames[2].size(), 12u);
  EXPECT_EQ(result.predicted.num_frames(), 14);

  options.last_frame = 6;  // one block = the whole range: nothing to train on
  try {
    RunHeldOut(options, sequence, {0}, MeanMethod(&recorder));
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("leave no training frame"));
  }
}

TEST(HeldOutTest, RidgeIsExactOnALinearSequenceAndNearestFrameIsNot) {
  const MeshSequence sequence = Strip(12);
  HeldOutOptions options;
  const HeldOutResult ridge = RunHeldOut(options, sequence, {4, 5}, GlobalRidgeMethod());
  EXPECT_LT(ridge.metrics.rms_percent, 1e-4);
  // The predicted vertices sit on the driving markers.
  ASSERT_TRUE(ridge.metrics.marker_max_percent.has_value());
  EXPECT_LT(*ridge.metrics.marker_max_percent, 1e-4);
  EXPECT_EQ(ridge.metrics.num_marker_values, 24);
  const HeldOutResult nearest = RunHeldOut(options, sequence, {4, 5}, NearestFrameMethod());
  EXPECT_GT(nearest.metrics.rms_percent, 10 * ridge.metrics.rms_percent);
  EXPECT_GE(nearest.synthesis_ms_per_frame, 0.0);
  const nlohmann::json j = HeldOutToJson(ridge);
  EXPECT_EQ(j.at("protocol"), "loo");
  EXPECT_EQ(j.at("num_folds"), 12);
  EXPECT_TRUE(j.at("metrics").contains("rms_percent"));
}

TEST(HeldOutTest, NoiseIsSeededAndOptionallyOnTrainingMarkers) {
  const MeshSequence sequence = Strip(8);
  const double d = BoundingBoxDiagonal(*sequence.rest);
  HeldOutOptions options;
  options.noise_percent = 1.0;
  options.seed = 7;
  Recorder a;
  Recorder b;
  RunHeldOut(options, sequence, {1, 2, 3}, MeanMethod(&a));
  RunHeldOut(options, sequence, {1, 2, 3}, MeanMethod(&b));
  ASSERT_EQ(a.training_markers.size(), 8u);
  EXPECT_EQ(a.training_markers[0][0], b.training_markers[0][0]);  // same seed, same noise
  // Frame index 1 as a training frame of folds 0 and 2 gets the same noisy markers.
  EXPECT_EQ(a.training_markers[0][0], a.training_markers[2][1]);
  const Eigen::Matrix3Xd exact = sequence.frames[1](Eigen::all, std::vector<int>{1, 2, 3});
  const double offset = (a.training_markers[0][0] - exact).cwiseAbs().maxCoeff();
  EXPECT_GT(offset, 0.0);
  EXPECT_LT(offset, 0.05 * d);  // 5 sigma
  options.noise_on_training_markers = false;
  Recorder c;
  const HeldOutResult result = RunHeldOut(options, sequence, {1, 2, 3}, MeanMethod(&c));
  EXPECT_EQ(c.training_markers[0][0], exact);
  // The marker residual is measured against the noisy driving markers.
  EXPECT_GT(*result.metrics.marker_mean_percent, 0.0);
}

TEST(HeldOutTest, BadInputsAreErrors) {
  const MeshSequence sequence = Strip(5);
  Recorder recorder;
  HeldOutOptions options;
  options.last_frame = 6;
  EXPECT_THROW(RunHeldOut(options, sequence, {0}, MeanMethod(&recorder)), InputError);
  options.last_frame = 0;
  EXPECT_THROW(RunHeldOut(options, sequence, {6}, MeanMethod(&recorder)), InputError);
  EXPECT_THROW(RunHeldOut(options, sequence, {}, MeanMethod(&recorder)), InputError);
  options.noise_percent = -1.0;
  EXPECT_THROW(RunHeldOut(options, sequence, {0}, MeanMethod(&recorder)), InputError);
  options.noise_percent = 0.0;
  const HeldOutMethod wrong = [](const TrainingSet&) -> Predictor {
    return [](const std::vector<Eigen::Matrix3Xd>&) { return std::vector<Eigen::Matrix3Xd>(); };
  };
  try {
    RunHeldOut(options, sequence, {0}, wrong);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("returned 0 meshes for 1 marker frames"));
  }
}

}  // namespace
}  // namespace meshsteer
