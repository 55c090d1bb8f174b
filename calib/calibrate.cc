#include "calib/calibrate.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "core/error.h"

namespace meshsteer::calib {
namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
using Pose6 = std::array<double, 6>;  // angle-axis (3), translation (3): target_from_source

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

Pose6 ToPose6(const Rigid3& t) {
  Eigen::AngleAxisd aa(t.rotation.normalized());
  Eigen::Vector3d v = aa.angle() * aa.axis();
  return {v[0], v[1], v[2], t.translation[0], t.translation[1], t.translation[2]};
}

Rigid3 FromPose6(const Pose6& p) {
  const Eigen::Vector3d v(p[0], p[1], p[2]);
  const double angle = v.norm();
  Eigen::Quaterniond q = angle < 1e-15 ? Eigen::Quaterniond::Identity()
                                       : Eigen::Quaterniond(Eigen::AngleAxisd(angle, v / angle));
  return Rigid3(q, Eigen::Vector3d(p[3], p[4], p[5]));
}

Rigid3 FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r64, t64;
  rvec.convertTo(r64, CV_64F);
  tvec.convertTo(t64, CV_64F);
  Pose6 p{r64.at<double>(0), r64.at<double>(1), r64.at<double>(2),
          t64.at<double>(0), t64.at<double>(1), t64.at<double>(2)};
  return FromPose6(p);
}

double RotationAngleDeg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b) * kRadToDeg;
}

cv::Mat CameraMatrixCv(const Camera& c) {
  cv::Mat k;
  cv::eigen2cv(c.CameraMatrix(), k);
  return k;
}
cv::Mat DistortionCv(const Camera& c) {
  cv::Mat d(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) d.at<double>(i) = c.params()[4 + i];
  return d;
}

// Angle between the board normal and the ray from the camera to the board centre, degrees.
double TiltDeg(const Rigid3& cam_from_board, const Eigen::Vector3d& centre_in_board) {
  const Eigen::Vector3d n = cam_from_board.rotation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d ray = (cam_from_board * centre_in_board).normalized();
  return std::acos(std::min(1.0, std::abs(n.dot(ray)))) * kRadToDeg;
}

// ------------------------------------------------------------------------------------------
// Bundle adjustment over intrinsic groups, camera poses and board poses.

struct BoardReprojectionError {
  BoardReprojectionError(const Eigen::Vector3d& point_in_board, const Eigen::Vector2d& pixel,
                         bool equal_focal)
      : point_in_board_(point_in_board), pixel_(pixel), equal_focal_(equal_focal) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* cam_from_world, const T* world_from_board,
                  T* residuals) const {
    const T x_in_board[3] = {T(point_in_board_[0]), T(point_in_board_[1]), T(point_in_board_[2])};
    T x_in_world[3], x_in_cam[3];
    ceres::AngleAxisRotatePoint(world_from_board, x_in_board, x_in_world);
    for (int i = 0; i < 3; ++i) x_in_world[i] += world_from_board[3 + i];
    ceres::AngleAxisRotatePoint(cam_from_world, x_in_world, x_in_cam);
    for (int i = 0; i < 3; ++i) x_in_cam[i] += cam_from_world[3 + i];
    if (x_in_cam[2] < T(1e-6)) return false;
    const T xy[2] = {x_in_cam[0] / x_in_cam[2], x_in_cam[1] / x_in_cam[2]};
    T d[2];
    Camera::Distort(intrinsics, xy, d);
    const T fy = equal_focal_ ? intrinsics[0] : intrinsics[1];
    residuals[0] = intrinsics[0] * d[0] + intrinsics[2] - T(pixel_[0]);
    residuals[1] = fy * d[1] + intrinsics[3] - T(pixel_[1]);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& p, const Eigen::Vector2d& px,
                                     bool equal_focal) {
    return new ceres::AutoDiffCostFunction<BoardReprojectionError, 2, 9, 6, 6>(
        new BoardReprojectionError(p, px, equal_focal));
  }

  Eigen::Vector3d point_in_board_;
  Eigen::Vector2d pixel_;
  bool equal_focal_;
};

struct Bundle {
  struct Obs {
    int camera, frame, point;
    Eigen::Vector2d pixel;
    bool inlier = true;
  };
  Eigen::Matrix3Xd board_points;
  std::vector<Camera::Params> intrinsics;  // per group
  std::vector<bool> group_fixed;
  std::vector<int> fixed_params;  // indices (0..8) held constant in every free group
  std::vector<std::vector<int>> group_fixed_params;  // more, per group (may be empty)
  bool equal_focal = false;
  std::vector<Pose6> cam_from_world;
  std::vector<int> camera_group;
  std::vector<bool> camera_pose_fixed;
  std::vector<Pose6> world_from_board;  // per frame
  std::vector<Obs> obs;

  Eigen::Vector2d Residual(const Obs& o) const {
    BoardReprojectionError f(board_points.col(o.point), o.pixel, equal_focal);
    double r[2];
    if (!f(intrinsics[camera_group[o.camera]].data(), cam_from_world[o.camera].data(),
           world_from_board[o.frame].data(), r)) {
      return Eigen::Vector2d::Constant(1e6);
    }
    return Eigen::Vector2d(r[0], r[1]);
  }
};

struct BundleOptions {
  std::vector<double> anneal_scales_px;
  double outlier_sigmas = 4;
  double outlier_min_px = 1;
  int max_iterations = 100;
  int num_threads = 2;
  bool covariance = false;
};

struct BundleResult {
  bool converged = true;
  int num_outliers = 0;
  double rms_px = 0;
  int num_inliers = 0;
  // 1-sigma of each intrinsic group (9) and camera position (world axes).
  std::vector<Camera::Params> intrinsics_stddev;
  std::vector<Eigen::Vector3d> position_stddev;
  bool covariance_ok = false;
};

