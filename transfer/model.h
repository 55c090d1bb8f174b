// The trained part-based model (paper sections 4 and 5): training from a mesh sequence and a
// marker sequence, synthesis of new mesh frames from new markers, and the model file.
//
//   TrainOptions options;                      // defaults chosen by measurement
//   options.synchronized = true;               // markers taken from the mesh frames
//   TrainReport report;
//   Model model = TrainModel(options, mesh, markers, spec, &report, progress);
//   SaveModel("horse.msm", model);
//   MeshSequence out = model.Synthesize({}, new_markers);
//
// Markers and mesh share one coordinate system and unit after `SynthesizeOptions::
// mesh_from_markers` / `marker_scale` (default: they already do). Up axis: TrainOptions::up.
#ifndef MESHSTEER_TRANSFER_MODEL_H_
#define MESHSTEER_TRANSFER_MODEL_H_

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/marker_trajectories.h"
#include "core/rigid3.h"
#include "transfer/marker_prior.h"
#include "transfer/marker_spec.h"
#include "transfer/mesh_sequence.h"
#include "transfer/pose_adaption.h"
#include "transfer/pose_features.h"
#include "transfer/progress.h"
#include "transfer/regression.h"
#include "transfer/segmentation.h"
#include "transfer/shape_model.h"
#include "transfer/skeleton.h"
#include "transfer/synthesis.h"

namespace meshsteer {

struct TrainOptions {
  SegmentationOptions segmentation;
  ShapeModelOptions shape;
  PoseFeatureOptions features;
  RidgeOptions regression;
  PoseAdaptionOptions adaption;
  // true: marker frame i was taken from mesh frame i (the --synchronized case): the markers
  // train the regression directly and are in mesh space. false: the markers are a different
  // motion of the same kind; the regression trains on the mesh's own virtual markers and the
  // markers only calibrate the pose adaption (stage D).
  bool synchronized = false;
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();  // mesh up axis (the Sumner horse: +y)
  // Default synthesis settings stored in the model.
  SynthesisOptions synthesis;
  int max_constraints_per_overlap = 48;
  // Expected noise of the markers: sigma per coordinate, mesh units (after marker_scale /
  // mesh_from_markers). 0 = exact markers, or as estimated (below). It trains the regression
  // noise-aware (errors-in-variables ridge, regression.h), weights the markers' positional
  // constraints in synthesis (noisy_marker_weight) and turns on the synthesis' rigid
  // registration to the markers (SynthesisOptions::register_to_markers).
  double marker_noise = 0.0;
  // Synchronized training with marker_noise = 0: estimate sigma from the training markers'
  // residual against the mesh vertices they sit on (per-marker mean offset in the body frame
  // removed). Exact markers estimate 0.
  bool estimate_marker_noise = true;
  // The positional constraint of a marker with noise sigma weighs
  // 1 / (1 / synthesis.marker_weight + (sigma / d)^2 / noisy_marker_weight), d = the rest
  // mesh's bounding-box diagonal: marker_weight for exact markers, noisy_marker_weight (d /
  // sigma)^2 for noisy ones. Measured on the horse (docs/transfer.md).
  double noisy_marker_weight = 3e-4;
  // Noisy markers only (marker_noise > 0, given or estimated): before the pose features are
  // computed, the driving markers are pulled towards the training configurations near them
  // (marker_prior.h). The positional constraints keep the markers as given. Synchronized
  // training only (the prior is built from the training markers).
  MarkerPriorOptions marker_prior;

  std::string Check() const;  // empty if valid
};

struct PartReport {
  int core_vertices = 0;
  int vertices = 0;          // with overlaps
  int parent = -1;           // virtual skeleton
  int shape_modes = 0;
  double explained_variance = 1.0;
  double rotation_loo_deg = 0.0;  // leave-one-out RMS of the predicted rotation (per axis)
  double shape_loo = 0.0;         // leave-one-out RMS of the shape coefficients (mesh units)
  std::vector<std::string> markers;  // spec markers on this part's core
};

struct TrainReport {
  int num_mesh_frames = 0;
  int num_marker_frames = 0;
  int num_training_pairs = 0;
  int num_vertices = 0;
  double diagonal = 0.0;
  double marker_noise = 0.0;              // sigma used (mesh units), given or estimated
  bool marker_noise_estimated = false;    // sigma estimated from the training markers
  int marker_prior_frames = 0;            // training frames in the marker prior
  int marker_prior_neighbours = 0;        // 0: off
  SegmentationSummary segmentation;
  std::vector<PartReport> parts;
  int root_part = 0;
  std::string reference;                  // "sacrum -> withers"
  std::vector<std::string> limbs;         // "withers -> hoof_fl"
  bool graph_derived = false;             // reference/limbs derived from the skeleton
  double translation_loo_percent = 0.0;   // root translation LOO RMS, % of d
  PoseAdaptionReport adaption;            // unsynchronised training only
  double time_s = 0.0;
  std::string Format() const;             // multi-line human-readable report
};

struct SynthesizeOptions {
  SynthesisOptions solver;           // overrides the model's defaults if use_model_solver false
  bool use_model_solver = true;
  // Markers as positional constraints: -1 = as trained (yes if synchronized), 0 no, 1 yes.
  int use_marker_positions = -1;
  // Driving markers to mesh space: x_mesh = mesh_from_markers * (marker_scale * x_marker).
  double marker_scale = 1.0;
  Rigid3 mesh_from_markers;
  bool warm_start = true;            // (reserved) start each frame from the previous one
  // Marker noise sigma per coordinate (mesh units) for the positional constraints' weight:
  // < 0 = as trained (Model::marker_noise), >= 0 overrides (the regression stays as trained;
  // the marker prior, marker_prior.h, pulls the features with this sigma, 0 = not at all).
  double marker_noise = -1.0;
};

struct SynthesizeReport {
  int num_frames = 0;
  int filled_values = 0;             // missing marker values replaced (transfer/marker_fill.h)
  int filled_by_neighbours = 0;      // of those, moved with their nearest markers (else held)
  std::vector<int> frames_with_filled_markers;  // 0-based
  double seconds = 0.0;
  double ms_per_frame = 0.0;
};

class Model {
 public:
  // --- data (public for serialisation and reports; treat as read-only) ---
  int num_vertices = 0;
  MeshTopology topology;
  Eigen::Matrix3Xd rest;                 // 3 x N
  MarkerSpec spec;                       // with the reference and limbs used
  MarkerGraph graph;
  bool markers_in_mesh_space = true;     // trained synchronized
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  PoseFeatureOptions features;
  std::vector<int> labels;               // N: disjoint part per vertex
  std::vector<std::pair<int, int>> adjacent_pairs;
  std::vector<std::vector<int>> overlaps;
  VirtualSkeleton skeleton;
  std::vector<PartShapeModel> parts;
  std::vector<std::vector<double>> blend_weights;
  std::vector<Eigen::Quaterniond> mean_body_rotations;  // K: mean of body_from_part rotations
  RidgeRegression regression;            // features -> [rot 3K | root translation 3 | shapes]
  FeatureAdaption adaption;              // driving features -> mesh feature space
  SynthesisOptions synthesis;
  int max_constraints_per_overlap = 48;
  double marker_noise = 0.0;             // sigma per coordinate, mesh units (TrainOptions)
  double noisy_marker_weight = 3e-4;     // TrainOptions::noisy_marker_weight
  MarkerPrior marker_prior;              // training marker frames in their body frames
  MarkerPriorOptions marker_prior_options;

