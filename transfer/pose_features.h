// Stage C (paper Table 1): pose parameters of a marker frame, in a body-fixed frame.
//
// Body frame (METHOD.md, B): origin at the midpoint of the reference edge (a, b); x axis along
// the reference edge a -> b projected onto the horizontal plane; y axis = up; z = x cross y.
// world_from_body maps body coordinates to the markers' (world) coordinates. Only the heading
// about `up` is removed: pitch and roll of the body stay in the parameters.
//
// Marker parameters M_mocap (one row per frame), in this order, each group optional:
//   positions   3 per marker: the marker in the body frame (units of the markers)
//   lengths     1 per limb edge: |m_j - m_i| (a change signals the bend of a joint in between)
//   angles      1 per limb edge: alpha_1 = angle(e_ref, first limb edge), alpha_j = angle
//               between successive limb edges (radians)
//   directions  3 per marker: unit direction of movement m(f+1) - m(f) in the body frame
//               (backward difference at the last frame; 0 where the marker does not move)
#ifndef MESHSTEER_TRANSFER_POSE_FEATURES_H_
#define MESHSTEER_TRANSFER_POSE_FEATURES_H_

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/rigid3.h"

namespace meshsteer {

// The paper's marker graph: reference edge and limbs (simple paths), as marker indices.
struct MarkerGraph {
  std::pair<int, int> reference{0, 1};
  std::vector<std::vector<int>> limbs;
  // Optional body template (FitBodyTemplate): marker positions in the body frame (3 x M, their
  // weighted centroid at 0) and weights (M, >= 0). Set: the body frame is the heading about up
  // and the translation that fit the template to all markers best (weighted least squares),
  // which averages marker noise over all markers; empty: the reference-edge frame.
  Eigen::Matrix3Xd body_template;
  Eigen::VectorXd body_weights;
};

struct PoseFeatureOptions {
  bool positions = true;
  bool lengths = true;
  bool angles = true;
  bool directions = false;  // measured: hurts held-out error on the horse (docs/transfer.md)
  // Body frame from all markers (a template fitted in training, FitBodyTemplate) instead of
  // the reference edge: averages marker noise; measured better with exact markers too
  // (docs/transfer.md). TrainModel uses it for synchronized training only.
  bool template_body_frame = true;
  std::string Check() const { return ""; }
};

// world_from_body of a marker frame (3 x M, column k = marker k). Returns false if the
// reference markers are missing (NaN) or the reference edge is (nearly) parallel to `up`.
bool ComputeBodyFrame(const Eigen::Matrix3Xd& markers, const std::pair<int, int>& reference,
                      const Eigen::Vector3d& up, Rigid3* world_from_body);

// The same for a graph: the template frame if the graph has a template (the heading is the
// least-squares rotation about `up`, the origin the weighted marker centroid), else the
// reference-edge frame. False if the frame cannot be formed (markers missing, degenerate).
bool ComputeBodyFrame(const Eigen::Matrix3Xd& markers, const MarkerGraph& graph,
                      const Eigen::Vector3d& up, Rigid3* world_from_body);

// Fits graph->body_template and body_weights (uniform) to training marker frames (3 x M each,
// finite): start from the reference-edge frames, then alternate template = mean marker
// position in the body frame and the template fit of each frame. Throws InputError if a body
// frame cannot be formed.
void FitBodyTemplate(const std::vector<Eigen::Matrix3Xd>& frames, const Eigen::Vector3d& up,
                     MarkerGraph* graph, int iterations = 3);

// Number of feature columns for M markers.
int NumPoseFeatures(const PoseFeatureOptions& options, const MarkerGraph& graph, int num_markers);

// Feature rows of a marker sequence: frames[f] is 3 x M (finite). Returns F x D. Throws
// InputError (naming frame f, 1-based) if a body frame cannot be formed.
Eigen::MatrixXd PoseFeatureMatrix(const PoseFeatureOptions& options, const MarkerGraph& graph,
                                  const Eigen::Vector3d& up,
                                  const std::vector<Eigen::Matrix3Xd>& frames);

// One feature row for frame `current`; `next` is the following frame for the directions (or
// the previous one with `next_is_previous`), may be null (directions 0).
Eigen::VectorXd PoseFeatureRow(const PoseFeatureOptions& options, const MarkerGraph& graph,
                               const Eigen::Vector3d& up, const Eigen::Matrix3Xd& current,
                               const Eigen::Matrix3Xd* next, bool next_is_previous);

// Expected covariance (D x D, feature units squared) of one feature row when every marker
// coordinate carries independent zero-mean noise of `sigma` (marker units): the linearised
// (central differences) propagation J J^T sigma^2, averaged over `frames` (as
// PoseFeatureMatrix pairs them; for the directions, the noise of the neighbouring frame
// counts too). sigma = 0 gives zeros. Throws InputError if sigma is negative or not finite, or
// as PoseFeatureMatrix.
Eigen::MatrixXd PoseFeatureNoiseCovariance(const PoseFeatureOptions& options,
                                           const MarkerGraph& graph, const Eigen::Vector3d& up,
                                           const std::vector<Eigen::Matrix3Xd>& frames,
                                           double sigma);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_POSE_FEATURES_H_
