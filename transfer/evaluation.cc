#include "transfer/evaluation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>

#include "core/error.h"

namespace meshsteer {
namespace {

constexpr char kWhat[] = "evaluation";

[[noreturn]] void Fail(const std::string& message) { ThrowInputError(kWhat, "", message); }

// Mean over (frame, edge) of |l - l_gt| and of l_gt, accumulated per frame.
struct EdgeSums {
  double abs_diff = 0.0;
  double truth_length = 0.0;
  double Percent() const { return truth_length > 0 ? 100.0 * abs_diff / truth_length : 0.0; }
};

EdgeSums SumEdges(const std::vector<std::pair<int, int>>& edges, const Eigen::Matrix3Xd& truth,
                  const Eigen::Matrix3Xd& predicted) {
  EdgeSums sums;
  for (const auto& [a, b] : edges) {
    const double l_truth = (truth.col(a) - truth.col(b)).norm();
    const double l_pred = (predicted.col(a) - predicted.col(b)).norm();
    sums.abs_diff += std::abs(l_pred - l_truth);
    sums.truth_length += l_truth;
  }
  return sums;
}

// Sum of squared second temporal differences and the number of scalars in it.
std::pair<double, double> SecondDifferenceSumSquares(const std::vector<Eigen::Matrix3Xd>& frames) {
  double sum = 0.0;
  double count = 0.0;
  for (std::size_t f = 1; f + 1 < frames.size(); ++f) {
    sum += (frames[f + 1] - 2.0 * frames[f] + frames[f - 1]).squaredNorm();
    count += 3.0 * static_cast<double>(frames[f].cols());
  }
  return {sum, count};
}

std::string Fixed(double value, int digits) {
  if (std::isinf(value)) return "inf";
  if (std::isnan(value)) return "nan";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, value);
  return buffer;
}

std::string Fixed(const std::optional<double>& value, int digits) {
  return value ? Fixed(*value, digits) : std::string("-");
}

nlohmann::json OptionalJson(const std::optional<double>& value) {
  if (!value || !std::isfinite(*value)) return nullptr;
  return *value;
}

nlohmann::json NumberJson(double value) {
  if (!std::isfinite(value)) return nullptr;
  return value;
}

}  // namespace

std::string EvaluationOptions::Check() const {
  if (!part_labels.empty() && !seam_edges.empty()) {
    return "give seam edges either as part labels or as an edge list, not both";
  }
  for (const auto& [a, b] : seam_edges) {
    if (a < 0 || b < 0) return "seam edge with a negative vertex index";
  }
  for (const auto& [name, vertex] : marker_vertices) {
    if (vertex < 0) return "marker '" + name + "' has a negative vertex index";
  }
  if (rest && FirstNonFiniteColumn(*rest) >= 0) {
    return "rest mesh has a non-finite coordinate at vertex " +
           std::to_string(FirstNonFiniteColumn(*rest));
  }
  return "";
}

PlausibilityResult MeasurePlausibility(const MeshSequence& predicted, const Eigen::Matrix3Xd& rest,
                                       const std::vector<int>& labels,
                                       const MeshSequence* reference) {
  const int n = predicted.num_vertices();
  if (rest.cols() != n) Fail("the rest mesh has " + std::to_string(rest.cols()) +
                             " vertices, the sequence " + std::to_string(n));
  if (!labels.empty() && static_cast<int>(labels.size()) != n)
    Fail("part labels cover " + std::to_string(labels.size()) + " of " + std::to_string(n) + " vertices");
  PlausibilityResult r;
  const auto edges = MeshEdges(predicted.topology);
  const auto seams = labels.empty() ? std::vector<std::pair<int, int>>{} : SeamEdges(predicted.topology, labels);
  double sum = 0.0;
  for (int f = 0; f < predicted.num_frames(); ++f) {
    const double e = SumEdges(edges, rest, predicted.frames[f]).Percent();
    r.edge_percent.push_back(e);
    sum += e;
    if (e > r.max_edge_percent) {
      r.max_edge_percent = e;
      r.max_edge_frame = f;
    }
    if (!seams.empty()) {
      const double s = SumEdges(seams, rest, predicted.frames[f]).Percent();
      r.max_seam_edge_percent = std::max(r.max_seam_edge_percent.value_or(0.0), s);
    }
  }
  if (predicted.num_frames() > 0) r.mean_edge_percent = sum / predicted.num_frames();
  if (predicted.num_frames() >= 3) {
    const auto [s, c] = SecondDifferenceSumSquares(predicted.frames);
    r.jitter_rms = std::sqrt(s / c);
  }
  if (reference && reference->num_frames() >= 3) {
    if (reference->num_vertices() != n) Fail("the reference motion has another vertex count");
    const auto [s, c] = SecondDifferenceSumSquares(reference->frames);
    if (s > 0) r.jitter_ratio = r.jitter_rms / std::sqrt(s / c);
  }
  return r;
}

