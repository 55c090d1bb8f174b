#include "transfer/regression.h"

#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "core/error.h"

namespace meshsteer {

std::string RidgeOptions::Check() const {
  std::ostringstream why;
  for (double l : relative_lambdas)
    if (!(l > 0) || !std::isfinite(l)) why << "relative lambdas must be positive; ";
  if (!(fixed_relative_lambda >= 0) || !std::isfinite(fixed_relative_lambda))
    why << "fixed_relative_lambda must be >= 0; ";
  return why.str();
}

void RidgeRegression::Fit(const RidgeOptions& options, const Eigen::MatrixXd& x,
                          const Eigen::MatrixXd& y, std::vector<RidgeGroup> groups) {
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("regression options", "", why);
  const int f = static_cast<int>(x.rows());
  if (f < 2) ThrowInputError("regression", "", "needs at least 2 training frames");
  if (y.rows() != f) ThrowInputError("regression", "", "inputs and outputs differ in frame count");
  if (!x.allFinite() || !y.allFinite())
    ThrowInputError("regression", "", "training data contains NaN or infinite values");
  const int o = static_cast<int>(y.cols());
  if (groups.empty()) groups.push_back({0, o});
  x_mean_ = x.colwise().mean().transpose();
  Eigen::MatrixXd xs = x.rowwise() - x_mean_.transpose();
  x_scale_ = (xs.colwise().squaredNorm() / f).cwiseSqrt().transpose();
  const double max_scale = x_scale_.size() ? x_scale_.maxCoeff() : 0.0;
  for (int j = 0; j < x_scale_.size(); ++j) {
    // Constant columns carry no information: scale 1 keeps them at 0 after centring.
    if (!(x_scale_(j) > 1e-12 * std::max(1.0, max_scale))) x_scale_(j) = std::numeric_limits<double>::infinity();
  }
  for (int j = 0; j < xs.cols(); ++j) xs.col(j) /= x_scale_(j);
  y_mean_ = y.colwise().mean().transpose();
  const Eigen::MatrixXd yc = y.rowwise() - y_mean_.transpose();
  const Eigen::MatrixXd k = xs * xs.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(k);
  const Eigen::VectorXd e = eig.eigenvalues().cwiseMax(0.0);
  const Eigen::MatrixXd& u = eig.eigenvectors();
  const double scale = std::max(k.trace() / f, 1e-300);
  std::vector<double> grid = options.relative_lambdas;
  if (options.fixed_relative_lambda > 0) {
    grid = {options.fixed_relative_lambda};
  } else if (grid.empty()) {
    for (double p = -6.0; p <= 3.0 + 1e-9; p += 0.25) grid.push_back(std::pow(10.0, p));
  }
  const Eigen::MatrixXd uty = u.transpose() * yc;  // F x O
  weights_.setZero(xs.cols(), o);
  groups_ = groups;
  group_lambdas_.assign(groups.size(), grid[0]);
  group_loo_rms_.assign(groups.size(), 0.0);
  group_at_edge_.assign(groups.size(), false);
  std::vector<double> best(groups.size(), std::numeric_limits<double>::infinity());
  for (size_t gi = 0; gi < grid.size(); ++gi) {
    const double lambda = grid[gi] * scale;
    const Eigen::VectorXd shrink = e.array() / (e.array() + lambda);
    // Fitted centred values and hat diagonal.
    const Eigen::MatrixXd fitted = u * (shrink.asDiagonal() * uty);
    const Eigen::VectorXd h =
        (u.array().square().matrix() * shrink).array() + 1.0 / f;
    for (size_t g = 0; g < groups.size(); ++g) {
      double sse = 0.0;
      for (int i = 0; i < f; ++i) {
        const double denom = std::max(1e-9, 1.0 - h(i));
        for (int c = groups[g].begin; c < groups[g].begin + groups[g].size; ++c) {
          const double r = (yc(i, c) - fitted(i, c)) / denom;
          sse += r * r;
        }
      }
      if (sse < best[g]) {
        best[g] = sse;
        group_lambdas_[g] = grid[gi];
        group_at_edge_[g] = grid.size() > 1 && (gi == 0 || gi + 1 == grid.size());
        group_loo_rms_[g] = std::sqrt(sse / std::max(1, f * groups[g].size));
      }
    }
  }
  for (size_t g = 0; g < groups.size(); ++g) {
    if (groups[g].size == 0) continue;
    const double lambda = group_lambdas_[g] * scale;
    const Eigen::VectorXd inv = (e.array() + lambda).inverse();
    const Eigen::MatrixXd alpha =
        u * (inv.asDiagonal() * uty.middleCols(groups[g].begin, groups[g].size));
    weights_.middleCols(groups[g].begin, groups[g].size) = xs.transpose() * alpha;
  }
}

Eigen::VectorXd RidgeRegression::Predict(const Eigen::VectorXd& x) const {
  MESHSTEER_CHECK(x.size() == x_mean_.size()) << x.size() << " vs " << x_mean_.size();
  const Eigen::VectorXd xs = (x - x_mean_).cwiseQuotient(x_scale_);
  return y_mean_ + weights_.transpose() * xs;
}

}  // namespace meshsteer
