#include "transfer/synthesis.h"

#include <gtest/gtest.h>

#include "tests/testing/testing.h"
#include "transfer/backend_test_util.h"
#include "transfer/rigid_fit.h"
#include "transfer/segmentation.h"
#include "transfer/skeleton.h"

namespace meshsteer {
namespace {

struct FingerSetup {
  testing::Finger finger = testing::MakeFinger();
  Segmentation seg;
  VirtualSkeleton skel;
  std::vector<PartShapeModel> models;
  std::vector<PartTrainingFit> fits;
  Synthesizer synth;
  double diagonal = 0;
  FingerSetup() {
    const auto& seq = finger.sequence;
    const auto nb = VertexNeighbors(seq.topology, seq.num_vertices());
    SegmentationOptions so;
    so.num_parts = 3;
    seg = SegmentNearRigidParts(so, *seq.rest, seq.frames, nb);
    skel = BuildVirtualSkeleton(seg, FitPartMotions(*seq.rest, seq.frames, seg.parts), *seq.rest);
    ShapeModelOptions mo;  // every mode: the models represent the training frames exactly
    mo.max_modes = 24;
    mo.variance_fraction = 1.0;
    models = BuildShapeModels(mo, *seq.rest, seq.frames, seg.parts, &fits);
    synth = Synthesizer(models, seg.adjacent_pairs, seg.overlaps, skel.parent, skel.order,
                        ComputeBlendWeights(seg.parts, nb, seq.num_vertices()), seq.num_vertices());
    diagonal = BoundingBoxDiagonal(*seq.rest);
  }
  SynthesisInput TrueInput(int f) const {
    SynthesisInput in;
    for (size_t p = 0; p < models.size(); ++p) {
      in.rotations.push_back(fits[p].world_from_part[f].rotation);
      in.shapes.push_back(fits[p].coefficients[f]);
    }
    in.root_translation = fits[skel.root].world_from_part[f].translation;
    return in;
  }
};

TEST(SynthesisTest, BlendWeightsSumToOne) {
  FingerSetup s;
  const auto nb = VertexNeighbors(s.finger.sequence.topology, s.finger.sequence.num_vertices());
  const auto w = ComputeBlendWeights(s.seg.parts, nb, s.finger.sequence.num_vertices());
  std::vector<double> total(s.finger.sequence.num_vertices(), 0.0);
  for (size_t p = 0; p < w.size(); ++p)
    for (size_t i = 0; i < w[p].size(); ++i) {
      EXPECT_GT(w[p][i], 0.0);
      total[s.seg.parts[p][i]] += w[p][i];
    }
  for (double t : total) EXPECT_NEAR(t, 1.0, 1e-12);
}

TEST(SynthesisTest, TruePosesAndShapesReproduceTrainingFrames) {
  FingerSetup s;
  for (int f : {0, 5, 17}) {
    SynthesisState state;
    SynthesisOptions o;
    s.synth.Solve(o, s.TrueInput(f), &state);
    Eigen::Matrix3Xd out;
    s.synth.Assemble(state, &out);
    EXPECT_LT(testing::RmsPercent(out, s.finger.sequence.frames[f], s.diagonal), 0.01) << "frame " << f;
  }
}

TEST(SynthesisTest, GreedyAlignmentAndRefinementFixBadPredictions) {
  FingerSetup s;
  const int f = 9;
  SynthesisInput in = s.TrueInput(f);
  // Perturb every non-root rotation by ~6 degrees and drop the shape predictions; markers at
  // the middle and the tip pull the chain back.
  for (size_t p = 0; p < in.rotations.size(); ++p) {
    if (static_cast<int>(p) == s.skel.root) continue;
    in.rotations[p] = RotationExp(Eigen::Vector3d(0.1, 0.03, -0.02)) * in.rotations[p];
    in.shapes[p].setZero();
  }
  const auto& truth = s.finger.sequence.frames[f];
  SynthesisOptions greedy;
  greedy.iterations = 0;
  SynthesisState state;
  Eigen::Matrix3Xd out;
  s.synth.Solve(greedy, in, &state);
  s.synth.Assemble(state, &out);
  const double greedy_error = testing::RmsPercent(out, truth, s.diagonal);
  for (int k : {2, 3, 4, 5}) in.markers.emplace_back(s.finger.spec.vertices[k], truth.col(s.finger.spec.vertices[k]));
  SynthesisOptions refine;
  SynthesisReport report;
  s.synth.Solve(refine, in, &state, &report);
  s.synth.Assemble(state, &out);
  const double refined_error = testing::RmsPercent(out, truth, s.diagonal);
  EXPECT_LT(report.final_cost, report.initial_cost);
  EXPECT_LT(refined_error, 0.5 * greedy_error);
}

// The whole prediction misplaced by one rigid transform (as a noisy body frame does):
// registration to exact markers puts it back before any refinement.
TEST(SynthesisTest, RegistrationToMarkersUndoesAGlobalMisplacement) {
  FingerSetup s;
  const int f = 7;
  const auto& truth = s.finger.sequence.frames[f];
  SynthesisInput in = s.TrueInput(f);
  const Rigid3 wrong(RotationExp(Eigen::Vector3d(0.02, 0.15, -0.05)), Eigen::Vector3d(0.05, -0.02, 0.03));
  for (auto& q : in.rotations) q = wrong.rotation * q;
  in.root_translation = wrong * in.root_translation;
  for (int k = 0; k < s.finger.spec.num_markers(); ++k)
    in.markers.emplace_back(s.finger.spec.vertices[k], truth.col(s.finger.spec.vertices[k]));
  SynthesisOptions plain, registered;
  plain.iterations = 0;
  registered.iterations = 0;
  registered.register_to_markers = true;
  SynthesisState state;
  Eigen::Matrix3Xd out;
  s.synth.Solve(plain, in, &state);
  s.synth.Assemble(state, &out);
  EXPECT_GT(testing::RmsPercent(out, truth, s.diagonal), 1.0);
  s.synth.Solve(registered, in, &state);
  s.synth.Assemble(state, &out);
  EXPECT_LT(testing::RmsPercent(out, truth, s.diagonal), 0.01);
  // With the refinement too, the priors moved along: the solution stays put.
  registered.iterations = 4;
  s.synth.Solve(registered, in, &state);
  s.synth.Assemble(state, &out);
  EXPECT_LT(testing::RmsPercent(out, truth, s.diagonal), 0.01);
}

}  // namespace
}  // namespace meshsteer