  // Weight of the markers' positional constraints for noise sigma (mesh units; < 0 = the
  // model's marker_noise), from solver.marker_weight (TrainOptions::noisy_marker_weight).
  double MarkerWeight(const SynthesisOptions& solver, double sigma = -1.0) const;

  int num_parts() const { return static_cast<int>(parts.size()); }
  // Must be called after the fields are set (TrainModel and LoadModel do).
  void Finalize();

  // One mesh frame (3 x N) from one marker frame (3 x M, spec order, mesh space, all finite).
  // `next` (may be null) is the following frame, for movement directions.
  // `marker_noise` < 0: the model's; else sigma (mesh units) for the marker weight.
  Eigen::Matrix3Xd SynthesizeFrame(const SynthesisOptions& solver, bool use_marker_positions,
                                   const Eigen::Matrix3Xd& markers,
                                   const Eigen::Matrix3Xd* next = nullptr,
                                   SynthesisState* state = nullptr,
                                   double marker_noise = -1.0) const;
  // One mesh frame per marker frame. Throws InputError if a spec marker is absent from
  // `markers` or a marker has no valid value at all.
  MeshSequence Synthesize(const SynthesizeOptions& options, const MarkerTrajectories& markers,
                          SynthesizeReport* report = nullptr,
                          const ProgressCallback& progress = {}) const;

 private:
  Synthesizer synthesizer_;
  std::vector<int> root_parts_of_markers_;
  double diagonal_ = 0.0;
};

// Trains on `mesh` (all its frames) and `markers` (names as in `spec`). Throws InputError on
// bad input: spec vertices out of range, spec markers missing from the marker file, markers
// constant in time or NaN in every frame, a mismatch of frame counts with `synchronized`,
// degenerate parts, invalid options.
Model TrainModel(const TrainOptions& options, const MeshSequence& mesh,
                 const MarkerTrajectories& markers, const MarkerSpec& spec,
                 TrainReport* report = nullptr, const ProgressCallback& progress = {});

// The same from plain frames: meshes[f] 3 x N, marker_frames[j] 3 x M (spec order; NaN =
// missing). With synchronized, marker frame j belongs to mesh frame j.
Model TrainModelFromFrames(const TrainOptions& options, const MeshTopology& topology,
                           const Eigen::Matrix3Xd& rest, const std::vector<Eigen::Matrix3Xd>& meshes,
                           const std::vector<Eigen::Matrix3Xd>& marker_frames,
                           const MarkerSpec& spec, TrainReport* report = nullptr,
                           const ProgressCallback& progress = {});

// Reference edge and limbs from the virtual skeleton for a spec without them: the reference
// is the most rigid pair of markers on the root part or its nearest parts; every other marker
// gets a one-edge limb from the reference marker nearer to it in the skeleton.
MarkerGraph DeriveMarkerGraph(const MarkerSpec& spec, const std::vector<int>& labels,
                              const VirtualSkeleton& skeleton,
                              const std::vector<Eigen::Matrix3Xd>& marker_frames, double diagonal,
                              const Eigen::Vector3d& up);

// Model file: binary, versioned ("MSHSTEER" + version + payload size + FNV-1a 64 checksum).
void SaveModel(const std::string& path, const Model& model);
// Throws InputError naming the file if it is not a model file, of another version, truncated,
// or fails its checksum or size checks.
Model LoadModel(const std::string& path);
std::string SerializeModel(const Model& model);
Model DeserializeModel(const std::string& bytes, const std::string& source);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_MODEL_H_
