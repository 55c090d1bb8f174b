#include "transfer/rigid_fit.h"

#include <random>

#include <gtest/gtest.h>

#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

TEST(RigidFitTest, RecoversKnownTransform) {
  std::mt19937 rng(testing::TestSeed());
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix3Xd src(3, 20);
  for (int i = 0; i < 20; ++i) src.col(i) = Eigen::Vector3d(g(rng), g(rng), g(rng));
  const Rigid3 truth(RotationExp(Eigen::Vector3d(0.3, -1.2, 0.5)), Eigen::Vector3d(1, 2, -3));
  Eigen::Matrix3Xd dst(3, 20);
  for (int i = 0; i < 20; ++i) dst.col(i) = truth * Eigen::Vector3d(src.col(i));
  std::vector<int> all(20);
  for (int i = 0; i < 20; ++i) all[i] = i;
  const Rigid3 fit = FitRigid(src, dst, all);
  EXPECT_LT(fit.rotation.angularDistance(truth.rotation), 1e-9);
  EXPECT_LT((fit.translation - truth.translation).norm(), 1e-9);
}

TEST(RigidFitTest, NeverReturnsAReflection) {
  Eigen::Matrix3Xd src(3, 4), dst(3, 4);
  src << 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1;
  dst = src;
  dst.row(0) *= -1;  // a mirror image: the best proper rotation, not the reflection
  const Rigid3 fit = FitRigid(src, dst, {0, 1, 2, 3});
  EXPECT_NEAR(fit.rotation.toRotationMatrix().determinant(), 1.0, 1e-12);
}

TEST(RigidFitTest, LogExpRoundTripAndMean) {
  for (const Eigen::Vector3d& w : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1e-8, 0, 0),
                                  Eigen::Vector3d(0.5, -0.2, 2.0), Eigen::Vector3d(0, 3.0, 0)}) {
    EXPECT_LT((RotationLog(RotationExp(w)) - w).norm(), 1e-9) << w.transpose();
  }
  const Eigen::Quaterniond a = RotationExp(Eigen::Vector3d(0, 0, 0.2));
  const Eigen::Quaterniond b = RotationExp(Eigen::Vector3d(0, 0, -0.2));
  Eigen::Quaterniond b_flipped = b;
  b_flipped.coeffs() *= -1;  // same rotation, other hemisphere
  EXPECT_LT(MeanRotation({a, b_flipped}).angularDistance(Eigen::Quaterniond::Identity()), 1e-12);
}

TEST(RigidFitTest, VertexNeighborsOfATriangle) {
  const MeshTopology t = MeshTopology::FromTriangles((Eigen::Matrix3Xi(3, 1) << 0, 1, 2).finished());
  const auto nb = VertexNeighbors(t, 4);
  EXPECT_EQ(nb[0], (std::vector<int>{1, 2}));
  EXPECT_TRUE(nb[3].empty());
}

}  // namespace
}  // namespace meshsteer
