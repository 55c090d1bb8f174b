// Timestamp matching of several camera streams: synthetic streams with jitter, clock offsets and
// drops (ground truth: frames of the same instant belong together), and the live multi-camera
// capture on emulated devices in real time.
#include "vision/capture/camera_sync.h"

#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include "tests/testing/testing.h"
#include "vision/capture/emulated_v4l2.h"

namespace meshsteer::capture {
namespace {

struct Arrival {
  double arrival_s;
  int stream;
  double timestamp_s;
  std::int64_t instant;  // ground truth: the frame's capture instant k
};

TEST(TimestampMatcher, MatchesFramesOfTheSameInstantDespiteJitterOffsetsAndDrops) {
  const int streams = 3, instants = 600;
  const double period = 1.0 / 30.0;
  std::mt19937 rng(testing::TestSeed());
  std::uniform_real_distribution<double> jitter(-0.2 * period, 0.2 * period);
  std::bernoulli_distribution drop(0.05);
  const double offset[streams] = {0.0, 0.03 * period, -0.04 * period};
  std::vector<Arrival> arrivals;
  std::vector<std::set<std::int64_t>> present(streams);
  for (int s = 0; s < streams; ++s)
    for (std::int64_t k = 0; k < instants; ++k) {
      if (drop(rng)) continue;
      const double t = k * period + offset[s] + jitter(rng);
      // Arrival order: threads deliver late by up to 3 periods, so streams interleave unevenly.
      arrivals.push_back({t + std::uniform_real_distribution<double>(0, 3 * period)(rng), s, t, k});
      present[s].insert(k);
    }
  // Each stream arrives in its own time order; across streams, by arrival time.
  std::stable_sort(arrivals.begin(), arrivals.end(), [](const Arrival& a, const Arrival& b) {
    return a.stream != b.stream ? a.stream < b.stream : a.timestamp_s < b.timestamp_s;
  });
  std::vector<double> last_arrival(streams, -1e9);
  for (auto& a : arrivals) {  // per stream, arrivals cannot overtake each other
    a.arrival_s = std::max(a.arrival_s, last_arrival[a.stream]);
    last_arrival[a.stream] = a.arrival_s;
  }
  std::stable_sort(arrivals.begin(), arrivals.end(),
                   [](const Arrival& a, const Arrival& b) { return a.arrival_s < b.arrival_s; });

  TimestampMatcherOptions options;
  options.streams = streams;
  options.tolerance_s = 0.5 * period;
  options.max_pending = 1000;
  TimestampMatcher matcher(options);
  std::vector<std::set<std::int64_t>> matched;
  MatchedSet set;
  for (const auto& a : arrivals) {
    matcher.Push(a.stream, a.timestamp_s, a.instant);  // the tag is the true instant
    while (matcher.Pop(&set))
      matched.push_back(std::set<std::int64_t>(set.tags.begin(), set.tags.end()));
  }
  matcher.Finish();

  std::set<std::int64_t> common;
  for (std::int64_t k = 0; k < instants; ++k)
    if (present[0].count(k) && present[1].count(k) && present[2].count(k)) common.insert(k);
  ASSERT_EQ(matched.size(), common.size());
  std::set<std::int64_t> got;
  for (const auto& m : matched) {
    ASSERT_EQ(m.size(), 1u) << "a set mixes instants";
    got.insert(*m.begin());
  }
  EXPECT_EQ(got, common);
  std::int64_t total = 0;
  for (int s = 0; s < streams; ++s) {
    total += static_cast<std::int64_t>(present[s].size());
    EXPECT_EQ(matcher.unmatched(s), static_cast<std::int64_t>(present[s].size() - common.size()))
        << "stream " << s;
  }
  EXPECT_EQ(matcher.unmatched_total() + 3 * matcher.matched_sets(), total);
}

TEST(TimestampMatcher, OutOfOrderAndOverflowingFramesAreCountedUnmatched) {
  TimestampMatcherOptions options;
  options.streams = 2;
  options.tolerance_s = 0.01;
  options.max_pending = 3;
  TimestampMatcher matcher(options);
  for (int k = 0; k < 5; ++k) matcher.Push(0, k * 0.1, k);  // stream 1 silent: 0 and 1 overflow
  EXPECT_EQ(matcher.unmatched(0), 2);
  matcher.Push(0, 0.05, 99);  // before the previous one
  EXPECT_EQ(matcher.unmatched(0), 3);
  matcher.Push(1, 0.305, 0);
  MatchedSet set;
  ASSERT_TRUE(matcher.Pop(&set));
  EXPECT_EQ(set.tags, (std::vector<std::int64_t>{3, 0}));
  EXPECT_NEAR(set.timestamp_s, 0.3025, 1e-12);
  EXPECT_EQ(matcher.unmatched(0), 4);  // frame 2 (0.2) was passed over
  const auto discarded = matcher.TakeDiscarded();
  EXPECT_EQ(discarded.size(), 4u);
  matcher.Finish();
  EXPECT_EQ(matcher.unmatched(0), 5);  // frame 4 left pending
  EXPECT_FALSE(matcher.Pop(&set));
}

TEST(MultiCameraCapture, TwoEmulatedCamerasInRealTimeGiveSetsOfTheSameInstant) {
  EmulatedV4l2 emulator;
  const double rate = 100;
  EmulatedFormat yuyv{V4L2_PIX_FMT_YUYV, "YUYV 4:2:2", {{64, 48}}, {100}};
  EmulatedDeviceOptions a;
  a.path = "/dev/video0";
  a.formats = {yuyv};
  a.real_time = true;
  a.start_time_s = 100.0;
  EmulatedDeviceOptions b = a;
  b.path = "/dev/video2";
  b.start_time_s = 100.002;  // 0.2 periods later
  b.drop_sequences = {5, 6};
  emulator.AddDevice(a);
  emulator.AddDevice(b);
  ScopedV4l2Syscalls installed(&emulator);

  MultiCameraOptions options;
  options.devices = {"/dev/video0", "/dev/video2"};
  options.stream.lock_exposure = options.stream.lock_focus = options.stream.lock_white_balance =
      false;
  options.max_pending = 50;
  options.stream.buffers = 32;  // 0.32 s of slack: a loaded machine loses no frame to overrun
  std::vector<std::int64_t> instants;
  {
    MultiCameraCapture capture(options);
    EXPECT_DOUBLE_EQ(capture.tolerance_s(), 0.005);
    std::vector<Frame> frames;
    for (int n = 0; n < 15; ++n) {
      ASSERT_TRUE(capture.Next(&frames)) << capture.end_message();
      ASSERT_EQ(frames.size(), 2u);
      const double ka = (frames[0].timestamp_s - 100.0) * rate,
                   kb = (frames[1].timestamp_s - 100.002) * rate;
      EXPECT_NEAR(ka, std::round(ka), 1e-3);
      EXPECT_EQ(std::lround(ka), std::lround(kb)) << "set " << n;
      instants.push_back(std::lround(ka));
      EXPECT_EQ(frames[0].width, 64);
    }
    EXPECT_GE(capture.unmatched(0), 2);  // instants 5 and 6 of camera 0 have no partner
  }
  const std::vector<std::int64_t> want = {0, 1, 2, 3, 4, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
  EXPECT_EQ(instants, want);
}

}  // namespace
}  // namespace meshsteer::capture
