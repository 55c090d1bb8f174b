// Sequence bundle adjustment on synthetic ground truth: three webcams like the synthetic
// world's (test_rigs.h, 1280 x 720, fx ~ 900, k1 ~ -0.1) on a ring 2.5 m from the centre,
// 12 markers moving on Lissajous curves (0.15 m amplitude, 0.8-1.2 Hz: speeds up to 1.5 m/s,
// in every direction; centres in a 0.8 x 0.5 x 0.8 m box around (0, 1, 0)), 90 frames at
// 30 fps (fewer in two tests, to keep them short under the sanitizers), pixel noise 0.3 px. Cameras
// 1 and 2 get their extrinsics perturbed (1 degree about a random axis, 2 cm in a random
// direction); camera 2 captures 8 ms after its timestamps. Errors are measured after removing the
// gauge that is left (camera 0 is fixed and is the truth; the scale is the baseline 0-1 of the
// perturbed rig, so estimates are scaled about camera 0's centre to the true baseline). Figures
// measured with seed 42 are in the comments and in docs/front-end-filters.md.
#include "vision/reconstruct/sequence_adjustment.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "core/error.h"
#include "tests/testing/testing.h"
#include "vision/reconstruct/test_rigs.h"

namespace meshsteer::reconstruct {
namespace {

constexpr double kRateHz = 30.0;
constexpr int kMarkers = 12;

struct Scene {
  CameraRig truth;
  std::vector<double> true_offsets_s;                // per camera: capture time - timestamp
  std::vector<std::vector<Eigen::Vector3d>> points;  // [frame][marker] at t_k = k / 30
  std::vector<std::vector<FrameObservations>> frames;
};

struct Lissajous {
  Eigen::Vector3d centre, freq_hz, phase;
  Eigen::Vector3d operator()(double t) const {
    Eigen::Vector3d x = centre;
    for (int c = 0; c < 3; ++c) x[c] += 0.15 * std::sin(2 * M_PI * freq_hz[c] * t + phase[c]);
    return x;
  }
};

Scene MakeScene(int num_frames, double offset2_s, double sigma_px, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, sigma_px);
  Scene s;
  s.truth = RingRig({0.0, 115.0, 235.0});
  s.true_offsets_s = {0.0, 0.0, offset2_s};
  std::vector<Lissajous> motion(kMarkers);
  for (Lissajous& l : motion) {
    l.centre = Eigen::Vector3d(0.4 * u(rng), 1.0 + 0.25 * u(rng), 0.4 * u(rng));
    l.freq_hz = Eigen::Vector3d(1.0 + 0.2 * u(rng), 1.0 + 0.2 * u(rng), 1.0 + 0.2 * u(rng));
    l.phase = Eigen::Vector3d(M_PI * u(rng), M_PI * u(rng), M_PI * u(rng));
  }
  for (int k = 0; k < num_frames; ++k) {
    const double t = k / kRateHz;
    std::vector<Eigen::Vector3d> pts;
    for (const Lissajous& l : motion) pts.push_back(l(t));
    s.points.push_back(pts);
    std::vector<FrameObservations> per_camera;
    for (int c = 0; c < s.truth.num_cameras(); ++c) {
      FrameObservations fo;
      fo.camera = CameraId(c);
      fo.frame_index = k;
      fo.timestamp_s = t;
      for (int m = 0; m < kMarkers; ++m) {
        const auto p = s.truth.Project(CameraId(c), motion[m](t + s.true_offsets_s[c]));
        if (!p || p->x() < 0 || p->y() < 0 || p->x() > 1279 || p->y() > 719) continue;
        fo.observations.push_back(
            Observation2D{MarkerId(m), *p + Eigen::Vector2d(noise(rng), noise(rng)), 1.0});
      }
      per_camera.push_back(fo);
    }
    s.frames.push_back(per_camera);
  }
  return s;
}

// Cameras 1.. rotated by angle_deg about a random axis (about their centre) and moved by
// shift_m in a random direction.
CameraRig Perturb(const CameraRig& rig, double angle_deg, double shift_m, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  CameraRig out = rig;
  for (int c = 1; c < rig.num_cameras(); ++c) {
    const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    const Eigen::Vector3d dir = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    const Rigid3 world_from_cam = rig.cameras[c].cam_from_world.Inverse();
    const Rigid3 moved(world_from_cam.rotation *
                           Eigen::Quaterniond(Eigen::AngleAxisd(angle_deg * M_PI / 180, axis)),
                       world_from_cam.translation + shift_m * dir);
    out.cameras[c].cam_from_world = moved.Inverse();
  }
  return out;
}

Eigen::Vector3d Centre(const RigCamera& c) { return c.cam_from_world.Inverse().translation; }

struct Errors {
  std::vector<double> rotation_deg, centre_m;  // per camera, after removing the scale
  double point_rms_m = 0.0;                    // per coordinate
  double scale = 1.0;                          // true baseline 0-1 / estimated
};

Errors Compare(const Scene& s, const CameraRig& rig, const std::vector<MarkerFrame>& points) {
  Errors e;
  const Eigen::Vector3d c0 = Centre(s.truth.cameras[0]);
  e.scale = (Centre(s.truth.cameras[1]) - c0).norm() / (Centre(rig.cameras[1]) - c0).norm();
  for (int c = 0; c < rig.num_cameras(); ++c) {
    const Eigen::Quaterniond d = rig.cameras[c].cam_from_world.rotation *
                                 s.truth.cameras[c].cam_from_world.rotation.inverse();
    e.rotation_deg.push_back(Eigen::AngleAxisd(d).angle() * 180 / M_PI);
    const Eigen::Vector3d centre = c0 + e.scale * (Centre(rig.cameras[c]) - c0);
    e.centre_m.push_back((centre - Centre(s.truth.cameras[c])).norm());
  }
  double sse = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < points.size(); ++k)
    for (int m = 0; m < kMarkers; ++m) {
      if (!points[k].valid[m]) continue;
      const Eigen::Vector3d x = c0 + e.scale * (points[k].positions_m.col(m) - c0);
      sse += (x - s.points[k][m]).squaredNorm();
      n += 3;
    }
  e.point_rms_m = std::sqrt(sse / n);
  return e;
}

