// Multi-view triangulation of 3D markers from calibrated cameras (issue 6, vision/reconstruct).
//
//   TriangulationOptions options;
//   TriangulationResult r = TriangulatePoint(rig, {{CameraId(0), px0}, {CameraId(2), px2}},
//   options); if (r.ok()) Use(r.x_in_world_m, r.covariance_m2);
//
// Method, per point:
//  1. each pixel is undistorted to a normalised ray (Camera::Unproject);
//  2. linear DLT: the homogeneous least-squares point of the rows x P3 - P1, y P3 - P2 of every
//     view (P = [R | t] = cam_from_world), by SVD;
//  3. with 3 or more views, a robust choice of views: every pair of views gives a DLT point,
//     scored over all views by the truncated squared reprojection error (MSAC); the views within
//     max_reprojection_error_px of the best point are the inliers, the others are dropped; if
//     another, different set of views of the same size agrees on another point about as well
//     (truncated score within max_reprojection_error_px^2 / 4 of the best), the result is
//     kAmbiguous (no point: which views are wrong cannot be told);
//  4. Ceres refines the point on the inliers, minimising the pixel reprojection error under a
//     Huber loss (huber_loss_px); views still beyond max_reprojection_error_px after it are
//     dropped and the point refined again;
//  5. covariance = s^2 (J^T J)^-1, J = d(pixels)/d(point) over the inliers (Gauss-Newton), s the
//     pixel noise: pixel_sigma_px if given, else estimated from the residuals (2 n - 3 degrees of
//     freedom).
// A point seen by fewer than 2 usable views is never guessed: the result says why it failed.
#ifndef MESHSTEER_VISION_RECONSTRUCT_TRIANGULATE_H_
#define MESHSTEER_VISION_RECONSTRUCT_TRIANGULATE_H_

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "core/camera_rig.h"
#include "core/ids.h"
#include "core/observations.h"

namespace meshsteer::reconstruct {

struct TriangulationOptions {
  // A view whose reprojection error exceeds this is an outlier (pixels, > 0).
  double max_reprojection_error_px = 4.0;
  // Huber loss scale of the refinement (pixels, > 0).
  double huber_loss_px = 2.0;
  // Smallest angle between the lines of sight of two inlier views (degrees, >= 0): a point
  // whose rays are nearly parallel, or nearly opposite (cameras facing each other across the
  // point), has no usable depth; with an angle of a its depth error is about 1 / sin(a) times
  // the lateral error. Measured on the rendered colour trots (docs/end-to-end.md): 7 deg
  // refuses a head marker seen at 175 deg by two cameras (27 mm off), 10 deg costs recall.
  double min_triangulation_angle_deg = 7.0;
  bool refine = true;       // Ceres refinement (step 4); false = the DLT point
  int max_iterations = 25;  // of the refinement, >= 1
  // Pixel noise for the covariance (pixels); 0 = estimated from the residuals.
  double pixel_sigma_px = 0.0;

  std::string Check() const;  // empty if valid, else what is wrong (names the field)
};

// One view of a point: the camera (index into the rig) and the pixel (OpenCV convention,
// distorted, as detected).
struct PointView {
  CameraId camera;
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();
  // This view's pixel noise relative to the others' (> 0, finite): the refinement (step 4)
  // divides its residual by it, and the covariance (step 5) counts it so. 1 for every view
  // gives the plain, unweighted estimate. The choice of views (step 3) and the outlier test
  // stay in pixels.
  double relative_sigma = 1.0;
};

enum class TriangulationStatus {
  kSuccess,
  kTooFewViews,      // TriangulateFrame only: seen (unambiguously) by fewer than 2 cameras
  kTooFewInliers,    // fewer than 2 views agree within max_reprojection_error_px
  kSmallAngle,       // the inlier rays are nearly parallel or opposite (min_triangulation_angle_deg)
  kUndistortFailed,  // fewer than 2 pixels could be undistorted
  kAmbiguous,        // two different sets of views, equally large, agree on different points
                     // (with 3 views, an outlier consistent with one other view)
};
std::string TriangulationStatusName(TriangulationStatus status);

struct TriangulationResult {
  TriangulationStatus status = TriangulationStatus::kTooFewInliers;
  Eigen::Vector3d x_in_world_m =
      Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  int num_views_given = 0;
  int num_views_used = 0;                     // inliers
  std::vector<bool> inlier;                   // per given view
  std::vector<double> reprojection_error_px;  // per given view (infinity: behind the camera or
                                              // not undistortable)
  double rms_reprojection_px = 0.0;           // over the inliers
  // 3 x 3 covariance of x_in_world_m (square metres); see step 5 above.
  Eigen::Matrix3d covariance_m2 = Eigen::Matrix3d::Zero();
  // Quality value: square root of the largest eigenvalue of covariance_m2 (metres).
  double uncertainty_m = 0.0;

  bool ok() const { return status == TriangulationStatus::kSuccess; }
};

// Triangulates one point from its views. InputError (core/error.h) for fewer than 2 views, a
// non-finite pixel, a camera index outside the rig, a camera given twice or invalid options.
TriangulationResult TriangulatePoint(const CameraRig& rig, const std::vector<PointView>& views,
                                     const TriangulationOptions& options = {});

// The linear DLT point of the given normalised rays (step 2 only; no undistortion, no
// robustness): normalised_xy[k] is (x, y) = (X / Z, Y / Z) in camera cam_from_world[k].
// For baselines and tests. Needs >= 2 views (MESHSTEER_CHECK).
Eigen::Vector3d TriangulateDlt(const std::vector<Rigid3>& cam_from_world,
                               const std::vector<Eigen::Vector2d>& normalised_xy);

// All markers of one time step from the detections of every camera. per_camera: one entry per
// camera that delivered a frame, FrameObservations::camera says which (InputError if outside
// the rig); Observation2D::marker = marker index 0..num_markers-1 (other ids are ignored); a camera
// that reports one marker more than once gives no view of it (an ambiguous identity is not
// guessed). Markers seen by fewer than 2 cameras stay missing.
struct FrameTriangulation {
  MarkerFrame markers;                      // positions, valid, quality = RMS reprojection px
  std::vector<TriangulationResult> points;  // per marker; num_views_given = cameras that saw it
};
FrameTriangulation TriangulateFrame(const CameraRig& rig,
                                    const std::vector<FrameObservations>& per_camera,
                                    int num_markers, const TriangulationOptions& options = {});

}  // namespace meshsteer::reconstruct

#endif  // MESHSTEER_VISION_RECONSTRUCT_TRIANGULATE_H_
