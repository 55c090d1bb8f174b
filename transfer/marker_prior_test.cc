#include "transfer/marker_prior.h"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Six markers on a cyclic motion of phase t (a gait's cycle): each moves on its own ellipse,
// some at twice the frequency, so the configurations lie on a closed curve in 18 dimensions.
Eigen::Matrix3Xd Configuration(double t) {
  Eigen::Matrix3Xd m(3, 6);
  for (int k = 0; k < 6; ++k) {
    const double w = (k % 2 == 0) ? 1.0 : 2.0, phase = 0.7 * k;
    m.col(k) << k * 0.3 + 0.1 * std::cos(w * t + phase), 0.2 * std::sin(w * t + phase),
        0.05 * std::cos(t + 2 * phase);
  }
  return m;
}

struct Noise {
  std::mt19937 rng;
  std::normal_distribution<double> n{0.0, 1.0};
  Eigen::Matrix3Xd Add(Eigen::Matrix3Xd m, double sigma) {
    for (int i = 0; i < m.size(); ++i) m.data()[i] += sigma * n(rng);
    return m;
  }
};

// Noisy training frames and noisy observations between them (the held-out case): the prior's
// estimate is nearer the truth than the observation, by more than half in squared error.
TEST(MarkerPriorTest, PullsNoisyObservationsTowardsTheMotion) {
  Noise noise{std::mt19937(testing::TestSeed())};
  const double sigma = 0.01;
  const int frames = 24;
  std::vector<Eigen::Matrix3Xd> training;
  for (int i = 0; i < frames; ++i) training.push_back(noise.Add(Configuration(2 * kPi * i / frames), sigma));
  MarkerPrior prior;
  prior.Fit(training, sigma);
  double raw = 0.0, denoised = 0.0;
  for (int i = 0; i < 48; ++i) {
    const double t = 2 * kPi * (i + 0.5) / 48;
    const Eigen::Matrix3Xd truth = Configuration(t);
    const Eigen::Matrix3Xd observed = noise.Add(truth, sigma);
    raw += (observed - truth).squaredNorm();
    denoised += (prior.Denoise({}, observed, sigma) - truth).squaredNorm();
  }
  EXPECT_LT(denoised, 0.5 * raw) << denoised << " vs " << raw;
}

// Exact markers pass unchanged; so do observations with the prior switched off.
TEST(MarkerPriorTest, ExactMarkersAndNoNeighboursPassUnchanged) {
  std::vector<Eigen::Matrix3Xd> training;
  for (int i = 0; i < 12; ++i) training.push_back(Configuration(2 * kPi * i / 12));
  MarkerPrior prior;
  prior.Fit(training, 0.0);
  const Eigen::Matrix3Xd observed = Configuration(0.3) + Eigen::Matrix3Xd::Constant(3, 6, 0.02);
  EXPECT_EQ((prior.Denoise({}, observed, 0.0) - observed).cwiseAbs().maxCoeff(), 0.0);
  MarkerPriorOptions off;
  off.neighbours = 0;
  EXPECT_EQ((prior.Denoise(off, observed, 0.01) - observed).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((MarkerPrior().Denoise({}, observed, 0.01) - observed).cwiseAbs().maxCoeff(), 0.0);
}

// A pose away from the training motion (one marker moved far off): with no floor it is pulled
// back to the motion, a floor lets the departure through in proportion f / (f + 1).
TEST(MarkerPriorTest, FloorLetsPosesAwayFromTheMotionThrough) {
  std::vector<Eigen::Matrix3Xd> training;
  for (int i = 0; i < 24; ++i) training.push_back(Configuration(2 * kPi * i / 24));
  MarkerPrior prior;
  prior.Fit(training, 0.0);
  Eigen::Matrix3Xd novel = Configuration(1.0);
  novel(2, 3) += 0.3;  // far from every training frame, across the motion
  const double sigma = 0.01;
  MarkerPriorOptions none, some;
  some.floor = 3.0;
  const double kept_none = prior.Denoise(none, novel, sigma)(2, 3) - Configuration(1.0)(2, 3);
  const double kept_some = prior.Denoise(some, novel, sigma)(2, 3) - Configuration(1.0)(2, 3);
  EXPECT_LT(std::abs(kept_none), 0.05);
  EXPECT_NEAR(kept_some, 0.75 * 0.3, 0.05);
}

// More neighbours than training frames is fine (all are used); a training noise larger than
// the neighbours' spread removes every direction (the estimate is the neighbours' mean).
TEST(MarkerPriorTest, NeighbourCountAndTrainingNoiseAreBounded) {
  std::vector<Eigen::Matrix3Xd> training;
  for (int i = 0; i < 5; ++i) training.push_back(Configuration(0.01 * i));
  MarkerPrior prior;
  prior.Fit(training, 10.0);
  MarkerPriorOptions many;
  many.neighbours = 50;
  const Eigen::Matrix3Xd observed = Configuration(0.02) + Eigen::Matrix3Xd::Constant(3, 6, 0.01);
  Eigen::Matrix3Xd mean = Eigen::Matrix3Xd::Zero(3, 6);
  for (const auto& f : training) mean += f / 5.0;
  EXPECT_LT((prior.Denoise(many, observed, 0.01) - mean).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(MarkerPriorTest, BadInputIsAnInputError) {
  MarkerPrior prior;
  std::vector<Eigen::Matrix3Xd> mixed = {Configuration(0.0), Eigen::Matrix3Xd::Zero(3, 5)};
  EXPECT_THROW(prior.Fit(mixed, 0.0), InputError);
  std::vector<Eigen::Matrix3Xd> nan = {Configuration(0.0), Configuration(1.0)};
  nan[1](0, 0) = std::nan("");
  EXPECT_THROW(prior.Fit(nan, 0.0), InputError);
  EXPECT_THROW(prior.Fit({Configuration(0.0)}, -1.0), InputError);
  prior.Fit({Configuration(0.0), Configuration(1.0), Configuration(2.0)}, 0.0);
  EXPECT_THROW(prior.Denoise({}, Eigen::Matrix3Xd::Zero(3, 4), 0.01), InputError);
  Eigen::Matrix3Xd observed = Configuration(0.5);
  EXPECT_THROW(prior.Denoise({}, observed, std::nan("")), InputError);
  EXPECT_THROW(prior.Denoise({}, observed, -0.1), InputError);
  observed(1, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(prior.Denoise({}, observed, 0.01), InputError);
  MarkerPriorOptions bad;
  bad.neighbours = -1;
  EXPECT_FALSE(bad.Check().empty());
  bad.neighbours = 8;
  bad.floor = std::nan("");
  EXPECT_FALSE(bad.Check().empty());
  EXPECT_THROW(prior.Denoise(bad, Configuration(0.5), 0.01), InputError);
}

}  // namespace
}  // namespace meshsteer