void Print(const char* label, const Errors& e) {
  std::printf(
      "%s: rotation error cam1 %.4f cam2 %.4f deg, centre error cam1 %.2f cam2 %.2f mm, "
      "point RMS %.3f mm, scale %.5f\n",
      label, e.rotation_deg[1], e.rotation_deg[2], e.centre_m[1] * 1e3, e.centre_m[2] * 1e3,
      e.point_rms_m * 1e3, e.scale);
}

// Measured (seed 42): reprojection RMS 8.63 -> 0.301 px, 4 iterations; errors cam1 1 deg /
// 20 mm -> 0.028 deg / 0.93 mm, cam2 1 deg / 20 mm -> 0.021 deg / 1.38 mm; offset of camera 2
// 8.006 ms (truth 8), camera 1 -0.010 ms; point RMS 6.88 -> 0.650 mm (factor 10.6; 0.635 mm
// with the true rig). Seeds 1-7: rotation errors at most 0.049 deg, centres 2.3 mm, offsets
// within 0.073 ms, point RMS factor 9.0-36.
TEST(AdjustSequence, RecoversPerturbedExtrinsicsAndTimeOffset) {
  const Scene s = MakeScene(90, 0.008, 0.3, testing::TestSeed());
  const CameraRig start = Perturb(s.truth, 1.0, 0.02, testing::TestSeed() + 1);
  const SequenceAdjustmentResult r = AdjustSequence(start, s.frames, kMarkers);
  ASSERT_TRUE(r.usable) << r.message;
  const Errors before = Compare(s, start, r.initial_points);
  const Errors after = Compare(s, r.rig, r.points);
  std::printf("%s (%.3f s)\n", r.message.c_str(), r.solve_time_s);
  Print("before", before);
  Print("after ", after);
  std::printf("time offsets: cam1 %.3f ms, cam2 %.3f ms (truth 0, 8)\n", r.time_offsets_s[1] * 1e3,
              r.time_offsets_s[2] * 1e3);
  EXPECT_EQ(r.time_offsets_s[0], 0.0);
  EXPECT_EQ(r.rig.cameras[0].cam_from_world.translation,
            start.cameras[0].cam_from_world.translation);
  EXPECT_NEAR(r.time_offsets_s[2], 0.008, 0.001);
  EXPECT_NEAR(r.time_offsets_s[1], 0.0, 0.001);
  for (int c = 1; c < 3; ++c) {
    EXPECT_LT(after.rotation_deg[c], 0.08) << c;
    EXPECT_LT(after.centre_m[c], 0.005) << c;
  }
  EXPECT_LT(r.final_rms_px, 0.4);  // about the pixel noise
  EXPECT_LT(after.point_rms_m, before.point_rms_m / 6.0);
}

