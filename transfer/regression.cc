#include "transfer/regression.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include <Eigen/Eigenvalues>

#include "core/error.h"

namespace meshsteer {

std::string RidgeOptions::Check() const {
  std::ostringstream why;
  for (double l : relative_lambdas)
    if (!(l > 0) || !std::isfinite(l)) why << "relative lambdas must be positive; ";
  if (!(fixed_relative_lambda >= 0) || !std::isfinite(fixed_relative_lambda))
    why << "fixed_relative_lambda must be >= 0; ";
  if (!(noise_penalty_scale >= 0) || !std::isfinite(noise_penalty_scale))
    why << "noise_penalty_scale must be finite and >= 0; ";
  return why.str();
}

void RidgeRegression::Fit(const RidgeOptions& options, const Eigen::MatrixXd& x,
                          const Eigen::MatrixXd& y, std::vector<RidgeGroup> groups) {
  Fit(options, x, y, std::move(groups), Eigen::MatrixXd());
}

void RidgeRegression::Fit(const RidgeOptions& options, const Eigen::MatrixXd& x,
                          const Eigen::MatrixXd& y, std::vector<RidgeGroup> groups,
                          const Eigen::MatrixXd& noise_covariance) {
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("regression options", "", why);
  const int f = static_cast<int>(x.rows());
  if (f < 2) ThrowInputError("regression", "", "needs at least 2 training frames");
  if (y.rows() != f) ThrowInputError("regression", "", "inputs and outputs differ in frame count");
  if (!x.allFinite() || !y.allFinite())
    ThrowInputError("regression", "", "training data contains NaN or infinite values");
  const int o = static_cast<int>(y.cols());
  const int d = static_cast<int>(x.cols());
  if (noise_covariance.size() > 0) {
    if (noise_covariance.rows() != d || noise_covariance.cols() != d)
      ThrowInputError("regression", "", "the input noise covariance is " +
                                            std::to_string(noise_covariance.rows()) + " x " +
                                            std::to_string(noise_covariance.cols()) +
                                            ", expected " + std::to_string(d) + " x " +
                                            std::to_string(d));
    if (!noise_covariance.allFinite())
      ThrowInputError("regression", "", "the input noise covariance is not finite");
    const double asym = (noise_covariance - noise_covariance.transpose()).cwiseAbs().maxCoeff();
    if (asym > 1e-9 * std::max(1e-300, noise_covariance.cwiseAbs().maxCoeff()))
      ThrowInputError("regression", "", "the input noise covariance is not symmetric");
  }
  for (const RidgeGroup& g : groups)
    if (g.begin < 0 || g.size < 0 || g.begin + g.size > o)
      ThrowInputError("regression", "", "output group outside the output columns");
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
  const double scale = std::max(k.trace() / f, 1e-300);
  std::vector<double> grid = options.relative_lambdas;
  if (options.fixed_relative_lambda > 0) {
    grid = {options.fixed_relative_lambda};
  } else if (grid.empty()) {
    for (double p = -6.0; p <= 3.0 + 1e-9; p += 0.25) grid.push_back(std::pow(10.0, p));
  }
  // Noise penalty in z-scored units, C_s = S^-1 C S^-1 = V diag(s) V^T (constant columns have
  // infinite scale and drop out).
  Eigen::MatrixXd noise_v;
  Eigen::VectorXd noise_s;
  bool noisy = false;
  if (noise_covariance.size() > 0 && options.noise_penalty_scale > 0) {
    Eigen::MatrixXd cs(d, d);
    for (int i = 0; i < d; ++i)
      for (int j = 0; j < d; ++j) {
        const double si = x_scale_(i), sj = x_scale_(j);
        cs(i, j) = std::isinf(si) || std::isinf(sj) ? 0.0 : noise_covariance(i, j) / (si * sj);
      }
    cs = 0.5 * (cs + cs.transpose());
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> ceig(cs);
    noise_s = (ceig.eigenvalues().cwiseMax(0.0) * (options.noise_penalty_scale * f)).eval();
    noise_v = ceig.eigenvectors();
    noisy = noise_s.maxCoeff() > 0.0;
  }
  const Eigen::MatrixXd xv = noisy ? Eigen::MatrixXd(xs * noise_v) : Eigen::MatrixXd();
  // Per lambda: the dual system. Isotropic penalty: K / lambda with K = U diag(e) U^T, so one
  // decomposition serves all lambdas. Noise penalty P = V diag(lambda + s) V^T:
  // K_P = Xs P^-1 Xs^T, decomposed per lambda. Either way the hat matrix of the centred fit is
  // U diag(e / (e + 1)) U^T for the decomposition U diag(e) U^T of the penalised kernel.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig;
  Eigen::VectorXd e_plain;
  Eigen::MatrixXd u_plain;
  if (!noisy) {
    eig.compute(k);
    e_plain = eig.eigenvalues().cwiseMax(0.0);
    u_plain = eig.eigenvectors();
  }
  auto penalised_kernel = [&](double lambda, Eigen::VectorXd* e, Eigen::MatrixXd* u) {
    if (!noisy) {
      *e = e_plain / lambda;
      *u = u_plain;
      return;
    }
    const Eigen::VectorXd inv = (noise_s.array() + lambda).inverse();
    const Eigen::MatrixXd kp = xv * inv.asDiagonal() * xv.transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> keig(0.5 * (kp + kp.transpose()));
    *e = keig.eigenvalues().cwiseMax(0.0);
    *u = keig.eigenvectors();
  };
  weights_.setZero(xs.cols(), o);
  groups_ = groups;
  group_lambdas_.assign(groups.size(), grid[0]);
  group_loo_rms_.assign(groups.size(), 0.0);
  group_at_edge_.assign(groups.size(), false);
  std::vector<double> best(groups.size(), std::numeric_limits<double>::infinity());
  Eigen::VectorXd e;
  Eigen::MatrixXd u;
  for (size_t gi = 0; gi < grid.size(); ++gi) {
    const double lambda = grid[gi] * scale;
    penalised_kernel(lambda, &e, &u);
    const Eigen::VectorXd shrink = e.array() / (e.array() + 1.0);
    // Fitted centred values and hat diagonal.
    const Eigen::MatrixXd fitted = u * (shrink.asDiagonal() * (u.transpose() * yc));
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
    const Eigen::MatrixXd yg = yc.middleCols(groups[g].begin, groups[g].size);
    if (!noisy) {
      // W = Xs^T (K + lambda I)^-1 Yc.
      const Eigen::VectorXd inv = (e_plain.array() + lambda).inverse();
      const Eigen::MatrixXd alpha = u_plain * (inv.asDiagonal() * (u_plain.transpose() * yg));
      weights_.middleCols(groups[g].begin, groups[g].size) = xs.transpose() * alpha;
    } else {
      // W = P^-1 Xs^T (K_P + I)^-1 Yc.
      penalised_kernel(lambda, &e, &u);
      const Eigen::VectorXd inv_k = (e.array() + 1.0).inverse();
      const Eigen::MatrixXd alpha = u * (inv_k.asDiagonal() * (u.transpose() * yg));
      const Eigen::VectorXd inv_p = (noise_s.array() + lambda).inverse();
      weights_.middleCols(groups[g].begin, groups[g].size) =
          noise_v * (inv_p.asDiagonal() * (xv.transpose() * alpha));
    }
  }
}

Eigen::VectorXd RidgeRegression::Predict(const Eigen::VectorXd& x) const {
  MESHSTEER_CHECK(x.size() == x_mean_.size()) << x.size() << " vs " << x_mean_.size();
  const Eigen::VectorXd xs = (x - x_mean_).cwiseQuotient(x_scale_);
  return y_mean_ + weights_.transpose() * xs;
}

}  // namespace meshsteer