std::vector<std::pair<int, int>> MeshEdges(const MeshTopology& topology) {
  std::vector<std::pair<int, int>> edges;
  edges.reserve(topology.face_vertices.size());
  for (int f = 0; f < topology.num_faces(); ++f) {
    const int n = topology.FaceSize(f);
    for (int k = 0; k < n; ++k) {
      const int a = topology.FaceVertex(f, k);
      const int b = topology.FaceVertex(f, (k + 1) % n);
      if (a == b) continue;
      edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

std::vector<std::pair<int, int>> SeamEdges(const MeshTopology& topology,
                                           const std::vector<int>& labels) {
  std::vector<std::pair<int, int>> seams;
  for (const auto& [a, b] : MeshEdges(topology)) {
    if (a >= static_cast<int>(labels.size()) || b >= static_cast<int>(labels.size())) {
      Fail("part labels cover " + std::to_string(labels.size()) +
           " vertices but the faces use vertex " + std::to_string(std::max(a, b)));
    }
    if (labels[a] != labels[b]) seams.emplace_back(a, b);
  }
  return seams;
}

EvaluationResult Evaluate(const EvaluationOptions& options, const MeshSequence& truth,
                          const MeshSequence& predicted) {
  if (const std::string problem = options.Check(); !problem.empty()) Fail(problem);
  const int num_frames = truth.num_frames();
  if (num_frames == 0) Fail("the ground truth has no frames");
  if (predicted.num_frames() != num_frames) {
    Fail("frame counts differ: ground truth has " + std::to_string(num_frames) +
         " frames, prediction has " + std::to_string(predicted.num_frames()));
  }
  const int n = truth.num_vertices();
  if (n == 0) Fail("the ground truth has no vertices");
  for (int f = 0; f < num_frames; ++f) {
    if (truth.frames[f].cols() != n) {
      ThrowInputError(kWhat, AtFrame(f + 1),
                      "ground truth frame has " + std::to_string(truth.frames[f].cols()) +
                          " vertices, expected " + std::to_string(n));
    }
    if (predicted.frames[f].cols() != n) {
      ThrowInputError(kWhat, AtFrame(f + 1),
                      "vertex counts differ: ground truth has " + std::to_string(n) +
                          " vertices, prediction has " +
                          std::to_string(predicted.frames[f].cols()));
    }
    if (const int v = FirstNonFiniteColumn(predicted.frames[f]); v >= 0) {
      ThrowInputError(kWhat, AtFrame(f + 1),
                      "prediction has a non-finite coordinate at vertex " + std::to_string(v));
    }
    if (const int v = FirstNonFiniteColumn(truth.frames[f]); v >= 0) {
      ThrowInputError(kWhat, AtFrame(f + 1),
                      "ground truth has a non-finite coordinate at vertex " + std::to_string(v));
    }
  }

  EvaluationResult result;
  result.num_frames = num_frames;
  result.num_vertices = n;

  // The normaliser d.
  const Eigen::Matrix3Xd* rest = nullptr;
  if (options.rest) {
    rest = &*options.rest;
    result.diagonal_source = "options.rest";
  } else if (truth.rest) {
    rest = &*truth.rest;
    result.diagonal_source = "truth.rest";
  } else {
    rest = &truth.frames[0];
    result.diagonal_source = "truth frame 1";
  }
  if (rest->cols() != n) {
    Fail("the rest mesh (" + result.diagonal_source + ") has " + std::to_string(rest->cols()) +
         " vertices, the sequences have " + std::to_string(n));
  }
  const double d = BoundingBoxDiagonal(*rest);
  if (!(d > 0.0) || !std::isfinite(d)) {
    Fail("the rest mesh (" + result.diagonal_source +
         ") has a zero bounding-box diagonal: the percentages are undefined");
  }
  result.diagonal = d;

  // Edges and seams.
  ValidateTopology(truth.topology, n, "ground truth", "");
  const std::vector<std::pair<int, int>> edges = MeshEdges(truth.topology);
  result.num_edges = static_cast<int>(edges.size());
  std::vector<std::pair<int, int>> seams;
  bool have_seams = false;
  if (!options.part_labels.empty()) {
    if (static_cast<int>(options.part_labels.size()) != n) {
      Fail("part labels: " + std::to_string(options.part_labels.size()) + " labels for " +
           std::to_string(n) + " vertices");
    }
    seams = SeamEdges(truth.topology, options.part_labels);
    have_seams = true;
  } else if (!options.seam_edges.empty()) {
    for (const auto& [a, b] : options.seam_edges) {
      if (a >= n || b >= n) {
        Fail("seam edge (" + std::to_string(a) + ", " + std::to_string(b) +
             ") uses a vertex outside [0, " + std::to_string(n) + ")");
      }
    }
    seams = options.seam_edges;
    have_seams = true;
  }
  result.num_seam_edges = static_cast<int>(seams.size());

  // Markers: (trajectory column, vertex) pairs.
  std::vector<std::pair<int, int>> marker_columns;
  const bool have_markers = options.markers.has_value() && !options.marker_vertices.empty();
  if (have_markers) {
    const MarkerTrajectories& markers = *options.markers;
    if (markers.num_frames() != num_frames) {
      Fail("marker trajectories have " + std::to_string(markers.num_frames()) +
           " frames, the sequences have " + std::to_string(num_frames));
    }
    for (const auto& [name, vertex] : options.marker_vertices) {
      const std::optional<int> column = markers.FindMarker(name);
      if (!column) Fail("marker '" + name + "' of the marker map is not in the trajectories");
      if (vertex >= n) {
        Fail("marker '" + name + "' maps to vertex " + std::to_string(vertex) +
             ", outside [0, " + std::to_string(n) + ")");
      }
      marker_columns.emplace_back(*column, vertex);
    }
  }

  // Per-frame pass.
  double truth_centred_sq = 0.0;
  EdgeSums all_edges;
  EdgeSums all_seams;
  double marker_sum = 0.0;
  double marker_max = 0.0;
  int marker_count = 0;
  double max_distance = 0.0;
  for (int f = 0; f < num_frames; ++f) {
    const Eigen::Matrix3Xd& y = truth.frames[f];
    const Eigen::Matrix3Xd& x = predicted.frames[f];
    const Eigen::Matrix3Xd diff = x - y;
    const Eigen::RowVectorXd distance_sq = diff.colwise().squaredNorm();
    const double sse_f = distance_sq.sum();
    Eigen::Index max_v = 0;
    const double max_sq_f = distance_sq.maxCoeff(&max_v);
    const Eigen::Vector3d centroid = y.rowwise().mean();
    const double centred_sq_f = (y.colwise() - centroid).squaredNorm();
    result.sse += sse_f;
    truth_centred_sq += centred_sq_f;
    if (std::sqrt(max_sq_f) > max_distance || f == 0) {
      max_distance = std::sqrt(max_sq_f);
      result.max_frame = f;
      result.max_vertex = static_cast<int>(max_v);
    }

    FrameMetrics fm;
    fm.frame = f;
    if (static_cast<int>(truth.frame_names.size()) == num_frames) fm.name = truth.frame_names[f];
    fm.rms_percent = 100.0 * std::sqrt(sse_f / (3.0 * n)) / d;
    fm.kg_percent = centred_sq_f > 0 ? 100.0 * std::sqrt(sse_f / centred_sq_f)
                                     : std::numeric_limits<double>::infinity();
    fm.max_percent = 100.0 * std::sqrt(max_sq_f) / d;
    if (!edges.empty()) {
      const EdgeSums sums = SumEdges(edges, y, x);
      all_edges.abs_diff += sums.abs_diff;
      all_edges.truth_length += sums.truth_length;
      fm.edge_percent = sums.Percent();
    }
    if (have_seams && !seams.empty()) {
      const EdgeSums sums = SumEdges(seams, y, x);
      all_seams.abs_diff += sums.abs_diff;
      all_seams.truth_length += sums.truth_length;
      fm.seam_edge_percent = sums.Percent();
    }
    if (have_markers) {
      double frame_sum = 0.0;
      double frame_max = 0.0;
      int frame_count = 0;
      for (const auto& [column, vertex] : marker_columns) {
        if (!options.markers->valid(f, column)) continue;
        const double r =
            100.0 * (options.markers->position(f, column) - x.col(vertex)).norm() / d;
        frame_sum += r;
        frame_max = std::max(frame_max, r);
        ++frame_count;
      }
      if (frame_count > 0) {
        fm.marker_mean_percent = frame_sum / frame_count;
        fm.marker_max_percent = frame_max;
      }
      marker_sum += frame_sum;
      marker_max = std::max(marker_max, frame_max);
      marker_count += frame_count;
    }
    if (options.per_frame) result.per_frame.push_back(std::move(fm));
  }

  const double total_scalars = 3.0 * n * static_cast<double>(num_frames);
  result.rms_percent = 100.0 * std::sqrt(result.sse / total_scalars) / d;
  result.e_rms = 20.0 * result.rms_percent;
  result.kg_percent = truth_centred_sq > 0 ? 100.0 * std::sqrt(result.sse / truth_centred_sq)
                                           : std::numeric_limits<double>::infinity();
  result.max_percent = 100.0 * max_distance / d;
  if (!edges.empty()) result.edge_percent = all_edges.Percent();
  if (have_seams && !seams.empty()) result.seam_edge_percent = all_seams.Percent();
  if (have_markers) {
    result.num_marker_values = marker_count;
    if (marker_count > 0) {
      result.marker_mean_percent = marker_sum / marker_count;
      result.marker_max_percent = marker_max;
    }
  }
  if (num_frames >= 3) {
    const auto [pred_sum, pred_count] = SecondDifferenceSumSquares(predicted.frames);
    const auto [truth_sum, truth_count] = SecondDifferenceSumSquares(truth.frames);
    result.jitter_rms_predicted = std::sqrt(pred_sum / pred_count);
    result.jitter_rms_truth = std::sqrt(truth_sum / truth_count);
    if (result.jitter_rms_truth > 0) {
      result.jitter_ratio = result.jitter_rms_predicted / result.jitter_rms_truth;
    }
  }
  return result;
}

std::string FormatEvaluationTable(const EvaluationResult& r, bool per_frame) {
  std::ostringstream out;
  out << r.num_frames << " frames, " << r.num_vertices << " vertices, " << r.num_edges
      << " edges; d = " << Fixed(r.diagonal, 6) << " (bbox diagonal of " << r.diagonal_source
      << ")\n";
  auto line = [&out](const std::string& label, const std::string& value) {
    char buffer[160];
    std::snprintf(buffer, sizeof(buffer), "  %-24s %s\n", label.c_str(), value.c_str());
    out << buffer;
  };
  line("RMS%", Fixed(r.rms_percent, 4));
  line("E_RMS (20 x RMS%)", Fixed(r.e_rms, 3));
  line("KG%", Fixed(r.kg_percent, 3));
  line("max%", Fixed(r.max_percent, 3) + "  (frame " + std::to_string(r.max_frame + 1) +
                   ", vertex " + std::to_string(r.max_vertex) + ")");
  line("edge%", Fixed(r.edge_percent, 3));
  line("seam edge%", r.num_seam_edges > 0
                         ? Fixed(r.seam_edge_percent, 3) + "  (" +
                               std::to_string(r.num_seam_edges) + " seam edges)"
                         : std::string("-"));
  line("jitter ratio", Fixed(r.jitter_ratio, 3));
  line("marker residual mean%", Fixed(r.marker_mean_percent, 4));
  line("marker residual max%", Fixed(r.marker_max_percent, 4));
  if (per_frame && !r.per_frame.empty()) {
    out << "\n  frame   name        RMS%      KG%    max%   edge%   seam%  marker%\n";
    for (const FrameMetrics& fm : r.per_frame) {
      char buffer[200];
      std::snprintf(buffer, sizeof(buffer), "  %5d   %-8s %7s %8s %7s %7s %7s %8s\n",
                    fm.frame + 1, fm.name.substr(0, 8).c_str(), Fixed(fm.rms_percent, 4).c_str(),
                    Fixed(fm.kg_percent, 3).c_str(), Fixed(fm.max_percent, 3).c_str(),
                    Fixed(fm.edge_percent, 3).c_str(), Fixed(fm.seam_edge_percent, 3).c_str(),
                    Fixed(fm.marker_mean_percent, 4).c_str());
      out << buffer;
    }
  }
  return out.str();
}

std::string FormatComparisonTable(
    const std::vector<std::pair<std::string, EvaluationResult>>& results) {
  std::ostringstream out;
  std::size_t width = 12;
  for (const auto& entry : results) width = std::max(width, entry.first.size() + 2);
  auto cell = [&out, width](const std::string& value) {
    out << std::string(width > value.size() ? width - value.size() : 1, ' ') << value;
  };
  auto row = [&](const char* name, auto value_of) {
    char buffer[64];
    std::snprintf(buffer, sizeof(buffer), "%-16s", name);
    out << buffer;
    for (const auto& entry : results) cell(value_of(entry.second));
    out << "\n";
  };
  {
    char buffer[64];
    std::snprintf(buffer, sizeof(buffer), "%-16s", "metric");
    out << buffer;
    for (const auto& entry : results) cell(entry.first);
    out << "\n";
  }
  row("RMS%", [](const EvaluationResult& r) { return Fixed(r.rms_percent, 4); });
  row("E_RMS", [](const EvaluationResult& r) { return Fixed(r.e_rms, 3); });
  row("KG%", [](const EvaluationResult& r) { return Fixed(r.kg_percent, 3); });
  row("max%", [](const EvaluationResult& r) { return Fixed(r.max_percent, 3); });
  row("edge%", [](const EvaluationResult& r) { return Fixed(r.edge_percent, 3); });
  row("seam edge%", [](const EvaluationResult& r) { return Fixed(r.seam_edge_percent, 3); });
  row("jitter ratio", [](const EvaluationResult& r) { return Fixed(r.jitter_ratio, 3); });
  row("marker mean%", [](const EvaluationResult& r) { return Fixed(r.marker_mean_percent, 4); });
  row("marker max%", [](const EvaluationResult& r) { return Fixed(r.marker_max_percent, 4); });
  return out.str();
}

nlohmann::json EvaluationToJson(const EvaluationResult& r) {
  nlohmann::json j;
  j["num_frames"] = r.num_frames;
  j["num_vertices"] = r.num_vertices;
  j["num_edges"] = r.num_edges;
  j["num_seam_edges"] = r.num_seam_edges;
  j["num_marker_values"] = r.num_marker_values;
  j["diagonal"] = r.diagonal;
  j["diagonal_source"] = r.diagonal_source;
  j["sse"] = r.sse;
  j["rms_percent"] = r.rms_percent;
  j["e_rms"] = r.e_rms;
  j["kg_percent"] = NumberJson(r.kg_percent);
  j["max_percent"] = r.max_percent;
  j["max_frame"] = r.max_frame;
  j["max_vertex"] = r.max_vertex;
  j["edge_percent"] = OptionalJson(r.edge_percent);
  j["seam_edge_percent"] = OptionalJson(r.seam_edge_percent);
  j["jitter_ratio"] = OptionalJson(r.jitter_ratio);
  j["jitter_rms_predicted"] = r.jitter_rms_predicted;
  j["jitter_rms_truth"] = r.jitter_rms_truth;
  j["marker_mean_percent"] = OptionalJson(r.marker_mean_percent);
  j["marker_max_percent"] = OptionalJson(r.marker_max_percent);
  if (!r.per_frame.empty()) {
    nlohmann::json frames = nlohmann::json::array();
    for (const FrameMetrics& fm : r.per_frame) {
      frames.push_back({{"frame", fm.frame},
                        {"name", fm.name},
                        {"rms_percent", fm.rms_percent},
                        {"kg_percent", NumberJson(fm.kg_percent)},
                        {"max_percent", fm.max_percent},
                        {"edge_percent", OptionalJson(fm.edge_percent)},
                        {"seam_edge_percent", OptionalJson(fm.seam_edge_percent)},
                        {"marker_mean_percent", OptionalJson(fm.marker_mean_percent)},
                        {"marker_max_percent", OptionalJson(fm.marker_max_percent)}});
    }
    j["per_frame"] = std::move(frames);
  }
  return j;
}

}  // namespace meshsteer
