// `meshsteer cameras` and `meshsteer record` end to end against the emulated V4L2 device (the
// real device code behind the syscall seam): listings, takes whose videos read back through
// OpenFrameSource with the frames the emulator sent, drops and corrupt payloads counted, an
// unplug mid-recording, SIGTERM (clean stop) and SIGKILL (files still readable) of a child.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <linux/videodev2.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <sstream>
#include <thread>

#include "apps/commands.h"
#include "core/error.h"
#include "tests/testing/testing.h"
#include "vision/capture/emulated_v4l2.h"
#include "vision/capture/frame_source.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;
using capture::EmulatedDeviceOptions;
using capture::EmulatedV4l2;
using capture::ScopedV4l2Syscalls;
using ::testing::HasSubstr;

struct CsvRow {
  long long frame = 0, video_frame = 0;
  unsigned sequence = 0;
  double kernel_t = 0, wall_t = 0;
  long long bytes = 0;
  unsigned dropped_before = 0;
  std::string status;
};

std::vector<CsvRow> ReadCsv(const fs::path& path) {
  std::vector<CsvRow> rows;
  std::istringstream in(testing::ReadTextFile(path));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line,
            "frame,video_frame,sequence,kernel_timestamp_s,wall_clock_s,bytes,dropped_before,flags,"
            "status");
  while (std::getline(in, line)) {
    CsvRow r;
    char flags[32], status[64];
    if (std::sscanf(line.c_str(), "%lld,%lld,%u,%lf,%lf,%lld,%u,%31[^,],%63s", &r.frame,
                    &r.video_frame, &r.sequence, &r.kernel_t, &r.wall_t, &r.bytes,
                    &r.dropped_before, flags, status) != 9) {
      ADD_FAILURE() << path << ": bad line '" << line << "'";
      continue;
    }
    r.status = status;
    rows.push_back(r);
  }
  return rows;
}

// Largest channel difference of a decoded frame from the emulator's MJPEG cells of `sequence`.
int MjpegError(const capture::Frame& frame, std::uint32_t sequence) {
  int worst = 0;
  for (int y = 8; y < frame.height; y += 16)
    for (int x = 8; x < frame.width; x += 16) {
      std::uint8_t bgr[3];
      capture::EmulatedCellBgr(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y),
                               sequence, bgr);
      const std::uint8_t* p = &frame.pixels[(static_cast<std::size_t>(y) * frame.width + x) * 3];
      for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(p[c] - bgr[c]));
    }
  return worst;
}

// Reads a take's video; checks every frame against the CSV's sequence; returns the frame count.
int CheckVideoAgainstCsv(const fs::path& video, const std::vector<CsvRow>& rows) {
  std::vector<std::uint32_t> sequences;  // by video frame
  for (const auto& r : rows)
    if (r.video_frame >= 0) {
      EXPECT_EQ(r.video_frame, static_cast<long long>(sequences.size()));
      sequences.push_back(r.sequence);
    }
  auto source = capture::OpenFrameSource(video.string());
  capture::Frame frame;
  int n = 0;
  while (source->Next(&frame)) {
    if (n < static_cast<int>(sequences.size())) {
      EXPECT_LE(MjpegError(frame, sequences[n]), 12) << video << " frame " << n;
    }
    ++n;
  }
  return n;
}

RecordOptions Record(const fs::path& take, std::vector<std::string> cameras, std::int64_t frames) {
  RecordOptions o;
  o.cameras = std::move(cameras);
  o.output = take.string();
  o.size = "160x96";
  o.frames = frames;
  o.progress = false;
  return o;
}

std::vector<capture::EmulatedFormat> SmallFormats(std::uint32_t rate = 30) {
  return {{V4L2_PIX_FMT_MJPEG, "Motion-JPEG", {{160, 96}, {320, 240}}, {rate}},
          {V4L2_PIX_FMT_YUYV, "YUYV 4:2:2", {{160, 96}, {320, 240}}, {rate}}};
}

