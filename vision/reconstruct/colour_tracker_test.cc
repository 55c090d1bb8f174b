// Colour-marker tracking on synthetic ground truth: 16 markers in 8 colours (two per colour, as
// in the synthetic world) on a turning, swaying body, swinging like limbs, 2-3 m from three webcams, pixel
// noise 0.3 px, views dropped at random (occlusion), ghost blobs of the same colours; the
// reference layout is the markers' rest pose in another frame and scale, with 3 cm of noise.
#include "vision/reconstruct/colour_tracker.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <random>

#include "core/error.h"
#include "vision/reconstruct/test_rigs.h"
#include "vision/reconstruct/tracking_spec.h"
#include "tests/testing/testing.h"

namespace meshsteer::reconstruct {
namespace {

// A body turning and swaying as a whole (yaw 0.6 rad/s, 0.15 m sway) whose markers swing
// like limbs (up to 0.12 m at 2 Hz): marker speeds up to about 2 m/s.
struct Motion {
  Eigen::Matrix3Xd rest;       // 3 x M, around (0, 1, 0)
  Eigen::Matrix3Xd amplitude;  // per-marker sinusoid amplitude (m)
  Eigen::VectorXd phase;
  double frequency_hz = 2.0;
  // From jump_at_s on, the whole body is moved by jump_m and turned by jump_yaw_rad about the
  // centre (a cut in the video, or a performer who left the volume and came back elsewhere).
  double jump_at_s = 1e9;
  Eigen::Vector3d jump_m = Eigen::Vector3d::Zero();
  double jump_yaw_rad = 0.0;
  Eigen::Matrix3Xd At(double t) const {
    Eigen::Matrix3Xd x = Unjumped(t);
    if (t >= jump_at_s) {
      const Eigen::Vector3d centre(0, 1, 0);
      const Eigen::Matrix3d r = Eigen::AngleAxisd(jump_yaw_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
      for (Eigen::Index k = 0; k < x.cols(); ++k) x.col(k) = centre + jump_m + r * (x.col(k) - centre);
    }
    return x;
  }
  Eigen::Matrix3Xd Unjumped(double t) const {
    const Eigen::Vector3d centre(0, 1, 0);
    const Eigen::Matrix3d r = Eigen::AngleAxisd(0.6 * t, Eigen::Vector3d::UnitY()).toRotationMatrix();
    const Eigen::Vector3d sway(0.15 * std::sin(1.3 * t), 0.0, 0.15 * std::cos(0.9 * t) - 0.15);
    Eigen::Matrix3Xd x = rest;
    for (Eigen::Index k = 0; k < x.cols(); ++k) {
      const Eigen::Vector3d local =
          rest.col(k) - centre + amplitude.col(k) * std::sin(2 * M_PI * frequency_hz * t + phase(k));
      x.col(k) = centre + sway + r * local;
    }
    return x;
  }
};

Motion MakeMotion(int markers, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.4, 0.4), a(0.0, 0.12), ph(0.0, 2 * M_PI);
  Motion m;
  m.rest.resize(3, markers);
  m.amplitude.resize(3, markers);
  m.phase.resize(markers);
  for (int k = 0; k < markers; ++k) {
    m.rest.col(k) = Eigen::Vector3d(u(rng), 1.0 + u(rng), u(rng));
    m.amplitude.col(k) = Eigen::Vector3d(a(rng), 0.4 * a(rng), a(rng));
    m.phase(k) = ph(rng);
  }
  return m;
}

struct TrackRun {
  double rms_m = 0;
  int tracked = 0, swaps = 0;
  int eligible = 0, eligible_tracked = 0;  // seen by 2+ cameras, once the tracker has started
  int frames_before_start = 0;
  int guessed = 0;  // values of markers seen by fewer than two cameras
};

// What may go wrong in the views besides noise, drops and random ghosts.
struct Trouble {
  int first_frame = 0, frames = 0;  // frames [first_frame, first_frame + frames)
  int hidden = -1;                  // this marker is seen by no camera then
  int fringe_at = -1;               // a blob of the hidden marker's colour at this marker's
                                    // sphere (2 px off its centre) in every camera then
  int fringe_from = 0, fringe_frames = 1 << 20;  // the fringe only in frames
                                    // [first_frame + fringe_from, ... + fringe_frames)
  double start_drop = 0.0;          // views dropped in the first start_frames frames
  int start_frames = 0;
  std::vector<int> hidden_before;   // per marker (optional): seen by no camera before this frame
};

// The views of one frame (per camera) and how many cameras saw each marker.
struct FrameViews {
  std::vector<FrameObservations> per_camera;
  std::vector<int> views;
};

FrameViews RenderFrame(const CameraRig& rig, const Eigen::Matrix3Xd& truth, const std::vector<int>& colours,
                       int f, double drop, int ghosts, const Trouble& trouble, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, 0.3);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::uniform_real_distribution<double> ux(0.0, 1279.0), uy(0.0, 719.0);
  const int m = static_cast<int>(colours.size());
  const bool troubled = f >= trouble.first_frame && f < trouble.first_frame + trouble.frames;
  if (f < trouble.start_frames) drop = trouble.start_drop;
  FrameViews fv;
  fv.views.assign(m, 0);
  for (int c = 0; c < rig.num_cameras(); ++c) {
    FrameObservations obs;
    obs.camera = CameraId(c);
    obs.frame_index = f;
    for (int k = 0; k < m; ++k) {
      if (u01(rng) < drop || (troubled && k == trouble.hidden)) continue;
      if (k < static_cast<int>(trouble.hidden_before.size()) && f < trouble.hidden_before[k]) continue;
      const auto p = rig.Project(CameraId(c), truth.col(k));
      if (!p) continue;
      obs.observations.push_back({MarkerId(colours[k]), *p + Eigen::Vector2d(noise(rng), noise(rng)), 1.0});
      ++fv.views[k];
    }
    const int into = f - trouble.first_frame - trouble.fringe_from;
    if (troubled && trouble.fringe_at >= 0 && into >= 0 && into < trouble.fringe_frames)
      if (const auto p = rig.Project(CameraId(c), truth.col(trouble.fringe_at)))
        obs.observations.push_back({MarkerId(colours[trouble.hidden]), *p + Eigen::Vector2d(2.0, 0.0), 1.0});
    for (int g = 0; g < ghosts; ++g)  // a blob of a marker colour somewhere in the image
      obs.observations.push_back({MarkerId(colours[g % m]), Eigen::Vector2d(ux(rng), uy(rng)), 1.0});
    fv.per_camera.push_back(obs);
  }
  return fv;
}

// Adds one frame's result to the run; a marker is an identity swap when its tracked point is
// nearer another marker's truth than its own.
void Score(const FrameTriangulation& out, const Eigen::Matrix3Xd& truth, const std::vector<int>& views,
           bool started, TrackRun* run, double* sse) {
  const int m = static_cast<int>(views.size());
  for (int k = 0; k < m; ++k) {
    run->eligible += views[k] >= 2 && started;
    if (!out.markers.valid[k]) continue;
    const Eigen::Vector3d x = out.markers.positions_m.col(k);
    const double e = (x - truth.col(k)).norm();
    for (int j = 0; j < m; ++j)
      if (j != k && (x - truth.col(j)).norm() < e) {
        ++run->swaps;
        break;
      }
    *sse += e * e;
    ++run->tracked;
    run->guessed += views[k] < 2;
    run->eligible_tracked += views[k] >= 2 && started;
  }
}

// Tracks `frames` frames at 30 Hz. With `backward`, the frames before the labelled one are
// tracked backwards from it (ColourMarkerTracker::TrackBackward) and counted too.
TrackRun TrackMotion(const CameraRig& rig, const Motion& motion, const std::vector<int>& colours,
                const Eigen::Matrix3Xd& layout, int frames, double drop, int ghosts,
                std::uint32_t seed, ColourMarkerTracker** keep = nullptr, const Trouble& trouble = {},
                const ColourTrackerOptions& options = {}, bool backward = false) {
  std::mt19937 rng(seed);
  auto* tracker = new ColourMarkerTracker(rig, colours, layout, options);
  TrackRun run;
  double sse = 0;
  std::vector<std::vector<FrameObservations>> observations;
  std::vector<FrameTriangulation> results;
  std::vector<std::vector<int>> views;
  for (int f = 0; f < frames; ++f) {
    const Eigen::Matrix3Xd truth = motion.At(f / 30.0);
    FrameViews fv = RenderFrame(rig, truth, colours, f, drop, ghosts, trouble, rng);
    results.push_back(tracker->Track(fv.per_camera, 1.0 / 30.0));
    run.frames_before_start += !tracker->started();
    if (!backward) Score(results.back(), truth, fv.views, tracker->started(), &run, &sse);
    observations.push_back(std::move(fv.per_camera));
    views.push_back(std::move(fv.views));
  }
  if (backward) {
    const std::vector<FrameTriangulation> before = tracker->TrackBackward(observations, results, 1.0 / 30.0);
    for (std::size_t f = 0; f < before.size(); ++f) results[f] = before[f];
    for (int f = 0; f < frames; ++f)
      Score(results[f], motion.At(f / 30.0), views[f], tracker->started(), &run, &sse);
  }
  run.rms_m = run.tracked ? std::sqrt(sse / run.tracked) : 0.0;
  if (keep) *keep = tracker;
  else delete tracker;
  return run;
}

std::vector<int> TwoPerColour(int markers) {
  std::vector<int> c(markers);
  for (int k = 0; k < markers; ++k) c[k] = k % 8;
  return c;
}

// The layout in another frame: rotated, shifted and in centimetres, with 3 cm of noise.
Eigen::Matrix3Xd LayoutOf(const Eigen::Matrix3Xd& rest, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 0.03);
  Eigen::Matrix3Xd noisy = rest;
  for (Eigen::Index k = 0; k < rest.cols(); ++k) noisy.col(k) += Eigen::Vector3d(n(rng), n(rng), n(rng));
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  return ((100.0 * r) * noisy).colwise() + Eigen::Vector3d(5, -20, 300);
}

