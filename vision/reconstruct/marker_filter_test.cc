// Temporal filters on synthetic ground truth: markers moving like a walking creature (sums of
// sinusoids at 1, 2 and 3 Hz, amplitudes 6, 2 and 1 cm, plus a 'hoof strike': a 5 cm swing
// arc that lands with 0.5 m/s and stops dead), sampled at 30 fps, Gaussian noise 2 mm per
// coordinate, random gaps. Errors are RMS per coordinate against the truth over the values
// valid in the input. Figures measured with the defaults are in the test comments and in
// docs/front-end-filters.md; the bounds leave a margin of 5-20 % over them.
#include "vision/reconstruct/marker_filter.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "core/error.h"
#include "tests/testing/testing.h"

namespace meshsteer::reconstruct {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRateHz = 30.0;

// Ground-truth position of marker m at time t (metres).
struct Motion {
  Eigen::Matrix3d amplitude_m;  // row = coordinate, column = harmonic (1, 2, 3 Hz)
  Eigen::Matrix3d phase_rad;
  double stride_phase_s = 0.0;
  bool hoof = false;
  double frequency_scale = 1.0;  // 1 = walking; sway uses 0.25 (0.25-0.75 Hz) and no hoof

  Eigen::Vector3d operator()(double t) const {
    Eigen::Vector3d x(0.0, 1.0, 0.0);
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k)
        x[c] += amplitude_m(c, k) *
                std::sin(2.0 * M_PI * (k + 1) * frequency_scale * t + phase_rad(c, k));
    if (hoof) {
      // Stride 0.8 s: swing (0.32 s) = a 5 cm arc in y, landing with a kink; stance = 0.
      const double period = 0.8, swing = 0.32;
      const double p = std::fmod(t + stride_phase_s, period);
      if (p < swing) x[1] += 0.05 * std::sin(M_PI * p / swing);
    }
    return x;
  }
};

std::vector<Motion> MakeMotions(int num_markers, bool sway, std::mt19937& rng) {
  std::uniform_real_distribution<double> phase(0.0, 2.0 * M_PI);
  std::uniform_real_distribution<double> scale(0.7, 1.3);
  std::vector<Motion> out(static_cast<std::size_t>(num_markers));
  for (int m = 0; m < num_markers; ++m) {
    Motion& mo = out[m];
    for (int c = 0; c < 3; ++c) {
      const double base[3] = {0.06, 0.02, 0.01};
      for (int k = 0; k < 3; ++k) {
        mo.amplitude_m(c, k) = base[k] * scale(rng);
        mo.phase_rad(c, k) = phase(rng);
      }
    }
    mo.hoof = !sway && m % 2 == 0;  // half the markers are feet
    if (sway) {
      mo.frequency_scale = 0.25;
      mo.amplitude_m *= 0.5;
    }
    mo.stride_phase_s = 0.8 * phase(rng) / (2.0 * M_PI);
  }
  return out;
}

struct Data {
  MarkerTrajectories truth;  // valid everywhere
  MarkerTrajectories noisy;  // noise, gaps, outliers
};

// num_frames at kRateHz (or jittered timestamps), noise sigma_m, gaps: each marker loses
// gap_count runs of 3-20 frames; outlier_fraction of the valid values get a 3-8 cm error.
Data MakeData(int num_markers, int num_frames, double sigma_m, int gap_count,
              double outlier_fraction, std::uint32_t seed, double timestamp_jitter = 0.0,
              bool sway = false) {
  std::mt19937 rng(seed);
  const std::vector<Motion> motions = MakeMotions(num_markers, sway, rng);
  std::vector<std::string> names;
  for (int m = 0; m < num_markers; ++m) names.push_back("m" + std::to_string(m));
  Data d{MarkerTrajectories(names, num_frames, kRateHz),
         MarkerTrajectories(names, num_frames, kRateHz)};
  if (timestamp_jitter > 0) {
    std::uniform_real_distribution<double> j(-timestamp_jitter, timestamp_jitter);
    std::vector<double> t(static_cast<std::size_t>(num_frames));
    for (int f = 0; f < num_frames; ++f) t[f] = (f + j(rng)) / kRateHz;
    d.truth.SetTimestamps(t);
    d.noisy.SetTimestamps(t);
  }
  std::normal_distribution<double> noise(0.0, sigma_m);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int m = 0; m < num_markers; ++m) {
    std::vector<bool> gap(static_cast<std::size_t>(num_frames), false);
    std::uniform_int_distribution<int> start(0, num_frames - 1), len(3, 20);
    for (int g = 0; g < gap_count; ++g) {
      const int s = start(rng), l = len(rng);
      for (int f = s; f < std::min(num_frames, s + l); ++f) gap[f] = true;
    }
    for (int f = 0; f < num_frames; ++f) {
      const Eigen::Vector3d x = motions[m](d.truth.timestamp_s(f));
      d.truth.Set(f, m, x);
      if (gap[f]) continue;
      Eigen::Vector3d y = x + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      if (u(rng) < outlier_fraction) {
        const Eigen::Vector3d dir =
            Eigen::Vector3d(noise(rng), noise(rng), noise(rng)).normalized();
        y += (0.03 + 0.05 * u(rng)) * dir;
      }
      d.noisy.Set(f, m, y);
    }
  }
  return d;
}