TEST(CamerasCommand, ListsDevicesFormatsAndControls) {
  EmulatedV4l2 emulator;
  emulator.AddDevice(EmulatedDeviceOptions{});
  EmulatedDeviceOptions meta;
  meta.path = "/dev/video1";
  meta.video_capture = false;
  emulator.AddDevice(meta);
  ScopedV4l2Syscalls installed(&emulator);
  std::ostringstream out;
  EXPECT_EQ(RunCameras(CamerasOptions(), out), 0);
  const std::string s = out.str();
  EXPECT_THAT(s, HasSubstr("/dev/video0: meshsteer emulated camera (driver meshsteer_emu, bus "
                           "platform:emulated, version 6.1.0)"));
  EXPECT_THAT(s, HasSubstr("capabilities: video_capture ext_pix_format streaming"));
  EXPECT_THAT(s, HasSubstr("MJPG (Motion-JPEG, compressed): 320x240 @ 30 15 Hz; 640x480 @ 30 15 "
                           "Hz; 1280x720 @ 30 15 Hz"));
  EXPECT_THAT(s, HasSubstr("YUYV (YUYV 4:2:2): 320x240"));
  EXPECT_THAT(s, HasSubstr("default 3, current 3: 1=Manual Mode 3=Aperture Priority Mode"));
  EXPECT_THAT(s, HasSubstr("Brightness"));
  EXPECT_THAT(s, HasSubstr("[inactive]"));
  EXPECT_THAT(s, HasSubstr("/dev/video1: not a video capture device"));
}

TEST(CamerasCommand, SaysSoWhenThereIsNoCamera) {
  EmulatedV4l2 emulator;  // no devices
  ScopedV4l2Syscalls installed(&emulator);
  std::ostringstream out;
  ::testing::internal::CaptureStderr();
  EXPECT_EQ(RunCameras(CamerasOptions(), out), 1);
  EXPECT_THAT(::testing::internal::GetCapturedStderr(), HasSubstr("no V4L2 device found"));
}

TEST(RecordCommand, TwoCamerasGiveReadableVideosAndTimestampsWithDropsCounted) {
  testing::TempDir dir;
  EmulatedV4l2 emulator;
  EmulatedDeviceOptions a;
  a.formats = SmallFormats();
  EmulatedDeviceOptions b = a;
  b.path = "/dev/video2";
  b.drop_sequences = {4, 5, 6};
  b.start_time_s = 7000.0;
  emulator.AddDevice(a);
  emulator.AddDevice(b);
  ScopedV4l2Syscalls installed(&emulator);
  const fs::path take = dir / "take";
  std::ostringstream out;
  ASSERT_EQ(RunRecord(Record(take, {"/dev/video0", "/dev/video2"}, 20), out), 0) << out.str();
  const std::string s = out.str();
  EXPECT_THAT(s, HasSubstr("cam0: /dev/video0 meshsteer emulated camera: MJPG 160x96 @ 30.00 Hz"));
  EXPECT_THAT(s, HasSubstr("exposure: 'Auto Exposure' 3 -> 1 (manual)"));
  EXPECT_THAT(
      s,
      HasSubstr(
          "cam0 (/dev/video0): 20 frames in cam0.avi, 0.63 s, 30.00 frames/s measured; dropped 0"));
  EXPECT_THAT(s, HasSubstr("cam1 (/dev/video2): 20 frames in cam1.avi"));
  EXPECT_THAT(s, HasSubstr("dropped 3 (sequence gaps)"));

  for (int c = 0; c < 2; ++c) {
    const auto rows = ReadCsv(take / ("cam" + std::to_string(c) + ".csv"));
    ASSERT_EQ(rows.size(), 20u);
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const unsigned want =
          c == 0 || k < 4 ? static_cast<unsigned>(k) : static_cast<unsigned>(k + 3);
      EXPECT_EQ(rows[k].sequence, want);
      EXPECT_EQ(rows[k].dropped_before, c == 1 && k == 4 ? 3u : 0u);
      EXPECT_EQ(rows[k].status, "ok");
      EXPECT_NEAR(rows[k].kernel_t, (c == 0 ? 5000.0 : 7000.0) + want / 30.0, 1e-6);
      EXPECT_GT(rows[k].bytes, 100);
    }
    EXPECT_EQ(CheckVideoAgainstCsv(take / ("cam" + std::to_string(c) + ".avi"), rows), 20);
  }
  const std::string info = testing::ReadTextFile(take / "take.txt");
  EXPECT_THAT(info, HasSubstr("status: complete"));
  EXPECT_THAT(info, HasSubstr("cam1.dropped: 3"));
  EXPECT_THAT(info, HasSubstr("cam0.frames: 20"));
  EXPECT_THAT(info, HasSubstr("cam1.timestamp_type: monotonic"));
  // The take exists now: refused without --force, replaced with it.
  EXPECT_THAT(testing::InputErrorMessage([&] { RunRecord(Record(take, {"/dev/video0"}, 3), out); }),
              HasSubstr("use --force"));
  RecordOptions again = Record(take, {"/dev/video0"}, 3);
  again.force = true;
  EXPECT_EQ(RunRecord(again, out), 0);
  EXPECT_FALSE(fs::exists(take / "cam1.avi"));  // the old take's second camera went with it
  EXPECT_EQ(ReadCsv(take / "cam0.csv").size(), 3u);
}

