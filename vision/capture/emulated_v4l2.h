// An emulated V4L2 capture device for tests (issue 6, test tier 1): installed behind the
// V4l2Syscalls seam, it answers the open/ioctl/mmap/poll calls the real device code makes with
// kernel-like semantics (vb2's buffer queue state machine, S_FMT adjusting to a supported size and
// replacing an unsupported pixel format, EBUSY for a second streaming owner, EINVAL for bad
// buffer indices, the V4L2_BUF_FLAG_* flags, monotonic timestamps and sequence numbers) and serves
// synthetic frames with a known pattern, YUYV or MJPEG (encoded with OpenCV). Faults on request:
// ENODEV after N frames (unplug), dropped sequences, truncated MJPEG payloads, EINTR and EAGAIN,
// a stall, missing controls.
//
//   EmulatedV4l2 emulator;
//   EmulatedDeviceOptions cam;  cam.path = "/dev/video0";  cam.disconnect_after_frames = 10;
//   emulator.AddDevice(cam);
//   ScopedV4l2Syscalls installed(&emulator);   // the device code now talks to the emulator
#ifndef MESHSTEER_VISION_CAPTURE_EMULATED_V4L2_H_
#define MESHSTEER_VISION_CAPTURE_EMULATED_V4L2_H_

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "vision/capture/v4l2_device.h"

namespace meshsteer::capture {

struct EmulatedFormat {
  std::uint32_t pixelformat = 0;
  std::string description;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> sizes;  // discrete (width, height)
  std::vector<std::uint32_t> rates_hz;                         // discrete, for every size
};

struct EmulatedControl {
  std::uint32_t id = 0;
  std::string name;
  std::uint32_t type = 0;  // V4L2_CTRL_TYPE_*
  std::int64_t minimum = 0, maximum = 0, step = 1, default_value = 0;
  std::int64_t value = 0;
  std::uint32_t flags = 0;
  std::vector<std::string> menu;  // entries minimum..maximum; "" = a gap (QUERYMENU: EINVAL)
};

struct EmulatedDeviceOptions {
  std::string path = "/dev/video0";
  std::string driver = "meshsteer_emu", card = "meshsteer emulated camera",
              bus_info = "platform:emulated";
  std::vector<EmulatedFormat> formats = DefaultFormats();
  std::vector<EmulatedControl> controls = DefaultControls();
  bool video_capture = true;  // false: a metadata node (QUERYCAP without VIDEO_CAPTURE)
  std::uint32_t timestamp_flags = 0x2000;  // V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC
  double start_time_s = 5000.0;            // timestamp of sequence 0
  double jitter_s = 0.0;                   // uniform +- jitter on timestamps (seeded)
  std::uint32_t seed = 1;
  // Frames come at their time (poll sleeps) into queued buffers; a frame due while the
  // application holds every buffer is lost, as with a real driver. Else: at once, never lost.
  bool real_time = false;
  int jpeg_quality = 95;
  bool jpeg_without_huffman_tables = false;  // MJPEG frames without DHT, like many UVC webcams
  // Faults.
  std::int64_t disconnect_after_frames = -1;   // ENODEV once this many frames were delivered
  std::int64_t stall_after_frames = -1;        // no more frames (poll times out), no error
  std::set<std::uint32_t> drop_sequences;      // sequence numbers the "driver" drops
  std::set<std::uint32_t> truncate_sequences;  // MJPEG: bytesused cut to a third (no EOI)
  std::set<std::uint32_t> error_sequences;     // V4L2_BUF_FLAG_ERROR on these
  int eintr_every = 0;                         // every k-th ioctl fails once with EINTR (0: never)
  int eagain_every = 0;  // every k-th frame: the first DQBUF says EAGAIN (forces poll)