void SolveOnce(Bundle* b, ceres::LossFunction* loss_prototype_scale_or_null, double scale,
               const BundleOptions& opt, bool* converged, ceres::Problem** keep = nullptr) {
  ceres::Problem::Options po;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  auto* problem = new ceres::Problem(po);
  std::set<int> used_groups, used_cams, used_frames;
  for (const Bundle::Obs& o : b->obs) {
    if (!o.inlier) continue;
    ceres::LossFunction* loss = scale > 0 ? new ceres::CauchyLoss(scale) : nullptr;
    const int g = b->camera_group[o.camera];
    problem->AddResidualBlock(
        BoardReprojectionError::Create(b->board_points.col(o.point), o.pixel, b->equal_focal),
        loss, b->intrinsics[g].data(), b->cam_from_world[o.camera].data(),
        b->world_from_board[o.frame].data());
    used_groups.insert(g);
    used_cams.insert(o.camera);
    used_frames.insert(o.frame);
  }
  (void)loss_prototype_scale_or_null;
  for (int g : used_groups) {
    if (b->group_fixed[g]) {
      problem->SetParameterBlockConstant(b->intrinsics[g].data());
    } else {
      std::vector<int> fixed = b->fixed_params;
      if (g < static_cast<int>(b->group_fixed_params.size()))
        for (int i : b->group_fixed_params[g])
          if (std::find(fixed.begin(), fixed.end(), i) == fixed.end()) fixed.push_back(i);
      if (b->equal_focal && std::find(fixed.begin(), fixed.end(), 1) == fixed.end()) fixed.push_back(1);
      if (!fixed.empty()) {
        problem->SetManifold(b->intrinsics[g].data(), new ceres::SubsetManifold(9, fixed));
      }
    }
  }
  for (int c : used_cams) {
    if (b->camera_pose_fixed[c]) problem->SetParameterBlockConstant(b->cam_from_world[c].data());
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_SCHUR;
  so.max_num_iterations = opt.max_iterations;
  so.num_threads = opt.num_threads;
  so.function_tolerance = 1e-10;
  so.parameter_tolerance = 1e-10;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, problem, &summary);
  if (summary.termination_type == ceres::FAILURE) *converged = false;
  if (keep) {
    *keep = problem;
  } else {
    delete problem;
  }
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

BundleResult SolveBundle(Bundle* b, const BundleOptions& opt) {
  BundleResult result;
  for (double s : opt.anneal_scales_px) SolveOnce(b, nullptr, s, opt, &result.converged);
  // Trim: residual norms of a 2D Gaussian have median 1.1774 sigma.
  std::vector<double> norms;
  for (const Bundle::Obs& o : b->obs) norms.push_back(b->Residual(o).norm());
  const double sigma = Median(norms) / 1.1774;
  const double threshold = std::max(opt.outlier_min_px, opt.outlier_sigmas * sigma);
  for (std::size_t i = 0; i < b->obs.size(); ++i) b->obs[i].inlier = norms[i] <= threshold;
  ceres::Problem* problem = nullptr;
  SolveOnce(b, nullptr, 0.0, opt, &result.converged, &problem);
  // Final figures.
  double sse = 0;
  for (const Bundle::Obs& o : b->obs) {
    if (o.inlier) {
      sse += b->Residual(o).squaredNorm();
      ++result.num_inliers;
    } else {
      ++result.num_outliers;
    }
  }
  result.rms_px = result.num_inliers ? std::sqrt(sse / result.num_inliers) : 0;
  result.intrinsics_stddev.assign(b->intrinsics.size(), Camera::Params::Zero());
  result.position_stddev.assign(b->cam_from_world.size(), Eigen::Vector3d::Zero());
  if (opt.covariance && result.num_inliers > 0) {
    // Residual variance per coordinate from the fit.
    int num_params = 0;
    for (std::size_t g = 0; g < b->intrinsics.size(); ++g) {
      if (!b->group_fixed[g] && problem->HasParameterBlock(b->intrinsics[g].data()))
        num_params += problem->ParameterBlockTangentSize(b->intrinsics[g].data());
    }
    for (std::size_t c = 0; c < b->cam_from_world.size(); ++c)
      if (!b->camera_pose_fixed[c] && problem->HasParameterBlock(b->cam_from_world[c].data())) num_params += 6;
    for (std::size_t f = 0; f < b->world_from_board.size(); ++f)
      if (problem->HasParameterBlock(b->world_from_board[f].data())) num_params += 6;
    const int dof = 2 * result.num_inliers - num_params;
    const double var = dof > 0 ? sse / dof : 0;
    ceres::Covariance::Options co;
    co.num_threads = opt.num_threads;
    co.algorithm_type = ceres::SPARSE_QR;
    ceres::Covariance cov(co);
    std::vector<std::pair<const double*, const double*>> blocks;
    for (std::size_t g = 0; g < b->intrinsics.size(); ++g) {
      const double* p = b->intrinsics[g].data();
      if (!b->group_fixed[g] && problem->HasParameterBlock(p)) blocks.emplace_back(p, p);
    }
    for (std::size_t c = 0; c < b->cam_from_world.size(); ++c) {
      const double* p = b->cam_from_world[c].data();
      if (!b->camera_pose_fixed[c] && problem->HasParameterBlock(p)) blocks.emplace_back(p, p);
    }
    if (cov.Compute(blocks, problem)) {
      result.covariance_ok = true;
      for (std::size_t g = 0; g < b->intrinsics.size(); ++g) {
        const double* p = b->intrinsics[g].data();
        if (b->group_fixed[g] || !problem->HasParameterBlock(p)) continue;
        Eigen::Matrix<double, 9, 9, Eigen::RowMajor> m;
        cov.GetCovarianceBlock(p, p, m.data());
        result.intrinsics_stddev[g] = (m.diagonal().cwiseMax(0) * var).cwiseSqrt();
        if (b->equal_focal) result.intrinsics_stddev[g][1] = result.intrinsics_stddev[g][0];
      }
      for (std::size_t c = 0; c < b->cam_from_world.size(); ++c) {
        const double* p = b->cam_from_world[c].data();
        if (b->camera_pose_fixed[c] || !problem->HasParameterBlock(p)) continue;
        Eigen::Matrix<double, 6, 6, Eigen::RowMajor> m;
        cov.GetCovarianceBlock(p, p, m.data());
        // Camera centre C = -R^T t. Linearise numerically.
        const Pose6 x = b->cam_from_world[c];
        auto centre = [](const Pose6& q) {
          const Rigid3 t = FromPose6(q);
          return Eigen::Vector3d(-(t.rotation.conjugate() * t.translation));
        };
        Eigen::Matrix<double, 3, 6> j;
        for (int k = 0; k < 6; ++k) {
          Pose6 a = x, bb = x;
          a[k] += 1e-7, bb[k] -= 1e-7;
          j.col(k) = (centre(a) - centre(bb)) / 2e-7;
        }
        const Eigen::Matrix3d cc = j * m * j.transpose() * var;
        result.position_stddev[c] = cc.diagonal().cwiseMax(0).cwiseSqrt();
      }
    }
  }
  delete problem;
  return result;
}

BundleOptions MakeBundleOptions(const std::vector<double>& scales, double sigmas, double min_px,
                                int iters, int threads, bool covariance) {
  BundleOptions o;
  o.anneal_scales_px = scales;
  o.outlier_sigmas = sigmas;
  o.outlier_min_px = min_px;
  o.max_iterations = iters;
  o.num_threads = threads;
  o.covariance = covariance;
  return o;
}

// ------------------------------------------------------------------------------------------
// Views.

struct ViewData {
  const ViewDetection* view = nullptr;
  std::vector<cv::Point3f> object;
  std::vector<cv::Point2f> image;
};

ViewData MakeViewData(const ViewDetection& v, const Eigen::Matrix3Xd& board_points) {
  ViewData d;
  d.view = &v;
  for (int i = 0; i < v.detection.size(); ++i) {
    const Eigen::Vector3d p = board_points.col(v.detection.point_ids[i]);
    d.object.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f);
    d.image.emplace_back(static_cast<float>(v.detection.pixels_px[i].x()),
                         static_cast<float>(v.detection.pixels_px[i].y()));
  }
  return d;
}

// True if the view's board points span two dimensions (not one row of corners).
bool SpansPlane(const ViewDetection& v, const Eigen::Matrix3Xd& board_points, double feature) {
  const int n = v.detection.size();
  if (n < 4) return false;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (int id : v.detection.point_ids) mean += board_points.col(id).head<2>();
  mean /= n;
  Eigen::Matrix2d c = Eigen::Matrix2d::Zero();
  for (int id : v.detection.point_ids) {
    const Eigen::Vector2d d = board_points.col(id).head<2>() - mean;
    c += d * d.transpose();
  }
  c /= n;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(c);
  return std::sqrt(std::max(0.0, es.eigenvalues()[0])) >= 0.25 * feature;
}

