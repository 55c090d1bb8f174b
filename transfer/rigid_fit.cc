#include "transfer/rigid_fit.h"

#include <algorithm>
#include <cmath>

#include <Eigen/SVD>

namespace meshsteer {

void RigidFitAccumulator::Add(const Eigen::Vector3d& source, const Eigen::Vector3d& target,
                              double weight) {
  weight_ += weight;
  sum_source_ += weight * source;
  sum_target_ += weight * target;
  sum_outer_ += weight * target * source.transpose();
}

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  const Eigen::Matrix3d v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0) u.col(2) = -u.col(2);
  return u * v.transpose();
}

Rigid3 RigidFitAccumulator::Solve() const {
  if (!(weight_ > 0)) return Rigid3::Identity();
  const Eigen::Vector3d cs = sum_source_ / weight_;
  const Eigen::Vector3d ct = sum_target_ / weight_;
  const Eigen::Matrix3d cov = sum_outer_ - weight_ * ct * cs.transpose();
  const Eigen::Matrix3d r = cov.squaredNorm() > 0 ? NearestRotation(cov) : Eigen::Matrix3d::Identity();
  return Rigid3(Eigen::Quaterniond(r).normalized(), ct - r * cs);
}

Rigid3 FitRigid(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                const std::vector<int>& indices) {
  RigidFitAccumulator acc;
  for (int v : indices) acc.Add(source.col(v), target.col(v));
  return acc.Solve();
}

Eigen::Vector3d RotationLog(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const double s = q.vec().norm();
  if (s < 1e-12) return 2.0 * q.vec();
  const double angle = 2.0 * std::atan2(s, q.w());
  return q.vec() * (angle / s);
}

Eigen::Quaterniond RotationExp(const Eigen::Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-12) {
    Eigen::Quaterniond q(1.0, 0.5 * w.x(), 0.5 * w.y(), 0.5 * w.z());
    return q.normalized();
  }
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle));
}

Eigen::Quaterniond MeanRotation(const std::vector<Eigen::Quaterniond>& rotations) {
  if (rotations.empty()) return Eigen::Quaterniond::Identity();
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  const Eigen::Vector4d first = rotations.front().coeffs();
  for (const auto& q : rotations) {
    Eigen::Vector4d c = q.coeffs();
    if (c.dot(first) < 0) c = -c;
    sum += c;
  }
  if (sum.norm() < 1e-12) return rotations.front();
  Eigen::Quaterniond mean;
  mean.coeffs() = sum.normalized();
  return mean;
}

std::vector<std::vector<int>> VertexNeighbors(const MeshTopology& topology, int num_vertices) {
  std::vector<std::vector<int>> nb(num_vertices);
  for (int f = 0; f < topology.num_faces(); ++f) {
    const int size = topology.FaceSize(f);
    for (int k = 0; k < size; ++k) {
      const int a = topology.FaceVertex(f, k), b = topology.FaceVertex(f, (k + 1) % size);
      if (a == b) continue;
      nb[a].push_back(b);
      nb[b].push_back(a);
    }
  }
  for (auto& list : nb) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
  return nb;
}

}  // namespace meshsteer
