// Held-out evaluation protocols: train a method on some frames of a mesh sequence (with virtual
// markers at chosen vertices), predict the other frames from their markers, and score the
// concatenated held-out predictions with Evaluate() (evaluation.h). Also farthest-point
// sampling of marker vertices, and the two baselines (baselines.h) wrapped as methods.
//
// Protocols over the frame range [first_frame, last_frame] (1-based, inclusive):
//   loo     each frame of the range is held out once; train on the other frames of the range.
//   blockK  the range is cut into consecutive blocks of K frames (the last may be shorter);
//           each block is held out once; train on the other frames of the range.
// Frames outside the range are never used (the Sumner horse's frames 25-48 repeat 1-24: use
// the range 1-24 or the held-out frames leak into training). Every frame of the range is
// predicted exactly once, so the held-out predictions form a sequence in frame order (jitter is
// meaningful).
// Virtual markers: marker k of frame f = vertex marker_vertices[k] of frame f, plus, if
// noise_percent > 0, Gaussian noise of sigma = noise_percent / 100 * d per coordinate (d = rest
// bbox diagonal), drawn once per (frame, marker, coordinate) from std::mt19937(seed) in frame,
// marker, coordinate order (so a frame's noisy markers are the same in every fold).
#ifndef MESHSTEER_TRANSFER_HELDOUT_H_
#define MESHSTEER_TRANSFER_HELDOUT_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "transfer/baselines.h"
#include "transfer/evaluation.h"
#include "transfer/mesh_sequence.h"

namespace meshsteer {

enum class HeldOutProtocol { kLeaveOneOut, kBlocks };

struct HeldOutOptions {
  HeldOutProtocol protocol = HeldOutProtocol::kLeaveOneOut;
  int block_size = 6;  // kBlocks only
  // Frame range, 1-based inclusive; last_frame = 0 means the last frame of the sequence.
  int first_frame = 1;
  int last_frame = 0;
  // Marker noise: sigma per coordinate, in % of d. 0 = exact markers.
  double noise_percent = 0.0;
  // Noise on the test (driving) markers only (false), or on the training markers too (true).
  // DESIGN.md's "noise 1 % of d: global ridge 0.734 RMS%" is matched by neither at 1 % per
  // coordinate, but by both at 1/sqrt(3) % per coordinate (docs/evaluation.md).
  bool noise_on_training_markers = true;
  // false: the driving markers are exact whatever noise the training markers carry (a
  // diagnostic: what the noisy-trained model gives if the driving noise were taken away).
  bool noise_on_driving_markers = true;
  std::uint32_t seed = 1;
  // Passed to Evaluate(): rest mesh for d (default: sequence.rest, else frame 1), seam edges.
  // Its `markers`/`marker_vertices` are filled by the protocol (the driving test markers).
  EvaluationOptions evaluation;

  // Empty if valid, else what is wrong.
  std::string Check() const;
};

// "loo" -> kLeaveOneOut; "blockK" (K >= 1, e.g. "block6") -> kBlocks with block_size K. Sets
// the protocol fields of `options`; false (options unchanged) if the name is not one of these.
bool ParseHeldOutProtocol(const std::string& name, HeldOutOptions* options);
// "loo" or "blockK".
std::string HeldOutProtocolName(const HeldOutOptions& options);
// "A-B" (1-based, inclusive, 1 <= A <= B) or "A" -> (A, B). nullopt if malformed.
std::optional<std::pair<int, int>> ParseFrameRange(const std::string& text);

// What a method is trained on in one fold.
struct TrainingSet {
  const MeshTopology* topology = nullptr;  // the sequence's faces
  const Eigen::Matrix3Xd* rest = nullptr;  // rest mesh (3 x N) that gives d
  std::vector<int> marker_vertices;        // M vertices, 0-based: marker k sits on vertex [k]
  std::vector<int> frames;                 // 0-based sequence indices of the training frames
  std::vector<Eigen::Matrix3Xd> meshes;    // per training frame, 3 x N
  std::vector<Eigen::Matrix3Xd> markers;   // per training frame, 3 x M (noisy if so configured)
};

// Predicts one mesh (3 x N) per marker frame (3 x M) of a held-out block, in order. Gets the
// whole block so that methods with temporal filtering can use it.
using Predictor =
    std::function<std::vector<Eigen::Matrix3Xd>(const std::vector<Eigen::Matrix3Xd>& markers)>;
// Trains on one fold and returns the predictor for its held-out frames.
using HeldOutMethod = std::function<Predictor(const TrainingSet& training)>;

struct HeldOutResult {
  std::string protocol;          // "loo" or "blockK"
  int first_frame = 0;           // 1-based range actually used
  int last_frame = 0;
  int num_folds = 0;
  int num_training_frames = 0;   // per fold (largest)
  EvaluationResult metrics;      // of the concatenated held-out predictions
  MeshSequence truth;            // the held-out frames, in frame order (names kept)
  MeshSequence predicted;        // the predictions of the same frames
  double analysis_seconds = 0.0;        // training, summed over folds (wall clock, 1 thread)
  double synthesis_ms_per_frame = 0.0;  // prediction time / predicted frames
};

// Runs `method` under the protocol of `options` on `sequence` with markers on
// `marker_vertices`. Throws InputError on bad options, an empty or out-of-range frame range, a
// range that leaves a fold with no training frame, marker vertices outside [0, N), or a
// predictor returning the wrong number or shape of meshes.
HeldOutResult RunHeldOut(const HeldOutOptions& options, const MeshSequence& sequence,
                         const std::vector<int>& marker_vertices, const HeldOutMethod& method);

// The baselines as methods (meshes/markers of the fold in, one prediction per marker frame).
HeldOutMethod NearestFrameMethod(const NearestFrameOptions& options = {});
HeldOutMethod GlobalRidgeMethod(const GlobalRidgeOptions& options = {});

// JSON of a held-out run: protocol, range, folds, timings and "metrics" (EvaluationToJson).
nlohmann::json HeldOutToJson(const HeldOutResult& result);

struct FarthestPointOptions {
  enum class Start {
    kClosestToCentroid,  // the vertex nearest the centroid of all vertices (default)
    kVertex,             // start_vertex
  };
  int num_samples = 16;
  Start start = Start::kClosestToCentroid;
  int start_vertex = 0;  // kVertex only

  std::string Check() const;
};

// Euclidean farthest-point sampling: the start vertex, then repeatedly the vertex whose
// distance to the nearest chosen vertex is largest (ties: lowest index). `positions` is 3 x N
// (normally the rest mesh). Returns num_samples distinct vertex indices in the order chosen
// (the start vertex first). Throws InputError if num_samples > N or start_vertex is out of
// range.
std::vector<int> FarthestPointSampling(const FarthestPointOptions& options,
                                       const Eigen::Matrix3Xd& positions);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_HELDOUT_H_
