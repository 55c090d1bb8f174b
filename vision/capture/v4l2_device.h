// V4L2 capture devices (issue 6), through raw ioctls on <linux/videodev2.h>: capabilities,
// formats / frame sizes / frame intervals, controls (with menus), format and rate negotiation,
// exposure / focus / white-balance locks, mmap streaming with the kernel's buffer timestamps and
// sequence numbers (dropped frames are counted from sequence gaps).
//
// Every system call goes through V4l2Syscalls, so that tests can put an emulated device behind
// the real code path (vision/capture/emulated_v4l2.h). This library depends on meshsteer_core
// only (no OpenCV, no libv4l), so that the kernel-tier probe stays a small binary.
//
//   auto device = V4l2Device::Open("/dev/video0");       // InputError: missing, not capture
//   V4l2StreamOptions options;  options.width = 1280;  options.height = 720;  options.rate_hz = 30;
//   const V4l2Negotiated got = device->Negotiate(options);  // what the driver actually gave
//   device->StartStreaming();
//   V4l2Frame frame;
//   while (device->Read(&frame).status == V4l2ReadStatus::kFrame) Use(frame.data);
#ifndef MESHSTEER_VISION_CAPTURE_V4L2_DEVICE_H_
#define MESHSTEER_VISION_CAPTURE_V4L2_DEVICE_H_

#include <poll.h>
#include <sys/types.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace meshsteer::capture {

// The system calls the device code makes; each returns what libc returns and sets errno.
class V4l2Syscalls {
 public:
  virtual ~V4l2Syscalls() = default;
  virtual int Open(const char* path, int flags) = 0;
  virtual int Close(int fd) = 0;
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* Mmap(std::size_t length, int prot, int flags, int fd, off_t offset) = 0;
  virtual int Munmap(void* address, std::size_t length) = 0;
  virtual int Poll(struct pollfd* fds, nfds_t count, int timeout_ms) = 0;
  // The V4L2 device nodes present ("/dev/video0", ...), in natural order.
  virtual std::vector<std::string> ListDevices() = 0;
};

// The real libc calls.
V4l2Syscalls& RealV4l2Syscalls();
// The table the device code uses (the real one unless a test installed another).
V4l2Syscalls& CurrentV4l2Syscalls();
// Installs `syscalls` (nullptr: back to the real ones). Not thread-safe against open devices:
// install before opening, uninstall after closing.
void SetV4l2Syscalls(V4l2Syscalls* syscalls);

// "YUYV" <-> v4l2_fourcc('Y','U','Y','V'). ParseFourcc throws InputError unless 4 characters
// ("MJPG", "YUYV"; "mjpg" and "yuyv" are accepted in lower case).
std::string FourccToString(std::uint32_t fourcc);
std::uint32_t ParseFourcc(const std::string& text);

struct V4l2Capabilities {
  std::string driver, card, bus_info;
  std::uint32_t version = 0;
  std::uint32_t capabilities = 0;  // of the physical device
  std::uint32_t device_caps = 0;   // of this node (capabilities if the driver has no DEVICE_CAPS)
  bool video_capture() const;      // single-planar video capture
  bool streaming() const;
  // Names of the set device_caps bits ("video_capture", "streaming", ...).
  std::vector<std::string> Names() const;
};

struct V4l2Fraction {
  std::uint32_t numerator = 0, denominator = 0;  // a frame interval: numerator / denominator s
  double rate_hz() const {
    return numerator > 0 ? static_cast<double>(denominator) / numerator : 0.0;
  }
};

struct V4l2FrameSize {
  std::uint32_t width = 0, height = 0;  // discrete size, or the maximum of a stepwise range
  bool stepwise = false;                // continuous or stepwise range (min below, step)
  std::uint32_t min_width = 0, min_height = 0, step_width = 0, step_height = 0;
  std::vector<V4l2Fraction> intervals;  // discrete intervals (empty when stepwise or unknown)
};

struct V4l2FormatInfo {
  std::uint32_t pixelformat = 0;
  std::string description;
  bool compressed = false;
  std::vector<V4l2FrameSize> sizes;
};

struct V4l2Control {
  std::uint32_t id = 0;
  std::string name;
  std::uint32_t type = 0;  // V4L2_CTRL_TYPE_*
  std::int64_t minimum = 0, maximum = 0, step = 0, default_value = 0;
  std::int64_t current = 0;
  bool has_current = false;
  std::uint32_t flags = 0;                                 // V4L2_CTRL_FLAG_*
  std::vector<std::pair<std::int64_t, std::string>> menu;  // (index, name) of menu controls
  std::string TypeName() const;  // "int", "bool", "menu", "intmenu", "int64", "button", ...
};

struct V4l2StreamOptions {
  std::uint32_t pixelformat = 0;  // 0: MJPG if offered, else YUYV, else the first format offered
  std::uint32_t width = 0, height = 0;  // 0: the driver's current size
  double rate_hz = 0.0;                 // 0: the driver's current rate
  int buffers = 4;                      // mmap buffers requested (2..32)
  int timeout_ms = 2000;                // a frame not delivered within this is a stall
  bool lock_exposure = true;            // auto exposure off where the device has the control
  bool lock_focus = true;               // auto focus off
  bool lock_white_balance = true;       // auto white balance off
  // With lock_exposure: the exposure time to set (ms; V4L2_CID_EXPOSURE_ABSOLUTE, in 100 us
  // units, clamped to the device's range and step); 0 leaves the time the device has. A short
  // time keeps moving markers sharp (8 ms of exposure smears a trotting horse's leg cards by
  // several pixels: docs/detection.md).
  double exposure_ms = 0.0;
  void Check() const;                   // InputError for values out of range
};

