// Colour-marker tracking over several calibrated cameras (issue 6, vision/reconstruct).
//
// Colour markers carry no identity of their own: several markers may share a colour, and a
// camera sees blobs, not names. Per time step and per colour:
//  1. candidates: every pair of detections of that colour in two cameras whose DLT point
//     reprojects within max_pair_error_px in both (epipolar consistency), in front of both;
//     further cameras support a candidate with their detection of that colour nearest to its
//     projection, if within max_pair_error_px;
//  2. points: candidates taken greedily, most views first, then those near a tracked marker's
//     predicted position (step 3, nearest first; only markers lost for less than
//     max_prediction_frames: an older last position is stale), then lowest reprojection
//     error, each detection used once;
//     each kept point is refined by TriangulatePoint (robust, Ceres);
//  3. identity: the points of a colour are assigned to that colour's markers by the optimal
//     assignment to their predicted positions (constant velocity from the last two frames),
//     within a gate of max_speed_m_s * elapsed time (at least min_gate_m); a marker missed in
//     the frame before, whose velocity is known, also within min_gate_m +
//     max_acceleration_m_s2 t^2 / 2 of its constant-velocity prediction (t: since it was seen;
//     a point beyond is a ghost: two cameras' blobs of other markers of its colour whose rays
//     happen to meet). A marker lost for longer than max_prediction_frames is left to step 5.
//  4. start: the first frame with enough points (min_start_fraction of the markers, >= 4) is
//     labelled by the reference layout (marker positions in some pose, any rigid frame and
//     scale): hypotheses from three anchor markers spread over the layout give similarity
//     transforms layout -> world, each refined by alternating nearest-point labelling (optimal
//     within each colour), keeping the inliers (within 15 % of the layout's RMS radius: limbs
//     may be in another pose than the layout's) and refitting on them; the labelling with the
//     most inliers (at least half the markers), then the lowest residual, is taken unless a
//     different labelling with as many inliers fits within start_margin of it (then the start
//     waits for a clearer frame). Markers whose colour is unique need
//     no layout; shared colours without a layout are refused (InputError by the constructor).
//  5. recovery: a marker lost for max_prediction_frames or more is predicted by the rigid motion
//     of its nearest markers since it was last seen; one hidden at the start (or an outlier of
//     the layout fit) where the layout, fitted to the frame's labelled markers, puts it. It
//     takes the nearest free point of its colour within max_gate_m, if no other is within twice
//     that distance and no other unlabelled marker of its colour is expected nearer that point.
//     (A lost marker not found there is then looked for where the layout puts it.)
//  6. one place, one colour: two markers of different colours closer than min_separation_m
//     are one sphere and a colour fringe at its rim (a magenta sphere over brown skin has a
//     red rim, a green one a lime rim; in two cameras the fringe triangulates at the sphere).
//     A weak one (labelled late, or farther from its prediction than half its gate or than
//     from the other point) is missing; two well predicted ones are both kept.
//  7. relabelling: when for relabel_after_frames frames in a row there are points enough to
//     label a first frame but fewer than a quarter of the markers (at least 2) are tracked, or
//     (with a layout) fewer than half of the tracked ones fit the layout under one similarity
//     transform (as in step 4), or some colour's tracked markers fit it far better with their
//     identities exchanged, the identities are lost or swapped (the performer left the volume
//     and came back, a jump in the video, two markers of one colour confused): swapped ones are
//     exchanged; otherwise the frame is labelled afresh as in step 4. A fresh labelling that
//     contradicts the tracking replaces it (the tracking restarts from it); one that agrees only
//     adds the markers the tracking lacks; none (an ambiguous frame): the tracking goes on and
//     the next frame tries again.
// Offline, TrackBackward tracks the frames before the labelled one backwards in time.
// A marker seen by fewer than two cameras, or whose point is outside its gate, is missing in
// that frame: never guessed.
#ifndef MESHSTEER_VISION_RECONSTRUCT_COLOUR_TRACKER_H_
#define MESHSTEER_VISION_RECONSTRUCT_COLOUR_TRACKER_H_

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/camera_rig.h"
#include "core/observations.h"
#include "vision/reconstruct/triangulate.h"