TEST(ColourTrackerTest, ThreeCamerasTrackEverySharedColourWithoutSwaps) {
  const CameraRig rig = RingRig({0, 120, 240});
  const Motion motion = MakeMotion(16, 7);
  ColourMarkerTracker* tracker = nullptr;
  const TrackRun r = TrackMotion(rig, motion, TwoPerColour(16), LayoutOf(motion.rest, 3), 90, 0.1, 2, 11,
                            &tracker);
  std::printf("3 cameras, 10%% views dropped, 2 ghosts per image: RMS %.3f mm over %d; recall %d of %d; "
              "swaps %d; labelled at frame %ld (%d markers, layout residual %.1f mm)\n",
              1000 * r.rms_m, r.tracked, r.eligible_tracked, r.eligible, r.swaps,
              tracker->stats().start_frame, tracker->stats().start_inliers,
              1000 * tracker->stats().start_residual_m);
  EXPECT_EQ(r.swaps, 0);
  EXPECT_LE(tracker->stats().start_frame, 5);
  EXPECT_LT(r.rms_m, 0.0015);
  EXPECT_GE(r.eligible_tracked, 0.98 * r.eligible);
  delete tracker;
}

// Step 7: after a jump of the whole body by 1.3 m (every marker outside its gate) the
// identities are lost; with relabelling a frame 15 frames later is labelled afresh. Measured:
// without relabelling 0 of 1244 values after the jump tracked; with it 942, and from frame 80
// on 932 of 932, none swapped, RMS 1.24 mm. After a jump by 0.7 m with a turn of 1.6 rad the
// tracker follows two pairs of same-coloured markers with swapped identities (233 swapped
// values from frame 80 on); the layout check exchanges them: 932 of 932, none swapped.
TEST(ColourTrackerTest, LostIdentitiesAreLabelledAfresh) {
  const CameraRig rig = RingRig({0, 120, 240});
  Motion motion = MakeMotion(16, 7);
  motion.jump_at_s = 2.0;  // frame 60
  motion.jump_m = Eigen::Vector3d(1.3, 0.0, 0.0);
  motion.jump_yaw_rad = 0.0;
  const std::vector<int> colours = TwoPerColour(16);
  const Eigen::Matrix3Xd layout = LayoutOf(motion.rest, 3);
  struct Result {
    TrackRun before, after, settled;  // frames < 60, >= 60, >= 80
    long relabelled = 0, exchanged = 0;
  };
  auto run = [&](int relabel_after_frames, const Motion& motion) {
    ColourTrackerOptions options;
    options.relabel_after_frames = relabel_after_frames;
    ColourMarkerTracker tracker(rig, colours, layout, options);
    std::mt19937 rng(21);
    Result r;
    double sse_before = 0, sse_after = 0, sse_settled = 0;
    for (int f = 0; f < 140; ++f) {
      const Eigen::Matrix3Xd truth = motion.At(f / 30.0);
      const FrameViews fv = RenderFrame(rig, truth, colours, f, 0.1, 2, Trouble(), rng);
      const FrameTriangulation out = tracker.Track(fv.per_camera, 1.0 / 30.0);
      if (f < 60) r.before.frames_before_start += !tracker.started();
      if (f < 60) Score(out, truth, fv.views, tracker.started(), &r.before, &sse_before);
      else Score(out, truth, fv.views, true, &r.after, &sse_after);
      if (f >= 80) Score(out, truth, fv.views, true, &r.settled, &sse_settled);
    }
    r.settled.rms_m = r.settled.tracked ? std::sqrt(sse_settled / r.settled.tracked) : 0.0;
    r.relabelled = tracker.stats().relabelled;
    r.exchanged = tracker.stats().exchanged;
    EXPECT_EQ(tracker.stats().start_frame, r.before.frames_before_start);  // the first labelling stays
    return r;
  };
  const Result off = run(0, motion);
  const Result on = run(15, motion);
  // A smaller jump with a turn: most markers land inside the gates of others, and the tracker
  // follows them with the wrong identities until the layout check relabels. (A jump of 0.73 m
  // with this turn, used before markers missed for a frame were bounded by their acceleration
  // as well, no longer swaps any: those markers wait for step 5 instead of taking the points
  // of others. 0.2 m: 350 values swapped without relabelling.)
  Motion turned = motion;
  turned.jump_m = Eigen::Vector3d(0.2, 0.0, 0.0);
  turned.jump_yaw_rad = 1.6;
  const Result swapped_off = run(0, turned);
  const Result swapped_on = run(15, turned);
  std::printf("jump with a turn: without relabelling %d of %d tracked from frame 80 on, %d swapped; "
              "with it %d of %d, %d swapped, RMS %.2f mm, relabelled %ld time(s), %ld identities exchanged\n",
              swapped_off.settled.eligible_tracked, swapped_off.settled.eligible, swapped_off.settled.swaps,
              swapped_on.settled.eligible_tracked, swapped_on.settled.eligible, swapped_on.settled.swaps,
              1000 * swapped_on.settled.rms_m, swapped_on.relabelled, swapped_on.exchanged);
  EXPECT_GT(swapped_off.settled.swaps, 100);
  EXPECT_GE(swapped_on.exchanged, 2);  // swapped pairs, exchanged without a fresh labelling
  EXPECT_EQ(swapped_on.settled.swaps, 0);
  EXPECT_GE(swapped_on.settled.eligible_tracked, 0.95 * swapped_on.settled.eligible);
  std::printf("jump at frame 60: without relabelling %d of %d values tracked after it (%d swapped); "
              "with it %d of %d (%d swapped), from frame 80 on %d of %d, %d swapped, RMS %.2f mm; "
              "relabelled %ld time(s); before the jump %d of %d in both\n",
              off.after.eligible_tracked, off.after.eligible, off.after.swaps, on.after.eligible_tracked,
              on.after.eligible, on.after.swaps, on.settled.eligible_tracked, on.settled.eligible,
              on.settled.swaps, 1000 * on.settled.rms_m, on.relabelled, on.before.eligible_tracked,
              on.before.eligible);
  EXPECT_EQ(off.relabelled, 0);
  EXPECT_LT(off.after.eligible_tracked, 0.2 * off.after.eligible);
  EXPECT_EQ(on.relabelled, 1);
  EXPECT_GE(on.settled.eligible_tracked, 0.95 * on.settled.eligible);
  EXPECT_EQ(on.settled.swaps, 0);
  EXPECT_LT(on.settled.rms_m, 0.0015);
  EXPECT_EQ(on.before.eligible_tracked, off.before.eligible_tracked);  // no change before
}