// What the driver actually set (it may differ from the request: the caller reports it).
struct V4l2Negotiated {
  std::uint32_t pixelformat = 0;
  std::uint32_t width = 0, height = 0, bytes_per_line = 0, size_image = 0;
  V4l2Fraction interval;       // {0, 0} if the driver does not report a frame interval
  bool rate_settable = false;  // V4L2_CAP_TIMEPERFRAME
};

// One control lock: which control, what happened.
struct V4l2LockResult {
  std::string what;      // "exposure", "exposure_time", "focus", "white_balance"
  bool present = false;  // the device has an automatic mode for it
  bool locked = false;   // the automatic mode is now off
  std::string message;   // e.g. "auto_exposure 3 -> 1 (manual)", "no auto-focus control"
};

struct V4l2Frame {
  std::vector<std::uint8_t> data;    // bytesused bytes of the buffer
  std::int64_t index = 0;            // 0-based count of frames delivered on this stream
  std::uint32_t sequence = 0;        // the driver's sequence number
  std::uint32_t flags = 0;           // V4L2_BUF_FLAG_*
  std::uint32_t buffer_length = 0;   // the mmap buffer's size
  double timestamp_s = 0.0;          // the kernel's buffer timestamp
  std::uint32_t dropped_before = 0;  // frames missing in the sequence just before this one
  bool error_flag() const;           // V4L2_BUF_FLAG_ERROR: the data may be corrupt
};

enum class V4l2ReadStatus { kFrame, kTimeout, kDisconnected, kStopped, kError };

struct V4l2ReadResult {
  V4l2ReadStatus status = V4l2ReadStatus::kFrame;
  std::string message;  // names the device and the frame for anything but kFrame
};

struct V4l2StreamStats {
  std::int64_t frames = 0;           // delivered
  std::int64_t dropped = 0;          // sum of sequence gaps between delivered frames
  std::int64_t error_frames = 0;     // delivered with V4L2_BUF_FLAG_ERROR
  bool timestamps_monotonic = true;  // never going backwards
  std::uint32_t first_sequence = 0, last_sequence = 0;
  double first_timestamp_s = 0.0, last_timestamp_s = 0.0;
  std::uint32_t timestamp_flags = 0;  // V4L2_BUF_FLAG_TIMESTAMP_MASK bits of the last frame
  std::string TimestampType() const;  // "monotonic", "copy", "unknown"
};

class V4l2Device {
 public:
  // Opens a V4L2 single-planar capture node. Throws InputError naming the path: no such device,
  // permission denied, busy, not a V4L2 device, not a video capture device, no streaming I/O.
  static std::unique_ptr<V4l2Device> Open(const std::string& path);
  ~V4l2Device();
  V4l2Device(const V4l2Device&) = delete;
  V4l2Device& operator=(const V4l2Device&) = delete;

  const std::string& path() const { return path_; }
  const V4l2Capabilities& capabilities() const { return caps_; }

  std::vector<V4l2FormatInfo> EnumerateFormats();
  std::vector<V4l2Control> EnumerateControls();

  // Sets pixel format, size and rate (S_FMT, S_PARM). A pixel format the device does not offer
  // is an InputError listing those it offers; size and rate are adjusted by the driver and the
  // result says what was set. InputError if the device is busy.
  V4l2Negotiated Negotiate(const V4l2StreamOptions& options);
  // Turns off automatic exposure / focus / white balance as the options ask, where the device
  // has those controls; reports each (absent controls are reported, not an error).
  std::vector<V4l2LockResult> LockControls(const V4l2StreamOptions& options);

  // REQBUFS + QUERYBUF + mmap + QBUF + STREAMON. Throws InputError if the device refuses.
  void StartStreaming();
  // The next frame (copied out; its buffer goes straight back to the driver). Handles EINTR and
  // EAGAIN; kTimeout after options.timeout_ms without a frame, kDisconnected on ENODEV / EIO /
  // POLLERR (unplugged), with a message naming the device and the last frame delivered.
  V4l2ReadResult Read(V4l2Frame* frame);
  // STREAMOFF + munmap + REQBUFS(0); also done by the destructor.
  void StopStreaming();

  const V4l2StreamStats& stats() const { return stats_; }
  const V4l2Negotiated& negotiated() const { return negotiated_; }

 private:
  V4l2Device(std::string path, int fd);
  int Xioctl(unsigned long request, void* arg);  // retries EINTR
  std::string Where() const;                     // "after frame N (t = ... s)"

  struct Buffer {
    void* start = nullptr;
    std::size_t length = 0;
  };
  std::string path_;
  int fd_ = -1;
  V4l2Syscalls* sys_;
  V4l2Capabilities caps_;
  V4l2Negotiated negotiated_;
  int buffers_requested_ = 4;
  int timeout_ms_ = 2000;
  std::vector<Buffer> buffers_;
  bool streaming_ = false;
  bool disconnected_ = false;
  V4l2StreamStats stats_;
};

}  // namespace meshsteer::capture

#endif  // MESHSTEER_VISION_CAPTURE_V4L2_DEVICE_H_