namespace meshsteer::reconstruct {

struct ColourTrackerOptions {
  double max_pair_error_px = 3.0;    // epipolar / support gate (reprojection, pixels)
  double max_speed_m_s = 6.0;        // fastest marker motion the gate allows
  double min_gate_m = 0.03;          // smallest gate radius
  double max_gate_m = 0.6;           // largest gate radius (markers lost for a long time)
  int max_prediction_frames = 3;     // constant-velocity prediction only this long after a loss
  double min_start_fraction = 0.75;  // markers with a point needed to label the first frame
  double start_margin = 1.5;         // second-best labelling residual / best, at least
  double min_separation_m = 0.08;    // markers of different colours are never closer than this
                                     // (closer: one is a colour fringe of the other's sphere)
  int relabel_after_frames = 15;     // step 7 (0: never)
  // Steps 3 (markers missed in the frame before) and 5: a lost marker with a velocity takes no
  // point farther from where that velocity takes it than min_gate_m + max_acceleration_m_s2
  // t^2 / 2 (t: time since it was seen; the bound fades as t grows past max_gate_m). Measured
  // on the rendered colour trots (docs/end-to-end.md), step 3's bound took the preset rig's
  // 60-frame trot from 39.2 to 7.3 mm RMS (three ghost values of 0.56-0.74 m gone).
  double max_acceleration_m_s2 = 50.0;
  // Slivers: with the spheres' radius known (> 0), a blob whose size (Observation2D::size_px)
  // is less than min_size_ratio (or more than max_size_ratio) of a whole sphere's at the
  // candidate point's depth is a colour fringe or a sphere mostly hidden (whose centroid is off
  // by pixels): a pair of two slivers is no candidate, and a point seen whole by two or more
  // cameras is triangulated without its slivers. Measured on rendered trots: blobs within
  // 0.3 px of the true centre have size ratios of 0.95-1.05; those 1-3 px off, about 0.80
  // (median); 3 px or more, 0.60.
  double sphere_radius_m = 0.0;
  double min_size_ratio = 0.6;
  double max_size_ratio = 1.6;
  // Partly hidden spheres count less: with sphere_radius_m known, a view whose size ratio is
  // below whole_size_ratio enters the triangulation with the relative pixel noise
  // 1 + partial_sigma_per_tenth * (whole_size_ratio - ratio) / 0.1 (PointView::relative_sigma),
  // so that two whole views outweigh a partial one (0 = every view counts the same). Measured
  // on the rendered colour trots (docs/end-to-end.md): 3D RMS 2.77 -> 2.36 mm at 2.6 m.
  double whole_size_ratio = 0.95;
  double partial_sigma_per_tenth = 3.0;
  TriangulationOptions triangulation;
  std::string Check() const;         // empty if valid, else what is wrong
};

struct ColourTrackerStats {
  long candidates = 0;           // epipolar-consistent pairs
  long points = 0;               // points kept after the greedy selection
  long assigned = 0;             // points given to a marker
  long unassigned = 0;           // points outside every gate (ghosts, or not yet started)
  long start_frame = -1;         // frame labelled by the reference layout (-1: not yet)
  double start_residual_m = 0;   // RMS of the similarity fit at the start (over its inliers)
  int start_inliers = 0;         // markers labelled at the start
  double start_second_residual_m = 0;  // the second-best labelling's (0: unique colours)
  long separation_conflicts = 0;  // markers of two colours at one place (the weaker one dropped)
  long slivers = 0;              // sliver pairs refused, sliver views left out (sphere_radius_m)
  long relabelled = 0;           // step 7: frames labelled afresh after the identities were lost
  long exchanged = 0;            // step 7: markers whose identity was exchanged with another's
                                 // of their colour (swapped identities put right)
};

class ColourMarkerTracker {
 public:
  // marker_colour[k]: the colour id of marker k (the detector's colour id). reference_layout:
  // 3 x M marker positions in one pose (columns with NaN are unknown), or empty. InputError for
  // shared colours without a layout, wrong sizes or invalid options.
  ColourMarkerTracker(const CameraRig& rig, std::vector<int> marker_colour,
                      Eigen::Matrix3Xd reference_layout, const ColourTrackerOptions& options = {});

  // One time step: the colour detections of every camera that delivered a frame
  // (Observation2D::marker = colour id). dt_s: time since the previous call (> 0).
  FrameTriangulation Track(const std::vector<FrameObservations>& per_camera, double dt_s);

  // Offline only (this tracker is left as it is, so a causal caller is unaffected): the frames
  // before the labelled one, tracked backwards in time, so that they are not lost. The pass
  // starts from the frame with the most markers among the labelled one and the
  // kBackwardLookAhead after it
  // (markers found soon after the labelling are then known before it too), seeded by Track's
  // results there; in the frames from the labelled one to that one, it only adds markers that
  // Track left missing. frames[f]: the detections given to Track for frame f (all frames up to
  // the labelled one at least); tracked[f]: what Track returned for frame f; dt_s: the time
  // between frames. Returns new results for frames 0 .. F - 1 (F >= start_frame; empty if not
  // started, or if frame 0 is labelled and has the most markers), to replace Track's. The rules are Track's: a marker seen
  // by fewer than two cameras is missing.
  std::vector<FrameTriangulation> TrackBackward(const std::vector<std::vector<FrameObservations>>& frames,
                                                const std::vector<FrameTriangulation>& tracked,
                                                double dt_s) const;

  // How far past the labelled frame TrackBackward looks for its start (frames).
  static constexpr long kBackwardLookAhead = 15;
  // How many leading frames TrackBackward reads (frames and tracked 0 .. this - 1: the labelled
  // one, the look-ahead and the seeds after it); -1 before the labelling. A caller may keep
  // only these.
  long BackwardPassFrames() const {
    return stats_.start_frame < 0 ? -1 : stats_.start_frame + kBackwardLookAhead + 3;
  }

