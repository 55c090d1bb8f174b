// The two baselines every evaluation runs beside the method (DESIGN.md, "Evaluation"):
//   - nearest training frame: the training mesh whose markers, rigidly aligned to the test
//     markers, fit them best, output rigidly aligned to the markers;
//   - global ridge regression from all marker coordinates (3M) to all vertex coordinates (3N),
//     lambda chosen by exact closed-form leave-one-out over a log grid.
// Both train on mesh frames and the marker positions of those frames (usually the mesh's own
// vertices at the marker vertices) and are applied to new marker frames. The method is worth
// its complexity where it beats them. See docs/evaluation.md for the measured figures.
//
// Shapes: a mesh frame is 3 x N (column v = vertex v), a marker frame is 3 x M (column k =
// marker k), both in the mesh's units. Missing markers are NaN columns (as
// MarkerTrajectories::Frame gives them).
#ifndef MESHSTEER_TRANSFER_BASELINES_H_
#define MESHSTEER_TRANSFER_BASELINES_H_

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/rigid3.h"

namespace meshsteer {

// Least-squares rigid transform target_from_source (Kabsch / Umeyama without scale, reflection
// excluded) minimising sum_k |R source_k + t - target_k|^2 over the columns k where both are
// finite. Both 3 x K, same K. Fewer than 3 usable columns: translation-only with 1-2 columns
// (rotation identity), identity with 0. Degenerate (collinear) point sets give one of the
// minimisers. `rms` (optional) receives sqrt(mean |R s + t - t_k|^2) over the used columns.
Rigid3 AlignRigid(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                  double* rms = nullptr);

// Applies `target_from_source` to every column of a 3 x N matrix.
Eigen::Matrix3Xd TransformPoints(const Rigid3& target_from_source,
                                 const Eigen::Matrix3Xd& points_in_source);

struct NearestFrameOptions {
  // Align each training frame's markers rigidly to the test markers before comparing, and
  // output the chosen training mesh under that transform. false: compare raw positions and
  // output the training mesh as it is.
  bool rigid_alignment = true;

  std::string Check() const { return ""; }
};

class NearestFrameBaseline {
 public:
  // meshes: F frames, each 3 x N; markers: F frames, each 3 x M, finite. Throws InputError if
  // F = 0, the counts differ, the shapes differ between frames, or a value is not finite.
  NearestFrameBaseline(const NearestFrameOptions& options, std::vector<Eigen::Matrix3Xd> meshes,
                       std::vector<Eigen::Matrix3Xd> markers);

  struct Prediction {
    Eigen::Matrix3Xd mesh;       // 3 x N
    int training_frame = 0;      // index into the training frames
    double marker_rms = 0.0;     // RMS marker distance after alignment, mesh units
    Rigid3 markers_from_training;  // the alignment applied (identity without alignment)
  };
  // markers: 3 x M (NaN columns = missing, skipped; at least one must be finite).
  Prediction Predict(const Eigen::Matrix3Xd& markers) const;

  int num_training_frames() const { return static_cast<int>(meshes_.size()); }

 private:
  NearestFrameOptions options_;
  std::vector<Eigen::Matrix3Xd> meshes_;
  std::vector<Eigen::Matrix3Xd> markers_;
};

struct GlobalRidgeOptions {
  // Candidate lambdas, relative to the mean eigenvalue of the centred marker Gram matrix
  // (trace(Xc Xc^T) / F), so the grid does not depend on the units or on M. Empty: the default
  // grid of decades 10^-8, 10^-7, ..., 10^2 (11 values: the grid that reproduces DESIGN.md's
  // reference figures best, see docs/evaluation.md; a finer grid picks a slightly better
  // lambda).
  std::vector<double> relative_lambdas;
  // If > 0: use this relative lambda and skip the leave-one-out search.
  double fixed_relative_lambda = 0.0;
  // false: the grid and the fixed value are absolute lambdas (mesh units^2) instead (the
  // default grid then spans the decades 10^-6 ... 10^4).
  bool relative_to_gram_scale = true;

  std::string Check() const;
};

// Ridge regression with an unpenalised intercept (centred data): y = y_mean + W^T (x - x_mean),
// x = the 3M marker coordinates of a frame (marker-major: x0 y0 z0 x1 ...), y = the 3N vertex
// coordinates. Trained in the dual (F x F) form, since F << 3M, 3N are common; lambda minimises
// the exact leave-one-out error sum_i |r_i|^2 / (1 - H_ii)^2 with H = 11^T / F + K (K + lambda
// I)^-1, K = Xc Xc^T (the held-out frame is also left out of the centring).
class GlobalRidgeBaseline {
 public:
  // Same inputs and errors as NearestFrameBaseline; needs F >= 2 unless a fixed lambda is given.
  GlobalRidgeBaseline(const GlobalRidgeOptions& options,
                      const std::vector<Eigen::Matrix3Xd>& meshes,
                      const std::vector<Eigen::Matrix3Xd>& markers);

  // markers: 3 x M, all finite (InputError otherwise). Returns 3 x N.
  Eigen::Matrix3Xd Predict(const Eigen::Matrix3Xd& markers) const;

  double relative_lambda() const { return relative_lambda_; }
  double lambda() const { return lambda_; }  // absolute, mesh units^2
  // Leave-one-out RMS per coordinate of the chosen lambda over the training frames, mesh units
  // (0 with a fixed lambda).
  double loo_rms() const { return loo_rms_; }
  // True if the chosen lambda is the smallest or largest of the grid (widen the grid).
  bool lambda_at_grid_edge() const { return lambda_at_grid_edge_; }
  // (relative lambda, LOO RMS per coordinate) for every grid value tried.
  const std::vector<std::pair<double, double>>& loo_curve() const { return loo_curve_; }

 private:
  int num_vertices_ = 0;
  int num_markers_ = 0;
  Eigen::VectorXd x_mean_;  // 3M
  Eigen::VectorXd y_mean_;  // 3N
  Eigen::MatrixXd weights_;  // 3M x 3N
  double relative_lambda_ = 0.0;
  double lambda_ = 0.0;
  double loo_rms_ = 0.0;
  bool lambda_at_grid_edge_ = false;
  std::vector<std::pair<double, double>> loo_curve_;
};

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_BASELINES_H_
