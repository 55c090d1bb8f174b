// MarkerFrontEnd on ground truth: a short rendered take of the synthetic world (the horse
// trotting with 16 AprilTag cards, 3 cameras on a 90 degree arc at 4 m, sensor noise and motion
// blur on), tracked with full-frame searches and with tracking windows; both against the true
// 3D marker centres (markers.csv).
#include "vision/frontend/marker_frontend.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <vector>

#include "calib/rig_io.h"
#include "core/error.h"
#include "core/formats/marker_io.h"
#include "samples/scene/scene_options.h"
#include "samples/scene/scene_writer.h"
#include "tests/testing/testing.h"
#include "vision/capture/frame_source.h"

namespace meshsteer::frontend {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 24;

class MarkerFrontEndTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const scene::SceneOptions options = scene::ParseSceneText(
        "preset: horse-trot-3cam\nframes: " + std::to_string(kFrames) +
            "\ncameras:\n  azimuth_start_deg: 20\n  azimuth_span_deg: 90\n"
            "  ring_radius_m: 4.0\noutput:\n  truth2d: false\n",
        "test scene", false);
    scene::WriteScene(options, Scene().string());
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path Scene() { return dir_->path() / "scene"; }

  struct Accuracy {
    double rms_mm = 0.0;
    int tracked = 0;   // values within 2 cm of the truth
    int wrong = 0;     // values farther than 2 cm
    std::int64_t full_searches = 0;
    std::int64_t frames = 0;
    int max_full_per_frame = 0;  // most cameras searching whole in one frame (after the first)
    int background_started = 0;  // background full searches started
    int background_tags = 0;     // windows opened from their results
    int slices = 0;              // camera frames that searched a band of a sliced full search
  };

  // wait_for_background: each frame's background searches finish before the next frame.
  static Accuracy Track(const FrontEndOptions& options, bool wait_for_background = false) {
    const CameraRig rig = ReadRig((Scene() / "rig.yaml").string());
    const reconstruct::TrackingSpec spec =
        reconstruct::ReadTrackingSpec((Scene() / "markers.yaml").string());
    const MarkerTrajectories truth = ReadMarkers((Scene() / "markers.csv").string());
    MarkerFrontEnd fe(rig, spec, Eigen::Matrix3Xd(), options);
    std::vector<std::unique_ptr<capture::FrameSource>> sources;
    for (const RigCamera& c : rig.cameras)
      sources.push_back(capture::OpenFrameSource((Scene() / (c.name + ".avi")).string()));
    Accuracy a;
    double sum2 = 0.0;
    for (int f = 0; f < kFrames; ++f) {
      for (int c = 0; c < rig.num_cameras(); ++c) {
        capture::Frame frame;
        if (!sources[c]->Next(&frame)) {
          fe.Skip(c);
          continue;
        }
        fe.Detect(c, frame.view(), frame.index, frame.timestamp_s);
      }
      if (wait_for_background) fe.WaitForBackgroundSearches();
      int full_now = 0;
      for (int c = 0; c < rig.num_cameras(); ++c) {
        full_now += fe.last(c).full_search ? 1 : 0;
        a.background_started += fe.last(c).background_search_started ? 1 : 0;
        a.background_tags += fe.last(c).background_tags_added;
        a.slices += fe.last(c).search_slice >= 0 ? 1 : 0;
      }
      if (f > 0) a.max_full_per_frame = std::max(a.max_full_per_frame, full_now);
      const reconstruct::FrameTriangulation t = fe.Reconstruct(1.0 / 30);
      for (int m = 0; m < fe.num_markers(); ++m) {
        if (!t.markers.valid[m]) continue;
        const std::optional<int> found = truth.FindMarker(spec.markers[m].name);
        EXPECT_TRUE(found) << spec.markers[m].name;
        if (!found || !truth.valid(f, *found)) continue;
        const int tm = *found;
        const double e = (t.markers.positions_m.col(m) - truth.position(f, tm)).norm();
        if (e > 0.02) {
          ++a.wrong;
          continue;
        }
        ++a.tracked;
        sum2 += e * e;
      }
    }
    for (int c = 0; c < rig.num_cameras(); ++c) {
      a.full_searches += fe.counts(c).full_searches;
      a.frames += fe.counts(c).frames;
    }
    a.rms_mm = a.tracked ? 1000.0 * std::sqrt(sum2 / a.tracked) : 0.0;
    return a;
  }

  // Live's windows: a blocking full search every third frame, on schedule only.
  static FrontEndOptions LiveSchedule() {
    FrontEndOptions o;
    o.tracking_mode = true;
    o.full_search_interval = 3;
    o.full_search_on_loss = false;
    return o;
  }
  // Track(LiveSchedule()), tracked once for the tests that compare with it.
  static const Accuracy& LiveScheduleBlocking() {
    static const Accuracy a = Track(LiveSchedule());
    return a;
  }