// RMS per coordinate of (a - truth) over the values valid in `mask` (and in a).
double RmsError(const MarkerTrajectories& a, const MarkerTrajectories& truth,
                const MarkerTrajectories& mask) {
  double sse = 0.0;
  int n = 0;
  for (int f = 0; f < a.num_frames(); ++f)
    for (int m = 0; m < a.num_markers(); ++m) {
      if (!mask.valid(f, m) || !a.valid(f, m)) continue;
      sse += (a.position(f, m) - truth.position(f, m)).squaredNorm();
      n += 3;
    }
  return n > 0 ? std::sqrt(sse / n) : kNaN;
}

MarkerTrajectories RunLive(const MarkerTrajectories& in, const LiveFilterOptions& options) {
  LiveMarkerFilter filter(in.num_markers(), options);
  MarkerTrajectories out(in.names(), in.num_frames(), 0.0);
  out.SetTimestamps(in.timestamps_s());
  for (int f = 0; f < in.num_frames(); ++f) {
    MarkerFrame frame;
    frame.timestamp_s = in.timestamp_s(f);
    frame.positions_m = in.Frame(f);
    for (int m = 0; m < in.num_markers(); ++m) frame.valid.push_back(in.valid(f, m));
    const MarkerFrame filtered = filter.Filter(frame);
    for (int m = 0; m < in.num_markers(); ++m)
      if (filtered.valid[m]) out.Set(f, m, filtered.positions_m.col(m));
  }
  return out;
}

// DESIGN.md's jitter ratio: RMS of the second temporal difference of a over the same of the
// truth, over frames f-1, f, f+1 all valid in a.
double JitterRatio(const MarkerTrajectories& a, const MarkerTrajectories& truth) {
  double sa = 0.0, st = 0.0;
  for (int m = 0; m < a.num_markers(); ++m)
    for (int f = 1; f + 1 < a.num_frames(); ++f) {
      if (!a.valid(f - 1, m) || !a.valid(f, m) || !a.valid(f + 1, m)) continue;
      sa += (a.position(f - 1, m) - 2 * a.position(f, m) + a.position(f + 1, m)).squaredNorm();
      st += (truth.position(f - 1, m) - 2 * truth.position(f, m) + truth.position(f + 1, m))
                .squaredNorm();
    }
  return std::sqrt(sa / st);
}

// Live filter on a marker at rest with 2 mm noise: RMS out / RMS in after 1 s.
double RestRatio(const LiveFilterOptions& options) {
  std::mt19937 rng(testing::TestSeed());
  std::normal_distribution<double> noise(0.0, 0.002);
  LiveMarkerFilter filter(1, options);
  double sse_in = 0.0, sse_out = 0.0;
  for (int f = 0; f < 900; ++f) {
    MarkerFrame in;
    in.timestamp_s = f / kRateHz;
    in.positions_m = Eigen::Vector3d(noise(rng), 1.0 + noise(rng), noise(rng));
    in.valid = {true};
    const MarkerFrame out = filter.Filter(in);
    if (f < 30) continue;  // settle
    sse_in += (in.positions_m.col(0) - Eigen::Vector3d(0, 1, 0)).squaredNorm();
    sse_out += (out.positions_m.col(0) - Eigen::Vector3d(0, 1, 0)).squaredNorm();
  }
  return std::sqrt(sse_out / sse_in);
}

