// Metrics of evaluation.h against hand-computed values.
#include "transfer/evaluation.h"

#include <cmath>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"

namespace meshsteer {
namespace {

using ::testing::HasSubstr;

// Unit cube [0,1]^3: 8 corners (vertex v has coordinates given by the bits of v), 12 triangles.
// Bounding-box diagonal sqrt(3); centroid (0.5, 0.5, 0.5); every corner at distance sqrt(3)/2
// from it; 18 distinct edges (12 sides of length 1, 6 face diagonals of length sqrt(2)).
MeshSequence Cube(int num_frames) {
  MeshSequence sequence;
  Eigen::Matrix3Xd corners(3, 8);
  for (int v = 0; v < 8; ++v) corners.col(v) << (v & 1), (v >> 1) & 1, (v >> 2) & 1;
  const int faces[12][3] = {{0, 1, 3}, {0, 3, 2}, {4, 6, 7}, {4, 7, 5}, {0, 4, 5}, {0, 5, 1},
                            {2, 3, 7}, {2, 7, 6}, {0, 2, 6}, {0, 6, 4}, {1, 5, 7}, {1, 7, 3}};
  for (const auto& face : faces) sequence.topology.AddFace({face[0], face[1], face[2]});
  for (int f = 0; f < num_frames; ++f) sequence.frames.push_back(corners);
  return sequence;
}

Eigen::Matrix3Xd ScaledAboutCentroid(const Eigen::Matrix3Xd& points, double scale) {
  const Eigen::Vector3d centroid = points.rowwise().mean();
  return (scale * (points.colwise() - centroid)).colwise() + centroid;
}

TEST(EvaluationTest, IdenticalSequencesScoreZero) {
  const MeshSequence truth = Cube(4);
  const EvaluationResult r = Evaluate({}, truth, truth);
  EXPECT_EQ(r.num_frames, 4);
  EXPECT_EQ(r.num_vertices, 8);
  EXPECT_EQ(r.num_edges, 18);
  EXPECT_NEAR(r.diagonal, std::sqrt(3.0), 1e-15);
  EXPECT_EQ(r.diagonal_source, "truth frame 1");
  EXPECT_EQ(r.rms_percent, 0.0);
  EXPECT_EQ(r.e_rms, 0.0);
  EXPECT_EQ(r.kg_percent, 0.0);
  EXPECT_EQ(r.max_percent, 0.0);
  ASSERT_TRUE(r.edge_percent.has_value());
  EXPECT_EQ(*r.edge_percent, 0.0);
  EXPECT_FALSE(r.seam_edge_percent.has_value());
  EXPECT_FALSE(r.marker_mean_percent.has_value());
  // A static truth has no jitter: the ratio is undefined.
  EXPECT_FALSE(r.jitter_ratio.has_value());
  ASSERT_EQ(r.per_frame.size(), 4u);
  EXPECT_EQ(r.per_frame[2].rms_percent, 0.0);
}

TEST(EvaluationTest, ConstantOffsetGivesKnownFigures) {
  const MeshSequence truth = Cube(3);
  MeshSequence predicted = truth;
  const double a = 0.01;  // every vertex moved by a along x
  for (auto& frame : predicted.frames) frame.row(0).array() += a;
  const EvaluationResult r = Evaluate({}, truth, predicted);
  const double d = std::sqrt(3.0);
  // SSE = N F a^2, so RMS% = 100 sqrt(a^2 / 3) / d = 100 a / 3.
  EXPECT_NEAR(r.sse, 8 * 3 * a * a, 1e-15);
  EXPECT_NEAR(r.rms_percent, 100.0 * a / 3.0, 1e-12);
  EXPECT_NEAR(r.e_rms, 20.0 * 100.0 * a / 3.0, 1e-11);
  EXPECT_NEAR(r.max_percent, 100.0 * a / d, 1e-12);
  // ||A~ - A|| = a sqrt(8F); ||A - E(A)|| = sqrt(8F * 3/4): KG% = 100 a sqrt(4/3).
  EXPECT_NEAR(r.kg_percent, 100.0 * a * std::sqrt(4.0 / 3.0), 1e-12);
  EXPECT_NEAR(*r.edge_percent, 0.0, 1e-12);  // a translation keeps every length
  for (const FrameMetrics& fm : r.per_frame) EXPECT_NEAR(fm.rms_percent, 100.0 * a / 3.0, 1e-12);
}

TEST(EvaluationTest, OffsetOfOneVertexInOneFrame) {
  const MeshSequence truth = Cube(2);
  MeshSequence predicted = truth;
  predicted.frames[1].col(5) += Eigen::Vector3d(0.0, 0.03, 0.04);  // distance 0.05
  const EvaluationResult r = Evaluate({}, truth, predicted);
  const double d = std::sqrt(3.0);
  EXPECT_NEAR(r.rms_percent, 100.0 * std::sqrt(0.0025 / (3.0 * 8 * 2)) / d, 1e-12);
  EXPECT_NEAR(r.max_percent, 100.0 * 0.05 / d, 1e-12);
  EXPECT_EQ(r.max_frame, 1);
  EXPECT_EQ(r.max_vertex, 5);
  EXPECT_EQ(r.per_frame[0].rms_percent, 0.0);
  EXPECT_NEAR(r.per_frame[1].rms_percent, 100.0 * std::sqrt(0.0025 / (3.0 * 8)) / d, 1e-12);
}

TEST(EvaluationTest, UniformScalingGivesKnownKgAndEdgeError) {
  const MeshSequence truth = Cube(2);
  MeshSequence predicted = truth;
  const double s = 1.02;
  for (auto& frame : predicted.frames) frame = ScaledAboutCentroid(frame, s);
  const EvaluationResult r = Evaluate({}, truth, predicted);
  // A~ - A = (s - 1)(A - E(A)): KG% = 100 |s - 1|.
  EXPECT_NEAR(r.kg_percent, 100.0 * (s - 1.0), 1e-10);
  // Every edge grows by the factor s: edge% = 100 |s - 1|.
  EXPECT_NEAR(*r.edge_percent, 100.0 * (s - 1.0), 1e-10);
  // Every vertex moves by (s - 1) sqrt(3) / 2: RMS% = 100 (s - 1) / 2 / d with d = sqrt(3).
  EXPECT_NEAR(r.rms_percent, 100.0 * (s - 1.0) / 2.0 / std::sqrt(3.0), 1e-10);
  EXPECT_NEAR(r.max_percent, 100.0 * (s - 1.0) / 2.0, 1e-10);
}

TEST(EvaluationTest, RestMeshSetsTheDiagonal) {
  MeshSequence truth = Cube(2);
  MeshSequence predicted = truth;
  for (auto& frame : predicted.frames) frame.row(1).array() += 0.01;
  truth.rest = 2.0 * truth.frames[0];  // diagonal 2 sqrt(3)
  EvaluationResult r = Evaluate({}, truth, predicted);
  EXPECT_EQ(r.diagonal_source, "truth.rest");
  EXPECT_NEAR(r.diagonal, 2.0 * std::sqrt(3.0), 1e-14);
  EXPECT_NEAR(r.rms_percent, 100.0 * 0.01 / std::sqrt(3.0) / (2.0 * std::sqrt(3.0)), 1e-12);
  EvaluationOptions options;
  options.rest = 4.0 * truth.frames[0];
  r = Evaluate(options, truth, predicted);
  EXPECT_EQ(r.diagonal_source, "options.rest");
  EXPECT_NEAR(r.diagonal, 4.0 * std::sqrt(3.0), 1e-14);
}

TEST(EvaluationTest, JitterOfKnownSinusoids) {
  // Every vertex follows x(f) = A sin(pi f / 2) (the cube translating along x); frames 0..5.
  // Second difference: A (sin(w(f+1)) - 2 sin(wf) + sin(w(f-1))) = -4 sin^2(w/2) A sin(wf)
  // = -2 A sin(pi f / 2). Over f = 1..4 the values sin = 1, 0, -1, 0 give mean square 4 A^2 / 2
  // on x and 0 on y, z: RMS = A sqrt(2 / 3).
  const double amplitude = 0.1;
  MeshSequence truth = Cube(6);
  MeshSequence predicted = truth;
  for (int f = 0; f < 6; ++f) {
    truth.frames[f].row(0).array() += amplitude * std::sin(M_PI * f / 2.0);
    predicted.frames[f].row(0).array() += 3.0 * amplitude * std::sin(M_PI * f / 2.0);
  }
  EvaluationOptions options;
  options.rest = Cube(1).frames[0];
  const EvaluationResult r = Evaluate(options, truth, predicted);
  EXPECT_NEAR(r.jitter_rms_truth, amplitude * std::sqrt(2.0 / 3.0), 1e-14);
  EXPECT_NEAR(r.jitter_rms_predicted, 3.0 * amplitude * std::sqrt(2.0 / 3.0), 1e-14);
  ASSERT_TRUE(r.jitter_ratio.has_value());
  EXPECT_NEAR(*r.jitter_ratio, 3.0, 1e-12);
  // Identical motion: ratio 1.
  EXPECT_NEAR(*Evaluate(options, truth, truth).jitter_ratio, 1.0, 1e-15);
}

TEST(EvaluationTest, PlausibilityAgainstTheRestMesh) {
  const Eigen::Matrix3Xd rest = Cube(1).frames[0];
  MeshSequence predicted = Cube(6);
  // Frame 3 is scaled by 1.05 (every edge 5 % longer); the others are the rest mesh moving
  // along x like the sinusoid of JitterOfKnownSinusoids.
  predicted.frames[3] = ScaledAboutCentroid(rest, 1.05);
  MeshSequence reference = Cube(6);
  for (int f = 0; f < 6; ++f) {
    if (f != 3) predicted.frames[f].row(0).array() += 0.1 * std::sin(M_PI * f / 2.0);
    reference.frames[f].row(0).array() += 0.05 * std::sin(M_PI * f / 2.0);
  }
  // Labels: x < 0.5 is part 0, x > 0.5 part 1; seams are the edges across x.
  std::vector<int> labels(8);
  for (int v = 0; v < 8; ++v) labels[v] = v & 1;
  const PlausibilityResult r = MeasurePlausibility(predicted, rest, labels, &reference);
  ASSERT_EQ(r.edge_percent.size(), 6u);
  for (int f = 0; f < 6; ++f) EXPECT_NEAR(r.edge_percent[f], f == 3 ? 5.0 : 0.0, 1e-9) << f;
  EXPECT_NEAR(r.max_edge_percent, 5.0, 1e-9);
  EXPECT_EQ(r.max_edge_frame, 3);
  EXPECT_NEAR(r.mean_edge_percent, 5.0 / 6.0, 1e-9);
  ASSERT_TRUE(r.max_seam_edge_percent.has_value());
  EXPECT_NEAR(*r.max_seam_edge_percent, 5.0, 1e-9);
  EXPECT_GT(r.jitter_rms, 0.0);
  ASSERT_TRUE(r.jitter_ratio.has_value());
  EXPECT_GT(*r.jitter_ratio, 1.0);
  // Without labels or reference: no seam figure, no ratio.
  const PlausibilityResult plain = MeasurePlausibility(predicted, rest, {}, nullptr);
  EXPECT_FALSE(plain.max_seam_edge_percent.has_value());
  EXPECT_FALSE(plain.jitter_ratio.has_value());
  // Size mismatches are input errors.
  EXPECT_THROW(MeasurePlausibility(predicted, Eigen::Matrix3Xd::Zero(3, 5), {}, nullptr), InputError);
  EXPECT_THROW(MeasurePlausibility(predicted, rest, std::vector<int>(3, 0), nullptr), InputError);
}

TEST(EvaluationTest, SeamEdgesFromLabelsAndFromAList) {
  // Quad 0-1-2-3 as triangles (0 1 2), (0 2 3); unit square in the z = 0 plane.
  MeshSequence truth;
  truth.topology.AddFace({0, 1, 2});
  truth.topology.AddFace({0, 2, 3});
  Eigen::Matrix3Xd square(3, 4);
  square << 0, 1, 1, 0,  //
      0, 0, 1, 1,        //
      0, 0, 0, 0;
  truth.frames = {square};
  EXPECT_EQ(MeshEdges(truth.topology),
            (std::vector<std::pair<int, int>>{{0, 1}, {0, 2}, {0, 3}, {1, 2}, {2, 3}}));
  // Part 0 = {0, 1}, part 1 = {2, 3}: seams (0,2), (0,3), (1,2).
  const std::vector<int> labels = {0, 0, 1, 1};
  EXPECT_EQ(SeamEdges(truth.topology, labels),
            (std::vector<std::pair<int, int>>{{0, 2}, {0, 3}, {1, 2}}));
  // Tear: part 1 moves up by 0.5 as a whole; lengths inside the parts are unchanged.
  MeshSequence predicted = truth;
  predicted.frames[0].block(1, 2, 1, 2).array() += 0.5;
  EvaluationOptions options;
  options.part_labels = labels;
  const EvaluationResult r = Evaluate(options, truth, predicted);
  ASSERT_TRUE(r.seam_edge_percent.has_value());
  EXPECT_EQ(r.num_seam_edges, 3);
  // Seam lengths: (0,2) sqrt2 -> sqrt(1 + 2.25); (0,3) 1 -> 1.5; (1,2) 1 -> 1.5.
  const double seam_diff = (std::sqrt(3.25) - std::sqrt(2.0)) + 0.5 + 0.5;
  const double seam_length = std::sqrt(2.0) + 2.0;
  EXPECT_NEAR(*r.seam_edge_percent, 100.0 * seam_diff / seam_length, 1e-12);
  // All edges: two more, (0,1) and (2,3), both unchanged, length 1 each.
  EXPECT_NEAR(*r.edge_percent, 100.0 * seam_diff / (seam_length + 2.0), 1e-12);
  // The same seams as an explicit list.
  EvaluationOptions listed;
  listed.seam_edges = {{0, 2}, {0, 3}, {1, 2}};
  EXPECT_NEAR(*Evaluate(listed, truth, predicted).seam_edge_percent, *r.seam_edge_percent,
              1e-15);
}

TEST(EvaluationTest, MarkerResidual) {
  const MeshSequence truth = Cube(2);
  const MeshSequence& predicted = truth;
  EvaluationOptions options;
  MarkerTrajectories markers({"a", "b", "unused"}, 2, 30.0);
  // Frame 0: a exactly on vertex 1, b 0.1 away from vertex 6. Frame 1: a 0.2 away, b missing.
  markers.Set(0, 0, truth.frames[0].col(1));
  markers.Set(0, 1, truth.frames[0].col(6) + Eigen::Vector3d(0, 0, 0.1));
  markers.Set(1, 0, truth.frames[1].col(1) + Eigen::Vector3d(0.2, 0, 0));
  markers.Set(0, 2, Eigen::Vector3d(9, 9, 9));
  options.markers = markers;
  options.marker_vertices = {{"a", 1}, {"b", 6}};
  const EvaluationResult r = Evaluate(options, truth, predicted);
  const double d = std::sqrt(3.0);
  EXPECT_EQ(r.num_marker_values, 3);
  EXPECT_NEAR(*r.marker_mean_percent, 100.0 * (0.0 + 0.1 + 0.2) / 3.0 / d, 1e-12);
  EXPECT_NEAR(*r.marker_max_percent, 100.0 * 0.2 / d, 1e-12);
  EXPECT_NEAR(*r.per_frame[0].marker_mean_percent, 100.0 * 0.05 / d, 1e-12);
  EXPECT_NEAR(*r.per_frame[1].marker_max_percent, 100.0 * 0.2 / d, 1e-12);
}

TEST(EvaluationTest, MismatchesAreInputErrors) {
  const MeshSequence truth = Cube(3);
  auto expect_error = [&](const EvaluationOptions& options, const MeshSequence& predicted,
                          const std::string& text) {
    try {
      Evaluate(options, truth, predicted);
      ADD_FAILURE() << "no error, expected one containing '" << text << "'";
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr(text));
    }
  };
  MeshSequence fewer = truth;
  fewer.frames.pop_back();
  expect_error({}, fewer, "frame counts differ: ground truth has 3 frames, prediction has 2");
  MeshSequence narrower = truth;
  narrower.frames[1] = narrower.frames[1].leftCols(7).eval();
  expect_error({}, narrower, "frame 2: vertex counts differ: ground truth has 8 vertices");
  MeshSequence nan = truth;
  nan.frames[2](1, 4) = std::nan("");
  expect_error({}, nan, "frame 3: prediction has a non-finite coordinate at vertex 4");

