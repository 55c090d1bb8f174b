#include "transfer/model.h"

#include <cmath>
#include <fstream>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/testing/testing.h"
#include "transfer/backend_test_util.h"

namespace meshsteer {
namespace {

using ::testing::HasSubstr;

TrainOptions FingerOptions(bool synchronized) {
  TrainOptions o;
  o.segmentation.num_parts = 3;
  o.synchronized = synchronized;
  o.up = Eigen::Vector3d::UnitZ();  // the finger stands along +y; its "ground" is the x-y plane
  return o;
}

MarkerTrajectories Trajectories(const MarkerSpec& spec, const std::vector<Eigen::Matrix3Xd>& frames) {
  MarkerTrajectories t(spec.names, static_cast<int>(frames.size()), 24.0);
  for (size_t f = 0; f < frames.size(); ++f)
    for (int k = 0; k < spec.num_markers(); ++k) t.Set(static_cast<int>(f), k, frames[f].col(k));
  return t;
}

TEST(ModelTest, SynchronizedTrainingPredictsHeldOutFrames) {
  const testing::Finger finger = testing::MakeFinger(24);
  const auto& seq = finger.sequence;
  // Train on the even frames, test on the odd ones.
  std::vector<Eigen::Matrix3Xd> train, test;
  for (int f = 0; f < seq.num_frames(); ++f) (f % 2 ? test : train).push_back(seq.frames[f]);
  const auto markers = testing::VirtualMarkerFrames(train, finger.spec.vertices);
  TrainReport report;
  const Model model = TrainModelFromFrames(FingerOptions(true), seq.topology, *seq.rest, train,
                                           markers, finger.spec, &report);
  EXPECT_EQ(model.num_parts(), 3);
  EXPECT_TRUE(report.graph_derived);
  EXPECT_FALSE(report.Format().empty());
  const double d = BoundingBoxDiagonal(*seq.rest);
  const auto test_markers = testing::VirtualMarkerFrames(test, finger.spec.vertices);
  double worst = 0.0;
  for (size_t j = 0; j < test.size(); ++j) {
    const Eigen::Matrix3Xd out = model.SynthesizeFrame(model.synthesis, true, test_markers[j]);
    worst = std::max(worst, testing::RmsPercent(out, test[j], d));
  }
  EXPECT_LT(worst, 0.3);
}

TEST(ModelTest, UnsynchronisedTrainingWithAdaptedMarkers) {
  const testing::Finger finger = testing::MakeFinger(24);
  // The markers: the same kind of motion, timed differently (another phase, 40 frames).
  const testing::Finger other = testing::MakeFinger(40, 36, 12, /*phase=*/1.0, 1.0, /*time_scale=*/1.0);
  const auto markers = Trajectories(finger.spec, testing::VirtualMarkerFrames(other.sequence.frames, finger.spec.vertices));
  TrainReport report;
  const Model model = TrainModel(FingerOptions(false), finger.sequence, markers, finger.spec, &report);
  EXPECT_FALSE(model.features.template_body_frame);  // synchronized training only
  EXPECT_TRUE(report.adaption.performed);
  EXPECT_TRUE(report.adaption.cyclic);
  SynthesizeReport sr;
  const MeshSequence out = model.Synthesize({}, markers, &sr);
  ASSERT_EQ(out.num_frames(), 40);
  const double d = BoundingBoxDiagonal(*finger.sequence.rest);
  double sum = 0.0;
  for (int f = 0; f < 40; ++f) sum += testing::RmsPercent(out.frames[f], other.sequence.frames[f], d);
  EXPECT_LT(sum / 40, 1.0);
}

TEST(ModelTest, MissingMarkerValuesAreFilledAndFlagged) {
  const testing::Finger finger = testing::MakeFinger(12);
  const auto frames = testing::VirtualMarkerFrames(finger.sequence.frames, finger.spec.vertices);
  const Model model = TrainModel(FingerOptions(true), finger.sequence, Trajectories(finger.spec, frames), finger.spec);
  MarkerTrajectories drive = Trajectories(finger.spec, frames);
  drive.SetMissing(3, 4);
  drive.SetMissing(0, 2);
  SynthesizeReport report;
  const MeshSequence out = model.Synthesize({}, drive, &report);
  EXPECT_EQ(report.filled_values, 2);
  EXPECT_EQ(report.frames_with_filled_markers, (std::vector<int>{0, 3}));
  for (const auto& f : out.frames) EXPECT_TRUE(f.allFinite());
}

TEST(ModelTest, SaveLoadRoundTripAndCorruptFiles) {
  const testing::Finger finger = testing::MakeFinger(12);
  const auto frames = testing::VirtualMarkerFrames(finger.sequence.frames, finger.spec.vertices);
  const Model model = TrainModel(FingerOptions(true), finger.sequence, Trajectories(finger.spec, frames), finger.spec);
  testing::TempDir dir;
  const std::string path = (dir / "finger.msm").string();
  SaveModel(path, model);
  const Model loaded = LoadModel(path);
  const Eigen::Matrix3Xd a = model.SynthesizeFrame(model.synthesis, true, frames[5]);
  const Eigen::Matrix3Xd b = loaded.SynthesizeFrame(loaded.synthesis, true, frames[5]);
  EXPECT_EQ((a - b).cwiseAbs().maxCoeff(), 0.0);
  const std::string bytes = SerializeModel(model);
  EXPECT_THAT([&] { DeserializeModel(bytes.substr(0, bytes.size() - 9), "m"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("size mismatch")));
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x20;
  EXPECT_THAT([&] { DeserializeModel(flipped, "m"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("checksum")));
  std::string version = bytes;
  version[8] = 9;
  EXPECT_THAT([&] { DeserializeModel(version, "m"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("version")));
  EXPECT_THAT([&] { DeserializeModel("hello", "m"); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("not a meshsteer model")));
  for (const auto& broken : testing::MakeBrokenVariants(
           std::vector<std::uint8_t>(bytes.begin(), bytes.end()), 20, testing::TestSeed()))
    EXPECT_THROW(DeserializeModel(std::string(broken.bytes.begin(), broken.bytes.end()), "m"), InputError)
        << broken.label;
}

// Noisy training and driving markers: the marker prior (the driving markers' features taken
// from the markers pulled towards the training configurations) predicts held-out frames
// better than the same model without it; exact markers are not touched by it.
TEST(ModelTest, MarkerPriorLowersTheErrorOfNoisyMarkers) {
  // 48 training frames of the finger's motion, 24 held out between them; eight noise draws
  // (the gain per draw is small on this 3-part finger and varies, 0.85-1.01 in squared error).
  const testing::Finger finger = testing::MakeFinger(72);
  const auto& seq = finger.sequence;
  const double d = BoundingBoxDiagonal(*seq.rest);
  std::vector<Eigen::Matrix3Xd> train, test;
  for (int f = 0; f < seq.num_frames(); ++f) (f % 3 == 1 ? test : train).push_back(seq.frames[f]);
  const auto exact_train = testing::VirtualMarkerFrames(train, finger.spec.vertices);
  const auto exact_test = testing::VirtualMarkerFrames(test, finger.spec.vertices);
  TrainOptions with = FingerOptions(true), without = FingerOptions(true);
  without.marker_prior.neighbours = 0;
  double sse_prior = 0.0, sse_plain = 0.0;
  for (int draw = 0; draw < 8; ++draw) {
    std::mt19937 rng(testing::TestSeed() + 100 + draw);
    std::normal_distribution<double> n(0.0, 0.01 * d);
    auto noisy = [&](std::vector<Eigen::Matrix3Xd> frames) {
      for (auto& m : frames)
        for (int i = 0; i < m.size(); ++i) m.data()[i] += n(rng);
      return frames;
    };
    const auto train_markers = noisy(exact_train);
    const auto test_markers = noisy(exact_test);
    TrainReport report;
    const Model prior = TrainModelFromFrames(with, seq.topology, *seq.rest, train, train_markers,
                                             finger.spec, &report);
    const Model plain = TrainModelFromFrames(without, seq.topology, *seq.rest, train,
                                             train_markers, finger.spec);
    if (draw == 0) {
      EXPECT_EQ(report.marker_prior_frames, static_cast<int>(train.size()));
      EXPECT_THAT(report.Format(), HasSubstr("marker prior: 8 nearest of 48 training frames"));
      // Exact markers (sigma 0 at synthesis) give the same mesh with or without the prior.
      EXPECT_EQ((prior.SynthesizeFrame(prior.synthesis, true, exact_test[0], nullptr, nullptr, 0.0) -
                 plain.SynthesizeFrame(plain.synthesis, true, exact_test[0], nullptr, nullptr, 0.0))
                    .cwiseAbs()
                    .maxCoeff(),
                0.0);
    }
    for (size_t j = 0; j < test.size(); ++j) {
      sse_prior += std::pow(testing::RmsPercent(prior.SynthesizeFrame(prior.synthesis, true, test_markers[j]), test[j], d), 2);
      sse_plain += std::pow(testing::RmsPercent(plain.SynthesizeFrame(plain.synthesis, true, test_markers[j]), test[j], d), 2);
    }
  }
  EXPECT_LT(sse_prior, 0.97 * sse_plain) << sse_prior << " vs " << sse_plain;
}

// Synchronized markers = their vertices + Gaussian noise of known sigma: the model estimates
// sigma from the training pairs, and exact markers estimate 0. The noisy model predicts
// held-out frames from noisy markers better than a model told the markers are exact.
TEST(ModelTest, EstimatesMarkerNoiseAndUsesIt) {
  const testing::Finger finger = testing::MakeFinger(24);
  const auto& seq = finger.sequence;
  const double d = BoundingBoxDiagonal(*seq.rest);
  const double sigma = 0.01 * d;
  std::mt19937 rng(testing::TestSeed() + 5);
  std::normal_distribution<double> n(0.0, sigma);
  std::vector<Eigen::Matrix3Xd> train, test;
  for (int f = 0; f < seq.num_frames(); ++f) (f % 3 == 2 ? test : train).push_back(seq.frames[f]);
  auto noisy = [&](std::vector<Eigen::Matrix3Xd> frames) {
    for (auto& m : frames)
      for (int i = 0; i < m.size(); ++i) m.data()[i] += n(rng);
    return frames;
  };
  const auto exact_markers = testing::VirtualMarkerFrames(train, finger.spec.vertices);
  const auto train_markers = noisy(exact_markers);
  const auto test_markers = noisy(testing::VirtualMarkerFrames(test, finger.spec.vertices));
  TrainReport exact_report, noisy_report;
  TrainModelFromFrames(FingerOptions(true), seq.topology, *seq.rest, train, exact_markers,
                       finger.spec, &exact_report);
  EXPECT_EQ(exact_report.marker_noise, 0.0);
  EXPECT_TRUE(exact_report.marker_noise_estimated);
  const Model aware = TrainModelFromFrames(FingerOptions(true), seq.topology, *seq.rest, train,
                                           train_markers, finger.spec, &noisy_report);
  EXPECT_TRUE(noisy_report.marker_noise_estimated);
  // 16 frames x 6 markers x 3 coordinates: the estimate is within ~15 % (mean offsets removed).
  EXPECT_NEAR(noisy_report.marker_noise, sigma, 0.2 * sigma);
  EXPECT_NEAR(aware.marker_noise, noisy_report.marker_noise, 1e-15);
  TrainOptions unaware_options = FingerOptions(true);
  unaware_options.estimate_marker_noise = false;
  const Model unaware = TrainModelFromFrames(unaware_options, seq.topology, *seq.rest, train,
                                             train_markers, finger.spec);
  EXPECT_EQ(unaware.marker_noise, 0.0);
  // The marker weight falls with the noise.
  EXPECT_EQ(unaware.MarkerWeight(unaware.synthesis), unaware.synthesis.marker_weight);
  EXPECT_LT(aware.MarkerWeight(aware.synthesis), 0.1 * aware.synthesis.marker_weight);
  EXPECT_EQ(aware.MarkerWeight(aware.synthesis, 0.0), aware.synthesis.marker_weight);
  double sse_aware = 0.0, sse_unaware = 0.0;
  for (size_t j = 0; j < test.size(); ++j) {
    sse_aware += std::pow(testing::RmsPercent(aware.SynthesizeFrame(aware.synthesis, true, test_markers[j]), test[j], d), 2);
    sse_unaware += std::pow(testing::RmsPercent(unaware.SynthesizeFrame(unaware.synthesis, true, test_markers[j]), test[j], d), 2);
  }
  EXPECT_LT(sse_aware, sse_unaware);
  // A given sigma wins over the estimate, and it survives the model file.
  TrainOptions given = FingerOptions(true);
  given.marker_noise = 0.5 * sigma;
  const Model told = TrainModelFromFrames(given, seq.topology, *seq.rest, train, train_markers, finger.spec);
  EXPECT_EQ(told.marker_noise, 0.5 * sigma);
  const Model loaded = DeserializeModel(SerializeModel(told), "m");
  EXPECT_EQ(loaded.marker_noise, told.marker_noise);
  EXPECT_EQ(loaded.graph.body_template, told.graph.body_template);
  EXPECT_EQ((loaded.SynthesizeFrame(loaded.synthesis, true, test_markers[0]) -
             told.SynthesizeFrame(told.synthesis, true, test_markers[0])).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(loaded.marker_prior.frames_.size(), told.marker_prior.frames_.size());
  EXPECT_EQ(loaded.marker_prior_options.neighbours, told.marker_prior_options.neighbours);
  TrainOptions bad = FingerOptions(true);
  bad.marker_noise = -1.0;
  EXPECT_THROW(TrainModelFromFrames(bad, seq.topology, *seq.rest, train, train_markers, finger.spec),
               InputError);
}

TEST(ModelTest, BadInputsAreInputErrors) {
  const testing::Finger finger = testing::MakeFinger(12);
  const auto& seq = finger.sequence;
  const auto frames = testing::VirtualMarkerFrames(seq.frames, finger.spec.vertices);
  auto error_of = [&](const MeshSequence& mesh, const MarkerTrajectories& markers, const MarkerSpec& spec,
                      bool synchronized) -> std::string {
    try {
      TrainModel(FingerOptions(synchronized), mesh, markers, spec);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  const MarkerTrajectories good = Trajectories(finger.spec, frames);
  MarkerSpec out_of_range = finger.spec;
  out_of_range.vertices[2] = seq.num_vertices() + 5;
  EXPECT_THAT(error_of(seq, good, out_of_range, true), HasSubstr("out of range"));
  MarkerSpec renamed = finger.spec;
  renamed.names[1] = "elbow";
  EXPECT_THAT(error_of(seq, good, renamed, true), HasSubstr("'elbow'"));
  std::vector<Eigen::Matrix3Xd> still(12, frames[0]);
  EXPECT_THAT(error_of(seq, Trajectories(finger.spec, still), finger.spec, false), HasSubstr("constant in time"));
  MarkerTrajectories nan = good;
  for (int f = 0; f < 12; ++f) nan.SetMissing(f, 3);
  EXPECT_THAT(error_of(seq, nan, finger.spec, true), HasSubstr("no valid value"));
  MarkerTrajectories short_markers = good.SubFrames(0, 8);
  EXPECT_THAT(error_of(seq, short_markers, finger.spec, true), HasSubstr("one marker frame per mesh frame"));
  MeshSequence still_mesh = seq;
  for (auto& f : still_mesh.frames) f = *seq.rest;
  EXPECT_THAT(error_of(still_mesh, good, finger.spec, true), HasSubstr("does not move"));
}

}  // namespace
}  // namespace meshsteer
