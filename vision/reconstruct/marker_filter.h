// Temporal filtering of 3D marker trajectories (issue 6, front end).
//
//   LiveMarkerFilter live(num_markers);             // causal, one frame in, one frame out
//   MarkerFrame out = live.Filter(triangulated);    // uses triangulated.timestamp_s
//
//   SmoothingResult s = SmoothTrajectories(trajectories);   // offline, zero phase
//
// Both filters work only on what was tracked: a missing value stays missing, a filter never
// runs across a gap and never extends a segment into missing frames. Figures (noise reduction,
// lag, the effect of outliers) are in docs/front-end-filters.md.
//
// Live filter: the One Euro filter (Casiez, Roussel and Vogel, CHI 2012), a first-order low-pass
// whose cutoff rises with speed, so that a marker at rest is smoothed strongly and a fast one is
// followed with little lag:
//   dt = t - t_prev (any positive step; timestamps need not be uniform)
//   alpha(f) = 1 / (1 + 1 / (2 pi f dt))
//   v = alpha(derivative_cutoff_hz) (x - x_hat_prev) / dt + (1 - alpha(...)) v_prev   (3D)
//   f = min_cutoff_hz + beta_per_m |v|             (|v| = 3D speed in m/s, so f is in Hz)
//   x_hat = alpha(f) x + (1 - alpha(f)) x_hat_prev  (each coordinate, same f)
// One cutoff per marker from the 3D speed (not one per coordinate): the result does not depend
// on the orientation of the world frame. A marker that is missing, or whose previous value is
// older than max_gap_s, restarts: its first value after the gap is passed through unchanged.
//
// Offline smoother: a penalised least-squares (Whittaker-Eilers) smoother, per marker and per
// tracked segment (maximal run of valid frames):
//   minimise  sum_i w_i |z_i - y_i|^2 + lambda sum_i |D2 z_i|^2
// with D2 the second divided difference scaled by the segment's mean step h^2 (for uniform
// steps z_{i-1} - 2 z_i + z_{i+1}). Its gain at frequency f for uniform steps is
//   H(f) = 1 / (1 + lambda (2 - 2 cos(2 pi f h))^2),
// real and positive (zero phase); lambda is set from cutoff_hz so that H(cutoff_hz) = 1/2. The
// ends of a segment need no padding or extension. With outlier_threshold_m > 0 the weights are
// iterated (Tukey's biweight on the 3D residual |z_i - y_i|), so a value far from the smooth
// curve gets weight 0 and does not drag its neighbours.
#ifndef MESHSTEER_VISION_RECONSTRUCT_MARKER_FILTER_H_
#define MESHSTEER_VISION_RECONSTRUCT_MARKER_FILTER_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/marker_trajectories.h"
#include "core/observations.h"

namespace meshsteer::reconstruct {

struct LiveFilterOptions {
  // Cutoff at rest (Hz, > 0). Lower = less jitter at rest, more lag when slow.
  double min_cutoff_hz = 1.0;
  // Cutoff increase per unit speed (Hz per m/s, i.e. 1/m, >= 0). Higher = less lag when fast.
  double beta_per_m = 40.0;
  // Cutoff of the speed estimate (Hz, > 0).
  double derivative_cutoff_hz = 3.0;
  // A marker whose last valid value is older than this restarts (seconds, > 0).
  double max_gap_s = 0.25;

  std::string Check() const;  // empty if valid, else what is wrong (names the field)
};

// Causal filter of a live stream of MarkerFrames, one state per marker.
class LiveMarkerFilter {
 public:
  // InputError for num_markers < 0 or invalid options.
  explicit LiveMarkerFilter(int num_markers, const LiveFilterOptions& options = {});

  // Filters one frame. in.positions_m: 3 x M (metres), column m = marker m; in.valid: M;
  // in.quality: M or empty (copied to the output). in.timestamp_s must be finite and greater
  // than the previous call's. Output: same markers, same validity, filtered positions (NaN
  // where missing). InputError for a wrong marker count, a valid marker with a non-finite
  // position, or a timestamp that is not finite or does not increase.
  MarkerFrame Filter(const MarkerFrame& in);

  // Forgets every marker's state (the next frame passes through unchanged).
  void Reset();

  int num_markers() const { return static_cast<int>(state_.size()); }
  const LiveFilterOptions& options() const { return options_; }

 private:
  struct MarkerState {
    bool active = false;
    double last_time_s = 0.0;
    Eigen::Vector3d x_hat = Eigen::Vector3d::Zero();  // metres
    Eigen::Vector3d v_hat = Eigen::Vector3d::Zero();  // m/s
  };
  LiveFilterOptions options_;
  std::vector<MarkerState> state_;
  bool has_time_ = false;
  double last_time_s_ = 0.0;
};

struct SmootherOptions {
  // Frequency where the gain is 1/2 (Hz, > 0, below half the frame rate of every segment).
  double cutoff_hz = 7.0;
  // Tukey biweight threshold on the 3D residual (metres); 0 = plain least squares.
  double outlier_threshold_m = 0.02;
  int robust_iterations = 6;  // weight iterations when outlier_threshold_m > 0 (>= 1)
  // With outlier_threshold_m > 0: values that end with weight 0 become missing (true) or are
  // replaced by the smooth curve through their neighbours (false).
  bool mark_outliers_missing = false;

  std::string Check() const;  // empty if valid, else what is wrong (names the field)
};

struct SmoothingResult {
  MarkerTrajectories trajectories;  // same names, frames, timestamps and validity as the input
                                    // (fewer valid values only with mark_outliers_missing)
  int num_segments = 0;             // tracked segments smoothed (3 frames or more)
  int num_short_segments = 0;       // segments of 1 or 2 frames, passed through unchanged
  int num_values = 0;               // valid values in the input
  int num_outliers = 0;             // values with final weight 0 (robust mode only)
};

// Smooths every marker within its tracked segments. InputError for invalid options or a
// cutoff at or above half the frame rate of a segment (names the marker and frame).
SmoothingResult SmoothTrajectories(const MarkerTrajectories& in,
                                   const SmootherOptions& options = {});

// What a user should hear about a robust smoothing: when more than max_fraction of the values
// were more than outlier_threshold_m off the smooth curve, those are most likely real motion
// that the cutoff is too low to follow (a trotting hoof at 4 Hz: 10 % of the values, 25 mm RMS
// instead of 2.3), not outliers (a tracker's wrong values are about 1 %). Empty otherwise.
std::string SmoothingWarning(const SmoothingResult& result, const SmootherOptions& options,
                             double max_fraction = 0.05);

}  // namespace meshsteer::reconstruct

#endif  // MESHSTEER_VISION_RECONSTRUCT_MARKER_FILTER_H_