// Orientations only (refine_positions = false, what `track --refine-rig` does unless asked for
// positions): 1 deg turns of cameras 1 and 2 are recovered, and every camera centre stays
// exactly where it was given.
TEST(AdjustSequence, OrientationsOnlyHoldTheCameraPositions) {
  const Scene s = MakeScene(45, 0.008, 0.3, testing::TestSeed());
  const CameraRig start = Perturb(s.truth, 1.0, 0.0, testing::TestSeed() + 1);
  SequenceAdjustmentOptions o;
  o.refine_positions = false;
  const SequenceAdjustmentResult r = AdjustSequence(start, s.frames, kMarkers, o);
  ASSERT_TRUE(r.usable) << r.message;
  const Errors before = Compare(s, start, r.initial_points), after = Compare(s, r.rig, r.points);
  Print("before", before);
  Print("after ", after);
  for (int c = 0; c < 3; ++c) {
    EXPECT_LT((Centre(r.rig.cameras[c]) - Centre(start.cameras[c])).norm(), 1e-9) << c;
    EXPECT_LT(after.rotation_deg[c], 0.08) << c;
  }
  EXPECT_NEAR(r.time_offsets_s[2], 0.008, 0.001);
  EXPECT_LT(after.point_rms_m, before.point_rms_m / 6.0);
}

// Without the time offsets in the model, camera 2's 8 ms (about 8 mm of motion) stays in the
// residuals and in the points (45 frames). Measured (seed 42): reprojection RMS 1.26 px and
// point RMS 2.20 mm without the offsets, 0.300 px and 0.656 mm with them (seeds 1-7: 1.15-1.32
// px and 1.8-5.1 mm against 0.30 px and 0.63-1.40 mm).
TEST(AdjustSequence, IgnoringTheTimeOffsetLeavesLargerErrors) {
  const Scene s = MakeScene(45, 0.008, 0.3, testing::TestSeed());
  const CameraRig start = Perturb(s.truth, 1.0, 0.02, testing::TestSeed() + 1);
  SequenceAdjustmentOptions no_offsets;
  no_offsets.refine_time_offsets = false;
  // The wrong model converges slowly (the residuals of camera 2 are not noise); one round of
  // 30 iterations shows the point and keeps the test short.
  no_offsets.outlier_threshold_px = 0.0;
  no_offsets.max_iterations = 30;
  const SequenceAdjustmentResult a = AdjustSequence(start, s.frames, kMarkers, no_offsets);
  const SequenceAdjustmentResult b = AdjustSequence(start, s.frames, kMarkers);
  ASSERT_TRUE(a.usable && b.usable);
  const Errors ea = Compare(s, a.rig, a.points), eb = Compare(s, b.rig, b.points);
  std::printf("%s\n", a.message.c_str());
  std::printf("without offsets: %.3f px, point RMS %.3f mm; with: %.3f px, %.3f mm\n",
              a.final_rms_px, ea.point_rms_m * 1e3, b.final_rms_px, eb.point_rms_m * 1e3);
  EXPECT_GT(a.final_rms_px, 1.5 * b.final_rms_px);
  EXPECT_GT(ea.point_rms_m, eb.point_rms_m);
}