// Two cameras at the same height: same-coloured markers near each other's epipolar lines make
// ghost points as consistent as the true ones; the prediction picks the true ones. Measured
// (10 % of views dropped): RMS 3.8 mm over 1554 values, 1 value swapped (a ghost taken while
// the marker's own pair was missing). Markers lost for several frames get wide gates, where
// ghosts can take over: three cameras are the safe set-up.
TEST(ColourTrackerTest, TwoCamerasRejectMostGhosts) {
  const CameraRig rig = RingRig({0, 70});
  const Motion motion = MakeMotion(16, 8);
  const TrackRun r = TrackMotion(rig, motion, TwoPerColour(16), LayoutOf(motion.rest, 4), 120, 0.1, 3, 12);
  std::printf("2 cameras, 10%% views dropped, 3 ghosts per image: RMS %.3f mm over %d; recall %d of %d; "
              "swaps %d\n",
              1000 * r.rms_m, r.tracked, r.eligible_tracked, r.eligible, r.swaps);
  EXPECT_LE(r.swaps, 0.005 * r.tracked);
  EXPECT_LT(r.rms_m, 0.015);
  EXPECT_GE(r.eligible_tracked, 0.95 * r.eligible);
}

// A sphere's rim blends with what is behind it: a magenta sphere over brown skin has a red
// fringe, a green one a lime fringe. Seen in every camera, the fringe triangulates as a point
// of the other colour at that sphere; while the marker of that colour is hidden, its gate
// (or the search for a lost marker) took the fringe: a wrong identity up to 0.6 m off, the
// horse trot's failure. Two markers of different colours are never at one place: the
// weaker of the two is missing.
TEST(ColourTrackerTest, ColourFringeAtAnotherSphereIsNotTakenForAHiddenMarker) {
  const CameraRig rig = RingRig({0, 120, 240});
  const Motion motion = MakeMotion(16, 7);
  // The hidden marker: 0; the fringe at the nearest marker of another colour.
  int near = -1;
  for (int j = 1; j < 16; ++j)
    if (j % 8 != 0 && (near < 0 || (motion.rest.col(j) - motion.rest.col(0)).norm() <
                                       (motion.rest.col(near) - motion.rest.col(0)).norm()))
      near = j;
  ASSERT_LT((motion.rest.col(near) - motion.rest.col(0)).norm(), 0.4);
  Trouble trouble;
  trouble.first_frame = 30;
  trouble.frames = 15;
  trouble.hidden = 0;
  trouble.fringe_at = near;
  ColourTrackerOptions without;
  without.min_separation_m = 0;  // the tracker before the rule
  const TrackRun before = TrackMotion(rig, motion, TwoPerColour(16), LayoutOf(motion.rest, 3), 90, 0.1, 2,
                                      11, nullptr, trouble, without);
  const TrackRun after = TrackMotion(rig, motion, TwoPerColour(16), LayoutOf(motion.rest, 3), 90, 0.1, 2,
                                     11, nullptr, trouble);
  std::printf("fringe of marker 0's colour at marker %d while 0 is hidden (15 frames): without the rule "
              "%d swaps, RMS %.1f mm; with it %d swaps, RMS %.3f mm, recall %d of %d\n",
              near, before.swaps, 1000 * before.rms_m, after.swaps, 1000 * after.rms_m,
              after.eligible_tracked, after.eligible);
  EXPECT_GE(before.swaps, 10);  // the failure is reproduced
  EXPECT_EQ(after.swaps, 0);
  EXPECT_LT(after.rms_m, 0.0015);
  EXPECT_GE(after.eligible_tracked, 0.98 * after.eligible);
}

