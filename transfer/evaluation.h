// Error metrics of a predicted mesh sequence against ground truth: the one definition of
// DESIGN.md ("Evaluation"), used by `meshsteer eval`, the held-out protocols (heldout.h) and
// every test that scores a method. See docs/evaluation.md.
//
// Notation: N vertices, F frames, x_fv (3-vector) = vertex v of predicted frame f, y_fv = the
// same in the ground truth, d = bounding-box diagonal of the rest mesh (EvaluationOptions::rest,
// else truth.rest, else truth frame 0; EvaluationResult::diagonal_source says which).
//   RMS%    = 100 * sqrt(SSE / (3 N F)) / d,  SSE = sum_fv |x_fv - y_fv|^2   (per coordinate)
//   E_RMS   = 20 * RMS%                       (Kavan et al. / Le & Deng's "E_RMS")
//   KG%     = 100 * ||A~ - A||_F / ||A - E(A)||_F (Karni & Gotsman), A = truth as 3N x F,
//             A~ = prediction, E(A) = each frame's vertex centroid repeated over its vertices
//   max%    = 100 * max_fv |x_fv - y_fv| / d
//   edge%   = 100 * mean_{f,e} |l_fe - l~_fe| / mean_{f,e} l_fe over the undirected edges e of
//             the faces (l = truth length, l~ = predicted length); seam edge% the same over the
//             seam edges only (edges whose endpoints carry different part labels, or a list)
//   jitter  = RMS of x_{f+1,v} - 2 x_fv + x_{f-1,v} over f = 1..F-2, all v and coordinates,
//             divided by the same of the truth (needs F >= 3 and a truth that moves)
//   marker residual = 100 * |m_fk - x_{f,v(k)}| / d for every valid driving marker k of frame f
//             and its vertex v(k); mean and max over all (f, k)
// Units: every length is in the mesh's units; d too, so the percentages are unit-free. Marker
// positions must be in the mesh's units (no conversion is applied).
#ifndef MESHSTEER_TRANSFER_EVALUATION_H_
#define MESHSTEER_TRANSFER_EVALUATION_H_

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "core/marker_trajectories.h"
#include "transfer/mesh_sequence.h"

namespace meshsteer {

struct EvaluationOptions {
  // Rest mesh giving the normaliser d (3 x N, same N as the sequences). Default: truth.rest,
  // else truth frame 0.
  std::optional<Eigen::Matrix3Xd> rest;

  // Seam edges, for the seam edge%. Either a part label per vertex (size N; seam edges are the
  // mesh edges whose two endpoints have different labels) or an explicit list of vertex pairs
  // (any pairs, 0-based, need not be mesh edges). Both empty: no seam metric. Both set: error.
  std::vector<int> part_labels;
  std::vector<std::pair<int, int>> seam_edges;

  // Driving markers, for the marker residual: trajectories with one frame per predicted frame
  // (mesh units) and marker name -> vertex (0-based). Markers of the map missing from the
  // trajectories are an error; markers of the trajectories not in the map are ignored; invalid
  // (missing) values are skipped. Unset or empty map: no marker metric.
  std::optional<MarkerTrajectories> markers;
  std::map<std::string, int> marker_vertices;

  // Fill EvaluationResult::per_frame.
  bool per_frame = true;

  // Empty if valid, else what is wrong (checks that do not need the sequences).
  std::string Check() const;
};

// Metrics of one frame (f), with the same definitions restricted to that frame.
struct FrameMetrics {
  int frame = 0;                  // 0-based index into the sequences
  std::string name;               // truth.frame_names[f] if present, else ""
  double rms_percent = 0.0;       // 100 * sqrt(SSE_f / (3 N)) / d
  double kg_percent = 0.0;        // 100 * |A~_f - A_f| / |A_f - centroid_f|
  double max_percent = 0.0;       // 100 * max_v |x_fv - y_fv| / d
  std::optional<double> edge_percent;
  std::optional<double> seam_edge_percent;
  std::optional<double> marker_mean_percent;
  std::optional<double> marker_max_percent;
};

struct EvaluationResult {
  int num_frames = 0;
  int num_vertices = 0;
  int num_edges = 0;       // undirected edges of the faces
  int num_seam_edges = 0;  // 0 if no seam input
  int num_marker_values = 0;  // valid (frame, marker) pairs scored
  double diagonal = 0.0;      // d, mesh units
  std::string diagonal_source;  // "options.rest", "truth.rest" or "truth frame 1"

