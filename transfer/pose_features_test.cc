#include "transfer/pose_features.h"

#include <random>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/testing/testing.h"
#include "transfer/rigid_fit.h"

namespace meshsteer {
namespace {

MarkerGraph Graph() {
  MarkerGraph g;
  g.reference = {0, 1};
  g.limbs = {{1, 2, 3}, {0, 4}};
  return g;
}

TEST(PoseFeaturesTest, InvariantToHeadingAndPosition) {
  std::mt19937 rng(testing::TestSeed());
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Matrix3Xd m(3, 5), next(3, 5);
  for (int k = 0; k < 5; ++k) {
    m.col(k) = Eigen::Vector3d(n(rng), n(rng), n(rng));
    next.col(k) = m.col(k) + 0.1 * Eigen::Vector3d(n(rng), n(rng), n(rng));
  }
  PoseFeatureOptions o;
  o.directions = true;
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  const Eigen::VectorXd a = PoseFeatureRow(o, Graph(), up, m, &next, false);
  EXPECT_EQ(a.size(), NumPoseFeatures(o, Graph(), 5));
  EXPECT_EQ(a.size(), 15 + 3 + 3 + 15);
  // Turn about the up axis and move: identical features.
  const Rigid3 t(RotationExp(Eigen::Vector3d(0, 1.1, 0)), Eigen::Vector3d(3, -1, 2));
  Eigen::Matrix3Xd m2(3, 5), next2(3, 5);
  for (int k = 0; k < 5; ++k) {
    m2.col(k) = t * Eigen::Vector3d(m.col(k));
    next2.col(k) = t * Eigen::Vector3d(next.col(k));
  }
  const Eigen::VectorXd b = PoseFeatureRow(o, Graph(), up, m2, &next2, false);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-9);
  // Tilting the body is not removed.
  const Rigid3 tilt(RotationExp(Eigen::Vector3d(0.5, 0, 0)), Eigen::Vector3d::Zero());
  for (int k = 0; k < 5; ++k) m2.col(k) = tilt * Eigen::Vector3d(m.col(k));
  const Eigen::VectorXd c = PoseFeatureRow(o, Graph(), up, m2, nullptr, false);
  EXPECT_GT((a.head(15) - c.head(15)).cwiseAbs().maxCoeff(), 1e-3);
}

TEST(PoseFeaturesTest, LengthsAndAngles) {
  Eigen::Matrix3Xd m(3, 5);
  m.col(0) << 0, 0, 0;
  m.col(1) << 1, 0, 0;
  m.col(2) << 1, -1, 0;   // first limb edge: down, 90 degrees from the reference
  m.col(3) << 1, -1, 2;   // then along z: 90 degrees from the previous edge
  m.col(4) << -1, 0, 0;   // opposite to the reference: 180 degrees
  PoseFeatureOptions o;
  o.positions = false;
  const Eigen::VectorXd f = PoseFeatureRow(o, Graph(), Eigen::Vector3d::UnitY(), m, nullptr, false);
  ASSERT_EQ(f.size(), 6);
  EXPECT_NEAR(f(0), 1.0, 1e-12);
  EXPECT_NEAR(f(1), 2.0, 1e-12);
  EXPECT_NEAR(f(2), 1.0, 1e-12);
  EXPECT_NEAR(f(3), M_PI / 2, 1e-12);
  EXPECT_NEAR(f(4), M_PI / 2, 1e-12);
  EXPECT_NEAR(f(5), M_PI, 1e-9);
}

Eigen::Matrix3Xd RandomMarkers(std::mt19937* rng, int m) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Matrix3Xd x(3, m);
  for (int k = 0; k < m; ++k) x.col(k) = Eigen::Vector3d(n(*rng), 0.3 * n(*rng), n(*rng));
  return x;
}