  static testing::TempDir* dir_;
};
testing::TempDir* MarkerFrontEndTest::dir_ = nullptr;

// Measured (24 frames, 3 cameras; before the lost tags' windows after full searches and the 2x
// windows of small tags): full frames 62 values, RMS 0.61 mm; windows with a full search
// every 2 / 3 / 5 / 10 frames: 57 / 52 / 43 / 39 values in 45 / 32 / 24 / 20 of 72 frames
// searched whole. Now (with 2 bits corrected in windows for the spec's tags): full frames 69,
// every 2 / 10 frames 64 / 44. Cards turning into view are only found by the next full search: the windows
// trade values for time, which is why tracking mode is off by default.
TEST_F(MarkerFrontEndTest, TrackingWindowsAreAsAccurateButMissCardsTurningIntoView) {
  FrontEndOptions full;
  const Accuracy a = Track(full);
  FrontEndOptions windows;
  windows.tracking_mode = true;
  windows.full_search_interval = 2;
  const Accuracy b = Track(windows);
  windows.full_search_interval = 10;
  const Accuracy c = Track(windows);
  std::printf("full frames: %d values, RMS %.2f mm, %d wrong; windows (full search every 2 / 10 "
              "frames): %d / %d values, RMS %.2f / %.2f mm, %d / %d wrong, %lld / %lld of %lld "
              "frames searched whole\n",
              a.tracked, a.rms_mm, a.wrong, b.tracked, c.tracked, b.rms_mm, c.rms_mm, b.wrong,
              c.wrong, static_cast<long long>(b.full_searches),
              static_cast<long long>(c.full_searches), static_cast<long long>(b.frames));
  ASSERT_GT(a.tracked, 50);
  EXPECT_EQ(a.wrong, 0);
  EXPECT_EQ(b.wrong, 0);
  EXPECT_EQ(c.wrong, 0);
  EXPECT_LT(a.rms_mm, 3.0);
  EXPECT_EQ(a.full_searches, a.frames);
  // Windows search at full resolution: the same accuracy (within 10 %); every other frame
  // searched whole keeps >= 85 % of the values; fewer full searches, fewer values.
  EXPECT_LT(b.rms_mm, a.rms_mm * 1.1 + 0.05);
  EXPECT_LT(c.rms_mm, a.rms_mm * 1.1 + 0.05);
  EXPECT_GE(b.tracked, a.tracked * 0.85);
  EXPECT_LT(b.full_searches, b.frames * 0.7);
  EXPECT_LT(c.full_searches, b.full_searches);
  EXPECT_LE(c.tracked, b.tracked);
}

// Live's bounded-cost windows: without full_search_on_loss the whole frame is searched only on
// schedule (exactly every third frame per camera here), and staggered schedules spread those
// searches over the cameras (one camera a frame). Measured (24 frames, 3 cameras): full
// searches on loss 57 values in 30 of 72 frames searched whole; on schedule only 55 values in
// 24; staggered 48 in 24 (a card turning into view is seen by a second camera only at that
// camera's next full search); RMS 0.57-0.61 mm, none wrong.
TEST_F(MarkerFrontEndTest, WindowsOnScheduleBoundTheCostOfAFrame) {
  FrontEndOptions o = LiveSchedule();
  const Accuracy& scheduled = LiveScheduleBlocking();
  o.stagger_full_searches = true;
  const Accuracy staggered = Track(o);
  o.stagger_full_searches = false;
  o.full_search_on_loss = true;
  const Accuracy on_loss = Track(o);
  std::printf("full search on loss: %d values, %lld of %lld frames searched whole; on schedule: "
              "%d values, %lld; staggered: %d values, %lld, at most %d cameras a frame (not "
              "staggered: %d); RMS %.2f / %.2f / %.2f mm\n",
              on_loss.tracked, static_cast<long long>(on_loss.full_searches),
              static_cast<long long>(on_loss.frames), scheduled.tracked,
              static_cast<long long>(scheduled.full_searches), staggered.tracked,
              static_cast<long long>(staggered.full_searches), staggered.max_full_per_frame,
              scheduled.max_full_per_frame, on_loss.rms_mm, scheduled.rms_mm, staggered.rms_mm);
  // 24 frames, interval 3: frames 0, 3, ..., 21 of each camera, 8 x 3 cameras.
  EXPECT_EQ(scheduled.full_searches, 24);
  EXPECT_EQ(scheduled.max_full_per_frame, 3);
  // Staggered: camera c's searches at frames 0 (all), then 3 + c, 6 + c, ...: one camera a
  // frame, 8 each.
  EXPECT_EQ(staggered.max_full_per_frame, 1);
  EXPECT_EQ(staggered.full_searches, 24);
  EXPECT_GT(on_loss.full_searches, scheduled.full_searches);
  for (const Accuracy* a : {&on_loss, &scheduled, &staggered}) {
    EXPECT_EQ(a->wrong, 0);
    EXPECT_GT(a->tracked, 0.75 * on_loss.tracked);
    EXPECT_LT(a->rms_mm, 3.0);
  }
}

