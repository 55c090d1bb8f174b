// meshsteer_vivid_loop: runs inside the kernel-tier VM (docs/capture.md, "Kernel tier"). Sends one
// YUYV frame through vivid's HDMI video output, which vivid's "Loop Video" control copies into its
// HDMI capture input, and captures it back through meshsteer's V4L2 capture code (V4l2Device), so a
// host-rendered marker frame crosses the real kernel driver both ways. Writes the Y plane of the
// last captured frame to OUT.y and prints key=value lines (loop_*).
//
//   meshsteer_vivid_loop --capture /dev/video0 --frame IN.yuyv --size WxH [--frames N] --out OUT.y
//
// The output node is the vivid node with V4L2_CAP_VIDEO_OUTPUT. Exit status 0 when N frames came
// back and at least half of them hold exactly the Y plane that was sent; 1 otherwise. (vivid
// shows its test pattern instead when the output queue runs dry for a frame, which a loaded
// machine can cause; those frames are counted as loop_frames_test_pattern, not failed.) OUT.y is
// the last frame that matched, else the last frame.
#include <fcntl.h>
#include <linux/v4l2-dv-timings.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "vision/capture/v4l2_device.h"

namespace {

[[noreturn]] void Fail(const std::string& what) {
  throw std::runtime_error(what +
                           (errno ? std::string(": ") + std::strerror(errno) : std::string()));
}

int Ioctl(int fd, unsigned long request, void* arg) {
  int r;
  do r = ioctl(fd, request, arg);
  while (r == -1 && errno == EINTR);
  return r;
}

// The index of the first input (output) whose name starts with "HDMI".
int FindHdmi(int fd, bool output) {
  for (std::uint32_t i = 0; i < 16; ++i) {
    if (output) {
      v4l2_output o{};
      o.index = i;
      if (Ioctl(fd, VIDIOC_ENUMOUTPUT, &o) < 0) break;
      if (std::strncmp(reinterpret_cast<char*>(o.name), "HDMI", 4) == 0) return static_cast<int>(i);
    } else {
      v4l2_input in{};
      in.index = i;
      if (Ioctl(fd, VIDIOC_ENUMINPUT, &in) < 0) break;
      if (std::strncmp(reinterpret_cast<char*>(in.name), "HDMI", 4) == 0)
        return static_cast<int>(i);
    }
  }
  errno = 0;
  Fail(std::string("vivid has no HDMI ") + (output ? "output" : "input"));
}

// Sets the control named `name` (vivid's "Loop Video", "OSD Text Mode"); false if there is none.
bool SetControl(int fd, const char* name, int value) {
  v4l2_queryctrl q{};
  q.id = V4L2_CTRL_FLAG_NEXT_CTRL;
  while (Ioctl(fd, VIDIOC_QUERYCTRL, &q) == 0) {
    if (std::strcmp(reinterpret_cast<char*>(q.name), name) == 0) {
      v4l2_control c{};
      c.id = q.id;
      c.value = value;
      if (Ioctl(fd, VIDIOC_S_CTRL, &c) < 0) Fail(std::string("VIDIOC_S_CTRL '") + name + "'");
      return true;
    }
    q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
  }
  return false;
}

std::string FindOutputNode() {
  for (int i = 0; i < 64; ++i) {
    const std::string path = "/dev/video" + std::to_string(i);
    const int fd = open(path.c_str(), O_RDWR | O_CLOEXEC);
    if (fd < 0) continue;
    v4l2_capability cap{};
    const bool out = Ioctl(fd, VIDIOC_QUERYCAP, &cap) == 0 &&
                     std::strcmp(reinterpret_cast<char*>(cap.driver), "vivid") == 0 &&
                     (cap.device_caps & V4L2_CAP_VIDEO_OUTPUT);
    close(fd);
    if (out) return path;
  }
  errno = 0;
  Fail("no vivid video output node under /dev/video*");
}

int Run(int argc, char** argv) {
  std::string capture_path = "/dev/video0", frame_path, out_path;
  unsigned width = 0, height = 0;
  long frames_wanted = 10;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i], v = argv[i + 1];
    if (a == "--capture")
      capture_path = v;
    else if (a == "--frame")
      frame_path = v;
    else if (a == "--out")
      out_path = v;
    else if (a == "--frames")
      frames_wanted = std::atol(v.c_str());
    else if (a == "--size")
      std::sscanf(v.c_str(), "%ux%u", &width, &height);
    else
      throw std::runtime_error("unknown argument " + a);
  }
  if (frame_path.empty() || out_path.empty() || width == 0 || height == 0 || frames_wanted < 1)
    throw std::runtime_error(
        "usage: meshsteer_vivid_loop --capture DEV --frame IN.yuyv --size WxH [--frames N] --out "
        "OUT.y");
  std::ifstream in(frame_path, std::ios::binary);
  const std::vector<std::uint8_t> sent((std::istreambuf_iterator<char>(in)),
                                       std::istreambuf_iterator<char>());
  if (sent.size() != std::size_t{width} * height * 2)
    throw std::runtime_error(frame_path + " holds " + std::to_string(sent.size()) +
                             " bytes, not a " + std::to_string(width) + "x" +
                             std::to_string(height) + " YUYV frame");

  // Routing, on the driver's device-wide state: HDMI in and out, both at the same DV timings
  // (CEA 640x480p59.94 when the frame is 640x480), then the loop on, vivid's text overlay off.
  const std::string output_path = FindOutputNode();
  std::printf("loop_output_node=%s\n", output_path.c_str());
  const int cap = open(capture_path.c_str(), O_RDWR | O_CLOEXEC);
  const int out = open(output_path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (cap < 0 || out < 0) Fail("open " + (cap < 0 ? capture_path : output_path));
  int input = FindHdmi(cap, false), output = FindHdmi(out, true);
  if (Ioctl(cap, VIDIOC_S_INPUT, &input) < 0) Fail("VIDIOC_S_INPUT");
  if (Ioctl(out, VIDIOC_S_OUTPUT, &output) < 0) Fail("VIDIOC_S_OUTPUT");
  std::printf("loop_input=%d\nloop_output=%d\n", input, output);
  if (width == 640 && height == 480) {
    v4l2_dv_timings t = V4L2_DV_BT_CEA_640X480P59_94;
    if (Ioctl(cap, VIDIOC_S_DV_TIMINGS, &t) < 0) Fail("VIDIOC_S_DV_TIMINGS (capture)");
    v4l2_dv_timings t2 = V4L2_DV_BT_CEA_640X480P59_94;
    if (Ioctl(out, VIDIOC_S_DV_TIMINGS, &t2) < 0) Fail("VIDIOC_S_DV_TIMINGS (output)");
  }
  v4l2_format fmt{};
  fmt.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  if (Ioctl(out, VIDIOC_G_FMT, &fmt) < 0) Fail("VIDIOC_G_FMT (output)");
  fmt.fmt.pix.width = width;
  fmt.fmt.pix.height = height;
  fmt.fmt.pix.pixelformat = V4L2_PIX_FMT_YUYV;
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  fmt.fmt.pix.bytesperline = 0;
  if (Ioctl(out, VIDIOC_S_FMT, &fmt) < 0) Fail("VIDIOC_S_FMT (output)");
  if (fmt.fmt.pix.width != width || fmt.fmt.pix.height != height ||
      fmt.fmt.pix.pixelformat != V4L2_PIX_FMT_YUYV) {
    errno = 0;
    Fail("vivid's output refused YUYV " + std::to_string(width) + "x" + std::to_string(height));
  }
  const std::uint32_t out_stride = fmt.fmt.pix.bytesperline, out_size = fmt.fmt.pix.sizeimage;

  // Capture side, through meshsteer's device code.
  auto device = meshsteer::capture::V4l2Device::Open(capture_path);
  meshsteer::capture::V4l2StreamOptions options;
  options.pixelformat = V4L2_PIX_FMT_YUYV;
  options.width = width;
  options.height = height;
  options.lock_exposure = options.lock_focus = options.lock_white_balance = false;
  const auto got = device->Negotiate(options);
  std::printf("loop_capture_size=%ux%u\n", got.width, got.height);
  if (got.width != width || got.height != height) {
    errno = 0;
    Fail("the HDMI capture input came up at " + std::to_string(got.width) + "x" +
         std::to_string(got.height));
  }
  const bool looping = SetControl(cap, "Loop Video", 1);
  SetControl(cap, "OSD Text Mode", 2);  // "None": no counters drawn over the frame
  std::printf("loop_control=%s\n", looping ? "yes" : "no");

  // Output buffers, each holding the frame, kept queued by a thread while we capture.
  v4l2_requestbuffers rb{};
  rb.count = 8;  // 130 ms of frames at 60 Hz queued ahead of the driver
  rb.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  rb.memory = V4L2_MEMORY_MMAP;
  if (Ioctl(out, VIDIOC_REQBUFS, &rb) < 0 || rb.count < 2) Fail("VIDIOC_REQBUFS (output)");
  for (std::uint32_t i = 0; i < rb.count; ++i) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    if (Ioctl(out, VIDIOC_QUERYBUF, &b) < 0) Fail("VIDIOC_QUERYBUF (output)");
    void* p = mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, out, b.m.offset);
    if (p == MAP_FAILED) Fail("mmap (output)");
    auto* dst = static_cast<std::uint8_t*>(p);
    for (unsigned y = 0; y < height; ++y)
      std::memcpy(dst + y * out_stride, sent.data() + y * width * 2, width * 2);
    b.bytesused = out_size;
    if (Ioctl(out, VIDIOC_QBUF, &b) < 0) Fail("VIDIOC_QBUF (output)");
  }
  int type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  if (Ioctl(out, VIDIOC_STREAMON, &type) < 0) Fail("VIDIOC_STREAMON (output)");
  std::atomic<bool> stop{false};
  std::atomic<long> shown{0};
  std::thread feeder([&] {
    while (!stop) {
      pollfd pf{out, POLLOUT, 0};
      if (poll(&pf, 1, 50) <= 0 || !(pf.revents & POLLOUT)) continue;
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
      b.memory = V4L2_MEMORY_MMAP;
      if (Ioctl(out, VIDIOC_DQBUF, &b) < 0) continue;
      ++shown;
      b.bytesused = out_size;
      Ioctl(out, VIDIOC_QBUF, &b);
    }
  });

  device->StartStreaming();
  meshsteer::capture::V4l2Frame frame;
  long received = 0, identical = 0;
  std::string end = "ok";
  const std::uint32_t stride = got.bytes_per_line;
  std::vector<std::uint8_t> luma(std::size_t{width} * height), kept;
  while (received < frames_wanted) {
    const auto r = device->Read(&frame);
    if (r.status != meshsteer::capture::V4l2ReadStatus::kFrame) {
      end = r.message;
      break;
    }
    ++received;
    if (frame.data.size() < std::size_t{stride} * height) continue;
    bool same = true;
    for (unsigned y = 0; y < height; ++y) {
      const std::uint8_t* row = frame.data.data() + std::size_t{y} * stride;
      for (unsigned x = 0; x < width; ++x) {
        luma[std::size_t{y} * width + x] = row[2 * x];
        if (row[2 * x] != sent[(std::size_t{y} * width + x) * 2]) same = false;
      }
    }
    if (same) ++identical;
    if (same || identical == 0) kept = luma;
  }
  stop = true;
  feeder.join();
  device->StopStreaming();
  type = V4L2_BUF_TYPE_VIDEO_OUTPUT;
  Ioctl(out, VIDIOC_STREAMOFF, &type);
  // The last matching frame's Y plane, else the last frame's (the host's detection says how).
  if (!kept.empty()) {
    std::ofstream o(out_path, std::ios::binary);
    o.write(reinterpret_cast<const char*>(kept.data()), static_cast<std::streamsize>(kept.size()));
  }
  const auto& st = device->stats();
  std::printf("loop_frames_shown=%ld\nloop_frames_received=%ld\nloop_frames_identical=%ld\n",
              shown.load(), received, identical);
  std::printf("loop_frames_test_pattern=%ld\n", received - identical);
  std::printf("loop_timestamps_monotonic=%s\nloop_timestamp_type=%s\nloop_dropped=%lld\n",
              st.timestamps_monotonic ? "yes" : "no", st.TimestampType().c_str(),
              static_cast<long long>(st.dropped));
  std::printf("loop_end=%s\n", end.c_str());
  const bool ok = received == frames_wanted && 2 * identical >= received;
  std::printf("loop_result=%s\n", ok ? "ok" : "failed");
  return ok ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::printf("loop_error=%s\nloop_result=error\n", e.what());
    return 1;
  }
}
