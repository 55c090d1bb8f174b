#include "transfer/pose_features.h"

#include <cmath>

#include "core/error.h"

namespace meshsteer {

bool ComputeBodyFrame(const Eigen::Matrix3Xd& markers, const std::pair<int, int>& reference,
                      const Eigen::Vector3d& up_in, Rigid3* world_from_body) {
  const Eigen::Vector3d a = markers.col(reference.first), b = markers.col(reference.second);
  if (!a.allFinite() || !b.allFinite() || !(up_in.norm() > 0)) return false;
  const Eigen::Vector3d up = up_in.normalized();
  Eigen::Vector3d x = b - a;
  const double length = x.norm();
  x -= x.dot(up) * up;
  if (!(x.norm() > 1e-3 * length) || !(length > 0)) return false;
  x.normalize();
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = up;
  r.col(2) = x.cross(up);
  *world_from_body = Rigid3(Eigen::Quaterniond(r).normalized(), 0.5 * (a + b));
  return true;
}

int NumPoseFeatures(const PoseFeatureOptions& o, const MarkerGraph& graph, int m) {
  int edges = 0;
  for (const auto& limb : graph.limbs) edges += static_cast<int>(limb.size()) - 1;
  return (o.positions ? 3 * m : 0) + (o.lengths ? edges : 0) + (o.angles ? edges : 0) +
         (o.directions ? 3 * m : 0);
}

namespace {
double Angle(const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
  return std::atan2(u.cross(v).norm(), u.dot(v));
}
}  // namespace

Eigen::VectorXd PoseFeatureRow(const PoseFeatureOptions& o, const MarkerGraph& graph,
                               const Eigen::Vector3d& up, const Eigen::Matrix3Xd& cur,
                               const Eigen::Matrix3Xd* next, bool next_is_previous) {
  const int m = static_cast<int>(cur.cols());
  Eigen::VectorXd row(NumPoseFeatures(o, graph, m));
  Rigid3 world_from_body;
  if (!ComputeBodyFrame(cur, graph.reference, up, &world_from_body))
    ThrowInputError("markers", "", "cannot form the body frame: reference markers missing or "
                                   "the reference edge is parallel to the up axis");
  const Eigen::Matrix3d body_from_world = world_from_body.rotation.conjugate().toRotationMatrix();
  int c = 0;
  if (o.positions)
    for (int k = 0; k < m; ++k) {
      row.segment<3>(c) = body_from_world * (cur.col(k) - world_from_body.translation);
      c += 3;
    }
  const Eigen::Vector3d ref = cur.col(graph.reference.second) - cur.col(graph.reference.first);
  if (o.lengths)
    for (const auto& limb : graph.limbs)
      for (size_t j = 0; j + 1 < limb.size(); ++j)
        row(c++) = (cur.col(limb[j + 1]) - cur.col(limb[j])).norm();
  if (o.angles)
    for (const auto& limb : graph.limbs)
      for (size_t j = 0; j + 1 < limb.size(); ++j) {
        const Eigen::Vector3d e = cur.col(limb[j + 1]) - cur.col(limb[j]);
        const Eigen::Vector3d prev = j == 0 ? ref : Eigen::Vector3d(cur.col(limb[j]) - cur.col(limb[j - 1]));
        row(c++) = Angle(prev, e);
      }
  if (o.directions)
    for (int k = 0; k < m; ++k) {
      Eigen::Vector3d dir = Eigen::Vector3d::Zero();
      if (next != nullptr) {
        const Eigen::Vector3d delta =
            next_is_previous ? Eigen::Vector3d(cur.col(k) - next->col(k))
                             : Eigen::Vector3d(next->col(k) - cur.col(k));
        if (delta.allFinite() && delta.norm() > 1e-12) dir = body_from_world * delta.normalized();
      }
      row.segment<3>(c) = dir;
      c += 3;
    }
  return row;
}

Eigen::MatrixXd PoseFeatureMatrix(const PoseFeatureOptions& o, const MarkerGraph& graph,
                                  const Eigen::Vector3d& up,
                                  const std::vector<Eigen::Matrix3Xd>& frames) {
  const int f_count = static_cast<int>(frames.size());
  const int m = f_count > 0 ? static_cast<int>(frames[0].cols()) : 0;
  Eigen::MatrixXd x(f_count, NumPoseFeatures(o, graph, m));
  for (int f = 0; f < f_count; ++f) {
    const bool last = f + 1 == f_count;
    const Eigen::Matrix3Xd* other = last ? (f > 0 ? &frames[f - 1] : nullptr) : &frames[f + 1];
    try {
      x.row(f) = PoseFeatureRow(o, graph, up, frames[f], other, last).transpose();
    } catch (const InputError& e) {
      ThrowInputError("markers", AtFrame(f + 1), e.what());
    }
  }
  return x;
}

}  // namespace meshsteer