bool SolvePnp(const ViewData& d, const Camera& camera, Rigid3* cam_from_board, double* rms_px) {
  if (d.object.size() < 4) return false;
  cv::Mat k = CameraMatrixCv(camera), dist = DistortionCv(camera), rvec, tvec;
  try {
    if (!cv::solvePnP(d.object, d.image, k, dist, rvec, tvec, false, cv::SOLVEPNP_IPPE)) return false;
    cv::solvePnPRefineLM(d.object, d.image, k, dist, rvec, tvec);
  } catch (const cv::Exception&) {
    return false;
  }
  // Outlier corners (a wrong sub-pixel peak, a mis-decoded tag) pull the pose away: refit on
  // the corners within max(2 px, 5 x median residual) until the inlier set stops changing.
  std::vector<double> norms;
  std::size_t num_inliers = d.object.size();
  for (int round = 0; round < 4; ++round) {
    *cam_from_board = FromRvecTvec(rvec, tvec);
    norms.clear();
    for (std::size_t i = 0; i < d.object.size(); ++i) {
      const Eigen::Vector3d x(d.object[i].x, d.object[i].y, d.object[i].z);
      const auto px = camera.Project(*cam_from_board * x);
      if (!px) return false;
      norms.push_back((*px - Eigen::Vector2d(d.image[i].x, d.image[i].y)).norm());
    }
    const double threshold = std::max(2.0, 5 * Median(norms));
    std::vector<cv::Point3f> obj;
    std::vector<cv::Point2f> img;
    for (std::size_t i = 0; i < norms.size(); ++i)
      if (norms[i] <= threshold) obj.push_back(d.object[i]), img.push_back(d.image[i]);
    if (obj.size() == num_inliers || obj.size() < 6) break;
    num_inliers = obj.size();
    try {
      if (!cv::solvePnP(obj, img, k, dist, rvec, tvec, false, cv::SOLVEPNP_IPPE)) return false;
      cv::solvePnPRefineLM(obj, img, k, dist, rvec, tvec);
    } catch (const cv::Exception&) {
      return false;
    }
  }
  // Robust figure (outlier corners must not reject a view): the median residual norm.
  *rms_px = Median(norms);
  return std::isfinite(*rms_px) && cam_from_board->translation.z() > 0;
}

// Farthest-point sampling over descriptors (rows), starting from `first`.
std::vector<int> FarthestPoints(const std::vector<Eigen::VectorXd>& desc, int count, int first) {
  const int n = static_cast<int>(desc.size());
  if (count <= 0 || count >= n) {
    std::vector<int> all(n);
    std::iota(all.begin(), all.end(), 0);
    return all;
  }
  std::vector<int> chosen{first};
  std::vector<double> dist(n, 1e300);
  while (static_cast<int>(chosen.size()) < count) {
    const int last = chosen.back();
    int best = -1;
    double best_d = -1;
    for (int i = 0; i < n; ++i) {
      dist[i] = std::min(dist[i], (desc[i] - desc[last]).squaredNorm());
      if (dist[i] > best_d) best_d = dist[i], best = i;
    }
    if (best_d <= 0) break;
    chosen.push_back(best);
  }
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

Camera GuessCamera(int w, int h) {
  Camera::Params p;
  const double f = 0.9 * std::max(w, h);
  p << f, f, (w - 1) / 2.0, (h - 1) / 2.0, 0, 0, 0, 0, 0;
  return Camera(w, h, p);
}

Eigen::Vector3d BoardCentre(const Board& board) {
  double x0, x1, y0, y1;
  board.Extent(&x0, &x1, &y0, &y1);
  return Eigen::Vector3d((x0 + x1) / 2, (y0 + y1) / 2, 0);
}

void Progress(const ProgressCallback& cb, const std::string& stage, const std::string& item,
              int done, int total) {
  if (cb) cb(CalibrationProgress{stage, item, done, total});
}

std::string Fmt(double v, int precision = 3) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(precision);
  s << v;
  return s.str();
}

// Linear triangulation from normalised rays (x, y, 1) and cam_from_world poses.
std::optional<Eigen::Vector3d> Triangulate(const std::vector<Eigen::Vector3d>& rays,
                                           const std::vector<Rigid3>& cam_from_world) {
  const int n = static_cast<int>(rays.size());
  Eigen::MatrixXd a(2 * n, 4);
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix<double, 3, 4> p = cam_from_world[i].ToMatrix();
    a.row(2 * i) = rays[i].x() * p.row(2) - p.row(0);
    a.row(2 * i + 1) = rays[i].y() * p.row(2) - p.row(1);
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  if (std::abs(x[3]) < 1e-12) return std::nullopt;
  return Eigen::Vector3d(x.head<3>() / x[3]);
}