TEST(RecordCommand, UnplugMidRecordingKeepsEveryFrameDeliveredBefore) {
  testing::TempDir dir;
  EmulatedV4l2 emulator;
  EmulatedDeviceOptions a;
  a.formats = SmallFormats();
  a.disconnect_after_frames = 12;
  EmulatedDeviceOptions b = a;
  b.path = "/dev/video2";
  b.disconnect_after_frames = -1;
  emulator.AddDevice(a);
  emulator.AddDevice(b);
  ScopedV4l2Syscalls installed(&emulator);
  const fs::path take = dir / "take";
  std::ostringstream out;
  ::testing::internal::CaptureStderr();
  EXPECT_EQ(RunRecord(Record(take, {"/dev/video0", "/dev/video2"}, 30), out), 2);
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_THAT(err, HasSubstr("cam0 stopped: /dev/video0: the camera stopped"));
  EXPECT_THAT(err, HasSubstr("after frame 12"));
  EXPECT_THAT(out.str(), HasSubstr("stopped early: /dev/video0"));
  EXPECT_EQ(emulator.FramesDelivered("/dev/video0"), 12);
  const auto rows0 = ReadCsv(take / "cam0.csv");
  EXPECT_EQ(rows0.size(), 12u);
  EXPECT_EQ(CheckVideoAgainstCsv(take / "cam0.avi", rows0), 12);
  const auto rows1 = ReadCsv(take / "cam1.csv");  // the other camera went on to the end
  EXPECT_EQ(rows1.size(), 30u);
  EXPECT_EQ(CheckVideoAgainstCsv(take / "cam1.avi", rows1), 30);
  const std::string info = testing::ReadTextFile(take / "take.txt");
  EXPECT_THAT(info, HasSubstr("status: camera stopped early"));
  EXPECT_THAT(info, HasSubstr("cam0.end: /dev/video0: the camera stopped"));
  EXPECT_THAT(info, HasSubstr("cam1.end: ok"));
}

TEST(RecordCommand, AStalledCameraStopsWithAMessageAndItsFramesKept) {
  testing::TempDir dir;
  EmulatedV4l2 emulator;
  EmulatedDeviceOptions a;
  a.formats = SmallFormats();
  a.stall_after_frames = 6;
  emulator.AddDevice(a);
  ScopedV4l2Syscalls installed(&emulator);
  const fs::path take = dir / "take";
  RecordOptions o = Record(take, {"/dev/video0"}, 20);
  o.timeout_ms = 50;
  std::ostringstream out;
  ::testing::internal::CaptureStderr();
  EXPECT_EQ(RunRecord(o, out), 2);
  EXPECT_THAT(::testing::internal::GetCapturedStderr(),
              HasSubstr("cam0 stopped: /dev/video0: no frame within 50 ms after frame 6"));
  const auto rows = ReadCsv(take / "cam0.csv");
  EXPECT_EQ(rows.size(), 6u);
  EXPECT_EQ(CheckVideoAgainstCsv(take / "cam0.avi", rows), 6);
  EXPECT_THAT(testing::ReadTextFile(take / "take.txt"), HasSubstr("cam0.frames: 6\n"));
}

TEST(RecordCommand, CorruptMjpegIsCountedAndLeftOutOfTheVideo) {
  testing::TempDir dir;
  EmulatedV4l2 emulator;
  EmulatedDeviceOptions a;
  a.formats = SmallFormats();
  a.truncate_sequences = {3};
  a.jpeg_without_huffman_tables =
      true;  // as many webcams send it: FFmpeg reads the take all the same
  emulator.AddDevice(a);
  ScopedV4l2Syscalls installed(&emulator);
  const fs::path take = dir / "take";
  std::ostringstream out;
  ::testing::internal::CaptureStderr();
  EXPECT_EQ(RunRecord(Record(take, {"/dev/video0"}, 10), out), 0);
  EXPECT_THAT(::testing::internal::GetCapturedStderr(),
              HasSubstr("frame 3: corrupt_truncated payload, not stored"));
  EXPECT_THAT(out.str(), HasSubstr("9 frames in cam0.avi"));
  EXPECT_THAT(out.str(), HasSubstr("corrupt 1"));
  const auto rows = ReadCsv(take / "cam0.csv");
  ASSERT_EQ(rows.size(), 10u);
  EXPECT_EQ(rows[3].status, "corrupt_truncated");
  EXPECT_EQ(rows[3].video_frame, -1);
  EXPECT_EQ(rows[4].video_frame, 3);
  EXPECT_EQ(CheckVideoAgainstCsv(take / "cam0.avi", rows), 9);
}

