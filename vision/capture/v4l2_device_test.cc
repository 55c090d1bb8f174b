// The real V4L2 device code (v4l2_device.cc, v4l2_frame_source.cc) against the emulated device
// behind the syscall seam: negotiation, exact frame content and order, timestamps, drops counted
// from sequence gaps, unplug mid-stream, EINTR/EAGAIN, control locks, bad requests.
#include "vision/capture/v4l2_device.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <linux/videodev2.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <thread>

#include "core/error.h"
#include "vision/capture/emulated_v4l2.h"
#include "vision/capture/v4l2_frame_source.h"
#include "tests/testing/testing.h"

namespace meshsteer::capture {
namespace {

using ::testing::HasSubstr;

struct Fixture {
  explicit Fixture(const EmulatedDeviceOptions& options) : installed(&emulator) {
    emulator.AddDevice(options);
  }
  EmulatedV4l2 emulator;
  ScopedV4l2Syscalls installed;
};

V4l2StreamOptions Yuyv(std::uint32_t w = 320, std::uint32_t h = 240, double rate = 30) {
  V4l2StreamOptions o;
  o.pixelformat = V4L2_PIX_FMT_YUYV;
  o.width = w;
  o.height = h;
  o.rate_hz = rate;
  return o;
}


// Largest channel error at the cell centres of the emulator's 320 x 240 test pattern of frame k.
int WorstCellError(const Frame& frame, std::uint32_t k) {
  int worst = 0;
  for (std::uint32_t y = 8; y < 240; y += 16)
    for (std::uint32_t x = 8; x < 320; x += 16) {
      std::uint8_t bgr[3];
      EmulatedCellBgr(x, y, k, bgr);
      const std::uint8_t* p = &frame.pixels[(y * 320 + x) * 3];
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(p[c] - bgr[c]));
    }
  return worst;
}

TEST(V4l2Device, ReportsCapabilitiesFormatsAndControls) {
  EmulatedDeviceOptions cam;
  cam.card = "Test Cam";
  Fixture f(cam);
  auto device = V4l2Device::Open("/dev/video0");
  EXPECT_EQ(device->capabilities().driver, "meshsteer_emu");
  EXPECT_EQ(device->capabilities().card, "Test Cam");
  const auto names = device->capabilities().Names();
  EXPECT_NE(std::find(names.begin(), names.end(), "video_capture"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "streaming"), names.end());
  // device_caps, not the physical device's: the metadata bit is not this node's.
  EXPECT_EQ(std::find(names.begin(), names.end(), "meta_capture"), names.end());

  const auto formats = device->EnumerateFormats();
  ASSERT_EQ(formats.size(), 2u);
  EXPECT_EQ(FourccToString(formats[0].pixelformat), "MJPG");
  EXPECT_TRUE(formats[0].compressed);
  EXPECT_EQ(FourccToString(formats[1].pixelformat), "YUYV");
  ASSERT_EQ(formats[1].sizes.size(), 3u);
  EXPECT_EQ(formats[1].sizes[2].width, 1280u);
  EXPECT_EQ(formats[1].sizes[2].height, 720u);
  ASSERT_EQ(formats[1].sizes[2].intervals.size(), 2u);
  EXPECT_DOUBLE_EQ(formats[1].sizes[2].intervals[0].rate_hz(), 30.0);
  EXPECT_DOUBLE_EQ(formats[1].sizes[2].intervals[1].rate_hz(), 15.0);

  const auto controls = device->EnumerateControls();
  EXPECT_EQ(controls.size(), 8u);  // 10 minus the two control classes
  const auto exposure = std::find_if(controls.begin(), controls.end(), [](const V4l2Control& c) {
    return c.id == V4L2_CID_EXPOSURE_AUTO;
  });
  ASSERT_NE(exposure, controls.end());
  EXPECT_EQ(exposure->TypeName(), "menu");
  ASSERT_EQ(exposure->menu.size(), 2u);  // indices 0 and 2 are gaps
  EXPECT_EQ(exposure->menu[0].first, 1);
  EXPECT_EQ(exposure->menu[0].second, "Manual Mode");
  EXPECT_EQ(exposure->menu[1].first, 3);
  EXPECT_TRUE(exposure->has_current);
  EXPECT_EQ(exposure->current, 3);
  EXPECT_EQ(exposure->default_value, 3);
}

TEST(V4l2Device, NegotiationReportsWhatTheDriverSet) {
  Fixture f(EmulatedDeviceOptions{});
  auto device = V4l2Device::Open("/dev/video0");
  const V4l2Negotiated got = device->Negotiate(Yuyv(700, 500, 20));
  EXPECT_EQ(FourccToString(got.pixelformat), "YUYV");
  EXPECT_EQ(got.width, 640u);  // the nearest size the driver has
  EXPECT_EQ(got.height, 480u);
  EXPECT_EQ(got.bytes_per_line, 1280u);
  EXPECT_TRUE(got.rate_settable);
  EXPECT_DOUBLE_EQ(got.interval.rate_hz(), 15.0);  // nearest to 20 of {30, 15}
  // Default request: MJPG preferred, the driver's current size.
  const V4l2Negotiated def = device->Negotiate(V4l2StreamOptions());
  EXPECT_EQ(FourccToString(def.pixelformat), "MJPG");
  EXPECT_EQ(def.width, 640u);
}

TEST(V4l2Device, RefusesAFormatTheDeviceDoesNotOffer) {
  Fixture f(EmulatedDeviceOptions{});
  auto device = V4l2Device::Open("/dev/video0");
  V4l2StreamOptions o;
  o.pixelformat = ParseFourcc("H264");
  const std::string e = testing::InputErrorMessage([&] { device->Negotiate(o); });
  EXPECT_THAT(e, HasSubstr("/dev/video0"));
  EXPECT_THAT(e, HasSubstr("does not offer pixel format H264"));
  EXPECT_THAT(e, HasSubstr("MJPG YUYV"));
  EXPECT_THAT(testing::InputErrorMessage([] { ParseFourcc("TOOLONG"); }), HasSubstr("not a pixel format"));
  EXPECT_THAT(testing::InputErrorMessage([&] { device->Negotiate(Yuyv(320, 0)); }),
              HasSubstr("both width and height"));
}

TEST(V4l2Device, YuyvFramesComeBackInOrderWithExactContentAndTimestamps) {
  EmulatedDeviceOptions cam;
  cam.start_time_s = 1234.5;
  Fixture f(cam);
  {
    auto device = V4l2Device::Open("/dev/video0");
    device->Negotiate(Yuyv());
    device->StartStreaming();
    EXPECT_EQ(f.emulator.MappedBuffers(), 4);
    V4l2Frame frame;
    for (std::uint32_t k = 0; k < 12; ++k) {  // more frames than buffers: requeueing works
      const V4l2ReadResult r = device->Read(&frame);
      ASSERT_EQ(r.status, V4l2ReadStatus::kFrame) << r.message;
      EXPECT_EQ(frame.index, k);
      EXPECT_EQ(frame.sequence, k);
      EXPECT_EQ(frame.dropped_before, 0u);
      EXPECT_NEAR(frame.timestamp_s, 1234.5 + k / 30.0, 1e-6);
      EXPECT_TRUE(frame.data == EmulatedYuyv(320, 240, k)) << "frame " << k;
      EXPECT_EQ(frame.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK, V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC);
    }
    EXPECT_EQ(device->stats().frames, 12);
    EXPECT_EQ(device->stats().dropped, 0);
    EXPECT_TRUE(device->stats().timestamps_monotonic);
    EXPECT_EQ(device->stats().TimestampType(), "monotonic");
    device->StopStreaming();
    EXPECT_EQ(f.emulator.MappedBuffers(), 0);
  }
  EXPECT_EQ(f.emulator.OpenFiles(), 0);
}

TEST(V4l2Device, CountsDroppedFramesFromSequenceGapsExactly) {
  EmulatedDeviceOptions cam;
  cam.drop_sequences = {3, 4, 10};
  Fixture f(cam);
  auto device = V4l2Device::Open("/dev/video0");
  device->Negotiate(Yuyv());
  device->StartStreaming();
  const std::vector<std::uint32_t> want = {0, 1, 2, 5, 6, 7, 8, 9, 11, 12};
  const std::vector<std::uint32_t> gaps = {0, 0, 0, 2, 0, 0, 0, 0, 1, 0};
  V4l2Frame frame;
  for (std::size_t k = 0; k < want.size(); ++k) {
    ASSERT_EQ(device->Read(&frame).status, V4l2ReadStatus::kFrame);
    EXPECT_EQ(frame.sequence, want[k]);
    EXPECT_EQ(frame.dropped_before, gaps[k]);
    EXPECT_TRUE(frame.data == EmulatedYuyv(320, 240, want[k]));
  }
  EXPECT_EQ(device->stats().dropped, 3);
  EXPECT_EQ(device->stats().frames, 10);
}

TEST(V4l2Device, FramesLostToASlowReaderAreCountedAsTheDriverLostThem) {
  EmulatedDeviceOptions cam;
  cam.formats = {{V4L2_PIX_FMT_YUYV, "YUYV 4:2:2", {{64, 48}}, {100}}};
  cam.real_time = true;
  Fixture f(cam);
  auto device = V4l2Device::Open("/dev/video0");
  V4l2StreamOptions o = Yuyv(64, 48, 100);
  o.buffers = 2;
  device->Negotiate(o);
  device->StartStreaming();
  V4l2Frame frame;
  for (int k = 0; k < 20; ++k) {
    ASSERT_EQ(device->Read(&frame).status, V4l2ReadStatus::kFrame);
    // Content and timestamp belong to the sequence number the driver gave.
    EXPECT_TRUE(frame.data == EmulatedYuyv(64, 48, frame.sequence));
    EXPECT_NEAR(frame.timestamp_s, 5000.0 + frame.sequence / 100.0, 1e-6);
    // Twice, hold on for 4.5 frame periods with 2 buffers: at least 2 frames find no buffer.
    if (k == 5 || k == 12) std::this_thread::sleep_for(std::chrono::milliseconds(45));
  }
  EXPECT_GE(f.emulator.FramesOverrun("/dev/video0"), 4);
  EXPECT_EQ(device->stats().dropped, f.emulator.FramesOverrun("/dev/video0"));
  EXPECT_EQ(device->stats().frames, 20);
}

TEST(V4l2Device, UnplugMidStreamKeepsTheFramesBeforeAndSaysWhere) {
  EmulatedDeviceOptions cam;
  cam.disconnect_after_frames = 7;
  Fixture f(cam);
  auto device = V4l2Device::Open("/dev/video0");
  device->Negotiate(Yuyv());
  device->StartStreaming();
  V4l2Frame frame;
  int frames = 0;
  V4l2ReadResult r;
  while ((r = device->Read(&frame)).status == V4l2ReadStatus::kFrame) {
    EXPECT_TRUE(frame.data == EmulatedYuyv(320, 240, static_cast<std::uint32_t>(frames)));
    ++frames;
    ASSERT_LT(frames, 100);
  }
  EXPECT_EQ(frames, 7);
  EXPECT_EQ(r.status, V4l2ReadStatus::kDisconnected);
  EXPECT_THAT(r.message, HasSubstr("/dev/video0"));
  EXPECT_THAT(r.message, HasSubstr("after frame 7"));
  EXPECT_THAT(r.message, HasSubstr("No such device"));
  EXPECT_EQ(device->Read(&frame).status, V4l2ReadStatus::kDisconnected);  // stays stopped
  device.reset();
  EXPECT_EQ(f.emulator.MappedBuffers(), 0);
  EXPECT_EQ(f.emulator.OpenFiles(), 0);
  // The node is gone: opening it again says so.
  EXPECT_THAT(testing::InputErrorMessage([] { V4l2Device::Open("/dev/video0"); }), HasSubstr("no such camera device"));
}

TEST(V4l2Device, RetriesEintrAndWaitsOnEagain) {
  EmulatedDeviceOptions cam;
  cam.eintr_every = 3;
  cam.eagain_every = 2;
  Fixture f(cam);
  auto device = V4l2Device::Open("/dev/video0");
  device->Negotiate(Yuyv());
  device->StartStreaming();
  V4l2Frame frame;
  for (std::uint32_t k = 0; k < 10; ++k) {
    ASSERT_EQ(device->Read(&frame).status, V4l2ReadStatus::kFrame);
    EXPECT_EQ(frame.sequence, k);
    EXPECT_TRUE(frame.data == EmulatedYuyv(320, 240, k));
  }
  EXPECT_GT(f.emulator.EintrInjected(), 5);
  EXPECT_EQ(f.emulator.EagainInjected(), 5);
}

TEST(V4l2Device, StallEndsWithATimeout) {
  EmulatedDeviceOptions cam;
  cam.stall_after_frames = 3;
  Fixture f(cam);
  auto device = V4l2Device::Open("/dev/video0");
  V4l2StreamOptions o = Yuyv();
  o.timeout_ms = 50;
  device->Negotiate(o);
  device->StartStreaming();
  V4l2Frame frame;
  for (int k = 0; k < 3; ++k) ASSERT_EQ(device->Read(&frame).status, V4l2ReadStatus::kFrame);
  const V4l2ReadResult r = device->Read(&frame);
  EXPECT_EQ(r.status, V4l2ReadStatus::kTimeout);
  EXPECT_THAT(r.message, HasSubstr("no frame within 50 ms after frame 3"));
}

TEST(V4l2Device, LocksExposureFocusAndWhiteBalance) {
  Fixture f(EmulatedDeviceOptions{});
  auto device = V4l2Device::Open("/dev/video0");
  const auto locks = device->LockControls(V4l2StreamOptions());
  ASSERT_EQ(locks.size(), 3u);
  for (const auto& l : locks) {
    EXPECT_TRUE(l.present) << l.what;
    EXPECT_TRUE(l.locked) << l.what << ": " << l.message;
  }
  EXPECT_EQ(f.emulator.ControlValue("/dev/video0", V4L2_CID_EXPOSURE_AUTO), V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(f.emulator.ControlValue("/dev/video0", V4L2_CID_EXPOSURE_AUTO_PRIORITY), 0);
  EXPECT_EQ(f.emulator.ControlValue("/dev/video0", V4L2_CID_FOCUS_AUTO), 0);
  EXPECT_EQ(f.emulator.ControlValue("/dev/video0", V4L2_CID_AUTO_WHITE_BALANCE), 0);
  EXPECT_THAT(locks[0].message, HasSubstr("'Auto Exposure' 3 -> 1 (manual)"));
  EXPECT_EQ(f.emulator.ControlValue("/dev/video0", V4L2_CID_BRIGHTNESS), 128);  // untouched
}

// --exposure-ms: set in manual mode, in the driver's 100 us units, clamped to its range.
TEST(V4l2Device, SetsTheExposureTimeInManualMode) {
  Fixture f(EmulatedDeviceOptions{});
  auto device = V4l2Device::Open("/dev/video0");
  V4l2StreamOptions o;
  o.exposure_ms = 2.5;
  auto locks = device->LockControls(o);
  ASSERT_EQ(locks.size(), 4u);
  EXPECT_EQ(locks[1].what, "exposure_time");
  EXPECT_TRUE(locks[1].locked) << locks[1].message;
  EXPECT_EQ(f.emulator.ControlValue("/dev/video0", V4L2_CID_EXPOSURE_AUTO), V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(f.emulator.ControlValue("/dev/video0", V4L2_CID_EXPOSURE_ABSOLUTE), 25);
  EXPECT_THAT(locks[1].message, HasSubstr("'Exposure Time, Absolute' 25.0 ms -> 2.5 ms"));
  o.exposure_ms = 0.1;  // below the emulated device's 0.3 ms
  locks = device->LockControls(o);
  EXPECT_EQ(f.emulator.ControlValue("/dev/video0", V4L2_CID_EXPOSURE_ABSOLUTE), 3);
  EXPECT_THAT(locks[1].message, HasSubstr("asked 0.1 ms; the device takes 0.3 ms to 204.7 ms"));
  // Out of range, or without the lock: refused before anything is set.
  o.exposure_ms = -1;
  EXPECT_THAT(testing::InputErrorMessage([&] { o.Check(); }), HasSubstr("--exposure-ms"));
  o.exposure_ms = 4;
  o.lock_exposure = false;
  EXPECT_THAT(testing::InputErrorMessage([&] { o.Check(); }), HasSubstr("needs the exposure locked"));
}

TEST(V4l2Device, ReportsAbsentControlsWithoutFailing) {
  EmulatedDeviceOptions cam;
  cam.controls = {
      {V4L2_CID_BRIGHTNESS, "Brightness", V4L2_CTRL_TYPE_INTEGER, 0, 255, 1, 128, 100, 0, {}}};
  Fixture f(cam);
  auto device = V4l2Device::Open("/dev/video0");
  const auto locks = device->LockControls(V4l2StreamOptions());
  ASSERT_EQ(locks.size(), 3u);
  for (const auto& l : locks) {
    EXPECT_FALSE(l.present);
    EXPECT_FALSE(l.locked);
    EXPECT_THAT(l.message, HasSubstr("no automatic " + l.what));
  }
  const auto controls = device->EnumerateControls();
  ASSERT_EQ(controls.size(), 1u);
  EXPECT_EQ(controls[0].current, 100);
}

TEST(V4l2Device, ClearErrorsForMissingBusyAndNonCaptureDevices) {
  EmulatedDeviceOptions meta;
  meta.path = "/dev/video1";
  meta.video_capture = false;
  Fixture f(EmulatedDeviceOptions{});
  f.emulator.AddDevice(meta);
  EXPECT_EQ(testing::InputErrorMessage([] { V4l2Device::Open("/dev/video9"); }),
            "/dev/video9: no such camera device (is it plugged in?)");
  EXPECT_THAT(testing::InputErrorMessage([] { V4l2Device::Open("/dev/video1"); }),
              HasSubstr("/dev/video1: not a video capture device"));
  auto first = V4l2Device::Open("/dev/video0");
  first->Negotiate(Yuyv());
  first->StartStreaming();
  auto second = V4l2Device::Open("/dev/video0");  // opening twice is allowed, streaming is not
  EXPECT_THAT(testing::InputErrorMessage([&] { second->Negotiate(Yuyv()); }),
              HasSubstr("/dev/video0: the camera is busy"));
  EXPECT_THAT(testing::InputErrorMessage([&] { second->StartStreaming(); }), HasSubstr("busy"));
  V4l2Frame frame;
  EXPECT_EQ(first->Read(&frame).status, V4l2ReadStatus::kFrame);  // the first stream is unharmed
}

TEST(V4l2Device, CopyTimestampsAndJitterAreReported) {
  EmulatedDeviceOptions cam;
  cam.timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_COPY;
  cam.jitter_s = 0.03;  // about a period at 30 Hz: some timestamps go backwards
  cam.seed = 3;
  Fixture f(cam);
  auto device = V4l2Device::Open("/dev/video0");
  device->Negotiate(Yuyv());
  device->StartStreaming();
  V4l2Frame frame;
  bool backwards = false;
  double prev = -1;
  for (int k = 0; k < 40; ++k) {
    ASSERT_EQ(device->Read(&frame).status, V4l2ReadStatus::kFrame);
    if (k > 0 && frame.timestamp_s < prev) backwards = true;
    prev = frame.timestamp_s;
  }
  EXPECT_EQ(device->stats().TimestampType(), "copy");
  EXPECT_TRUE(backwards);  // 40 draws with 0.03 s jitter at 0.033 s spacing
  EXPECT_FALSE(device->stats().timestamps_monotonic);
}

// The FrameSource on top: YUYV and MJPEG to BGR with the pattern's values.
TEST(V4l2FrameSource, YuyvBecomesGreyBgrOfTheLuma) {
  Fixture f(EmulatedDeviceOptions{});
  auto source = OpenV4l2FrameSource("/dev/video0", Yuyv());
  EXPECT_EQ(source->width(), 320);
  EXPECT_DOUBLE_EQ(source->rate_hz(), 30.0);
  Frame frame;
  for (std::uint32_t k = 0; k < 3; ++k) {
    ASSERT_TRUE(source->Next(&frame));
    ASSERT_EQ(frame.width, 320);
    ASSERT_EQ(frame.height, 240);
    int worst = 0;
    for (std::uint32_t y = 0; y < 240; y += 7)
      for (std::uint32_t x = 0; x < 320; x += 5) {
        // BT.601 video range, as OpenCV converts YUYV: grey = 1.164 (Y - 16), clipped.
        const int want =
            std::clamp(static_cast<int>(std::lround(1.164 * (EmulatedLuma(x, y, k) - 16))), 0, 255);
        const std::uint8_t* p = &frame.pixels[(y * 320 + x) * 3];
        for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(p[c] - want));
      }
    EXPECT_LE(worst, 2) << "frame " << k;
  }
}

TEST(V4l2FrameSource, MjpegDecodesAndTruncatedFramesAreSkippedAndCounted) {
  EmulatedDeviceOptions cam;
  cam.truncate_sequences = {2};
  Fixture f(cam);
  V4l2StreamOptions o;
  o.pixelformat = V4L2_PIX_FMT_MJPEG;
  o.width = 320;
  o.height = 240;
  auto source = OpenFrameSource("/dev/video0");  // through the generic opener (MJPG by default)
  ASSERT_EQ(source->width(), 320);               // the emulated driver starts at its first size
  source.reset();
  auto mjpg = OpenV4l2FrameSource("/dev/video0", o);
  Frame frame;
  const std::vector<std::uint32_t> want = {0, 1, 3, 4};
  for (std::uint32_t k : want) {
    ASSERT_TRUE(mjpg->Next(&frame));
    EXPECT_EQ(mjpg->last_sequence(), k);
    EXPECT_LE(WorstCellError(frame, k), 12) << "sequence " << k;
  }
  EXPECT_EQ(mjpg->undecodable_frames(), 1);
}

TEST(V4l2FrameSource, MjpegWithoutHuffmanTablesDecodes) {
  EmulatedDeviceOptions cam;
  cam.jpeg_without_huffman_tables = true;
  Fixture f(cam);
  V4l2StreamOptions o;
  o.pixelformat = V4L2_PIX_FMT_MJPEG;
  auto source = OpenV4l2FrameSource("/dev/video0", o);
  Frame frame;
  for (std::uint32_t k = 0; k < 2; ++k) {
    ASSERT_TRUE(source->Next(&frame));
    const auto with = EmulatedJpeg(320, 240, k, 95), without = EmulatedJpeg(320, 240, k, 95, true);
    EXPECT_LT(without.size(), with.size());  // the DHT segments are really gone
    EXPECT_LE(WorstCellError(frame, k), 12) << "sequence " << k;
  }
  EXPECT_EQ(source->undecodable_frames(), 0);
}

TEST(V4l2FrameSource, EndsWithTheUnplugMessage) {
  EmulatedDeviceOptions cam;
  cam.disconnect_after_frames = 4;
  Fixture f(cam);
  auto source = OpenV4l2FrameSource("/dev/video0", Yuyv());
  Frame frame;
  int n = 0;
  while (source->Next(&frame)) ++n;
  EXPECT_EQ(n, 4);
  EXPECT_THAT(source->end_message(), HasSubstr("/dev/video0: the camera stopped"));
  EXPECT_THAT(source->end_message(), HasSubstr("after frame 4"));
}

}  // namespace
}  // namespace meshsteer::capture
