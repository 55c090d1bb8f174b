// Small geometry helpers shared by the transfer back end: weighted Kabsch fits, rotation
// log/exp maps, quaternion means, vertex adjacency of a mesh.
#ifndef MESHSTEER_TRANSFER_RIGID_FIT_H_
#define MESHSTEER_TRANSFER_RIGID_FIT_H_

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/rigid3.h"
#include "transfer/mesh_sequence.h"

namespace meshsteer {

// Accumulates point pairs (source, target, weight) for a rigid fit target_from_source.
class RigidFitAccumulator {
 public:
  void Add(const Eigen::Vector3d& source, const Eigen::Vector3d& target, double weight = 1.0);
  double total_weight() const { return weight_; }
  // Least-squares rigid transform target_from_source (Kabsch / Umeyama without scale). With
  // fewer than 3 non-collinear pairs the rotation is the nearest proper rotation of the
  // (rank-deficient) covariance, i.e. still a valid rotation. Identity if no weight.
  Rigid3 Solve() const;

 private:
  double weight_ = 0.0;
  Eigen::Vector3d sum_source_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d sum_target_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_outer_ = Eigen::Matrix3d::Zero();  // sum w * target * source^T
};

// Rigid fit of target columns `indices` of `target` to the same columns of `source`
// (3 x N each): target_from_source.
Rigid3 FitRigid(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                const std::vector<int>& indices);

// Nearest rotation (polar decomposition with det +1) of a 3x3 matrix.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m);

// Rotation vector (axis * angle, radians, angle in [0, pi]) of a rotation and back.
Eigen::Vector3d RotationLog(const Eigen::Quaterniond& q);
Eigen::Quaterniond RotationExp(const Eigen::Vector3d& rotation_vector);

// Chordal mean of unit quaternions (hemisphere-aligned to the first, normalised average).
Eigen::Quaterniond MeanRotation(const std::vector<Eigen::Quaterniond>& rotations);

// Sorted vertex neighbours over the edges of the faces; size num_vertices.
std::vector<std::vector<int>> VertexNeighbors(const MeshTopology& topology, int num_vertices);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_RIGID_FIT_H_
