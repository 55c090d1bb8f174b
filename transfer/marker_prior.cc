#include "transfer/marker_prior.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include <Eigen/Eigenvalues>

#include "core/error.h"

namespace meshsteer {

std::string MarkerPriorOptions::Check() const {
  std::ostringstream why;
  if (neighbours < 0) why << "marker prior neighbours must be >= 0; ";
  if (!(floor >= 0) || !std::isfinite(floor)) why << "marker prior floor must be finite and >= 0; ";
  return why.str();
}

void MarkerPrior::Fit(std::vector<Eigen::Matrix3Xd> frames, double training_sigma) {
  if (!(training_sigma >= 0) || !std::isfinite(training_sigma))
    ThrowInputError("marker prior", "", "the training noise must be finite and >= 0");
  for (size_t i = 0; i < frames.size(); ++i) {
    if (frames[i].cols() != frames[0].cols() || frames[i].cols() < 1)
      ThrowInputError("marker prior", AtFrame(static_cast<int>(i) + 1),
                      "training frames differ in marker count");
    if (!frames[i].allFinite())
      ThrowInputError("marker prior", AtFrame(static_cast<int>(i) + 1),
                      "training frame contains NaN or infinite values");
  }
  frames_ = std::move(frames);
  training_sigma_ = training_sigma;
}

Eigen::Matrix3Xd MarkerPrior::Denoise(const MarkerPriorOptions& options,
                                      const Eigen::Matrix3Xd& observed, double sigma) const {
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("marker prior options", "", why);
  if (!(sigma >= 0) || !std::isfinite(sigma))
    ThrowInputError("marker prior", "", "the marker noise must be finite and >= 0");
  if (!observed.allFinite())
    ThrowInputError("marker prior", "", "the markers contain NaN or infinite values");
  if (sigma == 0 || frames_.size() < 2 || options.neighbours < 2) return observed;
  if (observed.cols() != frames_[0].cols())
    ThrowInputError("marker prior", "",
                    std::to_string(observed.cols()) + " markers, the prior has " +
                        std::to_string(frames_[0].cols()));
  const int dim = static_cast<int>(observed.size());
  const int k = std::min(options.neighbours, static_cast<int>(frames_.size()));
  std::vector<std::pair<double, int>> order;
  order.reserve(frames_.size());
  for (size_t j = 0; j < frames_.size(); ++j)
    order.emplace_back((frames_[j] - observed).squaredNorm(), static_cast<int>(j));
  std::partial_sort(order.begin(), order.begin() + k, order.end());
  Eigen::MatrixXd z(dim, k);
  for (int j = 0; j < k; ++j)
    z.col(j) = Eigen::Map<const Eigen::VectorXd>(frames_[order[j].second].data(), dim);
  const Eigen::VectorXd mu = z.rowwise().mean();
  z.colwise() -= mu;
  const Eigen::VectorXd r = Eigen::Map<const Eigen::VectorXd>(observed.data(), dim) - mu;
  // S = Z Z^T / (k - 1) through its k x k Gram matrix: eigenvalue l, direction Z w / |Z w|.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> gram(z.transpose() * z / (k - 1));
  const double s2 = sigma * sigma, floor = options.floor * s2;
  const double train2 = training_sigma_ * training_sigma_;
  const double g0 = floor / (floor + s2);
  Eigen::VectorXd out = mu + g0 * r;
  for (int i = 0; i < k; ++i) {
    const double l = gram.eigenvalues()(i);
    if (!(l > 1e-12 * std::max(1.0, gram.eigenvalues().maxCoeff()))) continue;
    const Eigen::VectorXd dir = (z * gram.eigenvectors().col(i)).normalized();
    const double var = std::max(0.0, l - train2) + floor;
    out += (var / (var + s2) - g0) * dir * dir.dot(r);
  }
  return Eigen::Map<const Eigen::Matrix3Xd>(out.data(), 3, observed.cols());
}

}  // namespace meshsteer
