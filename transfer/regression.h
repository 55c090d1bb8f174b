// Stage F (paper 4.3): ridge regression from pose parameters to skeleton pose and part shape
// coefficients, lambda per output group by exact closed-form leave-one-out.
//
// Model: y = y_mean + W^T ((x - x_mean) ./ x_scale) (z-scored inputs, unpenalised intercept).
// Dual form (F samples << D features): with the centred, scaled inputs Xs (F x D) and
// K = Xs Xs^T = U diag(e) U^T, the hat matrix is H = 11^T / F + U diag(e / (e + lambda)) U^T
// and the leave-one-out residual of sample i is r_i / (1 - H_ii). Each output group (e.g. the
// rotation of one part) picks its own lambda from a log grid relative to trace(K) / F.
#ifndef MESHSTEER_TRANSFER_REGRESSION_H_
#define MESHSTEER_TRANSFER_REGRESSION_H_

#include <string>
#include <vector>

#include <Eigen/Core>

namespace meshsteer {

struct RidgeOptions {
  // Relative lambdas tried (times trace(K) / F); empty = 10^-6 ... 10^3 in steps of 10^0.25.
  std::vector<double> relative_lambdas;
  // If > 0, use this relative lambda for every group (no search).
  double fixed_relative_lambda = 0.0;
  // Multiplier of the input-noise penalty (Fit with an input noise covariance only).
  double noise_penalty_scale = 1.0;
  std::string Check() const;
};

struct RidgeGroup {
  int begin = 0;  // first output column
  int size = 0;   // number of columns
};

class RidgeRegression {
 public:
  RidgeRegression() = default;
  // x: F x D inputs, y: F x O outputs (finite). groups cover [0, O) (empty = one group).
  // Throws InputError if F < 2, sizes disagree or values are not finite.
  void Fit(const RidgeOptions& options, const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
           std::vector<RidgeGroup> groups = {});
  // Errors-in-variables form: the inputs met at prediction time carry zero-mean noise of
  // covariance `input_noise_covariance` (D x D, input units squared, per input row). The
  // penalty becomes W^T (lambda I + noise_penalty_scale * F * C_s) W with C_s the covariance
  // in z-scored units: the expected extra squared error of the F training rows under that
  // noise, so the weights do not lean on features the noise swamps. lambda is still chosen per
  // group by exact leave-one-out (dual form, one F x F eigendecomposition per grid value). A
  // zero covariance gives the same fit as the overload above. Throws InputError if the
  // covariance is not D x D, not finite or not symmetric.
  void Fit(const RidgeOptions& options, const Eigen::MatrixXd& x, const Eigen::MatrixXd& y,
           std::vector<RidgeGroup> groups, const Eigen::MatrixXd& input_noise_covariance);

  // x: D inputs -> O outputs.
  Eigen::VectorXd Predict(const Eigen::VectorXd& x) const;

  int num_inputs() const { return static_cast<int>(x_mean_.size()); }
  int num_outputs() const { return static_cast<int>(y_mean_.size()); }
  const std::vector<RidgeGroup>& groups() const { return groups_; }
  // Per group: chosen relative lambda and leave-one-out RMS (output units) at that lambda.
  const std::vector<double>& group_relative_lambdas() const { return group_lambdas_; }
  const std::vector<double>& group_loo_rms() const { return group_loo_rms_; }
  // Per group: true if the lambda is at the end of the grid.
  const std::vector<bool>& group_at_grid_edge() const { return group_at_edge_; }

  // Raw access for serialisation.
  Eigen::VectorXd x_mean_, x_scale_, y_mean_;
  Eigen::MatrixXd weights_;  // D x O
  std::vector<RidgeGroup> groups_;
  std::vector<double> group_lambdas_, group_loo_rms_;
  std::vector<bool> group_at_edge_;
};

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_REGRESSION_H_
