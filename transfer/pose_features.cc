#include "transfer/pose_features.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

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

namespace {
// A fixed horizontal unit vector (world x, or z if x is vertical) and the matching base frame
// [e1, up, e1 x up] of heading 0.
Eigen::Matrix3d HeadingZeroFrame(const Eigen::Vector3d& up) {
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX() - up.x() * up;
  if (e1.norm() < 0.1) e1 = Eigen::Vector3d::UnitZ() - up.z() * up;
  e1.normalize();
  Eigen::Matrix3d r;
  r.col(0) = e1;
  r.col(1) = up;
  r.col(2) = e1.cross(up);
  return r;
}
}  // namespace

bool ComputeBodyFrame(const Eigen::Matrix3Xd& markers, const MarkerGraph& graph,
                      const Eigen::Vector3d& up_in, Rigid3* world_from_body) {
  const Eigen::Index m = markers.cols();
  if (graph.body_template.cols() == 0 || graph.body_template.cols() != m ||
      graph.body_weights.size() != m)
    return ComputeBodyFrame(markers, graph.reference, up_in, world_from_body);
  if (!(up_in.norm() > 0)) return false;
  const Eigen::Vector3d up = up_in.normalized();
  const Eigen::Matrix3d base = HeadingZeroFrame(up);
  double total = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero(), template_centroid = Eigen::Vector3d::Zero();
  for (Eigen::Index k = 0; k < m; ++k) {
    if (!markers.col(k).allFinite() || !(graph.body_weights(k) > 0)) continue;
    total += graph.body_weights(k);
    centroid += graph.body_weights(k) * markers.col(k);
    template_centroid += graph.body_weights(k) * (base * graph.body_template.col(k));
  }
  if (!(total > 0)) return false;
  centroid /= total;
  template_centroid /= total;
  double c = 0.0, s = 0.0, scale = 0.0;
  for (Eigen::Index k = 0; k < m; ++k) {
    if (!markers.col(k).allFinite() || !(graph.body_weights(k) > 0)) continue;
    Eigen::Vector3d a = base * graph.body_template.col(k) - template_centroid;
    Eigen::Vector3d b = markers.col(k) - centroid;
    a -= a.dot(up) * up;
    b -= b.dot(up) * up;
    c += graph.body_weights(k) * a.dot(b);
    s += graph.body_weights(k) * up.cross(a).dot(b);
    scale += graph.body_weights(k) * a.norm() * b.norm();
  }
  if (!(std::hypot(c, s) > 1e-6 * scale) || !(scale > 0)) return false;
  const Eigen::Matrix3d heading = Eigen::AngleAxisd(std::atan2(s, c), up).toRotationMatrix();
  const Eigen::Matrix3d r = heading * base;
  *world_from_body = Rigid3(Eigen::Quaterniond(r).normalized(), centroid - heading * template_centroid);
  return true;
}

void FitBodyTemplate(const std::vector<Eigen::Matrix3Xd>& frames, const Eigen::Vector3d& up,
                     MarkerGraph* graph, int iterations) {
  const int f_count = static_cast<int>(frames.size());
  if (f_count == 0) ThrowInputError("markers", "", "no frames to fit the body template to");
  const int m = static_cast<int>(frames[0].cols());
  graph->body_template.resize(3, 0);
  graph->body_weights.resize(0);
  for (int it = 0; it <= iterations; ++it) {
    Eigen::Matrix3Xd sum = Eigen::Matrix3Xd::Zero(3, m);
    for (int f = 0; f < f_count; ++f) {
      Rigid3 body;
      if (!ComputeBodyFrame(frames[f], *graph, up, &body))
        ThrowInputError("markers", AtFrame(f + 1), "cannot form the body frame for the template");
      const Eigen::Matrix3d body_from_world = body.rotation.conjugate().toRotationMatrix();
      sum += body_from_world * (frames[f].colwise() - body.translation);
    }
    graph->body_weights = Eigen::VectorXd::Ones(m);
    const Eigen::Vector3d mean = sum.rowwise().mean() / f_count;
    graph->body_template = (sum / f_count).colwise() - mean;
  }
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
  if (!ComputeBodyFrame(cur, graph, up, &world_from_body))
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

Eigen::MatrixXd PoseFeatureNoiseCovariance(const PoseFeatureOptions& o, const MarkerGraph& graph,
                                           const Eigen::Vector3d& up,
                                           const std::vector<Eigen::Matrix3Xd>& frames,
                                           double sigma) {
  if (!(sigma >= 0) || !std::isfinite(sigma))
    ThrowInputError("marker noise", "", "sigma must be finite and >= 0");
  const int f_count = static_cast<int>(frames.size());
  const int m = f_count > 0 ? static_cast<int>(frames[0].cols()) : 0;
  const int dim = NumPoseFeatures(o, graph, m);
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(dim, dim);
  if (sigma == 0 || f_count == 0) return cov;
  // Step: small against the marker spread, so the central difference is accurate.
  double extent = 0.0;
  for (const auto& fr : frames)
    extent = std::max(extent, (fr.rowwise().maxCoeff() - fr.rowwise().minCoeff()).norm());
  const double h = 1e-5 * std::max(extent, 1e-300);
  Eigen::MatrixXd jac(dim, 3 * m);
  for (int f = 0; f < f_count; ++f) {
    const bool last = f + 1 == f_count;
    const Eigen::Matrix3Xd* other = last ? (f > 0 ? &frames[f - 1] : nullptr) : &frames[f + 1];
    for (int which = 0; which < (o.directions && other ? 2 : 1); ++which) {
      Eigen::Matrix3Xd cur = frames[f];
      Eigen::Matrix3Xd oth = other ? *other : Eigen::Matrix3Xd();
      Eigen::Matrix3Xd& moved = which == 0 ? cur : oth;
      for (int k = 0; k < m; ++k)
        for (int c = 0; c < 3; ++c) {
          const double keep = moved(c, k);
          moved(c, k) = keep + h;
          const Eigen::VectorXd plus = PoseFeatureRow(o, graph, up, cur, other ? &oth : nullptr, last);
          moved(c, k) = keep - h;
          const Eigen::VectorXd minus = PoseFeatureRow(o, graph, up, cur, other ? &oth : nullptr, last);
          moved(c, k) = keep;
          jac.col(3 * k + c) = (plus - minus) / (2.0 * h);
        }
      cov.noalias() += jac * jac.transpose();
    }
  }
  cov *= sigma * sigma / f_count;
  return 0.5 * (cov + cov.transpose());
}

}  // namespace meshsteer
