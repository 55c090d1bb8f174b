// A local Gaussian prior on the marker configuration, from the training marker frames, that
// takes noise out of driving markers before their pose features are computed (stage F's input).
//
// The training frames, each in its body frame, are points in 3M dimensions near a
// low-dimensional manifold (a gallop is nearly a closed curve). An observed configuration r
// (body frame, noise sigma per coordinate) is modelled locally: its k nearest training frames
// give a mean mu and covariance S (rank < k; the training frames' own noise variance is taken
// off S's eigenvalues), plus a floor f sigma^2 in every direction. The posterior mean is
//   mu + (S + f s^2 I) (S + f s^2 I + s^2 I)^-1 (r - mu),
// so along the directions the neighbours vary in the observation is kept, across them it is
// pulled towards the neighbours. Exact markers (sigma = 0) pass unchanged. The floor lets poses
// away from the training motion through (f = 0: none do).
#ifndef MESHSTEER_TRANSFER_MARKER_PRIOR_H_
#define MESHSTEER_TRANSFER_MARKER_PRIOR_H_

#include <string>
#include <vector>

#include <Eigen/Core>

namespace meshsteer {

struct MarkerPriorOptions {
  int neighbours = 8;  // training frames in the local model (0 = no prior); see docs/transfer.md
  double floor = 0.0;  // variance floor in every direction, in units of sigma^2
  std::string Check() const;  // empty if valid
};

class MarkerPrior {
 public:
  // frames: training marker configurations in their body frames (3 x M each, same M, finite).
  // training_sigma: the noise per coordinate those frames carry (>= 0). Throws InputError.
  void Fit(std::vector<Eigen::Matrix3Xd> frames, double training_sigma);
  // The posterior mean of `observed` (3 x M, body frame, finite) seen with noise `sigma`
  // (per coordinate, >= 0). Returns `observed` unchanged if sigma = 0, the prior is empty or
  // options.neighbours = 0. Throws InputError on bad sizes or values.
  Eigen::Matrix3Xd Denoise(const MarkerPriorOptions& options, const Eigen::Matrix3Xd& observed,
                           double sigma) const;
  bool empty() const { return frames_.empty(); }

  // Raw access for serialisation.
  std::vector<Eigen::Matrix3Xd> frames_;
  double training_sigma_ = 0.0;
};

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_MARKER_PRIOR_H_