// One emulated camera, /dev/video0 with the small formats, for the test's lifetime.
struct OneCamera {
  OneCamera() {
    EmulatedDeviceOptions a;
    a.formats = SmallFormats();
    emulator.AddDevice(a);
  }
  testing::TempDir dir;
  EmulatedV4l2 emulator;
  ScopedV4l2Syscalls installed{&emulator};
};

TEST(RecordCommand, YuyvIsStoredRawAndReadsBack) {
  OneCamera cam;
  const fs::path& dir = cam.dir.path();
  const fs::path take = dir / "take";
  RecordOptions o = Record(take, {"/dev/video0"}, 5);
  o.format = "yuyv";
  std::ostringstream out;
  ASSERT_EQ(RunRecord(o, out), 0);
  auto source = capture::OpenFrameSource((take / "cam0.avi").string());
  capture::Frame frame;
  for (std::uint32_t k = 0; k < 5; ++k) {
    ASSERT_TRUE(source->Next(&frame));
    int worst = 0;
    for (std::uint32_t y = 0; y < 96; y += 3)
      for (std::uint32_t x = 0; x < 160; x += 3) {
        const int want = std::clamp(
            static_cast<int>(std::lround(1.164 * (capture::EmulatedLuma(x, y, k) - 16))), 0, 255);
        worst = std::max(worst, std::abs(frame.pixels[(y * 160 + x) * 3 + 1] - want));
      }
    EXPECT_LE(worst, 3) << "frame " << k;
  }
  EXPECT_FALSE(source->Next(&frame));
}

TEST(RecordCommand, ClearErrorsForBadRequests) {
  testing::TempDir dir;
  EmulatedV4l2 emulator;
  EmulatedDeviceOptions a;
  a.formats = {SmallFormats()[0]};  // MJPG only
  emulator.AddDevice(a);
  ScopedV4l2Syscalls installed(&emulator);
  std::ostringstream out;
  EXPECT_EQ(testing::InputErrorMessage([&] { RunRecord(Record(dir / "t", {"/dev/video7"}, 5), out); }),
            "/dev/video7: no such camera device (is it plugged in?)");
  RecordOptions o = Record(dir / "t", {"/dev/video0"}, 5);
  o.format = "yuyv";
  EXPECT_THAT(
      testing::InputErrorMessage([&] { RunRecord(o, out); }),
      HasSubstr("/dev/video0: the device does not offer pixel format YUYV (it offers: MJPG)"));
  o.format = "h264";
  EXPECT_THAT(testing::InputErrorMessage([&] { RunRecord(o, out); }),
              HasSubstr("--format: 'h264' (expected mjpg or yuyv)"));
  o = Record(dir / "t", {"/dev/video0", "/dev/video0"}, 5);
  EXPECT_THAT(testing::InputErrorMessage([&] { RunRecord(o, out); }), HasSubstr("given twice"));
  o = Record(dir / "t", {"/dev/video0"}, 5);
  o.size = "1280by720";
  EXPECT_THAT(testing::InputErrorMessage([&] { RunRecord(o, out); }), HasSubstr("not WIDTHxHEIGHT"));
  o = Record(dir / "t", {"/dev/video0"}, 5);
  o.exposure_ms = 4;
  o.lock_controls = false;
  EXPECT_THAT(testing::InputErrorMessage([&] { RunRecord(o, out); }),
              HasSubstr("--exposure-ms: needs the exposure locked"));
  EXPECT_FALSE(fs::exists(dir / "t"));  // nothing written for a refused request
}

TEST(RecordCommand, SetsTheExposureTimeAndSaysSo) {
  OneCamera cam;
  const fs::path& dir = cam.dir.path();
  RecordOptions o = Record(dir / "take", {"/dev/video0"}, 3);
  o.exposure_ms = 4;
  std::ostringstream out;
  ASSERT_EQ(RunRecord(o, out), 0) << out.str();
  EXPECT_THAT(out.str(), HasSubstr("exposure_time: 'Exposure Time, Absolute' 25.0 ms -> 4.0 ms"));
  EXPECT_EQ(cam.emulator.ControlValue("/dev/video0", V4L2_CID_EXPOSURE_ABSOLUTE), 40);
  EXPECT_THAT(testing::ReadTextFile(dir / "take" / "take.txt"),
              HasSubstr("cam0.lock.exposure_time: 'Exposure Time, Absolute' 25.0 ms -> 4.0 ms"));
}

