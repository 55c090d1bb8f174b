// Baselines on synthetic ground truth: rigid alignment, nearest frame, global ridge (including
// its closed-form leave-one-out against brute force).
#include "transfer/baselines.h"

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

using ::testing::HasSubstr;

Eigen::Matrix3Xd RandomPoints(int count, std::mt19937* random) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Matrix3Xd points(3, count);
  for (int i = 0; i < count; ++i) points.col(i) << normal(*random), normal(*random), normal(*random);
  return points;
}

Rigid3 RandomRigid(std::mt19937* random) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Quaterniond q(normal(*random), normal(*random), normal(*random), normal(*random));
  return Rigid3(q.normalized(), Eigen::Vector3d(normal(*random), normal(*random), normal(*random)));
}

TEST(AlignRigidTest, RecoversAKnownTransform) {
  std::mt19937 random(testing::TestSeed());
  const Eigen::Matrix3Xd source = RandomPoints(10, &random);
  const Rigid3 truth = RandomRigid(&random);
  Eigen::Matrix3Xd target = TransformPoints(truth, source);
  double rms = 1.0;
  const Rigid3 found = AlignRigid(source, target, &rms);
  EXPECT_LT(rms, 1e-12);
  EXPECT_LT((found.ToMatrix() - truth.ToMatrix()).cwiseAbs().maxCoeff(), 1e-12);
  // Missing columns are skipped.
  target.col(3).setConstant(std::nan(""));
  const Rigid3 with_gap = AlignRigid(source, target, &rms);
  EXPECT_LT((with_gap.ToMatrix() - truth.ToMatrix()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(AlignRigidTest, NeverReturnsAReflection) {
  std::mt19937 random(testing::TestSeed());
  const Eigen::Matrix3Xd source = RandomPoints(8, &random);
  Eigen::Matrix3Xd mirrored = source;
  mirrored.row(0) *= -1.0;  // the best orthogonal map is a reflection
  const Rigid3 found = AlignRigid(source, mirrored);
  EXPECT_NEAR(found.rotation.toRotationMatrix().determinant(), 1.0, 1e-12);
}

TEST(AlignRigidTest, FewPointsTranslateOnly) {
  Eigen::Matrix3Xd source(3, 2);
  source << 0, 1, 0, 0, 0, 0;
  const Eigen::Matrix3Xd target = source.colwise() + Eigen::Vector3d(1, 2, 3);
  const Rigid3 found = AlignRigid(source, target);
  EXPECT_TRUE(found.rotation.isApprox(Eigen::Quaterniond::Identity()));
  EXPECT_TRUE(found.translation.isApprox(Eigen::Vector3d(1, 2, 3)));
}

// Training data: F frames of an N-vertex "mesh", each a random rigid motion of a base shape
// plus a small non-rigid bend; markers = the vertices listed in `marker_vertices`.
struct Synthetic {
  std::vector<Eigen::Matrix3Xd> meshes;
  std::vector<Eigen::Matrix3Xd> markers;
};

Eigen::Matrix3Xd MarkersOf(const Eigen::Matrix3Xd& mesh, const std::vector<int>& vertices) {
  Eigen::Matrix3Xd markers(3, static_cast<Eigen::Index>(vertices.size()));
  for (std::size_t k = 0; k < vertices.size(); ++k) markers.col(k) = mesh.col(vertices[k]);
  return markers;
}

TEST(NearestFrameBaselineTest, PicksTheRightFrameAndAlignsIt) {
  std::mt19937 random(testing::TestSeed());
  const std::vector<int> marker_vertices = {0, 3, 5, 9};
  Synthetic data;
  for (int f = 0; f < 5; ++f) {
    data.meshes.push_back(RandomPoints(12, &random));
    data.markers.push_back(MarkersOf(data.meshes.back(), marker_vertices));
  }
  const NearestFrameBaseline baseline({}, data.meshes, data.markers);
  // The test frame is training frame 3 moved rigidly: the prediction is that motion of mesh 3.
  const Rigid3 motion = RandomRigid(&random);
  const Eigen::Matrix3Xd expected = TransformPoints(motion, data.meshes[3]);
  Eigen::Matrix3Xd test_markers = MarkersOf(expected, marker_vertices);
  NearestFrameBaseline::Prediction p = baseline.Predict(test_markers);
  EXPECT_EQ(p.training_frame, 3);
  EXPECT_LT(p.marker_rms, 1e-12);
  EXPECT_LT((p.mesh - expected).cwiseAbs().maxCoeff(), 1e-12);
  // One missing marker: still found.
  test_markers.col(1).setConstant(std::nan(""));
  p = baseline.Predict(test_markers);
  EXPECT_EQ(p.training_frame, 3);
  EXPECT_LT((p.mesh - expected).cwiseAbs().maxCoeff(), 1e-10);
  // Without alignment the training mesh comes back unchanged (the closest raw markers).
  NearestFrameOptions raw;
  raw.rigid_alignment = false;
  const NearestFrameBaseline unaligned(raw, data.meshes, data.markers);
  const NearestFrameBaseline::Prediction q = unaligned.Predict(data.markers[2]);
  EXPECT_EQ(q.training_frame, 2);
  EXPECT_EQ(q.mesh, data.meshes[2]);
}

TEST(NearestFrameBaselineTest, BadInputsAreErrors) {
  std::mt19937 random(testing::TestSeed());
  std::vector<Eigen::Matrix3Xd> meshes = {RandomPoints(4, &random), RandomPoints(4, &random)};
  std::vector<Eigen::Matrix3Xd> markers = {RandomPoints(2, &random)};
  EXPECT_THROW(NearestFrameBaseline({}, meshes, markers), InputError);
  markers.push_back(RandomPoints(3, &random));
  try {
    NearestFrameBaseline({}, meshes, markers);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("training frame 2: 3 markers, expected 2"));
  }
  markers[1] = RandomPoints(2, &random);
  const NearestFrameBaseline baseline({}, meshes, markers);
  EXPECT_THROW(baseline.Predict(Eigen::Matrix3Xd::Constant(3, 2, std::nan(""))), InputError);
  EXPECT_THROW(baseline.Predict(Eigen::Matrix3Xd::Zero(3, 5)), InputError);
}

TEST(GlobalRidgeBaselineTest, LinearDataIsPredictedAlmostExactly) {
  // Vertices are an affine function of the marker coordinates: y = B x + c.
  std::mt19937 random(testing::TestSeed());
  const int num_markers = 2;
  const int num_vertices = 7;
  const Eigen::MatrixXd b = Eigen::MatrixXd::Random(3 * num_vertices, 3 * num_markers);
  const Eigen::VectorXd c = Eigen::VectorXd::Random(3 * num_vertices);
  auto mesh_of = [&](const Eigen::Matrix3Xd& markers) {
    const Eigen::VectorXd y =
        b * Eigen::Map<const Eigen::VectorXd>(markers.data(), 3 * num_markers) + c;
    return Eigen::Matrix3Xd(Eigen::Map<const Eigen::Matrix3Xd>(y.data(), 3, num_vertices));
  };
  Synthetic data;
  for (int f = 0; f < 20; ++f) {
    data.markers.push_back(RandomPoints(num_markers, &random));
    data.meshes.push_back(mesh_of(data.markers.back()));
  }
  const GlobalRidgeBaseline ridge({}, data.meshes, data.markers);
  EXPECT_EQ(ridge.relative_lambda(), 1e-8);  // noiseless: the smallest lambda wins
  EXPECT_TRUE(ridge.lambda_at_grid_edge());
  EXPECT_LT(ridge.loo_rms(), 1e-6);
  EXPECT_EQ(ridge.loo_curve().size(), 11u);
  const Eigen::Matrix3Xd test = RandomPoints(num_markers, &random);
  EXPECT_LT((ridge.Predict(test) - mesh_of(test)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(GlobalRidgeBaselineTest, ClosedFormLeaveOneOutMatchesBruteForce) {
  std::mt19937 random(testing::TestSeed());
  std::normal_distribution<double> normal(0.0, 1.0);
  const int num_frames = 9;
  const int num_markers = 4;   // 12 inputs > 8 frames: the dual form matters
  const int num_vertices = 5;  // 15 outputs
  Synthetic data;
  for (int f = 0; f < num_frames; ++f) {
    data.markers.push_back(RandomPoints(num_markers, &random));
    Eigen::Matrix3Xd mesh = RandomPoints(num_vertices, &random);
    mesh.col(0) += 2.0 * data.markers.back().col(1);
    data.meshes.push_back(mesh);
  }
  const double relative_lambda = 0.3;
  GlobalRidgeOptions options;
  options.relative_lambdas = {relative_lambda};
  const GlobalRidgeBaseline ridge(options, data.meshes, data.markers);
  ASSERT_EQ(ridge.loo_curve().size(), 1u);
  const double lambda = ridge.lambda();  // absolute lambda used on the full training set

  // Brute force: primal ridge with an unpenalised intercept, refitted without frame i.
  double sse = 0.0;
  for (int i = 0; i < num_frames; ++i) {
    Eigen::MatrixXd x(num_frames - 1, 3 * num_markers);
    Eigen::MatrixXd y(num_frames - 1, 3 * num_vertices);
    for (int f = 0, row = 0; f < num_frames; ++f) {
      if (f == i) continue;
      x.row(row) = Eigen::Map<const Eigen::RowVectorXd>(data.markers[f].data(), 3 * num_markers);
      y.row(row) = Eigen::Map<const Eigen::RowVectorXd>(data.meshes[f].data(), 3 * num_vertices);
      ++row;
    }
    const Eigen::RowVectorXd x_mean = x.colwise().mean();
    const Eigen::RowVectorXd y_mean = y.colwise().mean();
    x.rowwise() -= x_mean;
    y.rowwise() -= y_mean;
    const Eigen::MatrixXd w =
        (x.transpose() * x + lambda * Eigen::MatrixXd::Identity(x.cols(), x.cols()))
            .ldlt()
            .solve(x.transpose() * y);
    const Eigen::RowVectorXd xi =
        Eigen::Map<const Eigen::RowVectorXd>(data.markers[i].data(), 3 * num_markers);
    const Eigen::RowVectorXd yi =
        Eigen::Map<const Eigen::RowVectorXd>(data.meshes[i].data(), 3 * num_vertices);
    sse += (y_mean + (xi - x_mean) * w - yi).squaredNorm();
  }
  const double brute_rms = std::sqrt(sse / (num_frames * 3.0 * num_vertices));
  EXPECT_NEAR(ridge.loo_curve()[0].second, brute_rms, 1e-10 * brute_rms);

  // And the trained model is that primal ridge on all frames.
  GlobalRidgeOptions fixed;
  fixed.fixed_relative_lambda = relative_lambda;
  const GlobalRidgeBaseline fixed_ridge(fixed, data.meshes, data.markers);
  EXPECT_DOUBLE_EQ(fixed_ridge.lambda(), lambda);
  const Eigen::Matrix3Xd test = RandomPoints(num_markers, &random);
  EXPECT_LT((fixed_ridge.Predict(test) - ridge.Predict(test)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(GlobalRidgeBaselineTest, BadInputsAreErrors) {
  std::mt19937 random(testing::TestSeed());
  const std::vector<Eigen::Matrix3Xd> one_mesh = {RandomPoints(4, &random)};
  const std::vector<Eigen::Matrix3Xd> one_marker = {RandomPoints(2, &random)};
  EXPECT_THROW(GlobalRidgeBaseline({}, one_mesh, one_marker), InputError);  // LOO needs F >= 2
  GlobalRidgeOptions bad;
  bad.relative_lambdas = {-1.0};
  EXPECT_THROW(GlobalRidgeBaseline(bad, one_mesh, one_marker), InputError);
  std::vector<Eigen::Matrix3Xd> meshes = {RandomPoints(4, &random), RandomPoints(4, &random)};
  std::vector<Eigen::Matrix3Xd> markers = {RandomPoints(2, &random), RandomPoints(2, &random)};
  markers[1](0, 1) = std::nan("");
  EXPECT_THROW(GlobalRidgeBaseline({}, meshes, markers), InputError);
  markers[1](0, 1) = 0.0;
  const GlobalRidgeBaseline ridge({}, meshes, markers);
  Eigen::Matrix3Xd test = RandomPoints(2, &random);
  test(2, 0) = std::nan("");
  try {
    ridge.Predict(test);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("marker 0 is missing"));
  }
}

}  // namespace
}  // namespace meshsteer
