#include "vision/reconstruct/triangulate.h"

#include <ceres/ceres.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>

#include "core/error.h"

namespace meshsteer::reconstruct {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Pixel reprojection residual of one view; the camera is fixed, the point is the parameter.
struct ReprojectionCost {
  ReprojectionCost(const RigCamera& camera, const Eigen::Vector2d& observed_px, double inv_sigma)
      : rotation(camera.cam_from_world.rotation.toRotationMatrix()),
        translation(camera.cam_from_world.translation),
        params(camera.camera.params()),
        observed(observed_px),
        inv_sigma(inv_sigma) {}

  template <typename T>
  bool operator()(const T* point, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> x_in_world(point);
    const Eigen::Matrix<T, 3, 1> x_in_cam = rotation.cast<T>() * x_in_world + translation.cast<T>();
    if (!Camera::PixelResidual(params, x_in_cam, observed, residual)) return false;  // behind
    residual[0] *= inv_sigma;
    residual[1] *= inv_sigma;
    return true;
  }

  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  Camera::Params params;
  Eigen::Vector2d observed;
  double inv_sigma;
};

// Reprojection error in pixels; infinity behind the camera.
double ReprojectionError(const RigCamera& c, const Eigen::Vector3d& x_in_world,
                         const Eigen::Vector2d& pixel) {
  if (!x_in_world.allFinite()) return kInf;
  const std::optional<Eigen::Vector2d> p = c.camera.Project(c.cam_from_world * x_in_world);
  if (!p) return kInf;
  return (*p - pixel).norm();
}

struct Views {
  std::vector<const RigCamera*> cameras;                   // per given view
  std::vector<Eigen::Vector2d> pixels;                     // per given view
  std::vector<double> sigmas;                              // per given view, relative
  std::vector<std::optional<Eigen::Vector2d>> normalised;  // nullopt: not undistortable
};

std::optional<Eigen::Vector3d> DltOf(const Views& v, const std::vector<int>& subset) {
  std::vector<Rigid3> poses;
  std::vector<Eigen::Vector2d> xy;
  for (int k : subset) {
    if (!v.normalised[k]) continue;
    poses.push_back(v.cameras[k]->cam_from_world);
    xy.push_back(*v.normalised[k]);
  }
  if (poses.size() < 2) return std::nullopt;
  const Eigen::Vector3d x = TriangulateDlt(poses, xy);
  if (!x.allFinite()) return std::nullopt;
  return x;
}

std::vector<double> Errors(const Views& v, const Eigen::Vector3d& x) {
  std::vector<double> e(v.pixels.size());
  for (std::size_t k = 0; k < e.size(); ++k)
    e[k] = ReprojectionError(*v.cameras[k], x, v.pixels[k]);
  return e;
}

std::vector<int> InliersOf(const std::vector<double>& errors, double threshold) {
  std::vector<int> in;
  for (std::size_t k = 0; k < errors.size(); ++k)
    if (errors[k] <= threshold) in.push_back(static_cast<int>(k));
  return in;
}

Eigen::Vector3d Refine(const Views& v, const std::vector<int>& inliers, const Eigen::Vector3d& x0,
                       const TriangulationOptions& options) {
  double x[3] = {x0[0], x0[1], x0[2]};
  ceres::Problem problem;
  for (int k : inliers) {
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 3>(
                                 new ReprojectionCost(*v.cameras[k], v.pixels[k], 1.0 / v.sigmas[k])),
                             new ceres::HuberLoss(options.huber_loss_px), x);
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  const Eigen::Vector3d refined(x[0], x[1], x[2]);
  if (!summary.IsSolutionUsable() || !refined.allFinite()) return x0;
  return refined;
}

double MaxRayAngleDeg(const Views& v, const std::vector<int>& inliers, const Eigen::Vector3d& x) {
  double best = 0.0;
  for (std::size_t a = 0; a < inliers.size(); ++a) {
    const Rigid3& pa = v.cameras[inliers[a]]->cam_from_world;
    const Eigen::Vector3d ra = x - pa.Inverse().translation;
    for (std::size_t b = a + 1; b < inliers.size(); ++b) {
      const Rigid3& pb = v.cameras[inliers[b]]->cam_from_world;
      const Eigen::Vector3d rb = x - pb.Inverse().translation;
      // Rays from cameras on opposite sides (angle near 180 deg) fix the depth as badly as
      // parallel ones: the angle that counts is the one between the lines.
      const double c = std::abs(std::clamp(ra.normalized().dot(rb.normalized()), -1.0, 1.0));
      best = std::max(best, std::acos(c) * 180.0 / M_PI);
    }
  }
  return best;
}

}  // namespace

