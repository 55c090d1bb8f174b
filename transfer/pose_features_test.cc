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