// recover_lost_in_windows (the default): after each full search, last frame's tags that it
// missed are searched in windows (small ones at twice the resolution). Measured (24 frames, 3
// cameras, full frames): 69 values instead of 62, RMS 0.66 / 0.61 mm, none wrong.
TEST_F(MarkerFrontEndTest, FullSearchesKeepTheirLostTagsInWindows) {
  FrontEndOptions o;
  const Accuracy with = Track(o);
  o.recover_lost_in_windows = false;
  const Accuracy without = Track(o);
  std::printf("full frames with lost tags searched in windows: %d values, RMS %.2f mm; without: "
              "%d values, RMS %.2f mm\n",
              with.tracked, with.rms_mm, without.tracked, without.rms_mm);
  EXPECT_GT(with.tracked, without.tracked);
  EXPECT_EQ(with.wrong, 0);
  EXPECT_LT(with.rms_mm, without.rms_mm * 1.1 + 0.05);
  EXPECT_EQ(with.full_searches, with.frames);
}

// Background full searches (live --background-full-searches): no frame after the first waits
// for a full search; a search's new tags enter the windows one frame later than a blocking
// search would find them. With every search finished before the next frame the run is
// repeatable: the same schedule (frames 0, 3, ..., 21: 24 searches). Measured (24 frames, 3
// cameras): blocking 55 values, background waited for 48 (cards turning into view are seen a
// frame later), free-running 39-42 (timing-dependent: here the three workers share a core
// with the loop that feeds them frames as fast as it can; in live the frames come at the
// camera's rate); RMS 0.57-0.60 mm, none wrong.
TEST_F(MarkerFrontEndTest, BackgroundFullSearchesKeepEveryFrameToItsWindows) {
  FrontEndOptions o = LiveSchedule();
  const Accuracy& blocking = LiveScheduleBlocking();
  o.background_full_search = true;
  const Accuracy waited = Track(o, true);
  const Accuracy free_running = Track(o, false);
  std::printf("blocking full searches: %d values, %lld searches, at most %d cameras a frame; "
              "background, waited for: %d values, %lld searches (%d started), %d windows opened "
              "from them, at most %d cameras a frame searched whole; free-running: %d values, "
              "%lld background searches finished of %d started; RMS %.2f / %.2f / %.2f mm\n",
              blocking.tracked, static_cast<long long>(blocking.full_searches),
              blocking.max_full_per_frame, waited.tracked,
              static_cast<long long>(waited.full_searches), waited.background_started,
              waited.background_tags, waited.max_full_per_frame, free_running.tracked,
              static_cast<long long>(free_running.full_searches - 3), free_running.background_started,
              blocking.rms_mm, waited.rms_mm, free_running.rms_mm);
  EXPECT_EQ(blocking.max_full_per_frame, 3);
  // Waited for, no frame searches whole; free-running, the loop outruns the workers (a starved
  // worker: a due search then runs at once), so frames may.
  EXPECT_EQ(waited.max_full_per_frame, 0);
  for (const Accuracy* a : {&waited, &free_running}) {
    EXPECT_EQ(a->wrong, 0);
    EXPECT_LT(a->rms_mm, 3.0);
    EXPECT_GT(a->tracked, 0);
  }
  // Waited for: the first frame's 3 blocking searches + 7 started per camera, all finished, and
  // their tags used (cards turning into view).
  EXPECT_EQ(waited.background_started, 21);
  EXPECT_EQ(waited.full_searches, 24);
  EXPECT_GT(waited.background_tags, 0);
  EXPECT_GE(waited.tracked, 0.8 * blocking.tracked);
  EXPECT_LT(waited.rms_mm, blocking.rms_mm * 1.1 + 0.05);
}