std::string TriangulationOptions::Check() const {
  std::ostringstream why;
  if (!(max_reprojection_error_px > 0))
    why << "max_reprojection_error_px must be > 0";
  else if (!(huber_loss_px > 0))
    why << "huber_loss_px must be > 0";
  else if (!(min_triangulation_angle_deg >= 0 && min_triangulation_angle_deg < 90))
    why << "min_triangulation_angle_deg must be in [0, 90)";
  else if (max_iterations < 1)
    why << "max_iterations must be >= 1";
  else if (!(pixel_sigma_px >= 0 && std::isfinite(pixel_sigma_px)))
    why << "pixel_sigma_px must be >= 0 (0 = estimated)";
  return why.str();
}

std::string TriangulationStatusName(TriangulationStatus status) {
  switch (status) {
    case TriangulationStatus::kSuccess:
      return "success";
    case TriangulationStatus::kTooFewViews:
      return "seen by fewer than 2 cameras";
    case TriangulationStatus::kTooFewInliers:
      return "fewer than 2 views agree";
    case TriangulationStatus::kSmallAngle:
      return "rays nearly parallel";
    case TriangulationStatus::kAmbiguous:
      return "views disagree ambiguously";
    case TriangulationStatus::kUndistortFailed:
      return "pixels could not be undistorted";
  }
  return "unknown";
}