  static std::vector<EmulatedFormat>
  DefaultFormats();  // MJPG and YUYV; 320x240, 640x480, 1280x720; 30, 15 Hz
  static std::vector<EmulatedControl>
  DefaultControls();  // UVC-like: brightness, exposure, focus, white balance
};

// The synthetic picture of frame `sequence`: a luma value per pixel (exact in YUYV; U = V = 128),
// and a blocky BGR picture for MJPEG (16 x 16 cells of constant colour, robust to JPEG).
std::uint8_t EmulatedLuma(std::uint32_t x, std::uint32_t y, std::uint32_t sequence);
std::vector<std::uint8_t> EmulatedYuyv(std::uint32_t width, std::uint32_t height,
                                       std::uint32_t sequence);
// BGR of the 16 x 16 cell holding (x, y).
void EmulatedCellBgr(std::uint32_t x, std::uint32_t y, std::uint32_t sequence, std::uint8_t bgr[3]);
// `without_huffman_tables`: the DHT segments left out, as many UVC webcams send MJPEG (decoders
// then use the standard tables of JPEG Annex K, which the encoder used).
std::vector<std::uint8_t> EmulatedJpeg(std::uint32_t width, std::uint32_t height,
                                       std::uint32_t sequence, int quality,
                                       bool without_huffman_tables = false);

class EmulatedV4l2 : public V4l2Syscalls {
 public:
  EmulatedV4l2();
  ~EmulatedV4l2() override;
  void AddDevice(const EmulatedDeviceOptions& options);

  int Open(const char* path, int flags) override;
  int Close(int fd) override;
  int Ioctl(int fd, unsigned long request, void* arg) override;
  void* Mmap(std::size_t length, int prot, int flags, int fd, off_t offset) override;
  int Munmap(void* address, std::size_t length) override;
  int Poll(struct pollfd* fds, nfds_t count, int timeout_ms) override;
  std::vector<std::string> ListDevices() override;

  // For tests: what the emulated "driver" did.
  std::int64_t FramesDelivered(const std::string& path) const;
  // Real time: frames lost because every buffer was with the application (driver overrun).
  std::int64_t FramesOverrun(const std::string& path) const;
  std::int64_t OpenFiles() const;      // fds not closed yet
  std::int64_t MappedBuffers() const;  // mmaps not unmapped yet
  std::int64_t EintrInjected() const;
  std::int64_t EagainInjected() const;
  // Current value of a control (after the code under test set it); InputError if absent.
  std::int64_t ControlValue(const std::string& path, std::uint32_t id) const;

 private:
  struct Device;
  struct OpenFile {
    Device* device = nullptr;
    bool nonblocking = false;
  };
  int IoctlLocked(int fd, OpenFile& file, Device& d, unsigned long request, void* arg);
  bool FrameReady(Device& d);
  void Fill(Device& d, std::uint32_t index, std::uint32_t sequence);
  void Advance(Device& d);  // real time: fills queued buffers with the frames due by now  // a
                            // queued buffer and (real time) the frame's time has come
  mutable std::mutex mutex_;
  std::map<std::string, std::unique_ptr<Device>> devices_;
  std::map<int, OpenFile> files_;
  int next_fd_ = 1000;
  std::int64_t ioctl_count_ = 0, eintr_injected_ = 0, eagain_injected_ = 0, mapped_ = 0;
};

// Installs a syscall table for a scope (tests): restores the real one on destruction.
class ScopedV4l2Syscalls {
 public:
  explicit ScopedV4l2Syscalls(V4l2Syscalls* syscalls) { SetV4l2Syscalls(syscalls); }
  ~ScopedV4l2Syscalls() { SetV4l2Syscalls(nullptr); }
  ScopedV4l2Syscalls(const ScopedV4l2Syscalls&) = delete;
  ScopedV4l2Syscalls& operator=(const ScopedV4l2Syscalls&) = delete;
};

}  // namespace meshsteer::capture

#endif  // MESHSTEER_VISION_CAPTURE_EMULATED_V4L2_H_