// A child records from a real-time emulated camera until the parent signals it. If a check
// fails before the child was reaped, the destructor kills it (no recorder is left running).
struct Child {
  pid_t pid = -1;
  fs::path take;
  Child() = default;
  Child(Child&& o) noexcept : pid(o.pid), take(std::move(o.take)) { o.pid = -1; }
  Child(const Child&) = delete;
  ~Child() {
    if (pid > 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
  // Sends `signal_number` and reaps the child; returns the wait status.
  int Signal(int signal_number) {
    kill(pid, signal_number);
    int status = 0;
    const pid_t r = waitpid(pid, &status, 0);
    EXPECT_EQ(r, pid);
    pid = -1;
    return status;
  }
};

Child StartRecordingChild(const fs::path& take) {
  Child c;
  c.take = take;
  c.pid = fork();
  if (c.pid == 0) {
    EmulatedV4l2 emulator;
    EmulatedDeviceOptions a;
    a.formats = SmallFormats(50);
    a.real_time = true;
    emulator.AddDevice(a);
    EmulatedDeviceOptions b = a;
    b.path = "/dev/video2";
    emulator.AddDevice(b);
    SetV4l2Syscalls(&emulator);
    RecordOptions o = Record(take, {"/dev/video0", "/dev/video2"}, 0);  // until a signal
    std::ostringstream out;
    int status = 70;
    try {
      status = RunRecord(o, out);
    } catch (...) {
    }
    _exit(status);
  }
  return c;
}

// Waits until both CSVs hold at least `rows` frames (10 s at most).
bool WaitForRows(const fs::path& take, int rows) {
  for (int i = 0; i < 500; ++i) {
    if (testing::CountLines(testing::ReadTextFile(take / "cam0.csv")) > rows &&
        testing::CountLines(testing::ReadTextFile(take / "cam1.csv")) > rows)
      return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

TEST(RecordCommand, SigtermStopsCleanlyWithEveryFrameStored) {
  testing::TempDir dir;
  Child child = StartRecordingChild(dir / "take");
  ASSERT_GT(child.pid, 0);
  ASSERT_TRUE(WaitForRows(child.take, 10));
  const int status = child.Signal(SIGTERM);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const std::string info = testing::ReadTextFile(child.take / "take.txt");
  EXPECT_THAT(info, HasSubstr("status: stopped by SIGTERM"));
  for (int c = 0; c < 2; ++c) {
    const std::string cam = "cam" + std::to_string(c);
    const auto rows = ReadCsv(child.take / (cam + ".csv"));
    EXPECT_GE(rows.size(), 10u);
    EXPECT_THAT(info, HasSubstr(cam + ".frames: " + std::to_string(rows.size()) + "\n"));
    EXPECT_EQ(CheckVideoAgainstCsv(child.take / (cam + ".avi"), rows),
              static_cast<int>(rows.size()));
  }
}

TEST(RecordCommand, SigkillLeavesReadableFiles) {
  testing::TempDir dir;
  Child child = StartRecordingChild(dir / "take");
  ASSERT_GT(child.pid, 0);
  ASSERT_TRUE(WaitForRows(child.take, 10));
  const int status = child.Signal(SIGKILL);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_THAT(testing::ReadTextFile(child.take / "take.txt"), HasSubstr("status: recording"));
  for (int c = 0; c < 2; ++c) {
    const std::string cam = "cam" + std::to_string(c);
    const auto rows = ReadCsv(child.take / (cam + ".csv"));
    ASSERT_GE(rows.size(), 10u);
    // The video chunk is written before its CSV line: the video holds every listed frame and at
    // most the one after it.
    const int frames = CheckVideoAgainstCsv(child.take / (cam + ".avi"), rows);
    EXPECT_GE(frames, static_cast<int>(rows.size()));
    EXPECT_LE(frames, static_cast<int>(rows.size()) + 1);
  }
}

TEST(RecordCommand, TheProgramSaysWhenTheCameraIsMissing) {
  testing::TempDir dir;
  const auto r =
      testing::RunProgram(dir.path(), std::string("'") + MESHSTEER_BINARY +
                                          "' record --camera /dev/video_missing_for_test -o '" +
                                          (dir / "take").string() + "' --frames 3");
  EXPECT_EQ(r.status, 1);
  EXPECT_THAT(r.err, HasSubstr("/dev/video_missing_for_test: no such camera device"));
  const auto c = testing::RunProgram(
      dir.path(), std::string("'") + MESHSTEER_BINARY + "' cameras /dev/video_missing_for_test");
  EXPECT_EQ(c.status, 1);
  EXPECT_THAT(c.out, HasSubstr("/dev/video_missing_for_test: no such camera device"));
}

}  // namespace
}  // namespace meshsteer
