// Stage D (paper 4.2): pose adaption between a marker motion and the mesh sequence when they
// are not synchronised.
//
// 1. Best-frame fit f*(j) (marker frame j -> mesh frame), per limb angle theta = angle between
//    the reference edge and the limb's first edge. Per-pair cost as the paper's eq. 4, on
//    z-scored angles: |z_m(j) - z_v(i)| + (1/2)(1 - sgn(Delta_m(j) Delta_v(i))) (sigma = 1 after
//    z-scoring), summed over limbs. Solved as a sequence alignment rather than frame by frame:
//    a cyclic mesh sequence gets a phase and speed search (i = phase + speed * j mod F_N,
//    speed in [min_speed, max_speed]); otherwise dynamic time warping with slopes 1/2..2.
// 2. Variance adaption per parameter: theta' = mu_mesh + (sigma_mesh / sigma_mocap)(theta -
//    mu_mocap), applied to every pose parameter (positions in the body frame, lengths, angles),
//    so ranges of motion and proportions agree. (The paper restores marker positions with IK
//    afterwards; our regression consumes the adapted parameters directly, so no IK is needed.)
#ifndef MESHSTEER_TRANSFER_POSE_ADAPTION_H_
#define MESHSTEER_TRANSFER_POSE_ADAPTION_H_

#include <string>
#include <vector>

#include <Eigen/Core>

namespace meshsteer {

struct PoseAdaptionOptions {
  enum class Cyclic { kAuto, kYes, kNo };
  Cyclic cyclic = Cyclic::kAuto;   // is the mesh sequence a loop?
  // Mesh frames per marker frame. The range is wide because motion capture is often recorded
  // at 5-10 x a mesh sequence's rate (VHDC at 240 Hz against a 24-frame gallop cycle: ~0.14).
  double min_speed = 0.05;
  double max_speed = 4.0;
  bool variance_adaption = true;
  std::string Check() const;
};

// Per-feature affine map x' = scale .* x + offset (identity when empty).
struct FeatureAdaption {
  Eigen::VectorXd scale, offset;
  bool empty() const { return scale.size() == 0; }
  Eigen::VectorXd Apply(const Eigen::VectorXd& x) const {
    return empty() ? x : Eigen::VectorXd(scale.cwiseProduct(x) + offset);
  }
};

struct PoseAdaptionReport {
  bool performed = false;
  bool cyclic = false;
  double phase = 0.0;         // mesh frame of marker frame 0 (cyclic)
  double speed = 1.0;         // mesh frames per marker frame (cyclic)
  double mean_cost = 0.0;     // mean per-frame alignment cost
  std::vector<int> mapping;   // f*(j) for every marker frame j
};

// mesh_angles: F_N x L limb angles of the mesh (virtual markers), mocap_angles: F_M x L;
// mesh_features / mocap_features: the full parameter rows (F_N x D, F_M x D). `mesh_cyclic`
// is used with Cyclic::kAuto. Throws InputError if a marker parameter never changes (markers
// constant in time) or the sizes disagree.
FeatureAdaption AdaptPose(const PoseAdaptionOptions& options, const Eigen::MatrixXd& mesh_angles,
                          const Eigen::MatrixXd& mocap_angles,
                          const Eigen::MatrixXd& mesh_features,
                          const Eigen::MatrixXd& mocap_features, bool mesh_cyclic,
                          PoseAdaptionReport* report);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_POSE_ADAPTION_H_