// Live filter on a noise-free ramp: the lag after 4 s, in seconds.
double RampLagS(const LiveFilterOptions& options, double speed_m_per_s) {
  LiveMarkerFilter filter(1, options);
  double lag_m = 0.0;
  for (int f = 0; f < 120; ++f) {
    MarkerFrame in;
    in.timestamp_s = f / kRateHz;
    in.positions_m = Eigen::Vector3d(speed_m_per_s * in.timestamp_s, 1.0, 0.0);
    in.valid = {true};
    lag_m = in.positions_m(0, 0) - filter.Filter(in).positions_m(0, 0);
  }
  return lag_m / speed_m_per_s;
}

void ExpectSameMask(const MarkerTrajectories& a, const MarkerTrajectories& b) {
  ASSERT_EQ(a.num_frames(), b.num_frames());
  ASSERT_EQ(a.num_markers(), b.num_markers());
  for (int f = 0; f < a.num_frames(); ++f)
    for (int m = 0; m < a.num_markers(); ++m) {
      ASSERT_EQ(a.valid(f, m), b.valid(f, m)) << "frame " << f << " marker " << m;
      if (!a.valid(f, m)) {
        EXPECT_TRUE(a.position(f, m).array().isNaN().all());
      }
    }
}

// ---------------------------------------------------------------------------------------------
// Live filter

// A marker at rest, 2 mm noise: the jitter drops to about half. Measured: ratio 0.511.
TEST(LiveMarkerFilter, MarkerAtRestJitterRatioBelow0p6) {
  const double ratio = RestRatio(LiveFilterOptions());
  std::printf("live, at rest: jitter ratio %.3f\n", ratio);
  EXPECT_LT(ratio, 0.6);
}

// Slow sway (0.25-0.75 Hz, 0.5-3 cm, speeds about 5 cm/s): RMS against the truth drops.
// Measured (seed 42): input 2.00 mm, filtered 1.64 mm, ratio 0.817.
TEST(LiveMarkerFilter, SlowSwayRmsRatioBelow0p9) {
  const Data d = MakeData(12, 600, 0.002, 3, 0.0, testing::TestSeed(), 0.0, /*sway=*/true);
  const MarkerTrajectories out = RunLive(d.noisy, LiveFilterOptions());
  ExpectSameMask(out, d.noisy);
  const double raw = RmsError(d.noisy, d.truth, d.noisy);
  const double filtered = RmsError(out, d.truth, d.noisy);
  std::printf("live, slow sway: input %.3f mm, filtered %.3f mm, ratio %.3f\n", raw * 1e3,
              filtered * 1e3, filtered / raw);
  EXPECT_LT(filtered / raw, 0.9);
}

// Walking at 30 fps (speeds around 0.7 m/s, 2 cm per frame) with 2 mm noise: no causal filter
// can gain here, the lag costs more than the noise it removes. The One Euro filter trades:
// RMS against the truth rises (measured: 2.00 -> 2.81 mm, ratio 1.40), the jitter ratio of
// DESIGN.md falls (measured 1.48 for the input -> 1.28). Both are bounded here.
TEST(LiveMarkerFilter, WalkingLagCostsRmsRatioBelow1p6JitterFalls) {
  const Data d = MakeData(12, 600, 0.002, 3, 0.0, testing::TestSeed());
  const MarkerTrajectories out = RunLive(d.noisy, LiveFilterOptions());
  ExpectSameMask(out, d.noisy);
  const double raw = RmsError(d.noisy, d.truth, d.noisy);
  const double filtered = RmsError(out, d.truth, d.noisy);
  const double raw_jitter = JitterRatio(d.noisy, d.truth);
  const double jitter = JitterRatio(out, d.truth);
  std::printf(
      "live, walking: input %.3f mm, filtered %.3f mm, ratio %.3f; jitter ratio %.2f -> "
      "%.2f\n",
      raw * 1e3, filtered * 1e3, filtered / raw, raw_jitter, jitter);
  EXPECT_LT(filtered / raw, 1.6);
  EXPECT_LT(jitter, 0.95 * raw_jitter);
}

