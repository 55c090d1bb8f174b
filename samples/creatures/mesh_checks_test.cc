#include "samples/creatures/mesh_checks.h"

#include <gtest/gtest.h>

#include <random>

#include "tests/testing/testing.h"

namespace meshsteer::creatures {
namespace {

// Unit tetrahedron with outward orientation.
void Tetrahedron(Eigen::Matrix3Xd* v, Eigen::Matrix3Xi* t) {
  v->resize(3, 4);
  *v << 0, 1, 0, 0,  //
      0, 0, 1, 0,    //
      0, 0, 0, 1;
  t->resize(3, 4);
  *t << 0, 0, 0, 1,  //
      2, 1, 3, 2,    //
      1, 3, 2, 3;
}

TEST(MeshChecks, TetrahedronIsClosedGenusZero) {
  Eigen::Matrix3Xd v;
  Eigen::Matrix3Xi t;
  Tetrahedron(&v, &t);
  const MeshTopologyReport r = CheckTopology(4, t);
  EXPECT_TRUE(r.IsClosedManifold()) << r.ToString();
  EXPECT_EQ(r.euler_characteristic, 2);
  EXPECT_NEAR(SignedVolume(v, t), 1.0 / 6.0, 1e-12);
  EXPECT_EQ(CountSelfIntersections(v, t), 0);
}

TEST(MeshChecks, DetectsFlippedTriangleAndHole) {
  Eigen::Matrix3Xd v;
  Eigen::Matrix3Xi t;
  Tetrahedron(&v, &t);
  Eigen::Matrix3Xi flipped = t;
  std::swap(flipped(1, 0), flipped(2, 0));
  EXPECT_EQ(CheckTopology(4, flipped).misoriented_edges, 3);
  const Eigen::Matrix3Xi open = t.leftCols(3);
  const MeshTopologyReport r = CheckTopology(4, open);
  EXPECT_EQ(r.boundary_edges, 3);
  EXPECT_FALSE(r.IsClosedManifold());
}

TEST(MeshChecks, DetectsCrossingTriangles) {
  Eigen::Matrix3Xd v(3, 6);
  v << 0, 1, 0, 0.2, 0.2, 0.2,  //
      0, 0, 1, 0.2, 0.2, 0.2,   //
      0, 0, 0, -1, 1, 1;
  v(0, 5) = 0.3;
  v(1, 4) = 0.3;
  Eigen::Matrix3Xi t(3, 2);
  t << 0, 3, 1, 4, 2, 5;
  EXPECT_EQ(CountSelfIntersections(v, t), 1);
  v.row(2).tail(3).array() += 3.0;  // move the second triangle away
  EXPECT_EQ(CountSelfIntersections(v, t), 0);
}

TEST(MeshChecks, FitRigidRecoversTransform) {
  std::mt19937 rng(testing::TestSeed());
  std::normal_distribution<double> normal;
  Eigen::Matrix3Xd source(3, 20);
  for (int i = 0; i < source.size(); ++i) source.data()[i] = normal(rng);
  const Eigen::Quaterniond q = Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng)).normalized();
  const Rigid3 t(q, Eigen::Vector3d(1, 2, 3));
  Eigen::Matrix3Xd target(3, 20);
  for (int i = 0; i < 20; ++i) target.col(i) = t * Eigen::Vector3d(source.col(i));
  const RigidFitResult fit = FitRigid(source, target);
  EXPECT_LT(fit.rms_m, 1e-12);
  EXPECT_LT((fit.target_from_source.translation - t.translation).norm(), 1e-12);
}

}  // namespace
}  // namespace meshsteer::creatures
