#include "core/camera.h"

#include <Eigen/LU>
#include <cmath>
#include <sstream>

namespace meshsteer {

Camera Camera::FromOpenCv(int width_px, int height_px, const Eigen::Matrix3d& k,
                          const Eigen::Matrix<double, 5, 1>& distortion) {
  Params p;
  p << k(0, 0), k(1, 1), k(0, 2), k(1, 2), distortion;
  return Camera(width_px, height_px, p);
}

Eigen::Matrix3d Camera::CameraMatrix() const {
  Eigen::Matrix3d k = Eigen::Matrix3d::Identity();
  k(0, 0) = fx();
  k(1, 1) = fy();
  k(0, 2) = cx();
  k(1, 2) = cy();
  return k;
}

std::string Camera::Validate() const {
  std::ostringstream why;
  if (!params_.allFinite()) why << "parameters are not all finite; ";
  if (!(fx() > 0) || !(fy() > 0)) why << "focal lengths must be positive (fx " << fx() << ", fy " << fy() << "); ";
  if (width_px_ <= 0 || height_px_ <= 0)
    why << "image size must be positive (" << width_px_ << " x " << height_px_ << "); ";
  std::string s = why.str();
  if (!s.empty()) s.resize(s.size() - 2);
  return s;
}

namespace {

// Distortion of a normalised point with its 2x2 Jacobian and the 2x5 Jacobian with respect to
// (k1 k2 p1 p2 k3).
void DistortWithJacobians(const Camera::Params& p, const Eigen::Vector2d& xy, Eigen::Vector2d* d,
                          Eigen::Matrix2d* d_d_xy, Eigen::Matrix<double, 2, 5>* d_d_k) {
  const double x = xy[0], y = xy[1];
  const double k1 = p[4], k2 = p[5], p1 = p[6], p2 = p[7], k3 = p[8];
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double d_radial_d_r2 = k1 + r2 * (2 * k2 + 3 * k3 * r2);
  (*d)[0] = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  (*d)[1] = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  if (d_d_xy) {
    // d r2 / dx = 2x, d r2 / dy = 2y.
    (*d_d_xy)(0, 0) = radial + x * d_radial_d_r2 * 2 * x + 2 * p1 * y + p2 * 6 * x;
    (*d_d_xy)(0, 1) = x * d_radial_d_r2 * 2 * y + 2 * p1 * x + p2 * 2 * y;
    (*d_d_xy)(1, 0) = y * d_radial_d_r2 * 2 * x + p1 * 2 * x + 2 * p2 * y;
    (*d_d_xy)(1, 1) = radial + y * d_radial_d_r2 * 2 * y + p1 * 6 * y + 2 * p2 * x;
  }
  if (d_d_k) {
    (*d_d_k) << x * r2, x * r2 * r2, 2 * x * y, r2 + 2 * x * x, x * r2 * r2 * r2,  //
        y * r2, y * r2 * r2, r2 + 2 * y * y, 2 * x * y, y * r2 * r2 * r2;
  }
}

}  // namespace

std::optional<Eigen::Vector2d> Camera::Project(
    const Eigen::Vector3d& x_in_cam, Eigen::Matrix<double, 2, 3>* d_pixel_d_point,
    Eigen::Matrix<double, 2, kNumParams>* d_pixel_d_params) const {
  const double z = x_in_cam.z();
  if (!(z > 1e-12) || !x_in_cam.allFinite()) return std::nullopt;
  const Eigen::Vector2d xy(x_in_cam.x() / z, x_in_cam.y() / z);
  Eigen::Vector2d d;
  Eigen::Matrix2d d_d_xy;
  Eigen::Matrix<double, 2, 5> d_d_k;
  DistortWithJacobians(params_, xy, &d, d_pixel_d_point ? &d_d_xy : nullptr,
                       d_pixel_d_params ? &d_d_k : nullptr);
  const Eigen::Vector2d pixel(fx() * d[0] + cx(), fy() * d[1] + cy());
  if (d_pixel_d_point) {
    Eigen::Matrix<double, 2, 3> d_xy_d_point;
    d_xy_d_point << 1 / z, 0, -xy[0] / z, 0, 1 / z, -xy[1] / z;
    const Eigen::Matrix2d f = Eigen::Vector2d(fx(), fy()).asDiagonal();
    *d_pixel_d_point = f * d_d_xy * d_xy_d_point;
  }
  if (d_pixel_d_params) {
    d_pixel_d_params->setZero();
    (*d_pixel_d_params)(0, 0) = d[0];
    (*d_pixel_d_params)(1, 1) = d[1];
    (*d_pixel_d_params)(0, 2) = 1;
    (*d_pixel_d_params)(1, 3) = 1;
    d_pixel_d_params->row(0).tail<5>() = fx() * d_d_k.row(0);
    d_pixel_d_params->row(1).tail<5>() = fy() * d_d_k.row(1);
  }
  return pixel;
}

std::optional<Eigen::Vector3d> Camera::Unproject(const Eigen::Vector2d& pixel) const {
  if (!pixel.allFinite()) return std::nullopt;
  const Eigen::Vector2d target((pixel[0] - cx()) / fx(), (pixel[1] - cy()) / fy());
  Eigen::Vector2d xy = target;  // initial guess: no distortion
  for (int iter = 0; iter < 50; ++iter) {
    Eigen::Vector2d d;
    Eigen::Matrix2d j;
    DistortWithJacobians(params_, xy, &d, &j, nullptr);
    const Eigen::Vector2d r = d - target;
    const double err_px = std::hypot(r[0] * fx(), r[1] * fy());
    if (err_px < 1e-9) return Eigen::Vector3d(xy[0], xy[1], 1.0);
    const double det = j.determinant();
    if (!(std::abs(det) > 1e-12)) return std::nullopt;
    Eigen::Vector2d step = j.inverse() * r;
    // Keep steps bounded so that a poor start does not jump into the polynomial's wild region.
    const double max_step = 0.5 * (1.0 + xy.norm());
    if (step.norm() > max_step) step *= max_step / step.norm();
    xy -= step;
    if (!xy.allFinite()) return std::nullopt;
  }
  Eigen::Vector2d d;
  DistortWithJacobians(params_, xy, &d, nullptr, nullptr);
  const Eigen::Vector2d r = d - target;
  if (std::hypot(r[0] * fx(), r[1] * fy()) < 1e-9) return Eigen::Vector3d(xy[0], xy[1], 1.0);
  return std::nullopt;
}

}  // namespace meshsteer
