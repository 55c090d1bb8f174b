#include "transfer/baselines.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "core/error.h"
#include "transfer/mesh_sequence.h"

namespace meshsteer {
namespace {

void CheckTrainingData(const char* what, const std::vector<Eigen::Matrix3Xd>& meshes,
                       const std::vector<Eigen::Matrix3Xd>& markers) {
  if (meshes.empty()) ThrowInputError(what, "", "no training frames");
  if (meshes.size() != markers.size()) {
    ThrowInputError(what, "",
                    std::to_string(meshes.size()) + " training meshes but " +
                        std::to_string(markers.size()) + " marker frames");
  }
  const Eigen::Index n = meshes[0].cols();
  const Eigen::Index m = markers[0].cols();
  if (n == 0) ThrowInputError(what, "", "training meshes have no vertices");
  if (m == 0) ThrowInputError(what, "", "training marker frames have no markers");
  for (std::size_t f = 0; f < meshes.size(); ++f) {
    const std::string where = "training " + AtFrame(f + 1);
    if (meshes[f].cols() != n) {
      ThrowInputError(what, where,
                      "mesh has " + std::to_string(meshes[f].cols()) + " vertices, expected " +
                          std::to_string(n));
    }
    if (markers[f].cols() != m) {
      ThrowInputError(what, where,
                      std::to_string(markers[f].cols()) + " markers, expected " +
                          std::to_string(m));
    }
    if (const int v = FirstNonFiniteColumn(meshes[f]); v >= 0) {
      ThrowInputError(what, where, "mesh vertex " + std::to_string(v) + " is not finite");
    }
    if (const int k = FirstNonFiniteColumn(markers[f]); k >= 0) {
      ThrowInputError(what, where,
                      "marker " + std::to_string(k) +
                          " is missing or not finite (training markers must be complete)");
    }
  }
}

}  // namespace

Rigid3 AlignRigid(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, double* rms) {
  MESHSTEER_CHECK(source.cols() == target.cols())
      << source.cols() << " source vs " << target.cols() << " target columns";
  std::vector<Eigen::Index> used;
  for (Eigen::Index k = 0; k < source.cols(); ++k) {
    if (source.col(k).allFinite() && target.col(k).allFinite()) used.push_back(k);
  }
  Rigid3 target_from_source;
  if (used.empty()) {
    if (rms) *rms = 0.0;
    return target_from_source;
  }
  const double count = static_cast<double>(used.size());
  Eigen::Vector3d source_mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d target_mean = Eigen::Vector3d::Zero();
  for (Eigen::Index k : used) {
    source_mean += source.col(k);
    target_mean += target.col(k);
  }
  source_mean /= count;
  target_mean /= count;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  if (used.size() >= 3) {
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // sum (t - t_mean)(s - s_mean)^T
    for (Eigen::Index k : used) {
      covariance += (target.col(k) - target_mean) * (source.col(k) - source_mean).transpose();
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(covariance,
                                                Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d sign = Eigen::Matrix3d::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) sign(2, 2) = -1.0;
    rotation = svd.matrixU() * sign * svd.matrixV().transpose();
  }
  target_from_source = Rigid3(rotation, target_mean - rotation * source_mean);
  if (rms) {
    double sum = 0.0;
    for (Eigen::Index k : used) {
      sum += (rotation * source.col(k) + target_from_source.translation - target.col(k))
                 .squaredNorm();
    }
    *rms = std::sqrt(sum / count);
  }
  return target_from_source;
}

Eigen::Matrix3Xd TransformPoints(const Rigid3& target_from_source,
                                 const Eigen::Matrix3Xd& points_in_source) {
  return (target_from_source.rotation.toRotationMatrix() * points_in_source).colwise() +
         target_from_source.translation;
}

// ---------------------------------------------------------------------------------------------

NearestFrameBaseline::NearestFrameBaseline(const NearestFrameOptions& options,
                                           std::vector<Eigen::Matrix3Xd> meshes,
                                           std::vector<Eigen::Matrix3Xd> markers)
    : options_(options), meshes_(std::move(meshes)), markers_(std::move(markers)) {
  if (const std::string problem = options_.Check(); !problem.empty()) {
    ThrowInputError("nearest-frame baseline", "", problem);
  }
  CheckTrainingData("nearest-frame baseline", meshes_, markers_);
}

NearestFrameBaseline::Prediction NearestFrameBaseline::Predict(
    const Eigen::Matrix3Xd& markers) const {
  if (markers.cols() != markers_[0].cols()) {
    ThrowInputError("nearest-frame baseline", "",
                    std::to_string(markers.cols()) + " markers given, trained with " +
                        std::to_string(markers_[0].cols()));
  }
  int usable = 0;
  for (Eigen::Index k = 0; k < markers.cols(); ++k) usable += markers.col(k).allFinite() ? 1 : 0;
  if (usable == 0) ThrowInputError("nearest-frame baseline", "", "every marker is missing");

  Prediction best;
  best.marker_rms = std::numeric_limits<double>::infinity();
  for (int t = 0; t < num_training_frames(); ++t) {
    double rms = 0.0;
    Rigid3 transform;
    if (options_.rigid_alignment) {
      transform = AlignRigid(markers_[t], markers, &rms);
    } else {
      double sum = 0.0;
      for (Eigen::Index k = 0; k < markers.cols(); ++k) {
        if (markers.col(k).allFinite()) sum += (markers_[t].col(k) - markers.col(k)).squaredNorm();
      }
      rms = std::sqrt(sum / usable);
    }
    if (rms < best.marker_rms) {
      best.marker_rms = rms;
      best.training_frame = t;
      best.markers_from_training = transform;
    }
  }
  best.mesh = TransformPoints(best.markers_from_training, meshes_[best.training_frame]);
  return best;
}

// ---------------------------------------------------------------------------------------------

std::string GlobalRidgeOptions::Check() const {
  for (double lambda : relative_lambdas) {
    if (!(lambda > 0.0) || !std::isfinite(lambda)) {
      return "relative lambdas must be finite and > 0";
    }
  }
  if (!(fixed_relative_lambda >= 0.0) || !std::isfinite(fixed_relative_lambda)) {
    return "fixed_relative_lambda must be finite and >= 0";
  }
  return "";
}

GlobalRidgeBaseline::GlobalRidgeBaseline(const GlobalRidgeOptions& options,
                                         const std::vector<Eigen::Matrix3Xd>& meshes,
                                         const std::vector<Eigen::Matrix3Xd>& markers) {
  constexpr char kWhat[] = "global ridge baseline";
  if (const std::string problem = options.Check(); !problem.empty()) {
    ThrowInputError(kWhat, "", problem);
  }
  CheckTrainingData(kWhat, meshes, markers);
  const int num_frames = static_cast<int>(meshes.size());
  if (num_frames < 2 && options.fixed_relative_lambda == 0.0) {
    ThrowInputError(kWhat, "", "leave-one-out needs at least 2 training frames");
  }
  num_vertices_ = static_cast<int>(meshes[0].cols());
  num_markers_ = static_cast<int>(markers[0].cols());

  // Rows = frames: X is F x 3M, Y is F x 3N.
  Eigen::MatrixXd x(num_frames, 3 * num_markers_);
  Eigen::MatrixXd y(num_frames, 3 * num_vertices_);
  for (int f = 0; f < num_frames; ++f) {
    x.row(f) = Eigen::Map<const Eigen::RowVectorXd>(markers[f].data(), 3 * num_markers_);
    y.row(f) = Eigen::Map<const Eigen::RowVectorXd>(meshes[f].data(), 3 * num_vertices_);
  }
  x_mean_ = x.colwise().mean().transpose();
  y_mean_ = y.colwise().mean().transpose();
  x.rowwise() -= x_mean_.transpose();
  y.rowwise() -= y_mean_.transpose();

  const Eigen::MatrixXd gram = x * x.transpose();  // F x F, centred
  const double scale = options.relative_to_gram_scale ? gram.trace() / num_frames : 1.0;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(gram);
  const Eigen::MatrixXd& u = eigen.eigenvectors();  // F x F, orthonormal
  const Eigen::VectorXd s = eigen.eigenvalues().cwiseMax(0.0);
  const Eigen::MatrixXd z = u.transpose() * y;        // F x 3N
  const Eigen::MatrixXd zzt = z * z.transpose();      // F x F

  if (options.fixed_relative_lambda > 0.0) {
    relative_lambda_ = options.fixed_relative_lambda;
  } else {
    std::vector<double> grid = options.relative_lambdas;
    if (grid.empty()) {
      const int lowest = options.relative_to_gram_scale ? -8 : -6;
      for (int i = 0; i <= 10; ++i) grid.push_back(std::pow(10.0, lowest + i));
    }
    std::sort(grid.begin(), grid.end());
    double best = std::numeric_limits<double>::infinity();
    std::size_t best_index = 0;
    for (std::size_t g = 0; g < grid.size(); ++g) {
      const double lambda = grid[g] * scale;
      // Residuals R = U diag(lambda / (s + lambda)) Z; H_ii = 1/F + sum_k U_ik^2 s_k/(s_k+lambda).
      const Eigen::VectorXd keep = (lambda / (s.array() + lambda)).matrix();
      const Eigen::VectorXd fit = (s.array() / (s.array() + lambda)).matrix();
      const Eigen::MatrixXd ud = u * keep.asDiagonal();                   // F x F
      const Eigen::VectorXd residual_sq = (ud * zzt).cwiseProduct(ud).rowwise().sum();
      const Eigen::VectorXd leverage =
          (u.cwiseAbs2() * fit).array() + 1.0 / num_frames;
      double sse = 0.0;
      for (int i = 0; i < num_frames; ++i) {
        const double one_minus_h = std::max(1.0 - leverage(i), 1e-12);
        sse += residual_sq(i) / (one_minus_h * one_minus_h);
      }
      const double rms = std::sqrt(sse / (static_cast<double>(num_frames) * y.cols()));
      loo_curve_.emplace_back(grid[g], rms);
      if (rms < best) {
        best = rms;
        best_index = g;
      }
    }
    relative_lambda_ = grid[best_index];
    loo_rms_ = best;
    lambda_at_grid_edge_ = grid.size() > 1 && (best_index == 0 || best_index + 1 == grid.size());
  }
  lambda_ = relative_lambda_ * scale;
  if (!(lambda_ > 0.0)) lambda_ = relative_lambda_;  // all training markers identical
  // Dual coefficients alpha = (K + lambda I)^-1 Yc = U diag(1 / (s + lambda)) Z; W = Xc^T alpha.
  const Eigen::VectorXd inverse = (1.0 / (s.array() + lambda_)).matrix();
  weights_ = x.transpose() * (u * (inverse.asDiagonal() * z));  // 3M x 3N
}

Eigen::Matrix3Xd GlobalRidgeBaseline::Predict(const Eigen::Matrix3Xd& markers) const {
  if (markers.cols() != num_markers_) {
    ThrowInputError("global ridge baseline", "",
                    std::to_string(markers.cols()) + " markers given, trained with " +
                        std::to_string(num_markers_));
  }
  if (const int k = FirstNonFiniteColumn(markers); k >= 0) {
    ThrowInputError("global ridge baseline", "",
                    "marker " + std::to_string(k) +
                        " is missing or not finite (the global ridge needs every marker)");
  }
  const Eigen::VectorXd x =
      Eigen::Map<const Eigen::VectorXd>(markers.data(), 3 * num_markers_) - x_mean_;
  const Eigen::VectorXd y = y_mean_ + weights_.transpose() * x;
  return Eigen::Map<const Eigen::Matrix3Xd>(y.data(), 3, num_vertices_);
}

}  // namespace meshsteer