// A ramp: steady-state lag close to the first-order value v / (2 pi (min_cutoff + beta v)).
// Measured with the defaults: 21.1 ms at 0.1 m/s (formula 31.8), 3.52 ms at 1 m/s (3.88),
// 1.27 ms at 3 m/s (1.32).
TEST(LiveMarkerFilter, RampLagAt1MetrePerSecondBelow5Ms) {
  const LiveFilterOptions o;
  for (double speed : {0.1, 1.0, 3.0}) {
    const double lag_s = RampLagS(o, speed);
    const double expected_s = 1.0 / (2 * M_PI * (o.min_cutoff_hz + o.beta_per_m * speed));
    std::printf("live, ramp %.1f m/s: lag %.2f mm = %.2f ms (first-order theory %.2f ms)\n", speed,
                lag_s * speed * 1e3, lag_s * 1e3, expected_s * 1e3);
    // The speed estimate uses x - x_hat_prev, which includes the lag, so the cutoff is a
    // little higher than with the true speed and the lag a little lower than the formula.
    EXPECT_GT(lag_s, 0.5 * expected_s) << speed;
    EXPECT_LT(lag_s, 1.05 * expected_s) << speed;
  }
  EXPECT_LT(RampLagS(o, 1.0), 0.005);
}

// A 5 cm step: within 1 mm of the new value after a bounded number of frames.
// Measured: 2 frames (67 ms).
TEST(LiveMarkerFilter, StepOf5CmSettlesWithin1MmIn6Frames) {
  LiveMarkerFilter filter(1);
  int settled_frame = -1;
  for (int f = 0; f < 60; ++f) {
    MarkerFrame in;
    in.timestamp_s = f / kRateHz;
    in.positions_m = Eigen::Vector3d(f >= 30 ? 0.05 : 0.0, 1.0, 0.0);
    in.valid = {true};
    const MarkerFrame out = filter.Filter(in);
    if (f >= 30 && settled_frame < 0 && std::abs(out.positions_m(0, 0) - 0.05) < 0.001)
      settled_frame = f - 30;
  }
  std::printf("live, 5 cm step: within 1 mm after %d frames\n", settled_frame);
  ASSERT_GE(settled_frame, 0);
  EXPECT_LE(settled_frame, 6);
}

// Variable time steps (each timestamp jittered by up to +-40 % of a frame): the filter uses
// the true steps, and the gain stays that of uniform steps.
TEST(LiveMarkerFilter, VariableTimeStepsSlowSwayRmsRatioBelow0p9) {
  const Data d = MakeData(12, 600, 0.002, 3, 0.0, testing::TestSeed(), 0.4, /*sway=*/true);
  const MarkerTrajectories out = RunLive(d.noisy, LiveFilterOptions());
  const double ratio = RmsError(out, d.truth, d.noisy) / RmsError(d.noisy, d.truth, d.noisy);
  std::printf("live, jittered timestamps, slow sway: ratio %.3f\n", ratio);
  EXPECT_LT(ratio, 0.9);
}

// Missing stays missing; the first value after a gap (or after a stall longer than
// max_gap_s) is passed through as it is: no value is carried over the gap.
TEST(LiveMarkerFilter, MissingStaysMissingAndRestartsAfterGap) {
  LiveMarkerFilter filter(2);
  auto frame = [](double t, Eigen::Vector3d a, bool a_valid, Eigen::Vector3d b) {
    MarkerFrame in;
    in.timestamp_s = t;
    in.positions_m.resize(3, 2);
    in.positions_m.col(0) = a_valid ? a : Eigen::Vector3d::Constant(kNaN);
    in.positions_m.col(1) = b;
    in.valid = {a_valid, true};
    return in;
  };
  for (int f = 0; f < 10; ++f)
    filter.Filter(frame(f / kRateHz, Eigen::Vector3d::Zero(), true, Eigen::Vector3d::Zero()));
  const MarkerFrame gap = filter.Filter(frame(10 / kRateHz, {}, false, Eigen::Vector3d::Zero()));
  EXPECT_FALSE(gap.valid[0]);
  EXPECT_TRUE(gap.positions_m.col(0).array().isNaN().all());
  EXPECT_TRUE(gap.valid[1]);
  const Eigen::Vector3d back(0.3, 0.2, 0.1);
  const MarkerFrame after = filter.Filter(frame(11 / kRateHz, back, true, back));
  EXPECT_EQ(after.positions_m.col(0), back);  // restarted: passed through
  EXPECT_LT(after.positions_m(0, 1), 0.3);    // continuing: smoothed
  // A stall of 0.5 s (> max_gap_s) restarts both.
  const Eigen::Vector3d later(-0.1, 0.0, 0.2);
  const MarkerFrame stalled = filter.Filter(frame(11 / kRateHz + 0.5, later, true, later));
  EXPECT_EQ(stalled.positions_m.col(0), later);
  EXPECT_EQ(stalled.positions_m.col(1), later);
}

