#include "transfer/pose_adaption.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

Eigen::MatrixXd Angles(int frames, double phase, double speed, double amplitude, double offset) {
  Eigen::MatrixXd a(frames, 2);
  for (int j = 0; j < frames; ++j) {
    const double t = 2 * M_PI * (phase + speed * j) / 24.0;
    a(j, 0) = offset + amplitude * std::sin(t);
    a(j, 1) = offset + amplitude * std::cos(2 * t) * 0.5;
  }
  return a;
}

TEST(PoseAdaptionTest, RecoversPhaseAndSpeedOfACyclicSequence) {
  const Eigen::MatrixXd mesh = Angles(24, 0.0, 1.0, 0.5, 1.0);
  // A slower recording (0.5 mesh frames per marker frame) starting at mesh frame 7, with a
  // larger range of motion and another offset: the z-scored angles still match.
  const Eigen::MatrixXd mocap = Angles(60, 7.0, 0.5, 0.9, 0.3);
  PoseAdaptionReport report;
  const FeatureAdaption adaption = AdaptPose({}, mesh, mocap, mesh, mocap, true, &report);
  EXPECT_TRUE(report.cyclic);
  EXPECT_NEAR(report.speed, 0.5, 0.03);
  EXPECT_NEAR(std::fmod(report.phase + 24.0, 24.0), 7.0, 0.6);
  // Variance adaption maps the marker parameters onto the mesh's mean and spread.
  const Eigen::VectorXd mapped = adaption.Apply(mocap.row(10).transpose());
  const Eigen::VectorXd expected = mesh.row(report.mapping[10]).transpose();
  EXPECT_LT((mapped - expected).cwiseAbs().maxCoeff(), 0.08);
}

TEST(PoseAdaptionTest, DynamicTimeWarpingIsMonotone) {
  Eigen::MatrixXd mesh(30, 1), mocap(45, 1);
  for (int i = 0; i < 30; ++i) mesh(i, 0) = std::pow(i / 29.0, 2);
  for (int j = 0; j < 45; ++j) mocap(j, 0) = std::pow(j / 44.0, 2);
  PoseAdaptionOptions options;
  options.cyclic = PoseAdaptionOptions::Cyclic::kNo;
  PoseAdaptionReport report;
  AdaptPose(options, mesh, mocap, mesh, mocap, false, &report);
  ASSERT_EQ(report.mapping.size(), 45u);
  for (size_t j = 1; j < report.mapping.size(); ++j) EXPECT_GE(report.mapping[j], report.mapping[j - 1]);
  EXPECT_LE(std::abs(report.mapping[44] - 29), 2);
  EXPECT_LE(std::abs(report.mapping[22] - 15), 3);
}

TEST(PoseAdaptionTest, ConstantMarkersAreAnInputError) {
  const Eigen::MatrixXd mesh = Angles(24, 0.0, 1.0, 0.5, 1.0);
  const Eigen::MatrixXd still = Eigen::MatrixXd::Constant(30, 2, 0.4);
  EXPECT_THROW(AdaptPose({}, mesh, still, mesh, still, true, nullptr), InputError);
}

}  // namespace
}  // namespace meshsteer