// Two markers of one colour hidden at the start: when the second of them (in marker order)
// comes into view, the first one, looked for where the layout puts it, must not take its point
// (the horse's two violet markers, left and right of the body, swapped this way for good on a
// take with nearer cameras). Measured (the pair 0.30 m apart): before the rule 38 values
// swapped and 29 of 116 found; with it none swapped, 116 of 116 found. (This take also made
// step 7 fire on a correct tracking at frame 42, where no clear fresh labelling was found: the
// tracker used to drop every marker until one was, 22 frames; now the tracking goes on.)
TEST(ColourTrackerTest, TwoHiddenMarkersOfOneColourDoNotTakeEachOthersPoint) {
  const CameraRig rig = RingRig({0, 120, 240});
  const Motion motion = MakeMotion(16, 7);
  // The colour whose two markers are nearest each other.
  int c = 0;
  for (int k = 1; k < 8; ++k)
    if ((motion.rest.col(k) - motion.rest.col(k + 8)).norm() < (motion.rest.col(c) - motion.rest.col(c + 8)).norm())
      c = k;
  const double apart = (motion.rest.col(c) - motion.rest.col(c + 8)).norm();
  ASSERT_LT(apart, 0.5);  // within the gate of the search for a hidden marker
  Trouble trouble;
  trouble.hidden_before.assign(16, 0);
  trouble.hidden_before[c] = 45;      // the first in marker order comes into view last
  trouble.hidden_before[c + 8] = 15;
  const std::vector<int> colours = TwoPerColour(16);
  ColourMarkerTracker tracker(rig, colours, LayoutOf(motion.rest, 3));
  std::mt19937 rng(11);
  int swapped = 0, found = 0, seen = 0;
  for (int f = 0; f < 90; ++f) {
    const Eigen::Matrix3Xd truth = motion.At(f / 30.0);
    const FrameViews fv = RenderFrame(rig, truth, colours, f, 0.1, 2, trouble, rng);
    const FrameTriangulation out = tracker.Track(fv.per_camera, 1.0 / 30.0);
    for (int k : {c, c + 8}) {
      const int other = k == c ? c + 8 : c;
      seen += fv.views[k] >= 2;
      if (!out.markers.valid[k]) continue;
      const Eigen::Vector3d x = out.markers.positions_m.col(k);
      found += fv.views[k] >= 2;
      swapped += (x - truth.col(other)).norm() < (x - truth.col(k)).norm();
    }
  }
  std::printf("markers %d and %d (one colour, %.2f m apart) hidden until frames 45 and 15: %d of %d values "
              "found, %d swapped; labelled at frame %ld\n",
              c, c + 8, apart, found, seen, swapped, tracker.stats().start_frame);
  EXPECT_LE(tracker.stats().start_frame, 5);
  EXPECT_EQ(swapped, 0);
  EXPECT_GE(found, 0.95 * seen);
}