// Rigid fit (Kabsch) of `from` onto `to` (3 x N); returns residual norms.
std::vector<double> RigidFitResiduals(const Eigen::Matrix3Xd& from, const Eigen::Matrix3Xd& to) {
  const Eigen::Vector3d mf = from.rowwise().mean(), mt = to.rowwise().mean();
  const Eigen::Matrix3Xd f = from.colwise() - mf, t = to.colwise() - mt;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(t * f.transpose(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1;
  const Eigen::Matrix3d r = svd.matrixU() * d * svd.matrixV().transpose();
  std::vector<double> res;
  for (int i = 0; i < from.cols(); ++i) res.push_back((r * f.col(i) - t.col(i)).norm());
  return res;
}

}  // namespace

// ------------------------------------------------------------------------------------------

std::string IntrinsicsOptions::Check() const {
  std::ostringstream why;
  if (max_views < 0) why << "max_views must be >= 0; ";
  if (min_views < 3) why << "min_views must be >= 3; ";
  if (max_views > 0 && max_views < min_views) why << "max_views must be >= min_views; ";
  if (min_points_per_view < 4) why << "min_points_per_view must be >= 4; ";
  for (double s : anneal_scales_px)
    if (!(s > 0)) why << "anneal scales must be positive; ";
  if (!(outlier_sigmas > 0)) why << "outlier_sigmas must be positive; ";
  if (!(outlier_min_px >= 0)) why << "outlier_min_px must be >= 0; ";
  if (max_iterations < 1) why << "max_iterations must be >= 1; ";
  if (num_threads < 1) why << "num_threads must be >= 1; ";
  if (!(min_tilt_deg >= 0 && min_tilt_deg < 90)) why << "min_tilt_deg must be in [0, 90); ";
  if (!(k3_min_coverage >= 0 && k3_min_coverage <= 1)) why << "k3_min_coverage must be in [0, 1]; ";
  if (k3_min_views < 0) why << "k3_min_views must be >= 0; ";
  std::string s = why.str();
  if (!s.empty()) s.resize(s.size() - 2);
  return s;
}

std::string RigOptions::Check() const {
  std::ostringstream why;
  const std::string in = intrinsics.Check();
  if (!in.empty()) why << "intrinsics: " << in << "; ";
  if (min_shared_views < 1) why << "min_shared_views must be >= 1; ";
  if (!(pair_inlier_rotation_deg > 0)) why << "pair_inlier_rotation_deg must be positive; ";
  if (!(pair_inlier_translation_ratio > 0)) why << "pair_inlier_translation_ratio must be positive; ";
  if (max_frames < 1) why << "max_frames must be >= 1; ";
  if (max_single_views < 0) why << "max_single_views must be >= 0; ";
  for (double s : anneal_scales_px)
    if (!(s > 0)) why << "anneal scales must be positive; ";
  if (!(outlier_sigmas > 0)) why << "outlier_sigmas must be positive; ";
  if (max_iterations < 1) why << "max_iterations must be >= 1; ";
  if (num_threads < 1) why << "num_threads must be >= 1; ";
  std::string s = why.str();
  if (!s.empty()) s.resize(s.size() - 2);
  return s;
}

IntrinsicsSummary CalibrateIntrinsics(const IntrinsicsOptions& options, const Board& board,
                                      const CameraDetections& camera) {
  const double t0 = Now();
  std::string why = options.Check();
  if (!why.empty()) ThrowInputError("intrinsics options", "", why);
  why = board.Check();
  if (!why.empty()) ThrowInputError(board.name, "", "invalid board: " + why);
  if (camera.image_width_px <= 0 || camera.image_height_px <= 0) {
    ThrowInputError("camera '" + camera.name + "'", "",
                    "image size must be positive (found " + std::to_string(camera.image_width_px) +
                        " x " + std::to_string(camera.image_height_px) + ")");
  }
  const int w = camera.image_width_px, h = camera.image_height_px;
  const Eigen::Matrix3Xd points = board.PointsInBoard();
  IntrinsicsSummary s;
  s.num_views_available = static_cast<int>(camera.views.size());

  // Usable views.
  std::vector<ViewData> usable;
  for (const ViewDetection& v : camera.views) {
    bool ids_ok = true;
    for (int id : v.detection.point_ids) ids_ok = ids_ok && id >= 0 && id < points.cols();
    if (!ids_ok || v.detection.pixels_px.size() != v.detection.point_ids.size()) {
      ThrowInputError("camera '" + camera.name + "'", AtFrame(v.frame_index + 1),
                      "detection holds point ids outside the board or mismatched sizes");
    }
    if (v.detection.size() >= options.min_points_per_view &&
        SpansPlane(v, points, board.FeatureSize())) {
      usable.push_back(MakeViewData(v, points));
    }
  }
  if (static_cast<int>(usable.size()) < options.min_views) {
    s.message = "camera '" + camera.name + "': only " + std::to_string(usable.size()) +
                " usable views of the board (need " + std::to_string(options.min_views) +
                "; a view needs " + std::to_string(options.min_points_per_view) +
                " points spanning the board)";
    return s;
  }

  // View selection: farthest points over (position, size, tilt).
  const Camera guess = camera.known_intrinsics ? *camera.known_intrinsics : GuessCamera(w, h);
  std::vector<Eigen::VectorXd> desc;
  int first = 0;
  for (std::size_t i = 0; i < usable.size(); ++i) {
    const ViewData& d = usable[i];
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const cv::Point2f& p : d.image) mean += Eigen::Vector2d(p.x, p.y);
    mean /= d.image.size();
    std::vector<cv::Point2f> hull;
    cv::convexHull(d.image, hull);
    const double area = cv::contourArea(hull);
    Eigen::VectorXd x(5);
    x << mean.x() / w, mean.y() / h, std::sqrt(area / (double(w) * h)), 0, 0;
    Rigid3 pose;
    double rms;
    if (SolvePnp(d, guess, &pose, &rms)) {
      const Eigen::Vector3d n = pose.rotation * Eigen::Vector3d::UnitZ();
      x[3] = n.x() * (n.z() > 0 ? 1 : -1);
      x[4] = n.y() * (n.z() > 0 ? 1 : -1);
    }
    desc.push_back(x);
    if (d.object.size() > usable[first].object.size()) first = static_cast<int>(i);
  }
  const std::vector<int> chosen = FarthestPoints(desc, options.max_views, first);
  std::vector<ViewData> views;
  for (int i : chosen) views.push_back(usable[i]);
  s.num_views_used = static_cast<int>(views.size());
  {
    std::set<int> cells;
    for (const ViewData& d : views)
      for (const cv::Point2f& p : d.image)
        cells.insert(std::clamp(static_cast<int>(6 * p.y / h), 0, 5) * 8 +
                     std::clamp(static_cast<int>(8 * p.x / w), 0, 7));
    s.coverage = cells.size() / 48.0;
  }
  const bool fixed_known = camera.fix_intrinsics && camera.known_intrinsics.has_value();
  s.k3_estimated = options.estimate_k3 && !fixed_known && s.coverage >= options.k3_min_coverage &&
                   s.num_views_used >= options.k3_min_views;

  // Initialiser.
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img;
  for (const ViewData& d : views) obj.push_back(d.object), img.push_back(d.image);
  cv::Mat k = cv::Mat::eye(3, 3, CV_64F), dist = cv::Mat::zeros(1, 5, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  int flags = 0;
  if (!options.estimate_principal_point) flags |= cv::CALIB_FIX_PRINCIPAL_POINT;
  if (!options.estimate_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  if (!s.k3_estimated) flags |= cv::CALIB_FIX_K3;
  if (options.equal_focal_lengths) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  if (camera.known_intrinsics) {
    k = CameraMatrixCv(*camera.known_intrinsics);
    dist = DistortionCv(*camera.known_intrinsics);
    flags |= cv::CALIB_USE_INTRINSIC_GUESS;
    if (camera.fix_intrinsics) {
      flags |= cv::CALIB_FIX_FOCAL_LENGTH | cv::CALIB_FIX_PRINCIPAL_POINT | cv::CALIB_FIX_K1 |
               cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_FIX_TANGENT_DIST;
    }
  } else {
    k.at<double>(0, 2) = (w - 1) / 2.0;
    k.at<double>(1, 2) = (h - 1) / 2.0;
  }
  try {
    s.opencv_rms_px = cv::calibrateCamera(obj, img, cv::Size(w, h), k, dist, rvecs, tvecs, flags);
  } catch (const cv::Exception& e) {
    s.message = "camera '" + camera.name + "': OpenCV's initial calibration failed (" + e.msg + ")";
    return s;
  }

  // Ceres refinement.
  Bundle b;
  b.board_points = points;
  Camera::Params p0;
  p0 << k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2), k.at<double>(1, 2),
      dist.at<double>(0), dist.at<double>(1), dist.at<double>(2), dist.at<double>(3),
      dist.at<double>(4);
  b.intrinsics = {p0};
  b.group_fixed = {camera.fix_intrinsics && camera.known_intrinsics.has_value()};
  if (!options.estimate_principal_point) b.fixed_params.insert(b.fixed_params.end(), {2, 3});
  if (!options.estimate_tangential) b.fixed_params.insert(b.fixed_params.end(), {6, 7});
  if (!s.k3_estimated) b.fixed_params.push_back(8);
  b.equal_focal = options.equal_focal_lengths;
  b.cam_from_world = {ToPose6(Rigid3::Identity())};
  b.camera_group = {0};
  b.camera_pose_fixed = {true};
  for (std::size_t v = 0; v < views.size(); ++v) {
    b.world_from_board.push_back(ToPose6(FromRvecTvec(rvecs[v], tvecs[v])));
    for (std::size_t i = 0; i < views[v].object.size(); ++i) {
      b.obs.push_back({0, static_cast<int>(v), views[v].view->detection.point_ids[i],
                       views[v].view->detection.pixels_px[i], true});
    }
  }
  const BundleResult r = SolveBundle(
      &b, MakeBundleOptions(options.anneal_scales_px, options.outlier_sigmas,
                            options.outlier_min_px, options.max_iterations, options.num_threads,
                            true));
  if (b.equal_focal) b.intrinsics[0][1] = b.intrinsics[0][0];
  s.camera = Camera(w, h, b.intrinsics[0]);
  s.stddev = r.intrinsics_stddev[0];
  s.rms_px = r.rms_px;
  s.num_points_used = r.num_inliers;
  s.num_outliers = r.num_outliers;
  const Eigen::Vector3d centre = BoardCentre(board);
  s.min_depth_m = 1e300;
  for (std::size_t v = 0; v < views.size(); ++v) {
    const Rigid3 pose = FromPose6(b.world_from_board[v]);
    s.used_frames.push_back(views[v].view->frame_index);
    s.cam_from_board.push_back(pose);
    const double depth = (pose * centre).z();
    s.min_depth_m = std::min(s.min_depth_m, depth);
    s.max_depth_m = std::max(s.max_depth_m, depth);
    s.max_tilt_deg = std::max(s.max_tilt_deg, TiltDeg(pose, centre));
  }
  const std::string cam = "camera '" + camera.name + "': ";
  if (!s.camera.Validate().empty() || !s.camera.params().allFinite()) {
    s.message = cam + "calibration diverged (" + s.camera.Validate() + ")";
    return s;
  }
  s.focal_observable = s.max_tilt_deg >= options.min_tilt_deg;
  if (!s.focal_observable) {
    s.warnings.push_back(cam + "the board was never tilted more than " + Fmt(s.max_tilt_deg, 1) +
                         " deg towards the camera: the focal length is not observable from "
                         "fronto-parallel views; tilt the board 20-45 deg in some views");
  }
  if (s.num_views_used < 10) {
    s.warnings.push_back(cam + "only " + std::to_string(s.num_views_used) +
                         " views used for intrinsics; 15 or more spread over the image are recommended");
  }
  if (options.estimate_k3 && !s.k3_estimated && !fixed_known) {
    s.warnings.push_back(cam + "k3 held at " + Fmt(s.camera.params()[8], 3) + ": the views cover " +
                         Fmt(100 * s.coverage, 0) + " % of the image in " + std::to_string(s.num_views_used) +
                         " views (k3 needs " + Fmt(100 * options.k3_min_coverage, 0) + " % and " +
                         std::to_string(options.k3_min_views) + " views)");
  }
  if (!r.covariance_ok) s.warnings.push_back(cam + "parameter uncertainties could not be computed");
  if (!r.converged) s.warnings.push_back(cam + "the refinement did not converge");
  s.success = true;
  s.message = cam + "RMS " + Fmt(s.rms_px) + " px over " + std::to_string(s.num_views_used) +
              " views, fx " + Fmt(s.camera.fx(), 1) + " +- " + Fmt(s.stddev[0], 1) + " px";
  s.time_s = Now() - t0;
  return s;
}

double RigReprojectionRms(const CameraRig& rig, const Board& board,
                          const std::vector<CameraDetections>& cameras,
                          const std::vector<std::int64_t>& frame_indices,
                          const std::vector<Rigid3>& world_from_board) {
  MESHSTEER_CHECK(frame_indices.size() == world_from_board.size());
  const Eigen::Matrix3Xd points = board.PointsInBoard();
  std::map<std::int64_t, Rigid3> poses;
  for (std::size_t i = 0; i < frame_indices.size(); ++i) poses[frame_indices[i]] = world_from_board[i];
  double sse = 0;
  long n = 0;
  for (std::size_t c = 0; c < cameras.size() && c < rig.cameras.size(); ++c) {
    for (const ViewDetection& v : cameras[c].views) {
      auto it = poses.find(v.frame_index);
      if (it == poses.end()) continue;
      const Rigid3 cam_from_board = rig.cameras[c].cam_from_world * it->second;
      for (int i = 0; i < v.detection.size(); ++i) {
        const auto px = rig.cameras[c].camera.Project(cam_from_board * points.col(v.detection.point_ids[i]));
        if (!px) continue;
        sse += (*px - v.detection.pixels_px[i]).squaredNorm();
        ++n;
      }
    }
  }
  return n ? std::sqrt(sse / n) : 0;
}

void BoardRigidityError(const CameraRig& rig, const Board& board,
                        const std::vector<CameraDetections>& cameras,
                        const std::vector<int>& use_cameras, double* rms_mm, double* max_mm,
                        int* num_frames) {
  const Eigen::Matrix3Xd points = board.PointsInBoard();
  std::vector<int> cams = use_cameras;
  if (cams.empty())
    for (std::size_t c = 0; c < cameras.size() && c < rig.cameras.size(); ++c) cams.push_back(int(c));
  // frame -> point -> (camera, pixel)
  std::map<std::int64_t, std::map<int, std::vector<std::pair<int, Eigen::Vector2d>>>> seen;
  for (int c : cams) {
    for (const ViewDetection& v : cameras[c].views)
      for (int i = 0; i < v.detection.size(); ++i)
        seen[v.frame_index][v.detection.point_ids[i]].emplace_back(c, v.detection.pixels_px[i]);
  }
  constexpr double kMaxReprojectionPx = 3.0;  // drops points with a bad observation
  double sse = 0, worst = 0;
  long n = 0;
  int frames = 0;
  for (const auto& [frame, by_point] : seen) {
    std::vector<int> ids;
    std::vector<Eigen::Vector3d> xs;
    for (const auto& [id, list] : by_point) {
      if (list.size() < 2) continue;
      std::vector<Eigen::Vector3d> rays;
      std::vector<Rigid3> poses;
      for (const auto& [c, px] : list) {
        const auto ray = rig.cameras[c].camera.Unproject(px);
        if (!ray) continue;
        rays.push_back(*ray);
        poses.push_back(rig.cameras[c].cam_from_world);
      }
      if (rays.size() < 2) continue;
      const auto x = Triangulate(rays, poses);
      if (!x) continue;
      bool ok = true;
      for (const auto& [c, px] : list) {
        const auto p = rig.cameras[c].camera.Project(rig.cameras[c].cam_from_world * *x);
        ok = ok && p && (*p - px).norm() < kMaxReprojectionPx;
      }
      if (!ok) continue;
      ids.push_back(id);
      xs.push_back(*x);
    }
    if (ids.size() < 4) continue;
    Eigen::Matrix3Xd from(3, ids.size()), to(3, ids.size());
    for (std::size_t i = 0; i < ids.size(); ++i) from.col(i) = points.col(ids[i]), to.col(i) = xs[i];
    // Needs a 2D spread of points for a meaningful fit.
    ViewDetection fake;
    fake.detection.point_ids = ids;
    if (!SpansPlane(fake, points, board.FeatureSize())) continue;
    // A corner detected wrongly in one camera triangulates off the board: trim residuals
    // over 4 x the frame's median once and refit (the board's shape is what is measured).
    std::vector<double> res = RigidFitResiduals(from, to);
    const double trim = 4 * Median(res);
    std::vector<int> keep;
    for (std::size_t i = 0; i < res.size(); ++i)
      if (res[i] <= trim) keep.push_back(static_cast<int>(i));
    if (keep.size() < res.size() && keep.size() >= 4) {
      Eigen::Matrix3Xd f2(3, keep.size()), t2(3, keep.size());
      for (std::size_t i = 0; i < keep.size(); ++i) f2.col(i) = from.col(keep[i]), t2.col(i) = to.col(keep[i]);
      res = RigidFitResiduals(f2, t2);
    }
    for (double r : res) {
      sse += r * r;
      worst = std::max(worst, r);
      ++n;
    }
    ++frames;
  }
  *num_frames = frames;
  if (n == 0) {
    *rms_mm = *max_mm = -1;
    return;
  }
  *rms_mm = 1000 * std::sqrt(sse / n);
  *max_mm = 1000 * worst;
}

RigSummary CalibrateRig(const RigOptions& options, const Board& board,
                        const std::vector<CameraDetections>& cameras) {
  const double t0 = Now();
  std::string why = options.Check();
  if (!why.empty()) ThrowInputError("calibration options", "", why);
  why = board.Check();
  if (!why.empty()) ThrowInputError(board.name, "", "invalid board: " + why);
  if (cameras.empty()) ThrowInputError("calibration", "", "no cameras given");
  const int nc = static_cast<int>(cameras.size());
  for (int i = 0; i < nc; ++i) {
    if (cameras[i].image_width_px <= 0 || cameras[i].image_height_px <= 0)
      ThrowInputError("camera '" + cameras[i].name + "'", "", "image size must be positive");
    for (int j = 0; j < i; ++j)
      if (cameras[i].name == cameras[j].name)
        ThrowInputError("calibration", "", "two cameras are named '" + cameras[i].name + "'");
    if (options.share_intrinsics && (cameras[i].image_width_px != cameras[0].image_width_px ||
                                     cameras[i].image_height_px != cameras[0].image_height_px))
      ThrowInputError("camera '" + cameras[i].name + "'", "",
                      "share_intrinsics needs equal image sizes for all cameras");
  }
  const Eigen::Matrix3Xd points = board.PointsInBoard();
  const Eigen::Vector3d centre = BoardCentre(board);
  RigSummary s;
  s.cameras.resize(nc);

  // 1. Intrinsics.
  std::vector<Camera> intr(nc);
  if (options.share_intrinsics) {
    CameraDetections pooled = cameras[0];
    pooled.name = "shared";
    pooled.views.clear();
    std::int64_t offset = 0;
    for (const CameraDetections& c : cameras) {
      std::int64_t max_frame = 0;
      for (const ViewDetection& v : c.views) {
        ViewDetection u = v;
        u.frame_index += offset;
        pooled.views.push_back(u);
        max_frame = std::max(max_frame, v.frame_index);
      }
      offset += max_frame + 1;
    }
    Progress(options.progress, "intrinsics", "shared", 0, 1);
    IntrinsicsSummary is = CalibrateIntrinsics(options.intrinsics, board, pooled);
    if (!is.success) {
      s.message = is.message;
      return s;
    }
    for (int c = 0; c < nc; ++c) {
      intr[c] = is.camera;
      s.cameras[c].intrinsics = is;
      // One set of intrinsics: its warnings (named 'shared') once, with the first camera.
      if (c > 0) s.cameras[c].intrinsics.warnings.clear();
    }
  } else {
    for (int c = 0; c < nc; ++c) {
      Progress(options.progress, "intrinsics", cameras[c].name, c, nc);
      IntrinsicsSummary is = CalibrateIntrinsics(options.intrinsics, board, cameras[c]);
      if (!is.success) {
        s.message = is.message;
        s.cameras[c].intrinsics = is;
        return s;
      }
      intr[c] = is.camera;
      s.cameras[c].intrinsics = is;
    }
  }
  for (int c = 0; c < nc; ++c) {
    s.cameras[c].name = cameras[c].name;
    s.cameras[c].num_frames_searched = cameras[c].num_frames_searched;
    s.cameras[c].num_views = static_cast<int>(cameras[c].views.size());
    for (const std::string& wtext : s.cameras[c].intrinsics.warnings) s.warnings.push_back(wtext);
  }

  // 2. Board pose per camera and frame.
  Progress(options.progress, "extrinsics", "board poses", 0, nc);
  struct PoseObs {
    Rigid3 cam_from_board;
    const ViewDetection* view;
  };
  std::vector<std::map<std::int64_t, PoseObs>> pnp(nc);
  for (int c = 0; c < nc; ++c) {
    const double max_rms = std::max(5.0, 10 * s.cameras[c].intrinsics.rms_px);
    for (const ViewDetection& v : cameras[c].views) {
      if (v.detection.size() < 4 || !SpansPlane(v, points, board.FeatureSize())) continue;
      Rigid3 pose;
      double rms;
      if (SolvePnp(MakeViewData(v, points), intr[c], &pose, &rms) && rms < max_rms)
        pnp[c][v.frame_index] = {pose, &v};
    }
  }

  // 3. Pairwise relative poses cam_a_from_cam_b, robustly averaged.
  struct Edge {
    int a, b;
    Rigid3 a_from_b;
    int inliers = 0;
  };
  std::vector<Edge> edges;
  for (int a = 0; a < nc; ++a) {
    for (int b = a + 1; b < nc; ++b) {
      std::vector<Rigid3> rel;
      for (const auto& [f, pa] : pnp[a]) {
        auto it = pnp[b].find(f);
        if (it != pnp[b].end()) rel.push_back(pa.cam_from_board * it->second.cam_from_board.Inverse());
      }
      if (rel.empty()) continue;
      PairReport pr;
      pr.camera_a = a, pr.camera_b = b, pr.shared_views = static_cast<int>(rel.size());
      // Medoid under a combined rotation/translation distance.
      auto dist = [&](const Rigid3& x, const Rigid3& y) {
        const double scale = 0.5 * (x.translation.norm() + y.translation.norm()) + 0.01;
        return RotationAngleDeg(x.rotation, y.rotation) / options.pair_inlier_rotation_deg +
               (x.translation - y.translation).norm() / (options.pair_inlier_translation_ratio * scale);
      };
      int medoid = 0;
      double best = 1e300;
      const int stride = std::max<int>(1, static_cast<int>(rel.size()) / 100);  // cap the O(n^2)
      for (std::size_t i = 0; i < rel.size(); ++i) {
        std::vector<double> d;
        for (std::size_t j = 0; j < rel.size(); j += stride) d.push_back(dist(rel[i], rel[j]));
        const double m = Median(d);
        if (m < best) best = m, medoid = static_cast<int>(i);
      }
      const Rigid3& m = rel[medoid];
      std::vector<int> in;
      for (std::size_t i = 0; i < rel.size(); ++i) {
        const double scale = m.translation.norm() + 0.01;
        if (RotationAngleDeg(rel[i].rotation, m.rotation) <= options.pair_inlier_rotation_deg &&
            (rel[i].translation - m.translation).norm() <=
                options.pair_inlier_translation_ratio * scale + 0.01)
          in.push_back(static_cast<int>(i));
      }
      Eigen::Matrix4d qq = Eigen::Matrix4d::Zero();
      Eigen::Vector3d tsum = Eigen::Vector3d::Zero();
      for (int i : in) {
        Eigen::Quaterniond q = rel[i].rotation;
        if (q.dot(m.rotation) < 0) q.coeffs() = -q.coeffs();
        qq += q.coeffs() * q.coeffs().transpose();
        tsum += rel[i].translation;
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(qq);
      Eigen::Quaterniond qa;
      qa.coeffs() = es.eigenvectors().col(3);
      Edge e{a, b, Rigid3(qa.normalized(), tsum / std::max<std::size_t>(1, in.size())),
             static_cast<int>(in.size())};
      pr.inlier_views = e.inliers;
      double sr = 0, st = 0;
      for (int i : in) {
        sr += std::pow(RotationAngleDeg(rel[i].rotation, e.a_from_b.rotation), 2);
        st += (rel[i].translation - e.a_from_b.translation).squaredNorm();
      }
      pr.spread_rotation_deg = in.empty() ? 0 : std::sqrt(sr / in.size());
      pr.spread_translation_mm = in.empty() ? 0 : 1000 * std::sqrt(st / in.size());
      s.pairs.push_back(pr);
      edges.push_back(e);
    }
  }

  // 4. Maximum spanning tree from camera 0 (Prim).
  std::vector<bool> in_tree(nc, false);
  std::vector<Rigid3> cam_from_world(nc);
  in_tree[0] = true;
  for (int step = 1; step < nc; ++step) {
    int best = -1;
    for (std::size_t i = 0; i < edges.size(); ++i) {
      const Edge& e = edges[i];
      if (e.inliers < options.min_shared_views || in_tree[e.a] == in_tree[e.b]) continue;
      if (best < 0 || e.inliers > edges[best].inliers) best = static_cast<int>(i);
    }
    if (best < 0) break;
    const Edge& e = edges[best];
    if (in_tree[e.a]) {
      cam_from_world[e.b] = e.a_from_b.Inverse() * cam_from_world[e.a];
      in_tree[e.b] = true;
    } else {
      cam_from_world[e.a] = e.a_from_b * cam_from_world[e.b];
      in_tree[e.a] = true;
    }
    for (PairReport& pr : s.pairs)
      if (pr.camera_a == e.a && pr.camera_b == e.b) pr.in_spanning_tree = true;
  }
  std::vector<std::string> lonely;
  for (int c = 0; c < nc; ++c) {
    if (!in_tree[c]) {
      int best_shared = 0;
      std::string with;
      for (const PairReport& pr : s.pairs) {
        if ((pr.camera_a == c || pr.camera_b == c) && pr.inlier_views > best_shared) {
          best_shared = pr.inlier_views;
          with = cameras[pr.camera_a == c ? pr.camera_b : pr.camera_a].name;
        }
      }
      lonely.push_back("'" + cameras[c].name + "' (" +
                       (best_shared ? std::to_string(best_shared) + " consistent views with '" + with + "'"
                                    : std::string("no views shared with any camera")) + ")");
    }
  }
  if (!lonely.empty()) {
    std::string list;
    for (const std::string& l : lonely) list += (list.empty() ? "" : ", ") + l;
    std::string seen;
    for (int c = 0; c < nc; ++c)
      seen += (c ? ", " : "") + cameras[c].name + " " + std::to_string(pnp[c].size());
    ThrowInputError("calibration", "",
                    "camera" + std::string(lonely.size() > 1 ? "s " : " ") + list +
                        " not linked to camera '" + cameras[0].name + "': each camera needs at least " +
                        std::to_string(options.min_shared_views) +
                        " frames where it and a linked camera both see the board (board poses per "
                        "camera: " + seen + "); show the board where two cameras see it at once, "
                        "e.g. between them and turned towards both");
  }

  // 5. Frames for the bundle adjustment.
  std::map<std::int64_t, int> frame_count;
  for (int c = 0; c < nc; ++c)
    for (const auto& [f, po] : pnp[c]) frame_count[f]++;
  std::vector<std::int64_t> multi;
  for (const auto& [f, n] : frame_count)
    if (n >= 2) multi.push_back(f);
  std::set<std::int64_t> chosen;
  if (static_cast<int>(multi.size()) <= options.max_frames) {
    chosen.insert(multi.begin(), multi.end());
  } else {
    // Every pair keeps some frames; then spread evenly.
    const int per_pair = std::max(3, options.max_frames / std::max<int>(1, static_cast<int>(s.pairs.size())) / 2);
    for (const PairReport& pr : s.pairs) {
      std::vector<std::int64_t> both;
      for (std::int64_t f : multi)
        if (pnp[pr.camera_a].count(f) && pnp[pr.camera_b].count(f)) both.push_back(f);
      const double step = std::max(1.0, double(both.size()) / per_pair);
      for (double i = 0; i < both.size(); i += step) chosen.insert(both[static_cast<std::size_t>(i)]);
    }
    const double step = double(multi.size()) / options.max_frames;
    for (double i = 0; i < multi.size() && static_cast<int>(chosen.size()) < options.max_frames; i += step)
      chosen.insert(multi[static_cast<std::size_t>(i)]);
  }
  if (options.refine_intrinsics) {
    for (int c = 0; c < nc; ++c)
      for (std::int64_t f : s.cameras[c].intrinsics.used_frames)
        if (pnp[c].count(f) || options.share_intrinsics) chosen.insert(f);
    // Views only one camera saw still measure that camera's intrinsics (and so the scale of
    // the rig): more of them, spread evenly over the video.
    if (options.max_single_views > 0) {
      for (int c = 0; c < nc; ++c) {
        std::vector<std::int64_t> single;
        for (const auto& [f, po] : pnp[c])
          if (frame_count[f] == 1 && !chosen.count(f)) single.push_back(f);
        const double step = std::max(1.0, double(single.size()) / options.max_single_views);
        for (double i = 0; i < single.size(); i += step) chosen.insert(single[static_cast<std::size_t>(i)]);
      }
    }
  }
  // Remove frames nobody has a PnP pose for (pooled frame indices of shared intrinsics).
  for (auto it = chosen.begin(); it != chosen.end();) {
    bool any = false;
    for (int c = 0; c < nc; ++c) any = any || pnp[c].count(*it);
    it = any ? std::next(it) : chosen.erase(it);
  }

  // 6. Bundle.
  Bundle b;
  b.board_points = points;
  const int groups = options.share_intrinsics ? 1 : nc;
  for (int g = 0; g < groups; ++g) b.intrinsics.push_back(intr[g].params());
  b.group_fixed.assign(groups, true);
  const IntrinsicsOptions& io = options.intrinsics;
  if (!io.estimate_principal_point) b.fixed_params.insert(b.fixed_params.end(), {2, 3});
  if (!io.estimate_tangential) b.fixed_params.insert(b.fixed_params.end(), {6, 7});
  if (!io.estimate_k3) b.fixed_params.push_back(8);
  b.group_fixed_params.assign(groups, {});
  for (int g = 0; g < groups; ++g)
    if (!s.cameras[options.share_intrinsics ? 0 : g].intrinsics.k3_estimated) b.group_fixed_params[g] = {8};
  b.equal_focal = io.equal_focal_lengths;
  for (int c = 0; c < nc; ++c) {
    b.cam_from_world.push_back(ToPose6(cam_from_world[c]));
    b.camera_group.push_back(options.share_intrinsics ? 0 : c);
    b.camera_pose_fixed.push_back(c == 0);
  }
  std::vector<double> max_tilt(nc, 0.0), min_depth(nc, 1e300), max_depth(nc, 0.0);
  for (std::int64_t f : chosen) {
    // Board pose from the camera that sees the most points.
    int best = -1;
    for (int c = 0; c < nc; ++c) {
      auto it = pnp[c].find(f);
      if (it == pnp[c].end()) continue;
      if (best < 0 || it->second.view->detection.size() > pnp[best][f].view->detection.size()) best = c;
    }
    const int fi = static_cast<int>(s.frame_indices.size());
    s.frame_indices.push_back(f);
    b.world_from_board.push_back(ToPose6(cam_from_world[best].Inverse() * pnp[best][f].cam_from_board));
    for (int c = 0; c < nc; ++c) {
      auto it = pnp[c].find(f);
      if (it == pnp[c].end()) continue;
      const ViewDetection& v = *it->second.view;
      for (int i = 0; i < v.detection.size(); ++i)
        b.obs.push_back({c, fi, v.detection.point_ids[i], v.detection.pixels_px[i], true});
      s.cameras[c].num_views_in_bundle++;
      max_tilt[c] = std::max(max_tilt[c], TiltDeg(it->second.cam_from_board, centre));
      const double depth = (it->second.cam_from_board * centre).z();
      min_depth[c] = std::min(min_depth[c], depth);
      max_depth[c] = std::max(max_depth[c], depth);
    }
  }
  if (options.refine_intrinsics) {
    for (int g = 0; g < groups; ++g) {
      bool observable = true, fixed = false;
      for (int c = 0; c < nc; ++c) {
        if (b.camera_group[c] != g) continue;
        fixed = fixed || (cameras[c].fix_intrinsics && cameras[c].known_intrinsics);
        if (!options.share_intrinsics)
          observable = max_tilt[c] >= io.min_tilt_deg && s.cameras[c].num_views_in_bundle >= io.min_views;
      }
      if (options.share_intrinsics) observable = s.cameras[0].intrinsics.focal_observable;
      b.group_fixed[g] = fixed || !observable;
    }
  }
  {
    double sse = 0;
    for (const Bundle::Obs& o : b.obs) sse += std::min(b.Residual(o).squaredNorm(), 1e4);
    s.initial_rms_px = b.obs.empty() ? 0 : std::sqrt(sse / b.obs.size());
  }
  Progress(options.progress, "bundle", "", 0, 1);
  const BundleResult r = SolveBundle(
      &b, MakeBundleOptions(options.anneal_scales_px, options.outlier_sigmas,
                            options.outlier_min_px, options.max_iterations, options.num_threads,
                            true));
  Progress(options.progress, "bundle", "", 1, 1);
  if (b.equal_focal)
    for (auto& p : b.intrinsics) p[1] = p[0];

  // 7. Results.
  s.rig.cameras.resize(nc);
  for (int c = 0; c < nc; ++c) {
    RigCamera& rc = s.rig.cameras[c];
    rc.name = cameras[c].name;
    rc.camera = Camera(cameras[c].image_width_px, cameras[c].image_height_px,
                       b.intrinsics[b.camera_group[c]]);
    rc.cam_from_world = FromPose6(b.cam_from_world[c]);
    CameraReport& cr = s.cameras[c];
    cr.intrinsics_refined_in_bundle = !b.group_fixed[b.camera_group[c]];
    cr.stddev = cr.intrinsics_refined_in_bundle ? r.intrinsics_stddev[b.camera_group[c]]
                                                : cr.intrinsics.stddev;
    cr.position_stddev_m = r.position_stddev[c];
    cr.min_depth_m = min_depth[c] > 1e299 ? 0 : min_depth[c];
    cr.max_depth_m = max_depth[c];
  }
  std::vector<double> cam_sse(nc, 0.0);
  for (const Bundle::Obs& o : b.obs) {
    CameraReport& cr = s.cameras[o.camera];
    if (o.inlier) {
      cam_sse[o.camera] += b.Residual(o).squaredNorm();
      cr.num_points_in_bundle++;
    } else {
      cr.num_outliers++;
    }
  }
  for (int c = 0; c < nc; ++c) {
    CameraReport& cr = s.cameras[c];
    cr.rms_px = cr.num_points_in_bundle ? std::sqrt(cam_sse[c] / cr.num_points_in_bundle) : 0;
  }
  s.rms_px = r.rms_px;
  s.num_points_in_bundle = r.num_inliers;
  s.num_outliers = r.num_outliers;
  s.num_frames_in_bundle = static_cast<int>(s.frame_indices.size());
  for (const Pose6& p : b.world_from_board) s.world_from_board.push_back(FromPose6(p));

  // World frame.
  if (options.world_frame == WorldFrame::kBoardOnFloor && !s.frame_indices.empty()) {
    int fi = -1;
    if (options.floor_frame_index >= 0) {
      for (std::size_t i = 0; i < s.frame_indices.size(); ++i)
        if (s.frame_indices[i] == options.floor_frame_index) fi = static_cast<int>(i);
      if (fi < 0)
        ThrowInputError("calibration", AtFrame(options.floor_frame_index + 1),
                        "the floor frame is not among the calibrated frames (no camera saw the board there)");
    } else {
      int best = -1;
      for (std::size_t i = 0; i < s.frame_indices.size(); ++i) {
        int n = 0;
        for (const Bundle::Obs& o : b.obs) n += (o.frame == int(i) && o.inlier);
        if (n > best) best = n, fi = static_cast<int>(i);
      }
    }
    Rigid3 world_from_floor = s.world_from_board[fi];
    // z up: towards the cameras' mean position.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const RigCamera& rc : s.rig.cameras) mean += rc.cam_from_world.Inverse().translation;
    mean /= nc;
    if ((world_from_floor.Inverse() * mean).z() < 0) {
      world_from_floor = world_from_floor *
                         Rigid3(Eigen::Quaterniond(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX())),
                                Eigen::Vector3d::Zero());
    }
    const Rigid3 floor_from_world = world_from_floor.Inverse();
    for (RigCamera& rc : s.rig.cameras) rc.cam_from_world = rc.cam_from_world * world_from_floor;
    for (Rigid3& wb : s.world_from_board) wb = floor_from_world * wb;
    for (CameraReport& cr : s.cameras)
      cr.position_stddev_m = (floor_from_world.rotation.toRotationMatrix() *
                              Eigen::Matrix3d(cr.position_stddev_m.cwiseAbs2().asDiagonal()) *
                              floor_from_world.rotation.toRotationMatrix().transpose())
                                 .diagonal().cwiseSqrt();  // cross terms ignored
  }

  // Rigidity and pair figures.
  BoardRigidityError(s.rig, board, cameras, {}, &s.rigidity_rms_mm, &s.rigidity_max_mm,
                     &s.rigidity_frames);
  for (PairReport& pr : s.pairs) {
    double mx;
    int nf;
    BoardRigidityError(s.rig, board, cameras, {pr.camera_a, pr.camera_b}, &pr.rigidity_rms_mm, &mx, &nf);
    const Eigen::Vector3d ca = s.rig.cameras[pr.camera_a].cam_from_world.Inverse().translation;
    const Eigen::Vector3d cb = s.rig.cameras[pr.camera_b].cam_from_world.Inverse().translation;
    pr.baseline_m = (ca - cb).norm();
  }

  // Coverage (8 x 6 cells) over every detected point.
  for (int c = 0; c < nc; ++c) {
    CameraReport& cr = s.cameras[c];
    int np = 0;
    for (const ViewDetection& v : cameras[c].views) np += v.detection.size();
    cr.points_px.resize(2, np);
    std::set<int> cells;
    int k = 0;
    for (const ViewDetection& v : cameras[c].views) {
      for (const Eigen::Vector2d& p : v.detection.pixels_px) {
        cr.points_px.col(k++) = p;
        const int cx = std::clamp(static_cast<int>(8 * p.x() / cameras[c].image_width_px), 0, 7);
        const int cy = std::clamp(static_cast<int>(6 * p.y() / cameras[c].image_height_px), 0, 5);
        cells.insert(cy * 8 + cx);
      }
    }
    cr.coverage = cells.size() / 48.0;
    const std::string cam = "camera '" + cr.name + "': ";
    if (cr.coverage < 0.5)
      s.warnings.push_back(cam + "the board covered only " + Fmt(100 * cr.coverage, 0) +
                           " % of the image; move it into the corners and edges so that the "
                           "distortion is measured where it is largest");
    if (cr.num_views_in_bundle < 5)
      s.warnings.push_back(cam + "only " + std::to_string(cr.num_views_in_bundle) +
                           " views in the joint adjustment; its pose rests on few frames");
    if (options.refine_intrinsics && !cr.intrinsics_refined_in_bundle &&
        !(cameras[c].fix_intrinsics && cameras[c].known_intrinsics))
      s.warnings.push_back(cam + "intrinsics were not refined in the joint adjustment (too few "
                                 "tilted views); they come from the per-camera stage");
    if (cr.num_outliers > 0.05 * (cr.num_outliers + cr.num_points_in_bundle))
      s.warnings.push_back(cam + std::to_string(cr.num_outliers) +
                           " corner detections (over 5 %) were rejected as outliers");
  }
  if (!r.covariance_ok && nc > 1)
    s.warnings.push_back("camera position uncertainties could not be computed");
  if (!r.converged) s.warnings.push_back("the joint bundle adjustment did not converge");
  if (s.rigidity_rms_mm > 0 && s.rigidity_rms_mm > 0.02 * 1000 * board.FeatureSize())
    s.warnings.push_back("the board triangulated from the rig deviates from its true shape by " +
                         Fmt(s.rigidity_rms_mm, 2) + " mm RMS (more than 2 % of a square): check "
                         "the board size in the board file and the synchronisation of the cameras");
  s.success = true;
  s.message = "RMS " + Fmt(s.rms_px) + " px over " + std::to_string(s.num_points_in_bundle) +
              " points in " + std::to_string(s.num_frames_in_bundle) + " frames" +
              (s.rigidity_rms_mm >= 0 ? ", board rigidity " + Fmt(s.rigidity_rms_mm, 2) + " mm RMS" : "");
  s.time_s = Now() - t0;
  return s;
}

}  // namespace meshsteer::calib