Eigen::Vector3d TriangulateDlt(const std::vector<Rigid3>& cam_from_world,
                               const std::vector<Eigen::Vector2d>& normalised_xy) {
  MESHSTEER_CHECK(cam_from_world.size() == normalised_xy.size() && cam_from_world.size() >= 2)
      << "TriangulateDlt: " << cam_from_world.size() << " poses, " << normalised_xy.size()
      << " points";
  const int n = static_cast<int>(cam_from_world.size());
  Eigen::MatrixXd a(2 * n, 4);
  for (int k = 0; k < n; ++k) {
    const Eigen::Matrix<double, 3, 4> p = cam_from_world[k].ToMatrix();
    a.row(2 * k) = normalised_xy[k].x() * p.row(2) - p.row(0);
    a.row(2 * k + 1) = normalised_xy[k].y() * p.row(2) - p.row(1);
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (!(std::abs(h[3]) > 1e-14 * h.norm())) return Eigen::Vector3d::Constant(kNaN);
  return h.head<3>() / h[3];
}

TriangulationResult TriangulatePoint(const CameraRig& rig, const std::vector<PointView>& views,
                                     const TriangulationOptions& options) {
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("", "triangulation options", why);
  if (views.size() < 2)
    ThrowInputError(
        "", "",
        "triangulation needs at least 2 views of a point, found " + std::to_string(views.size()));
  const int n = static_cast<int>(views.size());
  Views v;
  for (int k = 0; k < n; ++k) {
    const PointView& pv = views[k];
    if (pv.camera.value < 0 || pv.camera.value >= rig.num_cameras())
      ThrowInputError("", "view " + std::to_string(k),
                      "camera index " + std::to_string(pv.camera.value) + " is not in the rig (" +
                          std::to_string(rig.num_cameras()) + " cameras)");
    if (!pv.pixel_px.allFinite())
      ThrowInputError("", "view " + std::to_string(k), "pixel is not finite (NaN or infinity)");
    if (!(pv.relative_sigma > 0) || !std::isfinite(pv.relative_sigma))
      ThrowInputError("", "view " + std::to_string(k),
                      "relative_sigma must be > 0 and finite, found " +
                          std::to_string(pv.relative_sigma));
    for (int j = 0; j < k; ++j)
      if (views[j].camera == pv.camera)
        ThrowInputError("", "view " + std::to_string(k),
                        "camera " + std::to_string(pv.camera.value) + " is given twice");
    v.cameras.push_back(&rig.camera(pv.camera));
    v.pixels.push_back(pv.pixel_px);
    v.sigmas.push_back(pv.relative_sigma);
    const std::optional<Eigen::Vector3d> ray = v.cameras.back()->camera.Unproject(pv.pixel_px);
    v.normalised.push_back(ray ? std::optional<Eigen::Vector2d>(ray->head<2>()) : std::nullopt);
  }

  TriangulationResult r;
  r.num_views_given = n;
  r.inlier.assign(n, false);
  r.reprojection_error_px.assign(n, kInf);
  const double t = options.max_reprojection_error_px;

  std::vector<int> all(n);
  for (int k = 0; k < n; ++k) all[k] = k;
  std::optional<Eigen::Vector3d> x = DltOf(v, all);
  if (!x) {
    int usable = 0;
    for (const auto& xy : v.normalised) usable += xy.has_value();
    r.status =
        usable < 2 ? TriangulationStatus::kUndistortFailed : TriangulationStatus::kTooFewInliers;
    return r;
  }
  std::vector<int> inliers;
  if (n >= 3) {
    // MSAC over the DLT points of all views and of every pair of views.
    auto score = [&](const Eigen::Vector3d& p) {
      double s = 0.0;
      for (double e : Errors(v, p)) s += std::min(e * e, t * t);
      return s;
    };
    double best = score(*x);
    // The pair hypotheses: inlier set and score.
    std::vector<std::pair<std::vector<int>, double>> candidates;
    for (int a = 0; a < n; ++a) {
      for (int b = a + 1; b < n; ++b) {
        const std::optional<Eigen::Vector3d> p = DltOf(v, {a, b});
        if (!p) continue;
        const double s = score(*p);
        candidates.emplace_back(InliersOf(Errors(v, *p), t), s);
        if (s < best) {
          best = s;
          x = p;
        }
      }
    }
    inliers = InliersOf(Errors(v, *x), t);
    // Another set of views as large as the best one that agrees about as well (score within
    // t^2 / 4) on a different point: the data cannot say which views are wrong (e.g. an
    // outlier shifted along an epipolar line with 3 views), so no point is guessed.
    for (const auto& [other, other_score] : candidates) {
      if (inliers.size() >= 2 && other.size() == inliers.size() && other != inliers &&
          other_score < best + 0.25 * t * t) {
        r.reprojection_error_px = Errors(v, *x);
        r.status = TriangulationStatus::kAmbiguous;
        return r;
      }
    }
    if (inliers.size() >= 2 && inliers.size() < all.size()) {
      if (const std::optional<Eigen::Vector3d> p = DltOf(v, inliers)) x = p;
    }
    inliers = InliersOf(Errors(v, *x), t);
  } else {
    // Two views: both take part; the refined point decides whether they agree.
    const std::vector<double> e = Errors(v, *x);
    for (int k = 0; k < n; ++k)
      if (std::isfinite(e[k])) inliers.push_back(k);
  }
  if (inliers.size() < 2) {
    r.reprojection_error_px = Errors(v, *x);
    r.status = TriangulationStatus::kTooFewInliers;
    return r;
  }
  if (options.refine) {
    for (int round = 0; round < 3; ++round) {
      x = Refine(v, inliers, *x, options);
      const std::vector<int> next = InliersOf(Errors(v, *x), t);
      if (next == inliers) break;
      inliers = next;
      if (inliers.size() < 2) break;
    }
  } else {
    inliers = InliersOf(Errors(v, *x), t);
  }
  r.reprojection_error_px = Errors(v, *x);
  if (inliers.size() < 2) {
    r.status = TriangulationStatus::kTooFewInliers;
    return r;
  }
  if (MaxRayAngleDeg(v, inliers, *x) < options.min_triangulation_angle_deg) {
    r.status = TriangulationStatus::kSmallAngle;
    return r;
  }

  // Gauss-Newton covariance over the inliers, each view weighted by 1 / relative_sigma^2.
  Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
  double sse = 0.0, weighted_sse = 0.0;
  for (int k : inliers) {
    r.inlier[k] = true;
    const double e2 = r.reprojection_error_px[k] * r.reprojection_error_px[k];
    const double w = 1.0 / (v.sigmas[k] * v.sigmas[k]);
    sse += e2;
    weighted_sse += w * e2;
    const RigCamera& c = *v.cameras[k];
    Eigen::Matrix<double, 2, 3> d_pixel_d_cam;
    c.camera.Project(c.cam_from_world * *x, &d_pixel_d_cam);
    const Eigen::Matrix<double, 2, 3> j =
        d_pixel_d_cam * c.cam_from_world.rotation.toRotationMatrix();
    jtj += w * j.transpose() * j;
  }
  const int m = static_cast<int>(inliers.size());
  r.num_views_used = m;
  r.rms_reprojection_px = std::sqrt(sse / m);
  const double sigma2 = options.pixel_sigma_px > 0 ? options.pixel_sigma_px * options.pixel_sigma_px
                                                   : weighted_sse / static_cast<double>(2 * m - 3);
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(jtj);
  if (lu.isInvertible()) {
    r.covariance_m2 = sigma2 * lu.inverse();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(r.covariance_m2);
    r.uncertainty_m = std::sqrt(std::max(0.0, eig.eigenvalues().maxCoeff()));
  } else {
    r.covariance_m2 = Eigen::Matrix3d::Constant(kInf);
    r.uncertainty_m = kInf;
  }
  r.x_in_world_m = *x;
  r.status = TriangulationStatus::kSuccess;
  return r;
}

FrameTriangulation TriangulateFrame(const CameraRig& rig,
                                    const std::vector<FrameObservations>& per_camera,
                                    int num_markers, const TriangulationOptions& options) {
  MESHSTEER_CHECK(num_markers >= 0) << "num_markers = " << num_markers;
  std::vector<std::vector<PointView>> views(num_markers);
  std::vector<bool> camera_seen(rig.num_cameras(), false);
  for (const FrameObservations& fo : per_camera) {
    const int c = fo.camera.value;
    if (c < 0 || c >= rig.num_cameras())
      ThrowInputError("", "frame " + std::to_string(fo.frame_index),
                      "observations of camera " + std::to_string(c) + ", the rig has " +
                          std::to_string(rig.num_cameras()) + " cameras");
    if (camera_seen[c])
      ThrowInputError("", "frame " + std::to_string(fo.frame_index),
                      "observations of camera " + std::to_string(c) + " given twice");
    camera_seen[c] = true;
    std::vector<int> count(num_markers, 0);
    for (const Observation2D& o : fo.observations)
      if (o.marker.value >= 0 && o.marker.value < num_markers) ++count[o.marker.value];
    for (const Observation2D& o : fo.observations) {
      const int m = o.marker.value;
      if (m < 0 || m >= num_markers || count[m] != 1) continue;
      views[m].push_back(PointView{fo.camera, o.pixel_px});
    }
  }
  FrameTriangulation out;
  out.markers.timestamp_s = per_camera.empty() ? 0.0 : per_camera.front().timestamp_s;
  out.markers.positions_m = Eigen::Matrix3Xd::Constant(3, num_markers, kNaN);
  out.markers.valid.assign(num_markers, false);
  out.markers.quality.assign(num_markers, kNaN);
  out.points.resize(num_markers);
  for (int m = 0; m < num_markers; ++m) {
    TriangulationResult& r = out.points[m];
    if (views[m].size() < 2) {
      r.status = TriangulationStatus::kTooFewViews;
      r.num_views_given = static_cast<int>(views[m].size());
      continue;
    }
    r = TriangulatePoint(rig, views[m], options);
    if (r.ok()) {
      out.markers.positions_m.col(m) = r.x_in_world_m;
      out.markers.valid[m] = true;
      out.markers.quality[m] = r.rms_reprojection_px;
    }
  }
  return out;
}

}  // namespace meshsteer::reconstruct