  const ColourTrackerStats& stats() const { return stats_; }
  bool started() const { return started_; }

 private:
  struct Point {
    Eigen::Vector3d x;
    TriangulationResult result;
  };
  struct Prediction {
    int colour = -1;
    Eigen::Vector3d x = Eigen::Vector3d::Zero();
    double gate_m = 0.0;  // 0: no prediction
    bool tracked = false;  // lost for less than max_prediction_frames (a constant-velocity
                           // prediction; else only where it was last seen, which may be stale)
    // Where the marker's last velocity takes it, however long it has been lost (with a velocity).
    bool moving = false;
    Eigen::Vector3d moving_x = Eigen::Vector3d::Zero();
    // How far from moving_x its acceleration can have taken it since it was last seen:
    // min_gate_m + max_acceleration_m_s2 t^2 / 2 (steps 3 and 5).
    double reach_m = 0.0;
  };
  std::vector<Point> PointsOfColour(const std::vector<FrameObservations>& per_camera, int colour,
                                    const std::vector<Prediction>& predictions);
  bool Start(const std::vector<std::vector<Point>>& points_by_colour,
             std::vector<int>* point_of_marker);
  // Step 4's first condition: points for min_start_fraction of the markers (at least 4), each
  // colour counted up to its number of markers.
  bool EnoughToLabel(const std::vector<std::vector<Point>>& points_by_colour) const;
  void LabelLateMarkers(const std::vector<std::vector<Point>>& points,
                        const std::vector<Prediction>& predictions,
                        std::vector<int>* point_of_marker) const;
  int ColourIndex(int marker) const;
  // Takes markers' known positions as this time step's (valid ones seen, the others not):
  // the backward pass starts from the forward pass's labelled frames this way.
  void Seed(const MarkerFrame& markers, double dt_s);
  // Marker k seen now at x, elapsed seconds after it was last seen.
  void Remember(int k, const Eigen::Vector3d& x, double elapsed);
  void Snapshot(const std::vector<int>& seen_now, const Eigen::Matrix3Xd& positions);
  // Forgets every marker's history, or one marker's (step 7).
  void ForgetMarkers();
  void ForgetMarker(int k);
  // Step 7 and LabelLateMarkers: the layout fitted robustly to the markers with a point (a
  // similarity: fitted to all, then to those within twice the tolerance, 15 % of the layout's RMS
  // radius; inliers: those within it).
  struct LayoutFit {
    bool ok = false;  // 4 or more markers with a point and a known layout position
    Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // layout -> world
    int inliers = 0;
    double tolerance_m = 0.0;  // the inlier tolerance, in the world's scale
    Eigen::Vector3d Place(const Eigen::Vector3d& layout_x) const {
      return transform.topLeftCorner<3, 3>() * layout_x + transform.topRightCorner<3, 1>();
    }
  };
  LayoutFit FitLayout(const std::vector<std::vector<Point>>& points,
                      const std::vector<int>& point_of_marker) const;
  // The layout fitted to every marker with a point (plain least squares, SimilarityFit; its RMS
  // residual in *residual, infinite with fewer than 4).
  Eigen::Matrix4d FitLayoutToAll(const std::vector<std::vector<Point>>& points,
                                 const std::vector<int>& point_of_marker, double* residual) const;
  // Step 7: the identities with those of same-coloured markers exchanged where that fits the
  // layout far better (per colour, the optimal assignment of the markers' points to their places
  // in the fitted layout: less than half the summed distance of the current one, which exceeds
  // twice the fit's tolerance); empty if no colour is so.
  std::vector<int> SwappedIdentities(const std::vector<std::vector<Point>>& points,
                                     const std::vector<int>& point_of_marker, const LayoutFit& fit) const;

  CameraRig rig_;
  std::vector<int> marker_colour_;
  std::vector<int> colours_;       // distinct colour ids, sorted
  std::vector<int> colour_index_;  // per marker: its colour's index into colours_
  Eigen::Matrix3Xd layout_;
  double layout_radius_ = 0.0;
  ColourTrackerOptions options_;
  ColourTrackerStats stats_;
  bool started_ = false;
  long frame_ = 0;
  // Per marker: last two positions and how long ago they were seen (in seconds).
  std::vector<Eigen::Vector3d> last_, before_last_;
  std::vector<double> since_last_s_, last_step_s_;
  std::vector<int> frames_lost_;
  int poorly_tracked_frames_ = 0;  // step 7: consecutive frames with few markers tracked
  std::vector<bool> seen_once_, seen_twice_;
  // Per marker: every marker's position in the frame where it was last seen (M x 3 x M).
  std::vector<Eigen::Matrix3Xd> snapshot_;
  std::vector<std::vector<bool>> snapshot_valid_;
};

}  // namespace meshsteer::reconstruct

#endif  // MESHSTEER_VISION_RECONSTRUCT_COLOUR_TRACKER_H_