// Marker 0 is hidden from frame 30 for 15 frames; `ghost_after` frames later, for one frame, a
// point of its colour shows up at the nearest marker of another colour 0.x m away (the fringe of
// the test above; the 8 cm rule off to isolate the acceleration bound). Tracked with the bound
// off and at its default: without it the ghost is taken (an identity swap), with it not.
void ExpectTheAccelerationBoundRefusesAGhost(double min_distance_m, double max_distance_m,
                                             int ghost_after, const char* when) {
  const CameraRig rig = RingRig({0, 120, 240});
  const Motion motion = MakeMotion(16, 7);
  const auto from_0 = [&](int j) { return (motion.rest.col(j) - motion.rest.col(0)).norm(); };
  int at = -1;
  for (int j = 1; j < 16; ++j)
    if (j % 8 != 0 && from_0(j) > min_distance_m && from_0(j) < max_distance_m && (at < 0 || from_0(j) < from_0(at)))
      at = j;
  ASSERT_GE(at, 0);
  Trouble trouble;
  trouble.first_frame = 30;
  trouble.frames = 15;
  trouble.hidden = 0;
  trouble.fringe_at = at;
  trouble.fringe_from = ghost_after;
  trouble.fringe_frames = 1;
  ColourTrackerOptions unbounded;
  unbounded.min_separation_m = 0;
  unbounded.max_acceleration_m_s2 = 1e9;
  ColourTrackerOptions bounded = unbounded;
  bounded.max_acceleration_m_s2 = ColourTrackerOptions().max_acceleration_m_s2;
  const TrackRun before = TrackMotion(rig, motion, TwoPerColour(16), LayoutOf(motion.rest, 3), 90, 0.1, 2,
                                      11, nullptr, trouble, unbounded);
  const TrackRun after = TrackMotion(rig, motion, TwoPerColour(16), LayoutOf(motion.rest, 3), 90, 0.1, 2,
                                     11, nullptr, trouble, bounded);
  std::printf("a point of marker 0's colour at marker %d (%.2f m away) %s: without the bound %d swaps; "
              "with it %d swaps, RMS %.3f mm, recall %d of %d\n",
              at, from_0(at), when, before.swaps, after.swaps, 1000 * after.rms_m, after.eligible_tracked,
              after.eligible);
  EXPECT_GE(before.swaps, 1);
  EXPECT_EQ(after.swaps, 0);
  EXPECT_GE(after.eligible_tracked, 0.98 * after.eligible);
}

// A marker lost for 3 frames (the lost-marker search, whose gate is 0.6 m) while a point of its
// colour shows up for one frame farther from where its own motion takes it than an
// acceleration of 50 m/s^2 allows (0.47 m after 4 frames; the trot's spread_04 took a ghost
// 0.55 m off this way): not taken. (The bound fades with time: a ghost there for longer is
// taken a frame later; the 8 cm rule is what stops fringes.)
TEST(ColourTrackerTest, LostMarkerTakesNoPointItsMotionCannotReach) {
  ExpectTheAccelerationBoundRefusesAGhost(0.5, 0.6, 3, "while 0 is hidden");
}

// The same for a marker missed in just one frame (step 3's assignment, whose gate is
// max_speed_m_s * t = 0.4 m after 2 frames): a point of its colour at a marker 0.18-0.35 m away
// is beyond the 0.14 m its motion can reach then at 50 m/s^2, and is not taken. (The rendered
// trot on the presets' rig took three such ghosts, 0.56-0.74 m off, docs/end-to-end.md.)
TEST(ColourTrackerTest, MarkerMissedForAFrameTakesNoPointItsMotionCannotReach) {
  ExpectTheAccelerationBoundRefusesAGhost(0.18, 0.35, 1, "a frame after 0 was hidden");
}