// A rigid body turning about up and moving: the template frame follows it exactly, so the
// template (the markers in the body frame) is the same in every frame and the features are
// invariant.
TEST(PoseFeaturesTest, TemplateBodyFrameFollowsARigidBody) {
  std::mt19937 rng(testing::TestSeed() + 3);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  const Eigen::Matrix3Xd body = RandomMarkers(&rng, 6);
  std::vector<Eigen::Matrix3Xd> frames;
  for (int f = 0; f < 8; ++f) {
    const Rigid3 t(RotationExp(Eigen::Vector3d(0, 0.4 * f - 1.0, 0)),
                   Eigen::Vector3d(0.5 * f, 0.1 * f, -0.2 * f));
    Eigen::Matrix3Xd m(3, 6);
    for (int k = 0; k < 6; ++k) m.col(k) = t * Eigen::Vector3d(body.col(k));
    frames.push_back(m);
  }
  MarkerGraph graph = Graph();
  graph.limbs = {{1, 2}, {0, 3}};
  FitBodyTemplate(frames, up, &graph);
  ASSERT_EQ(graph.body_template.cols(), 6);
  EXPECT_LT(graph.body_template.rowwise().mean().norm(), 1e-12);  // centred
  PoseFeatureOptions o;
  const Eigen::VectorXd first = PoseFeatureRow(o, graph, up, frames[0], nullptr, false);
  for (int f = 0; f < 8; ++f) {
    Rigid3 world_from_body;
    ASSERT_TRUE(ComputeBodyFrame(frames[f], graph, up, &world_from_body));
    // The body's up axis is the world's up axis (heading only).
    EXPECT_LT((world_from_body.rotation * Eigen::Vector3d::UnitY() - up).norm(), 1e-12);
    for (int k = 0; k < 6; ++k)
      EXPECT_LT((world_from_body * Eigen::Vector3d(graph.body_template.col(k)) - frames[f].col(k)).norm(),
                1e-9);
    EXPECT_LT((PoseFeatureRow(o, graph, up, frames[f], nullptr, false) - first).cwiseAbs().maxCoeff(), 1e-9);
  }
  // Noise on all markers moves the template frame less than the reference-edge frame.
  std::normal_distribution<double> n(0.0, 0.05);
  double err_template = 0.0, err_edge = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Matrix3Xd noisy = frames[3];
    for (int i = 0; i < noisy.size(); ++i) noisy.data()[i] += n(rng);
    Rigid3 clean_t, clean_e, noisy_t, noisy_e;
    ASSERT_TRUE(ComputeBodyFrame(frames[3], graph, up, &clean_t));
    ASSERT_TRUE(ComputeBodyFrame(noisy, graph, up, &noisy_t));
    ASSERT_TRUE(ComputeBodyFrame(frames[3], graph.reference, up, &clean_e));
    ASSERT_TRUE(ComputeBodyFrame(noisy, graph.reference, up, &noisy_e));
    err_template += (noisy_t.translation - clean_t.translation).squaredNorm();
    err_edge += (noisy_e.translation - clean_e.translation).squaredNorm();
  }
  EXPECT_LT(err_template, 0.6 * err_edge);
}

// The linearised feature noise covariance matches the sample covariance of the features of
// noisy copies of the markers.
TEST(PoseFeaturesTest, NoiseCovarianceMatchesMonteCarlo) {
  std::mt19937 rng(testing::TestSeed() + 4);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  const Eigen::Matrix3Xd m = RandomMarkers(&rng, 5);
  PoseFeatureOptions o;
  o.template_body_frame = false;
  const double sigma = 1e-3;
  const Eigen::MatrixXd cov = PoseFeatureNoiseCovariance(o, Graph(), up, {m}, sigma);
  const Eigen::VectorXd clean = PoseFeatureRow(o, Graph(), up, m, nullptr, false);
  ASSERT_EQ(cov.rows(), clean.size());
  std::normal_distribution<double> n(0.0, sigma);
  const int trials = 4000;
  Eigen::MatrixXd sample = Eigen::MatrixXd::Zero(clean.size(), clean.size());
  for (int t = 0; t < trials; ++t) {
    Eigen::Matrix3Xd noisy = m;
    for (int i = 0; i < noisy.size(); ++i) noisy.data()[i] += n(rng);
    const Eigen::VectorXd e = PoseFeatureRow(o, Graph(), up, noisy, nullptr, false) - clean;
    sample += e * e.transpose() / trials;
  }
  // Sampling error of a covariance from 4000 draws: a few percent of the diagonal scale.
  const double scale = cov.diagonal().maxCoeff();
  EXPECT_LT((sample - cov).cwiseAbs().maxCoeff(), 0.1 * scale);
  EXPECT_NEAR(sample.trace(), cov.trace(), 0.05 * cov.trace());
  EXPECT_EQ(PoseFeatureNoiseCovariance(o, Graph(), up, {m}, 0.0).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_THROW(PoseFeatureNoiseCovariance(o, Graph(), up, {m}, -1.0), InputError);
}

TEST(PoseFeaturesTest, VerticalOrMissingReferenceIsAnError) {
  Eigen::Matrix3Xd m = Eigen::Matrix3Xd::Zero(3, 5);
  m.col(1) << 0, 1, 0;  // parallel to up
  Rigid3 body;
  EXPECT_FALSE(ComputeBodyFrame(m, {0, 1}, Eigen::Vector3d::UnitY(), &body));
  EXPECT_THROW(PoseFeatureMatrix({}, Graph(), Eigen::Vector3d::UnitY(), {m}), InputError);
  m.col(1) << 1, 0, 0;
  m(0, 0) = NAN;
  EXPECT_FALSE(ComputeBodyFrame(m, {0, 1}, Eigen::Vector3d::UnitY(), &body));
}

}  // namespace
}  // namespace meshsteer
