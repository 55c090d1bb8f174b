// Sequence bundle adjustment (issue 6, optional): refines the rig's extrinsics and per-camera
// time offsets from the marker data of a recorded sequence.
//
//   SequenceAdjustmentOptions options;
//   SequenceAdjustmentResult r = AdjustSequence(rig, frames, num_markers, options);
//   if (r.usable) { rig = r.rig; ... r.time_offsets_s, r.points ... }
//
// Model. Frame k has a reference time t_k (the timestamp of camera 0's observations in that
// frame; the mean of the given timestamps if camera 0 has none) and one 3D point X_k,m per
// marker. Camera c's observations in frame k carry the timestamp s_c,k; the camera's true
// capture time is s_c,k + dt_c (dt_c = the camera's time offset, dt_0 = 0). It sees the marker
// where it was then, to first order
//   X(s_c,k + dt_c) = X_k + (s_c,k + dt_c - t_k) V_k,
// with V_k the finite-difference velocity of the per-frame points (central (X_k+1 - X_k-1) /
// (t_k+1 - t_k-1) when both neighbours are tracked, one-sided at the ends of a segment). The
// residual is the pixel reprojection error of that point (intrinsics fixed, Huber or Cauchy
// loss). Unknowns: every X_k,m, cam_from_world of cameras 1..C-1 (if refine_extrinsics), dt_c
// of cameras 1..C-1 (if refine_time_offsets).
//
// Gauge: camera 0's pose is held fixed (6 degrees of freedom) and the distance between the
// centres of cameras 0 and 1 keeps its initial value (scale): camera 1's centre moves on the
// sphere around camera 0's centre (ceres::SphereManifold). The refined rig is therefore in the
// initial rig's world frame and scale; compare with a reference after removing the scale.
// Time gauge: dt_0 = 0.
//
// Initial points: TriangulatePoint with options.triangulation (its outlier threshold must be
// larger than the reprojection errors the extrinsic errors cause: 25 px by default). Points
// that cannot be triangulated are left out; when time offsets are refined, points without a
// tracked neighbour frame are left out too (they have no velocity).
#ifndef MESHSTEER_VISION_RECONSTRUCT_SEQUENCE_ADJUSTMENT_H_
#define MESHSTEER_VISION_RECONSTRUCT_SEQUENCE_ADJUSTMENT_H_

#include <string>
#include <vector>

#include "core/camera_rig.h"
#include "core/observations.h"
#include "vision/reconstruct/triangulate.h"

namespace meshsteer::reconstruct {

enum class RobustLoss { kHuber, kCauchy };

struct SequenceAdjustmentOptions {
  bool refine_extrinsics = true;    // cameras 1..C-1 (camera 0 is the gauge)
  // With refine_extrinsics: also the cameras' positions (false: orientations only). A camera
  // whose markers are seen with only one other camera has its distance along that baseline
  // unconstrained (the epipolar geometry fixes its direction only); hold the positions then.
  bool refine_positions = true;
  bool refine_time_offsets = true;  // dt_c of cameras 1..C-1
  // Initial time offsets, one per camera (seconds), or empty for all 0. Entry 0 must be 0.
  std::vector<double> initial_time_offsets_s;
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale_px = 1.0;  // > 0
  // After the first solve, every view of every point (also those the initial triangulation
  // left out) is checked against the refined model; views beyond this are dropped, and the
  // points that lose a view and keep fewer than 3 (with 2, which one is wrong cannot be told);
  // then the problem is solved again (pixels, >= 0; 0 = one round only).
  double outlier_threshold_px = 3.0;
  // Largest |dt_c| accepted as a result (seconds, > 0); beyond it the offset is not
  // observable from the data and the result is marked unusable.
  double max_time_offset_s = 0.1;
  int min_frames = 3;                    // fewer frames: InputError (>= 3)
  int min_observations_per_camera = 20;  // of usable points, per camera refined (>= 1)
  int max_iterations = 100;              // >= 1
  int num_threads = 1;                   // >= 1
  // Initial triangulation (see above). Its default outlier threshold is raised to 25 px.
  TriangulationOptions triangulation = DefaultTriangulation();

  std::string Check() const;  // empty if valid, else what is wrong (names the field)

  static TriangulationOptions DefaultTriangulation() {
    TriangulationOptions t;
    t.max_reprojection_error_px = 25.0;
    t.huber_loss_px = 5.0;
    return t;
  }
};

struct SequenceAdjustmentResult {
  bool usable = false;  // false: the solver failed or a result is out of range; rig and
                        // offsets are then the initial ones
  std::string message;  // what happened, in words
  CameraRig rig;        // refined (intrinsics unchanged)
  std::vector<double> time_offsets_s;  // per camera, seconds; [0] = 0
  // Per frame: reference time t_k, 3 x M refined points (NaN and valid = false where not
  // used), quality = RMS reprojection error of the point's observations (px).
  std::vector<MarkerFrame> points;
  std::vector<MarkerFrame> initial_points;  // the initial triangulation, same layout
  double initial_rms_px = 0.0;  // reprojection RMS over the observations of the first round,
                                // initial model
  double final_rms_px = 0.0;    // over the observations of the last round, refined model
  int num_frames = 0;
  int num_points = 0;                 // 3D points of the first round
  int num_points_final = 0;           // of the last round
  int num_observations = 0;           // 2D observations of the first round
  int num_observations_final = 0;     // of the last round
  int num_rejected_observations = 0;  // views the second round rejects (with dropped points)
  int num_iterations = 0;
  double solve_time_s = 0.0;
  std::string solver_report;  // ceres::Solver::Summary::BriefReport()
};

// frames[k]: the observations of every camera in frame k (as TriangulateFrame takes them:
// FrameObservations::camera = rig index, Observation2D::marker = marker index 0..num_markers-1,
// other ids ignored, a marker reported twice by one camera ignored in that image).
// InputError (core/error.h) for invalid options, a rig of fewer than 2 cameras, fewer than
// min_frames frames, a camera outside the rig or given twice in a frame, a non-finite pixel or
// timestamp, frames whose reference times do not increase, or a camera to refine with fewer
// than min_observations_per_camera usable observations (the message names it).
SequenceAdjustmentResult AdjustSequence(const CameraRig& rig,
                                        const std::vector<std::vector<FrameObservations>>& frames,
                                        int num_markers,
                                        const SequenceAdjustmentOptions& options = {});

}  // namespace meshsteer::reconstruct

#endif  // MESHSTEER_VISION_RECONSTRUCT_SEQUENCE_ADJUSTMENT_H_
