// Pinhole camera with OpenCV's radial-tangential distortion (k1 k2 p1 p2 k3).
//
// Conventions (OpenCV's): camera frame x right, y down, z forward (metres); pixel (0, 0) is the
// centre of the top-left pixel. For a point X_in_cam = (X, Y, Z), Z > 0:
//   x = X / Z, y = Y / Z, r2 = x^2 + y^2
//   radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3
//   xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
//   yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
//   u = fx xd + cx,  v = fy yd + cy      (pixels)
#ifndef MESHSTEER_CORE_CAMERA_H_
#define MESHSTEER_CORE_CAMERA_H_

#include <Eigen/Core>
#include <optional>
#include <string>

namespace meshsteer {

class Camera {
 public:
  static constexpr int kNumParams = 9;  // fx fy cx cy k1 k2 p1 p2 k3
  using Params = Eigen::Matrix<double, kNumParams, 1>;

  Camera() { params_ << 1, 1, 0, 0, 0, 0, 0, 0, 0; }
  Camera(int width_px, int height_px, const Params& params)
      : width_px_(width_px), height_px_(height_px), params_(params) {}
  // From a 3x3 camera matrix and 5 distortion coefficients (k1 k2 p1 p2 k3).
  static Camera FromOpenCv(int width_px, int height_px, const Eigen::Matrix3d& camera_matrix,
                           const Eigen::Matrix<double, 5, 1>& distortion);

  int width_px() const { return width_px_; }
  int height_px() const { return height_px_; }
  const Params& params() const { return params_; }
  Params& mutable_params() { return params_; }
  double fx() const { return params_[0]; }
  double fy() const { return params_[1]; }
  double cx() const { return params_[2]; }
  double cy() const { return params_[3]; }
  Eigen::Matrix3d CameraMatrix() const;
  Eigen::Matrix<double, 5, 1> Distortion() const { return params_.tail<5>(); }

  // Empty if the parameters are usable (finite, positive focal lengths, positive size), else
  // what is wrong, in words.
  std::string Validate() const;

  // Projects a point in camera coordinates (metres) to pixels. Returns nullopt for points at or
  // behind the image plane (Z <= 1e-12). Optional Jacobians: 2 x 3 with respect to the point,
  // 2 x 9 with respect to params() in the order above.
  std::optional<Eigen::Vector2d> Project(
      const Eigen::Vector3d& x_in_cam, Eigen::Matrix<double, 2, 3>* d_pixel_d_point = nullptr,
      Eigen::Matrix<double, 2, kNumParams>* d_pixel_d_params = nullptr) const;

  // The ray through a pixel: normalised coordinates (x, y, 1) with Project((x, y, 1)) = pixel.
  // Undistortion by Gauss-Newton; nullopt if it does not converge to 1e-9 px (for pixels far
  // outside the region where the distortion polynomial is invertible).
  std::optional<Eigen::Vector3d> Unproject(const Eigen::Vector2d& pixel) const;

  // The distortion map on normalised coordinates, templated for automatic differentiation.
  // params: the 9 parameters in order; xy: undistorted normalised point; out: distorted.
  template <typename T>
  static void Distort(const T* params, const T* xy, T* out) {
    const T& x = xy[0];
    const T& y = xy[1];
    const T r2 = x * x + y * y;
    const T radial = T(1) + r2 * (params[4] + r2 * (params[5] + r2 * params[8]));
    out[0] = x * radial + T(2) * params[6] * x * y + params[7] * (r2 + T(2) * x * x);
    out[1] = y * radial + params[6] * (r2 + T(2) * y * y) + T(2) * params[7] * x * y;
  }

  // Reprojection residual (pixels) of a point in camera coordinates against an observed pixel,
  // templated for automatic differentiation (Ceres cost functors). False for a point not in
  // front of the camera (the solver then rejects the step).
  template <typename T>
  static bool PixelResidual(const Params& params, const Eigen::Matrix<T, 3, 1>& x_in_cam,
                            const Eigen::Vector2d& observed_px, T* residual) {
    if (!(x_in_cam[2] > T(1e-9))) return false;
    const T xy[2] = {x_in_cam[0] / x_in_cam[2], x_in_cam[1] / x_in_cam[2]};
    T p[kNumParams];
    for (int i = 0; i < kNumParams; ++i) p[i] = T(params[i]);
    T d[2];
    Distort(p, xy, d);
    residual[0] = p[0] * d[0] + p[2] - T(observed_px[0]);
    residual[1] = p[1] * d[1] + p[3] - T(observed_px[1]);
    return true;
  }

 private:
  int width_px_ = 0;
  int height_px_ = 0;
  Params params_;
};

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_CAMERA_H_
