// Camera calibration from board detections: intrinsics per camera, then the rig.
//
//   detections per camera and frame (board_detect.h)
//     -> CalibrateIntrinsics: view selection for coverage and pose diversity, OpenCV
//        calibrateCamera as initialiser, Ceres refinement with robust loss and outlier
//        trimming, parameter standard deviations (pinhole + k1 k2 p1 p2 k3)
//     -> CalibrateRig: board pose per camera and frame (PnP) -> pairwise relative poses,
//        robustly averaged -> maximum spanning tree over cameras weighted by shared views ->
//        joint Ceres bundle adjustment over all cameras and board poses (intrinsics refined
//        where observable), Cauchy loss with an annealed scale, outlier trimming -> report
//        figures (RMS, coverage, depth range, board rigidity error in millimetres).
//
// Frames are synchronised by frame index: ViewDetection::frame_index k of every camera shows
// the same instant. Reprojection RMS is OpenCV's: sqrt(mean over points of |residual|^2), in
// pixels (so for isotropic noise of sigma px per coordinate it tends to sigma * sqrt(2)).
#ifndef MESHSTEER_CALIB_CALIBRATE_H_
#define MESHSTEER_CALIB_CALIBRATE_H_

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "calib/board.h"
#include "calib/board_detect.h"
#include "core/camera.h"
#include "core/camera_rig.h"
#include "core/rigid3.h"

namespace meshsteer::calib {

// The board as seen by one camera in one frame.
struct ViewDetection {
  std::int64_t frame_index = 0;
  BoardDetection detection;
};

// Everything one camera saw.
struct CameraDetections {
  std::string name;
  int image_width_px = 0;
  int image_height_px = 0;
  std::vector<ViewDetection> views;  // frames where the board was found, any order
  int num_frames_searched = 0;       // frames the detector looked at (for the report)
  // Known intrinsics (e.g. from an earlier calibration): used instead of calibrating; kept
  // fixed when fix_intrinsics, else only the starting point of the refinement.
  std::optional<Camera> known_intrinsics;
  bool fix_intrinsics = false;
};

// Progress of a long run: stage name ("detect", "intrinsics", "extrinsics", "bundle"), the
// camera or item being worked on, done out of total.
struct CalibrationProgress {
  std::string stage;
  std::string item;
  int done = 0;
  int total = 0;
};
using ProgressCallback = std::function<void(const CalibrationProgress&)>;

struct IntrinsicsOptions {
  // Which parameters are estimated (the others stay at their start values: 0 for distortion,
  // the image centre for the principal point).
  bool estimate_principal_point = true;
  bool estimate_tangential = true;  // p1 p2
  bool estimate_k3 = true;
  bool equal_focal_lengths = false;  // fx = fy (square pixels)
  // k3 only matters far from the centre: with estimate_k3 it is still held at 0 when the used
  // views' corners cover less than this fraction of the image (8 x 6 cells) or there are fewer
  // views than k3_min_views (k2 and k3 then trade off against each other and the focal length;
  // seen on 640 x 360 renders with 15-30 % coverage: k2 = -1.4, k3 = 10; docs/calibration.md).
  double k3_min_coverage = 0.5;
  int k3_min_views = 10;

  // View selection: at most this many views (farthest-point sampling over board position,
  // apparent size and tilt); 0 = all views.
  int max_views = 40;
  int min_views = 4;           // fewer usable views -> calibration fails with a message
  int min_points_per_view = 8; // views with fewer points (or nearly collinear ones) are skipped

  // Robust refinement: Cauchy loss at each of these scales in turn (pixels), then residuals
  // above max(outlier_min_px, outlier_sigmas x robust sigma) are dropped and the problem is
  // solved once more with a plain squared loss.
  std::vector<double> anneal_scales_px = {4.0, 2.0, 1.0};
  double outlier_sigmas = 4.0;
  double outlier_min_px = 1.0;
  int max_iterations = 100;

  // Observability: a camera whose views never tilt the board more than this (angle between
  // the board normal and the viewing ray) has an unobservable focal length (warning).
  double min_tilt_deg = 15.0;

  int num_threads = 2;
  std::uint32_t seed = 1;  // reserved for randomised selection (the current one is deterministic)

  std::string Check() const;  // empty if valid
};

struct IntrinsicsSummary {
  bool success = false;
  std::string message;  // why it failed, or a one-line summary
  Camera camera;
  Camera::Params stddev = Camera::Params::Zero();  // 1-sigma of each parameter (0 if fixed)
  double rms_px = 0;          // over the inlier points of the used views
  double opencv_rms_px = 0;   // cv::calibrateCamera's RMS on the same views (the initialiser)
  int num_views_available = 0;
  int num_views_used = 0;
  int num_points_used = 0;
  int num_outliers = 0;
  std::vector<std::int64_t> used_frames;   // frame indices of the used views
  std::vector<Rigid3> cam_from_board;      // per used view
  double min_depth_m = 0, max_depth_m = 0;  // board centre depth over used views
  double max_tilt_deg = 0;
  bool focal_observable = true;
  bool k3_estimated = false;   // false: held at its start value (see k3_min_coverage)
  double coverage = 0;         // of the used views' corners, 8 x 6 cells
  std::vector<std::string> warnings;
  double time_s = 0;
};

// Calibrates one camera's intrinsics from its views. Throws InputError for invalid options or
// an image size <= 0; a calibration that cannot be done (too few views) returns success = false.
IntrinsicsSummary CalibrateIntrinsics(const IntrinsicsOptions& options, const Board& board,
                                      const CameraDetections& camera);

enum class WorldFrame {
  kCamera0,      // world = camera 0's frame
  kBoardOnFloor  // world = the board in frame `floor_frame_index`, z up (towards the cameras)
};

struct RigOptions {
  IntrinsicsOptions intrinsics;
  // Refine intrinsics in the joint bundle adjustment (per camera, only where the focal length
  // is observable). Cameras with fix_intrinsics stay fixed.
  bool refine_intrinsics = true;
  // All cameras share one set of intrinsics (identical cameras; image sizes must match).
  bool share_intrinsics = false;