// The first frames show too few markers to be labelled; tracked backwards from the labelled
// frame, they are not lost (offline; Track alone, as `live` uses it, loses them).
TEST(ColourTrackerTest, FramesBeforeTheLabelledOneAreTrackedBackwards) {
  const CameraRig rig = RingRig({0, 120, 240});
  const Motion motion = MakeMotion(16, 7);
  Trouble trouble;
  trouble.start_frames = 6;
  trouble.start_drop = 0.55;  // most markers in fewer than two cameras: no labelling yet
  ColourMarkerTracker* tracker = nullptr;
  const TrackRun forward = TrackMotion(rig, motion, TwoPerColour(16), LayoutOf(motion.rest, 3), 60, 0.1, 2,
                                       11, &tracker, trouble);
  const long start = tracker->stats().start_frame;
  delete tracker;
  const TrackRun both = TrackMotion(rig, motion, TwoPerColour(16), LayoutOf(motion.rest, 3), 60, 0.1, 2, 11,
                                    nullptr, trouble, {}, /*backward=*/true);
  std::printf("labelled at frame %ld: forward only recall %d of %d (after the start); with the backward "
              "pass %d of %d (all frames), %d swaps, RMS %.3f mm, %d values of markers in < 2 cameras\n",
              start, forward.eligible_tracked, forward.eligible, both.eligible_tracked, both.eligible,
              both.swaps, 1000 * both.rms_m, both.guessed);
  ASSERT_GE(start, 3);
  EXPECT_GT(both.eligible, forward.eligible);
  EXPECT_GE(both.eligible_tracked, 0.97 * both.eligible);
  EXPECT_EQ(both.swaps, 0);
  EXPECT_EQ(both.guessed, 0);
  EXPECT_LT(both.rms_m, 0.0015);
}

TEST(ColourTrackerTest, UniqueColoursNeedNoLayout) {
  const CameraRig rig = RingRig({0, 120, 240});
  const Motion motion = MakeMotion(6, 9);
  std::vector<int> colours = {0, 1, 2, 3, 4, 5};
  const TrackRun r = TrackMotion(rig, motion, colours, Eigen::Matrix3Xd(), 30, 0.0, 0, 13);
  EXPECT_EQ(r.swaps, 0);
  EXPECT_EQ(r.eligible_tracked, r.eligible);
  EXPECT_LT(r.rms_m, 0.0015);
}

// One frame of blobs of whole spheres of radius_m at `truth` (one per marker, colour
// colours[k]) in every camera of the rig that sees them, with Gaussian noise of noise_px per
// coordinate (0: none). Marker 0 in camera 2 is a sliver when sliver_offset_px > 0: sliver_size
// of a whole blob's size (40 % by default), its centroid that far off along x.
std::vector<FrameObservations> SphereBlobs(const CameraRig& rig, const Eigen::Matrix3Xd& truth,
                                           const std::vector<int>& colours, double radius_m, int frame,
                                           double noise_px, std::mt19937* rng, double sliver_offset_px,
                                           double sliver_size = 0.4) {
  std::normal_distribution<double> noise(0.0, noise_px > 0 ? noise_px : 1.0);
  std::vector<FrameObservations> per_camera;
  for (int c = 0; c < rig.num_cameras(); ++c) {
    FrameObservations obs;
    obs.camera = CameraId(c);
    obs.frame_index = frame;
    const RigCamera& rc = rig.camera(CameraId(c));
    for (int k = 0; k < static_cast<int>(truth.cols()); ++k) {
      const auto p = rig.Project(CameraId(c), truth.col(k));
      if (!p) continue;
      const double whole = rc.camera.fx() * radius_m / (rc.cam_from_world * truth.col(k)).z();
      const bool sliver = k == 0 && c == 2 && sliver_offset_px > 0;
      Eigen::Vector2d px = *p;
      if (noise_px > 0) px += Eigen::Vector2d(noise(*rng), noise(*rng));
      if (sliver) px.x() += sliver_offset_px;
      obs.observations.push_back({MarkerId(colours[static_cast<std::size_t>(k)]), px, 1.0, (sliver ? sliver_size : 1.0) * whole});
    }
    per_camera.push_back(obs);
  }
  return per_camera;
}

// A sphere mostly hidden in one camera (a sliver of it seen, whose centroid is 2.5 px off the
// sphere's centre) is known by its size: with the spheres' radius given, the sliver takes no
// part and the two whole views give the point. Measured (0.1 px noise): marker 0's RMS 4.14 mm
// with the sliver, 0.47 mm without it.
TEST(ColourTrackerTest, SliversOfSpheresTakeNoPartInPoints) {
  const CameraRig rig = RingRig({0, 120, 240});
  const Motion motion = MakeMotion(6, 9);
  const std::vector<int> colours = {0, 1, 2, 3, 4, 5};
  const double radius = 0.03;
  auto run = [&](double sphere_radius_m, long* slivers) {
    ColourTrackerOptions options;
    options.sphere_radius_m = sphere_radius_m;
    ColourMarkerTracker tracker(rig, colours, Eigen::Matrix3Xd(), options);
    std::mt19937 rng(5);
    double sse = 0;
    int found = 0;
    for (int f = 0; f < 30; ++f) {
      const Eigen::Matrix3Xd truth = motion.At(f / 30.0);
      const FrameTriangulation out =
          tracker.Track(SphereBlobs(rig, truth, colours, radius, f, 0.1, &rng, 2.5), 1.0 / 30.0);
      if (!out.markers.valid[0]) continue;
      ++found;
      sse += (out.markers.positions_m.col(0) - truth.col(0)).squaredNorm();
    }
    *slivers = tracker.stats().slivers;
    EXPECT_EQ(found, 30);
    return std::sqrt(sse / std::max(found, 1));
  };
  long slivers_without = 0, slivers_with = 0;
  const double without = run(0.0, &slivers_without);
  const double with = run(radius, &slivers_with);
  std::printf("marker 0 with a sliver in camera 2: RMS %.2f mm (radius unknown), %.3f mm (radius "
              "0.03 m; %ld slivers set aside)\n", 1000 * without, 1000 * with, slivers_with);
  EXPECT_EQ(slivers_without, 0);
  EXPECT_GE(slivers_with, 30);
  EXPECT_GT(without, 0.0025);
  EXPECT_LT(with, 0.001);
}