TEST(LiveMarkerFilter, BadInputIsRefused) {
  LiveMarkerFilter filter(1);
  MarkerFrame in;
  in.timestamp_s = 0.0;
  in.positions_m = Eigen::Vector3d(kNaN, 0, 0);
  in.valid = {true};
  EXPECT_NE(testing::InputErrorMessage([&] { filter.Filter(in); }).find("non-finite"),
            std::string::npos);
  in.valid = {false};  // a missing marker may hold NaN
  EXPECT_NO_THROW(filter.Filter(in));
  EXPECT_NE(testing::InputErrorMessage([&] { filter.Filter(in); }).find("increase"),
            std::string::npos);
  in.timestamp_s = kNaN;
  EXPECT_NE(testing::InputErrorMessage([&] { filter.Filter(in); }).find("not finite"),
            std::string::npos);
  MarkerFrame two;
  two.timestamp_s = 1.0;
  two.positions_m = Eigen::Matrix3Xd::Zero(3, 2);
  two.valid = {true, true};
  EXPECT_NE(testing::InputErrorMessage([&] { filter.Filter(two); }).find("expected 1 markers"),
            std::string::npos);
  LiveFilterOptions bad;
  bad.min_cutoff_hz = 0.0;
  EXPECT_NE(testing::InputErrorMessage([&] { LiveMarkerFilter f(1, bad); }).find("min_cutoff_hz"),
            std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Offline smoother

// Walking motion, noise 1, 2 and 3 mm. Measured (seed 42): ratios 0.802, 0.675, 0.645 (the
// hoof-strike kinks keep a floor of error that does not shrink with the noise).
TEST(SmoothTrajectories, NoiseOnlyWalkingMotionRmsRatioBelow0p75) {
  for (double sigma_m : {0.001, 0.002, 0.003}) {
    const Data d = MakeData(12, 600, sigma_m, 3, 0.0, testing::TestSeed());
    const SmoothingResult s = SmoothTrajectories(d.noisy);
    ExpectSameMask(s.trajectories, d.noisy);
    EXPECT_EQ(s.trajectories.timestamps_s(), d.noisy.timestamps_s());
    const double raw = RmsError(d.noisy, d.truth, d.noisy);
    const double smoothed = RmsError(s.trajectories, d.truth, d.noisy);
    std::printf(
        "smoother, noise only, sigma %.0f mm: input %.3f mm, smoothed %.3f mm, ratio %.3f (%d "
        "segments), jitter ratio %.2f -> %.2f\n",
        sigma_m * 1e3, raw * 1e3, smoothed * 1e3, smoothed / raw, s.num_segments,
        JitterRatio(d.noisy, d.truth), JitterRatio(s.trajectories, d.truth));
    EXPECT_LT(smoothed / raw, sigma_m < 0.0015 ? 0.9 : 0.75) << sigma_m;
    EXPECT_EQ(s.num_outliers, 0);
  }
}

// Zero phase: a 2 Hz sinusoid comes out with no delay (the best-fitting shift is 0 within
// 0.5 ms) and gain H(2 Hz) = 1 / (1 + (g(2) / g(cutoff))^2), g(f) = 2 - 2 cos(2 pi f / 30).
TEST(SmoothTrajectories, SinusoidHasNoDelayAndTheStatedGain) {
  const int n = 300;
  MarkerTrajectories in({"a"}, n, kRateHz);
  for (int f = 0; f < n; ++f)
    in.Set(f, 0, Eigen::Vector3d(0.05 * std::sin(2 * M_PI * 2.0 * f / kRateHz), 0, 0));
  const SmootherOptions o;
  const SmoothingResult s = SmoothTrajectories(in, o);
  // Least-squares amplitude of sin and cos components away from the ends.
  double ss = 0, sc = 0, nn = 0;
  for (int f = 60; f < n - 60; ++f) {
    const double w = 2 * M_PI * 2.0 * f / kRateHz;
    ss += s.trajectories.position(f, 0)[0] * std::sin(w);
    sc += s.trajectories.position(f, 0)[0] * std::cos(w);
    nn += std::sin(w) * std::sin(w);
  }
  const double gain = std::hypot(ss, sc) / nn / 0.05;
  const double delay_s = std::atan2(-sc, ss) / (2 * M_PI * 2.0);
  auto g = [](double f) { return 2 - 2 * std::cos(2 * M_PI * f / kRateHz); };
  const double expected = 1.0 / (1.0 + std::pow(g(2.0) / g(o.cutoff_hz), 2));
  std::printf("smoother, 2 Hz sinusoid: gain %.4f (theory %.4f), delay %.3f ms\n", gain, expected,
              delay_s * 1e3);
  EXPECT_NEAR(gain, expected, 0.01);
  EXPECT_LT(std::abs(delay_s), 0.0005);
}

// Segments are independent: changing the data after a gap does not change anything before
// it, values in the gap stay missing, and 1-2 frame segments pass through.
TEST(SmoothTrajectories, NeverCrossesOrFillsGaps) {
  Data d = MakeData(1, 100, 0.002, 0, 0.0, testing::TestSeed());
  for (int f = 40; f < 45; ++f) d.noisy.SetMissing(f, 0);
  d.noisy.SetMissing(47, 0);  // frames 45-46: a 2-frame segment
  const SmoothingResult a = SmoothTrajectories(d.noisy);
  MarkerTrajectories changed = d.noisy;
  for (int f = 48; f < 100; ++f)
    changed.Set(f, 0, d.noisy.position(f, 0) + Eigen::Vector3d(1, 0, 0));
  const SmoothingResult b = SmoothTrajectories(changed);
  ExpectSameMask(a.trajectories, d.noisy);
  for (int f = 0; f < 47; ++f) {
    if (!d.noisy.valid(f, 0)) continue;
    EXPECT_EQ(a.trajectories.position(f, 0), b.trajectories.position(f, 0)) << f;
  }
  EXPECT_EQ(a.trajectories.position(45, 0), d.noisy.position(45, 0));
  EXPECT_EQ(a.num_segments, 2);
  EXPECT_EQ(a.num_short_segments, 1);
}

// Variable timestamps: divided differences keep the smoother's gain.
TEST(SmoothTrajectories, VariableTimeStepsRmsRatioBelow0p75) {
  const Data d = MakeData(12, 600, 0.002, 3, 0.0, testing::TestSeed(), 0.4);
  const SmoothingResult s = SmoothTrajectories(d.noisy);
  const double ratio =
      RmsError(s.trajectories, d.truth, d.noisy) / RmsError(d.noisy, d.truth, d.noisy);
  std::printf("smoother, jittered timestamps: ratio %.3f\n", ratio);
  EXPECT_LT(ratio, 0.75);
}

// A few outliers (1 % of values, 3-8 cm off) on top of the 2 mm noise. Measured (seed 42):
// input 4.00 mm RMS; live filter 4.20 mm; plain smoother 2.58 mm (the outliers are spread over
// their neighbours, not removed); the robust smoother (the default, Tukey 2 cm) 1.37 mm, as
// on the same data without outliers (1.35 mm), with 75 values flagged.
TEST(SmoothTrajectories, FewOutliersPlainSpreadsThemRobustRemovesThem) {
  const Data d = MakeData(12, 600, 0.002, 3, 0.01, testing::TestSeed());
  const Data clean = MakeData(12, 600, 0.002, 3, 0.0, testing::TestSeed());
  const double raw = RmsError(d.noisy, d.truth, d.noisy);
  SmootherOptions plain_options;
  plain_options.outlier_threshold_m = 0.0;
  const double plain =
      RmsError(SmoothTrajectories(d.noisy, plain_options).trajectories, d.truth, d.noisy);
  const double live = RmsError(RunLive(d.noisy, LiveFilterOptions()), d.truth, d.noisy);
  SmootherOptions robust_options;  // the defaults: Tukey, 2 cm
  const SmoothingResult robust = SmoothTrajectories(d.noisy, robust_options);
  const double robust_rms = RmsError(robust.trajectories, d.truth, d.noisy);
  const double clean_rms = RmsError(SmoothTrajectories(clean.noisy, plain_options).trajectories,
                                    clean.truth, clean.noisy);
  std::printf(
      "outliers: input %.2f mm, live %.2f mm, plain smoother %.2f mm, robust smoother %.2f mm "
      "(%d outliers flagged), plain smoother on the same data without outliers %.2f mm\n",
      raw * 1e3, live * 1e3, plain * 1e3, robust_rms * 1e3, robust.num_outliers, clean_rms * 1e3);
  EXPECT_GT(plain, 1.6 * clean_rms);       // outliers hurt the plain smoother
  EXPECT_LT(robust_rms, 1.2 * clean_rms);  // the robust one is nearly unaffected
  EXPECT_GT(robust.num_outliers, 0);

  // With mark_outliers_missing, the flagged values become missing (nothing else changes).
  robust_options.mark_outliers_missing = true;
  const SmoothingResult flagged = SmoothTrajectories(d.noisy, robust_options);
  EXPECT_EQ(flagged.trajectories.CountValid(), d.noisy.CountValid() - flagged.num_outliers);
}

// A cutoff far below the motion (a 3 Hz, 10 cm sway smoothed at 1 Hz) makes the robust
// smoother take real motion for outliers: the warning says so. At 10 Hz, and with the 1 %
// outliers above, it stays silent.
TEST(SmoothTrajectories, WarnsWhenTheCutoffTakesMotionForOutliers) {
  const int n = 240;
  MarkerTrajectories in({"a"}, n, kRateHz);
  for (int f = 0; f < n; ++f)
    in.Set(f, 0, Eigen::Vector3d(0.1 * std::sin(2 * M_PI * 3.0 * f / kRateHz), 0, 0));
  SmootherOptions low;
  low.cutoff_hz = 1.0;
  const SmoothingResult s = SmoothTrajectories(in, low);
  const std::string warning = SmoothingWarning(s, low);
  std::printf("3 Hz sway at a 1 Hz cutoff: %d of %d values replaced; %s\n", s.num_outliers,
              s.num_values, warning.c_str());
  EXPECT_GT(s.num_outliers, n / 10);
  EXPECT_NE(warning.find("1 Hz"), std::string::npos) << warning;
  EXPECT_NE(warning.find("higher cutoff"), std::string::npos) << warning;
  SmootherOptions high;
  high.cutoff_hz = 10.0;
  EXPECT_EQ(SmoothingWarning(SmoothTrajectories(in, high), high), "");
  const Data d = MakeData(12, 600, 0.002, 3, 0.01, testing::TestSeed());
  const SmoothingResult few = SmoothTrajectories(d.noisy);
  EXPECT_GT(few.num_outliers, 0);
  EXPECT_EQ(SmoothingWarning(few, SmootherOptions()), "");
  SmootherOptions plain;  // no robust weights: nothing is replaced, nothing to say
  plain.outlier_threshold_m = 0;
  plain.cutoff_hz = 1.0;
  EXPECT_EQ(SmoothingWarning(SmoothTrajectories(in, plain), plain), "");
}

// The robust smoother on clean data costs little (the hoof strikes are not taken for outliers).
TEST(SmoothTrajectories, RobustModeOnNoiseOnlyInputCostsLessThan10Percent) {
  const Data d = MakeData(12, 600, 0.002, 3, 0.0, testing::TestSeed());
  const SmoothingResult robust = SmoothTrajectories(d.noisy);  // the defaults: Tukey, 2 cm
  SmootherOptions plain_options;
  plain_options.outlier_threshold_m = 0.0;
  const double plain =
      RmsError(SmoothTrajectories(d.noisy, plain_options).trajectories, d.truth, d.noisy);
  const double robust_rms = RmsError(robust.trajectories, d.truth, d.noisy);
  std::printf("robust smoother, noise only: %.3f mm vs plain %.3f mm, %d flagged\n",
              robust_rms * 1e3, plain * 1e3, robust.num_outliers);
  EXPECT_LT(robust_rms, 1.1 * plain);
  EXPECT_EQ(robust.num_outliers, 0);
}

TEST(SmoothTrajectories, BadInputIsRefused) {
  MarkerTrajectories in({"a"}, 10, kRateHz);
  for (int f = 0; f < 10; ++f) in.Set(f, 0, Eigen::Vector3d::Zero());
  SmootherOptions o;
  o.cutoff_hz = 15.0;  // = half of 30 fps
  EXPECT_NE(testing::InputErrorMessage([&] { SmoothTrajectories(in, o); }).find("half the frame"),
            std::string::npos);
  o.cutoff_hz = -1;
  EXPECT_NE(testing::InputErrorMessage([&] { SmoothTrajectories(in, o); }).find("cutoff_hz"),
            std::string::npos);
  MarkerTrajectories no_times({"a"}, 10, 0.0);  // rate 0 and no timestamps set: all zero
  for (int f = 0; f < 10; ++f) no_times.Set(f, 0, Eigen::Vector3d::Zero());
  EXPECT_NE(testing::InputErrorMessage([&] { SmoothTrajectories(no_times); }).find("increase"),
            std::string::npos);
}

// Parameter sweep behind the defaults (not run by default):
//   reconstruct_marker_filter_test --gtest_also_run_disabled_tests --gtest_filter='*Sweep*'
TEST(MarkerFilterSweep, DISABLED_Sweep) {
  const Data d = MakeData(12, 900, 0.002, 3, 0.0, testing::TestSeed());
  const Data outl = MakeData(12, 900, 0.002, 3, 0.01, testing::TestSeed());
  const double raw = RmsError(d.noisy, d.truth, d.noisy);
  const double raw_jitter = JitterRatio(d.noisy, d.truth);
  std::printf("input: rms %.3f mm, jitter ratio %.2f\n", raw * 1e3, raw_jitter);
  for (double dcut : {1.0, 3.0}) {
    for (double min_cutoff : {0.5, 1.0, 2.0, 3.0}) {
      for (double beta : {0.0, 5.0, 10.0, 20.0, 40.0, 80.0}) {
        LiveFilterOptions o;
        o.min_cutoff_hz = min_cutoff;
        o.beta_per_m = beta;
        o.derivative_cutoff_hz = dcut;
        const MarkerTrajectories out = RunLive(d.noisy, o);
        const double e = RmsError(out, d.truth, d.noisy);
        std::printf(
            "live dcut %.0f min_cutoff %.1f Hz beta %4.0f /m: walking rms ratio %.3f, jitter ratio "
            "%.2f, at rest %.3f, lag at 1 m/s %.1f ms\n",
            dcut, min_cutoff, beta, e / raw, JitterRatio(out, d.truth), RestRatio(o),
            RampLagS(o, 1.0) * 1e3);
      }
    }
  }
  for (double cutoff : {3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0}) {
    SmootherOptions o;
    o.cutoff_hz = cutoff;
    o.outlier_threshold_m = 0.0;  // plain first
    const MarkerTrajectories out = SmoothTrajectories(d.noisy, o).trajectories;
    std::printf("smoother cutoff %.1f Hz: rms ratio %.3f, jitter ratio %.2f\n", cutoff,
                RmsError(out, d.truth, d.noisy) / raw, JitterRatio(out, d.truth));
    for (double th : {0.01, 0.015, 0.02, 0.03}) {
      o.outlier_threshold_m = th;
      const SmoothingResult a = SmoothTrajectories(d.noisy, o);
      const SmoothingResult b = SmoothTrajectories(outl.noisy, o);
      std::printf(
          "   robust %.3f m: clean rms ratio %.3f (%d flagged), with outliers %.3f mm (%d "
          "flagged)\n",
          th, RmsError(a.trajectories, d.truth, d.noisy) / raw, a.num_outliers,
          RmsError(b.trajectories, outl.truth, outl.noisy) * 1e3, b.num_outliers);
    }
  }
}

}  // namespace
}  // namespace meshsteer::reconstruct