  EvaluationOptions both;
  both.part_labels = std::vector<int>(8, 0);
  both.seam_edges = {{0, 1}};
  expect_error(both, truth, "not both");
  EvaluationOptions labels;
  labels.part_labels = {0, 1};
  expect_error(labels, truth, "2 labels for 8 vertices");
  EvaluationOptions seam;
  seam.seam_edges = {{0, 8}};
  expect_error(seam, truth, "outside [0, 8)");
  EvaluationOptions rest;
  rest.rest = Eigen::Matrix3Xd::Zero(3, 8);
  expect_error(rest, truth, "zero bounding-box diagonal");
  rest.rest = Eigen::Matrix3Xd::Ones(3, 5);
  expect_error(rest, truth, "has 5 vertices, the sequences have 8");

  EvaluationOptions markers;
  markers.markers = MarkerTrajectories({"a"}, 2, 30.0);
  markers.marker_vertices = {{"a", 0}};
  expect_error(markers, truth, "marker trajectories have 2 frames, the sequences have 3");
  markers.markers = MarkerTrajectories({"a"}, 3, 30.0);
  markers.marker_vertices = {{"b", 0}};
  expect_error(markers, truth, "marker 'b' of the marker map is not in the trajectories");
  markers.marker_vertices = {{"a", 8}};
  expect_error(markers, truth, "maps to vertex 8");
}

TEST(EvaluationTest, TableAndJson) {
  const MeshSequence truth = Cube(3);
  MeshSequence predicted = truth;
  predicted.frames[1].col(0).x() += 0.1;
  EvaluationOptions options;
  options.part_labels = {0, 0, 0, 0, 1, 1, 1, 1};
  const EvaluationResult r = Evaluate(options, truth, predicted);
  const std::string table = FormatEvaluationTable(r, /*per_frame=*/true);
  EXPECT_THAT(table, HasSubstr("RMS%"));
  EXPECT_THAT(table, HasSubstr("KG%"));
  EXPECT_THAT(table, HasSubstr("seam edge%"));
  EXPECT_THAT(table, HasSubstr("jitter ratio"));
  EXPECT_THAT(table, HasSubstr("(frame 2, vertex 0)"));
  const std::string comparison = FormatComparisonTable({{"method", r}, {"ridge", r}});
  EXPECT_THAT(comparison, HasSubstr("method"));
  EXPECT_THAT(comparison, HasSubstr("ridge"));

  const nlohmann::json j = EvaluationToJson(r);
  EXPECT_DOUBLE_EQ(j.at("rms_percent").get<double>(), r.rms_percent);
  EXPECT_DOUBLE_EQ(j.at("kg_percent").get<double>(), r.kg_percent);
  EXPECT_TRUE(j.at("marker_mean_percent").is_null());
  EXPECT_EQ(j.at("per_frame").size(), 3u);
  EXPECT_EQ(j.at("per_frame")[1].at("frame").get<int>(), 1);
  // Round trip through text.
  EXPECT_EQ(nlohmann::json::parse(j.dump()), j);
}

}  // namespace
}  // namespace meshsteer