  WorldFrame world_frame = WorldFrame::kCamera0;
  std::int64_t floor_frame_index = -1;  // -1 = the frame with the most cameras and points

  // Two cameras are linked when they saw the board in at least this many common frames
  // (inlier frames after robust averaging of the relative pose).
  int min_shared_views = 3;
  // Robust averaging of a pair's relative pose: per-frame estimates within these bounds of
  // the medoid are inliers.
  double pair_inlier_rotation_deg = 3.0;
  double pair_inlier_translation_ratio = 0.1;  // of the distance between the cameras, + 1 cm

  // Joint bundle adjustment: at most this many frames (frames seen by several cameras first,
  // spread evenly; plus the views each camera's intrinsics used when refining intrinsics).
  int max_frames = 300;
  // With refine_intrinsics, also up to this many frames per camera that only it saw (spread
  // evenly): they constrain its intrinsics, on which the rig's scale rests (AprilGrid preset
  // geometry at 2.5 m: focal error 0.084 % -> 0.064 %, docs/calibration.md).
  int max_single_views = 150;
  std::vector<double> anneal_scales_px = {8.0, 4.0, 2.0, 1.0};
  double outlier_sigmas = 4.0;
  double outlier_min_px = 1.0;
  int max_iterations = 100;
  int num_threads = 2;

  ProgressCallback progress;  // may be empty

  std::string Check() const;
};

struct CameraReport {
  std::string name;
  IntrinsicsSummary intrinsics;  // the per-camera stage
  int num_frames_searched = 0;
  int num_views = 0;             // frames where the board was found
  int num_views_in_bundle = 0;
  int num_points_in_bundle = 0;
  int num_outliers = 0;
  double rms_px = 0;             // final, over inlier points in the bundle adjustment
  double coverage = 0;           // fraction of 8 x 6 image cells holding a detected point
  double min_depth_m = 0, max_depth_m = 0;
  bool intrinsics_refined_in_bundle = false;
  Camera::Params stddev = Camera::Params::Zero();  // final 1-sigma intrinsics (bundle if refined)
  Eigen::Vector3d position_stddev_m = Eigen::Vector3d::Zero();  // camera centre, world axes
  Eigen::Matrix2Xd points_px;    // 2 x P, every detected point (coverage picture)
};

struct PairReport {
  int camera_a = 0, camera_b = 0;
  int shared_views = 0;         // frames both saw
  int inlier_views = 0;         // after robust averaging
  bool in_spanning_tree = false;
  double spread_rotation_deg = 0;   // RMS of per-frame PnP relative rotations around the result
  double spread_translation_mm = 0; // same, translation
  double baseline_m = 0;            // distance between the two camera centres (final)
  double rigidity_rms_mm = -1;      // board rigidity error using only this pair (-1: no data)
};

struct RigSummary {
  bool success = false;
  std::string message;
  CameraRig rig;                  // cameras in input order; cam_from_world per WorldFrame
  std::vector<CameraReport> cameras;
  std::vector<PairReport> pairs;  // pairs with at least one shared view
  double rms_px = 0;              // all inlier points of the bundle adjustment
  int num_frames_in_bundle = 0;
  int num_points_in_bundle = 0;
  int num_outliers = 0;
  double initial_rms_px = 0;      // before the bundle adjustment (inliers of the final set)
  // Board rigidity: board corners triangulated from the calibrated rig (frames seen by two or
  // more cameras) against the board's known geometry after a rigid fit, millimetres. Per frame,
  // corners reprojecting over 3 px or fitting worse than 4 x the frame's median are dropped.
  double rigidity_rms_mm = -1;    // -1 if no frame was seen by two cameras
  double rigidity_max_mm = -1;
  int rigidity_frames = 0;
  // world_from_board of each bundle frame (for diagnostics and tests).
  std::vector<std::int64_t> frame_indices;
  std::vector<Rigid3> world_from_board;
  std::vector<std::string> warnings;  // plain words
  double time_s = 0;
};

// Calibrates a rig from the detections of every camera. Throws InputError for invalid
// options, no cameras, duplicate names, image sizes <= 0, and cameras linked to no other
// (naming them). success = false with a message for calibrations that cannot be done.
RigSummary CalibrateRig(const RigOptions& options, const Board& board,
                        const std::vector<CameraDetections>& cameras);

// Board-corner reprojection RMS of a rig on detections, given the board poses (tests,
// baselines): sqrt(mean |residual|^2) over every point of the listed frames.
double RigReprojectionRms(const CameraRig& rig, const Board& board,
                          const std::vector<CameraDetections>& cameras,
                          const std::vector<std::int64_t>& frame_indices,
                          const std::vector<Rigid3>& world_from_board);

// Board rigidity error (RMS and max, mm) of a rig on detections, as in RigSummary. Only
// cameras listed in `use_cameras` (empty = all). Returns -1 for both when no frame has a
// point seen by two of those cameras.
void BoardRigidityError(const CameraRig& rig, const Board& board,
                        const std::vector<CameraDetections>& cameras,
                        const std::vector<int>& use_cameras, double* rms_mm, double* max_mm,
                        int* num_frames);

}  // namespace meshsteer::calib

#endif  // MESHSTEER_CALIB_CALIBRATE_H_
