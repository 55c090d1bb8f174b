#include "transfer/heldout.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <utility>

#include "core/error.h"
#include "core/marker_trajectories.h"

namespace meshsteer {
namespace {

constexpr char kWhat[] = "held-out evaluation";

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

Eigen::Matrix3Xd MarkersAt(const Eigen::Matrix3Xd& mesh, const std::vector<int>& vertices) {
  Eigen::Matrix3Xd markers(3, static_cast<Eigen::Index>(vertices.size()));
  for (std::size_t k = 0; k < vertices.size(); ++k) markers.col(k) = mesh.col(vertices[k]);
  return markers;
}

}  // namespace

std::string HeldOutOptions::Check() const {
  if (protocol == HeldOutProtocol::kBlocks && block_size < 1) return "block size must be >= 1";
  if (first_frame < 1) return "first frame must be >= 1 (frames are 1-based)";
  if (last_frame != 0 && last_frame < first_frame) {
    return "last frame " + std::to_string(last_frame) + " is before first frame " +
           std::to_string(first_frame);
  }
  if (!(noise_percent >= 0.0) || !std::isfinite(noise_percent)) {
    return "noise must be finite and >= 0 (% of the bbox diagonal)";
  }
  return evaluation.Check();
}

bool ParseHeldOutProtocol(const std::string& name, HeldOutOptions* options) {
  if (name == "loo") {
    options->protocol = HeldOutProtocol::kLeaveOneOut;
    return true;
  }
  if (name.size() > 5 && name.compare(0, 5, "block") == 0) {
    const std::string digits = name.substr(5);
    if (digits.size() > 6 || !std::all_of(digits.begin(), digits.end(),
                                          [](char c) { return c >= '0' && c <= '9'; })) {
      return false;
    }
    const int size = std::stoi(digits);
    if (size < 1) return false;
    options->protocol = HeldOutProtocol::kBlocks;
    options->block_size = size;
    return true;
  }
  return false;
}

std::string HeldOutProtocolName(const HeldOutOptions& options) {
  return options.protocol == HeldOutProtocol::kLeaveOneOut
             ? std::string("loo")
             : "block" + std::to_string(options.block_size);
}

std::optional<std::pair<int, int>> ParseFrameRange(const std::string& text) {
  auto parse = [](const std::string& s) -> std::optional<int> {
    if (s.empty() || s.size() > 9) return std::nullopt;
    for (char c : s) {
      if (c < '0' || c > '9') return std::nullopt;
    }
    return std::stoi(s);
  };
  const std::size_t dash = text.find('-');
  const std::optional<int> first = parse(text.substr(0, dash));
  const std::optional<int> last =
      dash == std::string::npos ? first : parse(text.substr(dash + 1));
  if (!first || !last || *first < 1 || *last < *first) return std::nullopt;
  return std::make_pair(*first, *last);
}

HeldOutResult RunHeldOut(const HeldOutOptions& options, const MeshSequence& sequence,
                         const std::vector<int>& marker_vertices, const HeldOutMethod& method) {
  if (const std::string problem = options.Check(); !problem.empty()) {
    ThrowInputError(kWhat, "", problem);
  }
  const int total_frames = sequence.num_frames();
  const int n = sequence.num_vertices();
  const int first = options.first_frame;
  const int last = options.last_frame == 0 ? total_frames : options.last_frame;
  if (first > total_frames || last > total_frames) {
    ThrowInputError(kWhat, "",
                    "frame range " + std::to_string(first) + "-" + std::to_string(last) +
                        " is outside the sequence's " + std::to_string(total_frames) +
                        " frames");
  }
  if (marker_vertices.empty()) ThrowInputError(kWhat, "", "no marker vertices");
  for (int v : marker_vertices) {
    if (v < 0 || v >= n) {
      ThrowInputError(kWhat, "",
                      "marker vertex " + std::to_string(v) + " is outside [0, " +
                          std::to_string(n) + ")");
    }
  }
  const Eigen::Matrix3Xd& rest = options.evaluation.rest ? *options.evaluation.rest
                                                         : sequence.RestOrFirstFrame();
  if (rest.cols() != n) {
    ThrowInputError(kWhat, "",
                    "the rest mesh has " + std::to_string(rest.cols()) + " vertices, expected " +
                        std::to_string(n));
  }
  const double d = BoundingBoxDiagonal(rest);
  const int num_markers = static_cast<int>(marker_vertices.size());

  // Exact and (possibly) noisy markers of every frame in the range, index f - (first - 1).
  const int range_size = last - first + 1;
  std::vector<Eigen::Matrix3Xd> exact_markers;
  std::vector<Eigen::Matrix3Xd> noisy_markers;
  std::mt19937 random(options.seed);
  std::normal_distribution<double> normal(0.0, options.noise_percent / 100.0 * d);
  for (int i = 0; i < range_size; ++i) {
    exact_markers.push_back(MarkersAt(sequence.frames[first - 1 + i], marker_vertices));
    Eigen::Matrix3Xd noisy = exact_markers.back();
    if (options.noise_percent > 0.0) {
      for (int k = 0; k < num_markers; ++k) {
        for (int c = 0; c < 3; ++c) noisy(c, k) += normal(random);
      }
    }
    noisy_markers.push_back(std::move(noisy));
  }
  const std::vector<Eigen::Matrix3Xd>& train_markers_all =
      options.noise_on_training_markers ? noisy_markers : exact_markers;

  // Folds: consecutive groups of range indices.
  const int fold_size = options.protocol == HeldOutProtocol::kLeaveOneOut ? 1 : options.block_size;
  HeldOutResult result;
  result.protocol = HeldOutProtocolName(options);
  result.first_frame = first;
  result.last_frame = last;
  result.truth.topology = sequence.topology;
  result.truth.rate_hz = sequence.rate_hz;
  result.truth.rest = rest;
  result.predicted.topology = sequence.topology;
  result.predicted.rate_hz = sequence.rate_hz;
  result.predicted.rest = rest;
  const bool named = sequence.frame_names.size() == sequence.frames.size();
  MarkerTrajectories driving;
  {
    std::vector<std::string> names;
    for (int k = 0; k < num_markers; ++k) names.push_back("marker" + std::to_string(k));
    driving = MarkerTrajectories(names, range_size, sequence.rate_hz);
  }
  double synthesis_seconds = 0.0;
  for (int begin = 0; begin < range_size; begin += fold_size) {
    const int end = std::min(range_size, begin + fold_size);
    TrainingSet training;
    training.topology = &sequence.topology;
    training.rest = &rest;
    training.marker_vertices = marker_vertices;
    for (int i = 0; i < range_size; ++i) {
      if (i >= begin && i < end) continue;
      training.frames.push_back(first - 1 + i);
      training.meshes.push_back(sequence.frames[first - 1 + i]);
      training.markers.push_back(train_markers_all[i]);
    }
    if (training.frames.empty()) {
      ThrowInputError(kWhat, "",
                      "frames " + std::to_string(first) + "-" + std::to_string(last) +
                          " leave no training frame for the held-out frames " +
                          std::to_string(first + begin) + "-" + std::to_string(first + end - 1));
    }
    result.num_training_frames =
        std::max(result.num_training_frames, static_cast<int>(training.frames.size()));
    const auto train_start = std::chrono::steady_clock::now();
    const Predictor predictor = method(training);
    result.analysis_seconds += SecondsSince(train_start);

    const std::vector<Eigen::Matrix3Xd>& driving_all =
        options.noise_on_driving_markers ? noisy_markers : exact_markers;
    const std::vector<Eigen::Matrix3Xd> test_markers(driving_all.begin() + begin,
                                                     driving_all.begin() + end);
    const auto predict_start = std::chrono::steady_clock::now();
    const std::vector<Eigen::Matrix3Xd> predictions = predictor(test_markers);
    synthesis_seconds += SecondsSince(predict_start);
    if (predictions.size() != test_markers.size()) {
      ThrowInputError(kWhat, "",
                      "the method returned " + std::to_string(predictions.size()) +
                          " meshes for " + std::to_string(test_markers.size()) + " marker frames");
    }
    for (int i = begin; i < end; ++i) {
      const int frame = first - 1 + i;
      const Eigen::Matrix3Xd& prediction = predictions[i - begin];
      if (prediction.cols() != n) {
        ThrowInputError(kWhat, AtFrame(frame + 1),
                        "the method predicted " + std::to_string(prediction.cols()) +
                            " vertices, expected " + std::to_string(n));
      }
      result.truth.frames.push_back(sequence.frames[frame]);
      result.predicted.frames.push_back(prediction);
      if (named) {
        result.truth.frame_names.push_back(sequence.frame_names[frame]);
        result.predicted.frame_names.push_back(sequence.frame_names[frame]);
      }
      for (int k = 0; k < num_markers; ++k) driving.Set(i, k, driving_all[i].col(k));
    }
    ++result.num_folds;
  }
  result.synthesis_ms_per_frame = 1000.0 * synthesis_seconds / range_size;

  EvaluationOptions evaluation = options.evaluation;
  evaluation.rest = rest;
  evaluation.markers = std::move(driving);
  evaluation.marker_vertices.clear();
  for (int k = 0; k < num_markers; ++k) {
    evaluation.marker_vertices["marker" + std::to_string(k)] = marker_vertices[k];
  }
  result.metrics = Evaluate(evaluation, result.truth, result.predicted);
  return result;
}

HeldOutMethod NearestFrameMethod(const NearestFrameOptions& options) {
  return [options](const TrainingSet& training) -> Predictor {
    auto model = std::make_shared<const NearestFrameBaseline>(options, training.meshes,
                                                              training.markers);
    return [model](const std::vector<Eigen::Matrix3Xd>& markers) {
      std::vector<Eigen::Matrix3Xd> meshes;
      for (const Eigen::Matrix3Xd& frame : markers) meshes.push_back(model->Predict(frame).mesh);
      return meshes;
    };
  };
}

HeldOutMethod GlobalRidgeMethod(const GlobalRidgeOptions& options) {
  return [options](const TrainingSet& training) -> Predictor {
    auto model =
        std::make_shared<const GlobalRidgeBaseline>(options, training.meshes, training.markers);
    return [model](const std::vector<Eigen::Matrix3Xd>& markers) {
      std::vector<Eigen::Matrix3Xd> meshes;
      for (const Eigen::Matrix3Xd& frame : markers) meshes.push_back(model->Predict(frame));
      return meshes;
    };
  };
}

nlohmann::json HeldOutToJson(const HeldOutResult& result) {
  return {{"protocol", result.protocol},
          {"first_frame", result.first_frame},
          {"last_frame", result.last_frame},
          {"num_folds", result.num_folds},
          {"num_training_frames", result.num_training_frames},
          {"analysis_seconds", result.analysis_seconds},
          {"synthesis_ms_per_frame", result.synthesis_ms_per_frame},
          {"metrics", EvaluationToJson(result.metrics)}};
}

std::string FarthestPointOptions::Check() const {
  if (num_samples < 1) return "number of samples must be >= 1";
  if (start == Start::kVertex && start_vertex < 0) return "start vertex must be >= 0";
  return "";
}

std::vector<int> FarthestPointSampling(const FarthestPointOptions& options,
                                       const Eigen::Matrix3Xd& positions) {
  constexpr char kFps[] = "farthest-point sampling";
  if (const std::string problem = options.Check(); !problem.empty()) {
    ThrowInputError(kFps, "", problem);
  }
  const Eigen::Index n = positions.cols();
  if (options.num_samples > n) {
    ThrowInputError(kFps, "",
                    std::to_string(options.num_samples) + " samples requested from " +
                        std::to_string(n) + " vertices");
  }
  if (const int v = FirstNonFiniteColumn(positions); v >= 0) {
    ThrowInputError(kFps, "", "vertex " + std::to_string(v) + " is not finite");
  }
  Eigen::Index start = 0;
  if (options.start == FarthestPointOptions::Start::kVertex) {
    if (options.start_vertex >= n) {
      ThrowInputError(kFps, "",
                      "start vertex " + std::to_string(options.start_vertex) +
                          " is outside [0, " + std::to_string(n) + ")");
    }
    start = options.start_vertex;
  } else {
    const Eigen::Vector3d centroid = positions.rowwise().mean();
    (positions.colwise() - centroid).colwise().squaredNorm().minCoeff(&start);
  }
  std::vector<int> chosen{static_cast<int>(start)};
  Eigen::RowVectorXd nearest_sq = (positions.colwise() - positions.col(start)).colwise()
                                      .squaredNorm();
  while (static_cast<int>(chosen.size()) < options.num_samples) {
    Eigen::Index next = 0;
    nearest_sq.maxCoeff(&next);  // first maximum = lowest index on ties
    chosen.push_back(static_cast<int>(next));
    nearest_sq = nearest_sq.cwiseMin(
        (positions.colwise() - positions.col(next)).colwise().squaredNorm());
  }
  return chosen;
}

}  // namespace meshsteer