// A sliver far off its sphere's centre (6 px, beyond the 3 px that would let it join the two
// whole views' point) pairs with one whole view into a point of its own, 17 mm off. Between
// points of as many views, both near the marker's prediction, the one with more whole views is
// taken first: 0.000 mm RMS (measured; 16.4 mm when the order was views, then nearness to the
// prediction).
TEST(ColourTrackerTest, PointOfTwoWholeViewsBeatsAPointWithASliver) {
  const CameraRig rig = RingRig({0, 120, 240});
  const Motion motion = MakeMotion(6, 9);
  const std::vector<int> colours = {0, 1, 2, 3, 4, 5};
  const double radius = 0.03;
  ColourTrackerOptions options;
  options.sphere_radius_m = radius;
  ColourMarkerTracker tracker(rig, colours, Eigen::Matrix3Xd(), options);
  double sse = 0, sse_sliver_point = 0;
  int found = 0;
  for (int f = 0; f < 30; ++f) {
    const Eigen::Matrix3Xd truth = motion.At(f / 30.0);
    const std::vector<FrameObservations> per_camera =
        SphereBlobs(rig, truth, colours, radius, f, 0.0, nullptr, f >= 10 ? 6.0 : 0.0);
    Eigen::Vector2d sliver_px = Eigen::Vector2d::Zero();  // marker 0's blob in camera 2
    for (const Observation2D& o : per_camera[2].observations)
      if (o.marker == MarkerId(colours[0])) sliver_px = o.pixel_px;
    const FrameTriangulation out = tracker.Track(per_camera, 1.0 / 30.0);
    if (f < 10 || !out.markers.valid[0]) continue;
    ++found;
    sse += (out.markers.positions_m.col(0) - truth.col(0)).squaredNorm();
    // Where the sliver and camera 0's whole view would put it.
    const TriangulationResult r =
        TriangulatePoint(rig, {{CameraId(0), *rig.Project(CameraId(0), truth.col(0))}, {CameraId(2), sliver_px}});
    if (r.ok()) sse_sliver_point += (r.x_in_world_m - truth.col(0)).squaredNorm();
  }
  const double rms = std::sqrt(sse / std::max(found, 1)), sliver_rms = std::sqrt(sse_sliver_point / 20);
  std::printf("marker 0, a sliver 6 px off in camera 2 from frame 10: RMS %.3f mm over %d frames "
              "(the sliver's point with camera 0: %.1f mm)\n", 1000 * rms, found, 1000 * sliver_rms);
  EXPECT_EQ(found, 20);
  EXPECT_GT(sliver_rms, 0.005);
  EXPECT_LT(rms, 0.0005);
}

// A sphere partly hidden in one camera, not a sliver (75 % of a whole blob's size, its
// centroid 2 px off): it takes part in the point, but as a noisier view
// (partial_sigma_per_tenth), so the two whole views decide where the point is.
TEST(ColourTrackerTest, PartlyHiddenViewCountsLessThanWholeViews) {
  const CameraRig rig = RingRig({0, 120, 240});
  const Motion motion = MakeMotion(6, 9);
  const std::vector<int> colours = {0, 1, 2, 3, 4, 5};
  const double radius = 0.03;
  auto run = [&](double partial_sigma_per_tenth) {
    ColourTrackerOptions options;
    options.sphere_radius_m = radius;
    options.partial_sigma_per_tenth = partial_sigma_per_tenth;
    ColourMarkerTracker tracker(rig, colours, Eigen::Matrix3Xd(), options);
    std::mt19937 rng(7);
    double sse = 0;
    int found = 0, three_views = 0;
    for (int f = 0; f < 30; ++f) {
      const Eigen::Matrix3Xd truth = motion.At(f / 30.0);
      const FrameTriangulation out = tracker.Track(
          SphereBlobs(rig, truth, colours, radius, f, 0.1, &rng, 2.0, 0.75), 1.0 / 30.0);
      if (!out.markers.valid[0]) continue;
      ++found;
      three_views += out.points[0].num_views_used == 3;
      sse += (out.markers.positions_m.col(0) - truth.col(0)).squaredNorm();
    }
    EXPECT_EQ(found, 30);
    EXPECT_EQ(three_views, 30);  // the partial view is used, not dropped
    return std::sqrt(sse / std::max(found, 1));
  };
  const double equal = run(0.0), weighted = run(ColourTrackerOptions().partial_sigma_per_tenth);
  std::printf("marker 0 partly hidden in camera 2 (75 %% of its size, 2 px off): RMS %.3f mm with "
              "every view equal, %.3f mm with the partial view counting less\n",
              1000 * equal, 1000 * weighted);
  EXPECT_LT(weighted, 0.5 * equal);
  ColourTrackerOptions bad;
  bad.partial_sigma_per_tenth = -1;
  EXPECT_NE(bad.Check().find("partial_sigma_per_tenth"), std::string::npos);
  bad = ColourTrackerOptions();
  bad.whole_size_ratio = std::nan("");
  EXPECT_NE(bad.Check().find("whole_size_ratio"), std::string::npos);
}