// The true rig and no time offset: nothing to correct. The reprojection error cannot rise;
// the cameras move by the estimation noise of 90 frames x 12 markers at 0.3 px (measured over
// seeds 42, 1-7: at most 0.039 deg and 2.2 mm; it shrinks with more frames, see the disabled
// test below), and the points follow: point RMS 0.635 -> 0.637 mm (seed 42), at worst 0.629 ->
// 0.730 mm (seed 3) against triangulation with the true rig.
TEST(AdjustSequence, NoPerturbationStaysWithinItsEstimationNoise) {
  const Scene s = MakeScene(90, 0.0, 0.3, testing::TestSeed());
  const SequenceAdjustmentResult r = AdjustSequence(s.truth, s.frames, kMarkers);
  ASSERT_TRUE(r.usable) << r.message;
  const Errors before = Compare(s, s.truth, r.initial_points);
  const Errors after = Compare(s, r.rig, r.points);
  Print("no perturbation, before", before);
  Print("no perturbation, after ", after);
  std::printf("reprojection %.4f -> %.4f px, offsets %.3f %.3f ms\n", r.initial_rms_px,
              r.final_rms_px, r.time_offsets_s[1] * 1e3, r.time_offsets_s[2] * 1e3);
  EXPECT_LE(r.final_rms_px, r.initial_rms_px);
  EXPECT_LT(after.point_rms_m, 1.25 * before.point_rms_m);
  for (int c = 1; c < 3; ++c) {
    EXPECT_LT(after.rotation_deg[c], 0.08) << c;
    EXPECT_LT(after.centre_m[c], 0.005) << c;
    EXPECT_LT(std::abs(r.time_offsets_s[c]), 0.0005) << c;
  }
}