// Sliced full searches (live's default): with 3 slices and a full search every 3 frames, every
// frame after the first two searches one band besides the windows, no frame searches whole,
// and a sweep ends where a scheduled full search would have been (the same 24 searches). The
// tags a band finds are used in its own frame, unlike background searches. Measured (24
// frames, 3 cameras): blocking 55 values, sliced 57, sliced with sweeps on loss too 55; RMS
// 0.58-0.61 mm, none wrong.
TEST_F(MarkerFrontEndTest, SlicedFullSearchesSpreadTheCostOverFrames) {
  FrontEndOptions o = LiveSchedule();
  const Accuracy& blocking = LiveScheduleBlocking();
  o.full_search_slices = 3;
  const Accuracy sliced = Track(o);
  o.full_search_on_loss = true;
  const Accuracy sliced_on_loss = Track(o);
  std::printf("blocking full searches: %d values, %lld searches; sliced in 3: %d values, %lld "
              "sweeps, at most %d cameras a frame searched whole, %d camera frames with a band; "
              "sliced, sweeps also on loss: %d values, %lld sweeps; RMS %.2f / %.2f / %.2f mm\n",
              blocking.tracked, static_cast<long long>(blocking.full_searches), sliced.tracked,
              static_cast<long long>(sliced.full_searches), sliced.max_full_per_frame,
              sliced.slices, sliced_on_loss.tracked,
              static_cast<long long>(sliced_on_loss.full_searches), blocking.rms_mm,
              sliced.rms_mm, sliced_on_loss.rms_mm);
  EXPECT_EQ(blocking.max_full_per_frame, 3);
  EXPECT_EQ(sliced.max_full_per_frame, 0);
  // Frames 3..23 of each camera search a band (7 sweeps of 3), frames 1 and 2 none.
  EXPECT_EQ(sliced.slices, 3 * 21);
  EXPECT_EQ(sliced.full_searches, 24);
  EXPECT_GE(sliced_on_loss.full_searches, sliced.full_searches);
  for (const Accuracy* a : {&sliced, &sliced_on_loss}) {
    EXPECT_EQ(a->wrong, 0);
    EXPECT_LT(a->rms_mm, blocking.rms_mm * 1.1 + 0.05);
    EXPECT_GE(a->tracked, 0.9 * blocking.tracked);
  }
}

TEST_F(MarkerFrontEndTest, AFrameOfTheWrongSizeIsRefusedAndASkippedCameraGivesNoView) {
  const CameraRig rig = ReadRig((Scene() / "rig.yaml").string());
  const reconstruct::TrackingSpec spec =
      reconstruct::ReadTrackingSpec((Scene() / "markers.yaml").string());
  MarkerFrontEnd fe(rig, spec, Eigen::Matrix3Xd(), FrontEndOptions());
  std::vector<std::uint8_t> pixels(64 * 48, 128);
  const ImageView small{64, 48, 1, 64, pixels.data()};
  try {
    fe.Detect(0, small, 0, 0.0);
    FAIL() << "a 64x48 frame was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("64x48"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(rig.cameras[0].name), std::string::npos) << e.what();
  }
  // Only camera 0 delivers: every marker is seen by fewer than 2 cameras, so none is made up.
  capture::Frame frame;
  auto source = capture::OpenFrameSource((Scene() / (rig.cameras[0].name + ".avi")).string());
  ASSERT_TRUE(source->Next(&frame));
  fe.Detect(0, frame.view(), frame.index, frame.timestamp_s);
  for (int c = 1; c < rig.num_cameras(); ++c) fe.Skip(c);
  const reconstruct::FrameTriangulation t = fe.Reconstruct(1.0 / 30);
  for (int m = 0; m < fe.num_markers(); ++m) EXPECT_FALSE(t.markers.valid[m]) << m;
  EXPECT_EQ(SizeMismatch(rig, 0, 64, 48, "rig.yaml").find("the video is 64x48"), 0u);
  EXPECT_EQ(SizeMismatch(rig, 0, rig.cameras[0].camera.width_px(),
                         rig.cameras[0].camera.height_px(), "rig.yaml"),
            "");
}

TEST(FrontEndOptions, BadValuesAreNamed) {
  FrontEndOptions o;
  EXPECT_EQ(o.Check(), "");
  o.decimate = 0.5;
  EXPECT_NE(o.Check().find("decimate"), std::string::npos);
  o = FrontEndOptions();
  o.full_search_interval = 0;
  EXPECT_NE(o.Check().find("full_search_interval"), std::string::npos);
  o = FrontEndOptions();
  o.full_search_slices = 3;  // without tracking_mode
  EXPECT_NE(o.Check().find("full_search_slices"), std::string::npos);
  o.tracking_mode = true;
  EXPECT_EQ(o.Check(), "");
  o.background_full_search = true;
  EXPECT_NE(o.Check().find("background_full_search"), std::string::npos);
  o.background_full_search = false;
  o.full_search_slices = 0;
  EXPECT_NE(o.Check().find("full_search_slices"), std::string::npos);
  o.full_search_slices = 3;
  o.slice_overlap_px = -1;
  EXPECT_NE(o.Check().find("slice_overlap_px"), std::string::npos);
}

}  // namespace
}  // namespace meshsteer::frontend