TEST(ColourTrackerTest, MarkerSeenByOneCameraStaysMissing) {
  const CameraRig rig = RingRig({0, 120, 240});
  const Motion motion = MakeMotion(6, 10);
  ColourMarkerTracker tracker(rig, {0, 1, 2, 3, 4, 5}, Eigen::Matrix3Xd());
  const Eigen::Matrix3Xd truth = motion.At(0);
  std::vector<FrameObservations> per_camera;
  for (int c = 0; c < 3; ++c) {
    FrameObservations obs;
    obs.camera = CameraId(c);
    for (int k = 0; k < 6; ++k) {
      if (k == 5 && c > 0) continue;  // marker 5: camera 0 only
      obs.observations.push_back({MarkerId(k), *rig.Project(CameraId(c), truth.col(k)), 1.0});
    }
    per_camera.push_back(obs);
  }
  const FrameTriangulation out = tracker.Track(per_camera, 1.0 / 30);
  for (int k = 0; k < 5; ++k) EXPECT_TRUE(out.markers.valid[k]) << k;
  EXPECT_FALSE(out.markers.valid[5]);
}

TEST(ColourTrackerTest, SharedColoursWithoutLayoutAndBadInputAreClearErrors) {
  const CameraRig rig = RingRig({0, 120});
  EXPECT_NE(testing::InputErrorMessage([&] { ColourMarkerTracker(rig, {0, 0, 1}, Eigen::Matrix3Xd()); }).find("share colour 0"), std::string::npos);
  EXPECT_NE(testing::InputErrorMessage([&] { ColourMarkerTracker(rig, {0, 1}, Eigen::Matrix3Xd::Zero(3, 3)); }).find("reference layout has 3 markers"), std::string::npos);
  ColourMarkerTracker t(rig, {0, 1}, Eigen::Matrix3Xd());
  FrameObservations bad;
  bad.camera = CameraId(5);
  EXPECT_NE(testing::InputErrorMessage([&] { t.Track({bad}, 1.0 / 30); }).find("outside the rig"), std::string::npos);
}

TEST(TrackingSpecTest, ReadsSphereSpecsWithKnownAndCustomColours) {
  testing::TempDir dir;
  const auto path = dir.path() / "markers.yaml";
  std::ofstream(path) << "tracking:\n  kind: sphere\n  list:\n"
                         "    - {name: a, vertex: 3, colour: red}\n"
                         "    - {name: b, colour: teal, colour_rgb: [0.1, 0.6, 0.5]}\n"
                         "    - {name: c, colour: red}\n";
  const TrackingSpec spec = ReadTrackingSpec(path.string());
  ASSERT_EQ(spec.markers.size(), 3u);
  EXPECT_TRUE(spec.spheres());
  EXPECT_EQ(spec.num_colours(), 2);
  EXPECT_EQ(spec.markers[0].colour_id, spec.markers[2].colour_id);
  EXPECT_NEAR(spec.ColourHue(0), 0.0, 1e-9);
  EXPECT_NEAR(spec.ColourHue(1), 168.0, 0.5);
  EXPECT_NEAR(spec.ColourTolerance(0), 12.0, 1e-9);  // 168 deg apart: capped at 12
  EXPECT_EQ(spec.sphere_radius_m, 0.0);  // not given

  std::ofstream(path) << "tracking:\n  kind: sphere\n  sphere_radius_m: 0.025\n  list:\n    - {name: a, colour: red}\n";
  EXPECT_DOUBLE_EQ(ReadTrackingSpec(path.string()).sphere_radius_m, 0.025);
  std::ofstream(path) << "tracking:\n  kind: sphere\n  sphere_radius_m: -1\n  list:\n    - {name: a, colour: red}\n";
  EXPECT_NE(testing::InputErrorMessage([&] { ReadTrackingSpec(path.string()); }).find("radius in metres"), std::string::npos);

  std::ofstream(path) << "tracking:\n  kind: sphere\n  list:\n    - {name: a, colour: mauve}\n";
  EXPECT_NE(testing::InputErrorMessage([&] { ReadTrackingSpec(path.string()); }).find("unknown colour 'mauve'"), std::string::npos);
  std::ofstream(path) << "tracking:\n  kind: sphere\n  list:\n    - {name: a, tag_id: 3}\n";
  EXPECT_NE(testing::InputErrorMessage([&] { ReadTrackingSpec(path.string()); }).find("colour: COLOUR"), std::string::npos);
  std::ofstream(path) << "tracking:\n  kind: laser\n  list:\n    - {name: a, tag_id: 3}\n";
  EXPECT_NE(testing::InputErrorMessage([&] { ReadTrackingSpec(path.string()); }).find("apriltag or sphere"), std::string::npos);
}

}  // namespace
}  // namespace meshsteer::reconstruct