// A few wrong observations (2 % of them 15-40 px off, like a mislabelled blob), Cauchy loss,
// 60 frames: the robust loss keeps them from pulling the rig, the second round drops them (and
// the points left with 2 views). Measured (seed 42): 53 outliers; reprojection 8.68 -> 0.305
// px; 129 views rejected, 664 of 720 points kept; rotation errors 0.026 / 0.016 deg, centres
// 0.74 / 1.24 mm; point RMS 0.656 mm, worst point 2.9 mm. Seeds 1-7: rotations at most
// 0.089 deg (seed 3), centres 3.5 mm, point RMS 0.63-1.25 mm, worst point 4.6 mm.
TEST(AdjustSequence, CauchyLossWithOutlierObservations) {
  Scene s = MakeScene(60, 0.008, 0.3, testing::TestSeed());
  std::mt19937 rng(testing::TestSeed() + 7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int outliers = 0;
  for (auto& frame : s.frames)
    for (auto& fo : frame)
      for (Observation2D& o : fo.observations)
        if (u(rng) < 0.02) {
          const double a = 2 * M_PI * u(rng), d = 15 + 25 * u(rng);
          o.pixel_px += d * Eigen::Vector2d(std::cos(a), std::sin(a));
          ++outliers;
        }
  const CameraRig start = Perturb(s.truth, 1.0, 0.02, testing::TestSeed() + 1);
  SequenceAdjustmentOptions options;
  options.loss = RobustLoss::kCauchy;
  const SequenceAdjustmentResult r = AdjustSequence(start, s.frames, kMarkers, options);
  ASSERT_TRUE(r.usable) << r.message;
  const Errors after = Compare(s, r.rig, r.points);
  std::printf("%d outlier observations: %s\n", outliers, r.message.c_str());
  Print("outliers, after", after);
  double worst_m = 0.0;
  const Eigen::Vector3d c0 = Centre(s.truth.cameras[0]);
  for (std::size_t k = 0; k < r.points.size(); ++k)
    for (int m = 0; m < kMarkers; ++m)
      if (r.points[k].valid[m])
        worst_m = std::max(
            worst_m,
            (c0 + after.scale * (r.points[k].positions_m.col(m) - c0) - s.points[k][m]).norm());
  std::printf("worst point %.2f mm, %d of %d points kept\n", worst_m * 1e3, r.num_points_final,
              60 * kMarkers);
  std::printf("time offset cam2 %.3f ms\n", r.time_offsets_s[2] * 1e3);
  EXPECT_NEAR(r.time_offsets_s[2], 0.008, 0.001);
  for (int c = 1; c < 3; ++c) {
    EXPECT_LT(after.rotation_deg[c], 0.12) << c;
    EXPECT_LT(after.centre_m[c], 0.005) << c;
  }
  EXPECT_LT(r.final_rms_px, 0.4);
  EXPECT_LT(after.point_rms_m, 0.0015);
  EXPECT_LT(worst_m, 0.01);  // no point is left on an outlier
  EXPECT_GT(r.num_points_final, 0.85 * 60 * kMarkers);
}

TEST(AdjustSequence, BadInputGetsAClearError) {
  const Scene s = MakeScene(10, 0.0, 0.3, testing::TestSeed());
  auto message = [&](const CameraRig& rig, const std::vector<std::vector<FrameObservations>>& f,
                     const SequenceAdjustmentOptions& o = {}) {
    return testing::InputErrorMessage([&] { AdjustSequence(rig, f, kMarkers, o); });
  };
  {  // too few frames
    const std::vector<std::vector<FrameObservations>> two(s.frames.begin(), s.frames.begin() + 2);
    EXPECT_NE(message(s.truth, two).find("at least 3 frames"), std::string::npos);
  }
  {  // NaN pixel
    auto f = s.frames;
    f[4][1].observations[0].pixel_px.x() = std::numeric_limits<double>::quiet_NaN();
    const std::string msg = message(s.truth, f);
    EXPECT_NE(msg.find("frame 4, camera 1"), std::string::npos) << msg;
    EXPECT_NE(msg.find("not finite"), std::string::npos) << msg;
  }
  {  // NaN timestamp
    auto f = s.frames;
    f[2][0].timestamp_s = std::numeric_limits<double>::quiet_NaN();
    EXPECT_NE(message(s.truth, f).find("timestamp"), std::string::npos);
  }
  {  // camera outside the rig, camera twice
    auto f = s.frames;
    f[3][2].camera = CameraId(5);
    EXPECT_NE(message(s.truth, f).find("camera 5"), std::string::npos);
    f[3][2].camera = CameraId(1);
    EXPECT_NE(message(s.truth, f).find("given twice"), std::string::npos);
  }
  {  // a camera that sees (almost) nothing: not enough observations to refine it
    auto f = s.frames;
    for (auto& frame : f)
      frame[2].observations.resize(std::min<std::size_t>(1, frame[2].observations.size()));
    const std::string msg = message(s.truth, f);
    EXPECT_NE(msg.find("camera 2"), std::string::npos) << msg;
    EXPECT_NE(msg.find("usable observations"), std::string::npos) << msg;
  }
  {  // frames out of order
    auto f = s.frames;
    std::swap(f[3], f[4]);
    EXPECT_NE(message(s.truth, f).find("must increase"), std::string::npos);
  }
  {  // one camera only; bad options
    CameraRig one = s.truth;
    one.cameras.resize(1);
    EXPECT_NE(message(one, s.frames).find("at least 2 cameras"), std::string::npos);
    SequenceAdjustmentOptions o;
    o.initial_time_offsets_s = {0.0, 0.0};
    EXPECT_NE(message(s.truth, s.frames, o).find("initial_time_offsets_s"), std::string::npos);
    o.initial_time_offsets_s = {};
    o.loss_scale_px = 0.0;
    EXPECT_NE(message(s.truth, s.frames, o).find("loss_scale_px"), std::string::npos);
  }
}

// The estimation noise of the no-perturbation case shrinks with the data (not run by default):
//   reconstruct_sequence_adjustment_test --gtest_also_run_disabled_tests
//       --gtest_filter='*ShrinksWithMoreFrames*'
TEST(AdjustSequenceNoise, DISABLED_EstimationNoiseShrinksWithMoreFrames) {
  for (int frames : {90, 300}) {
    std::printf("%d frames\n", frames);
    const Scene s = MakeScene(frames, 0.0, 0.3, testing::TestSeed());
    SequenceAdjustmentOptions o;
    o.refine_time_offsets = false;
    const SequenceAdjustmentResult r = AdjustSequence(s.truth, s.frames, kMarkers, o);
    Print("true rig, offsets fixed, before", Compare(s, s.truth, r.initial_points));
    Print("true rig, offsets fixed, after ", Compare(s, r.rig, r.points));
    const SequenceAdjustmentResult r2 = AdjustSequence(s.truth, s.frames, kMarkers);
    Print("true rig, offsets refined, after", Compare(s, r2.rig, r2.points));
    std::printf("%s\n", r2.message.c_str());
  }
}
}  // namespace
}  // namespace meshsteer::reconstruct
