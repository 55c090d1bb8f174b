#include "transfer/shape_model.h"

#include <random>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/testing/testing.h"
#include "transfer/backend_test_util.h"

namespace meshsteer {
namespace {

TEST(ShapeModelTest, AllModesReconstructTrainingFramesExactly) {
  const testing::Finger finger = testing::MakeFinger(12);
  const auto& seq = finger.sequence;
  std::vector<int> all(seq.num_vertices());
  for (int v = 0; v < seq.num_vertices(); ++v) all[v] = v;
  ShapeModelOptions options;
  options.max_modes = 12;
  options.variance_fraction = 1.0;
  std::vector<PartTrainingFit> fits;
  const auto models = BuildShapeModels(options, *seq.rest, seq.frames, {all}, &fits);
  ASSERT_EQ(models.size(), 1u);
  EXPECT_GT(models[0].num_modes(), 1);
  // Orthonormal modes.
  const Eigen::MatrixXd gram = models[0].modes.transpose() * models[0].modes;
  EXPECT_LT((gram - Eigen::MatrixXd::Identity(gram.rows(), gram.cols())).norm(), 1e-9);
  for (int f = 0; f < seq.num_frames(); ++f) {
    const Eigen::Matrix3Xd local = models[0].Shape(fits[0].coefficients[f]);
    Eigen::Matrix3Xd world = fits[0].world_from_part[f].rotation.toRotationMatrix() * local;
    world.colwise() += fits[0].world_from_part[f].translation;
    EXPECT_LT((world - seq.frames[f]).cwiseAbs().maxCoeff(), 1e-7) << "frame " << f;
  }
}

TEST(ShapeModelTest, ARigidPartHasNoShapeVariance) {
  const testing::Finger finger = testing::MakeFinger(12);
  const auto& seq = finger.sequence;
  std::vector<int> tip;  // well inside the last segment: moves rigidly
  for (int v = 0; v < seq.num_vertices(); ++v)
    if ((*seq.rest)(1, v) > 1.2) tip.push_back(v);
  std::vector<PartTrainingFit> fits;
  const auto models = BuildShapeModels({}, *seq.rest, seq.frames, {tip}, &fits);
  EXPECT_EQ(models[0].num_modes(), 0);  // nothing above the numerical floor
  for (int f = 0; f < seq.num_frames(); ++f) {
    Eigen::Matrix3Xd world = fits[0].world_from_part[f].rotation.toRotationMatrix() *
                             models[0].Shape(Eigen::VectorXd());
    world.colwise() += fits[0].world_from_part[f].translation;
    for (size_t i = 0; i < tip.size(); ++i)
      EXPECT_LT((world.col(i) - seq.frames[f].col(tip[i])).norm(), 1e-9);
  }
}

TEST(ShapeModelTest, DegeneratePartsAreInputErrors) {
  const testing::Finger finger = testing::MakeFinger(6);
  const auto& seq = finger.sequence;
  EXPECT_THROW(BuildShapeModels({}, *seq.rest, seq.frames, {{0, 1}}, nullptr), InputError);
  // Ring vertices 0, 12, 24 sit on one line along the tube.
  EXPECT_THROW(BuildShapeModels({}, *seq.rest, seq.frames, {{0, 12, 24}}, nullptr), InputError);
}

}  // namespace
}  // namespace meshsteer