  double sse = 0.0;          // sum of squared vertex errors, mesh units^2
  double rms_percent = 0.0;
  double e_rms = 0.0;        // 20 * rms_percent
  double kg_percent = 0.0;   // +inf if the truth is degenerate (all frames a single point)
  double max_percent = 0.0;
  int max_frame = 0;         // where max% occurs (0-based)
  int max_vertex = 0;
  std::optional<double> edge_percent;       // unset without faces
  std::optional<double> seam_edge_percent;  // unset without seam input or seam edges
  std::optional<double> jitter_ratio;       // unset if F < 3 or the truth has no jitter
  double jitter_rms_predicted = 0.0;        // mesh units (0 if F < 3)
  double jitter_rms_truth = 0.0;
  std::optional<double> marker_mean_percent;  // unset without marker input
  std::optional<double> marker_max_percent;

  std::vector<FrameMetrics> per_frame;  // one per frame if options.per_frame
};

// Scores `predicted` against `truth`. Throws InputError if the frame counts or vertex counts
// differ, a rest mesh / part label / seam edge / marker vertex does not fit N, the markers'
// frame count differs from F, a mapped marker is missing from the trajectories, or d is 0.
// Topology is taken from `truth` (predicted.topology is not compared: it may be empty).
EvaluationResult Evaluate(const EvaluationOptions& options, const MeshSequence& truth,
                          const MeshSequence& predicted);

// The undirected edges of the faces, each once as (a, b) with a < b, sorted.
std::vector<std::pair<int, int>> MeshEdges(const MeshTopology& topology);

// The edges of `topology` whose endpoints have different labels (labels.size() = N).
std::vector<std::pair<int, int>> SeamEdges(const MeshTopology& topology,
                                           const std::vector<int>& labels);

// Plausibility of a synthesised sequence without ground truth (steering with new motion
// capture): every frame's edge% against the rest mesh (DESIGN.md's edge% with the rest as
// truth; torn or exploded frames show here), the same over part seams, the jitter (RMS of
// second differences) and its ratio to a reference motion's (e.g. the training sequence).
struct PlausibilityResult {
  std::vector<double> edge_percent;   // per frame, against the rest mesh
  double max_edge_percent = 0.0;
  int max_edge_frame = 0;             // 0-based
  double mean_edge_percent = 0.0;
  std::optional<double> max_seam_edge_percent;   // with part labels
  double jitter_rms = 0.0;            // mesh units (0 if F < 3)
  std::optional<double> jitter_ratio; // with a reference motion of >= 3 frames that moves
};
// `labels` (size N, or empty) marks part seams; `reference` (may be null) gives the jitter
// baseline. Throws InputError on size mismatches.
PlausibilityResult MeasurePlausibility(const MeshSequence& predicted, const Eigen::Matrix3Xd& rest,
                                       const std::vector<int>& labels,
                                       const MeshSequence* reference);

// Plain-text table of the summary metrics (one metric per line, fixed format) and, if
// `per_frame` and the result has them, a per-frame table below it. Ends with a newline.
std::string FormatEvaluationTable(const EvaluationResult& result, bool per_frame = false);

// Several results side by side: one column per (label, result), one row per metric. For the
// held-out comparison "method vs baselines".
std::string FormatComparisonTable(
    const std::vector<std::pair<std::string, EvaluationResult>>& results);

// JSON object with every field of `result` (unset optionals are null); "per_frame" is an array
// of objects if present.
nlohmann::json EvaluationToJson(const EvaluationResult& result);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_EVALUATION_H_
