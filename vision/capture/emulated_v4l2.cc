#include "vision/capture/emulated_v4l2.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <deque>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <thread>

#include "core/error.h"

namespace meshsteer::capture {
namespace {

constexpr std::uint32_t kOffsetStride = 1u << 24;  // mmap offset of buffer i: i * 16 MiB

void CopyName(unsigned char* dst, std::size_t n, const std::string& s) {
  std::memset(dst, 0, n);
  std::memcpy(dst, s.data(), std::min(n - 1, s.size()));
}
void CopyName(char* dst, std::size_t n, const std::string& s) {
  CopyName(reinterpret_cast<unsigned char*>(dst), n, s);
}

int Fail(int e) {
  errno = e;
  return -1;
}

}  // namespace

std::vector<EmulatedFormat> EmulatedDeviceOptions::DefaultFormats() {
  const std::vector<std::pair<std::uint32_t, std::uint32_t>> sizes = {
      {320, 240}, {640, 480}, {1280, 720}};
  return {{V4L2_PIX_FMT_MJPEG, "Motion-JPEG", sizes, {30, 15}},
          {V4L2_PIX_FMT_YUYV, "YUYV 4:2:2", sizes, {30, 15}}};
}

std::vector<EmulatedControl> EmulatedDeviceOptions::DefaultControls() {
  std::vector<EmulatedControl> c;
  c.push_back({V4L2_CID_USER_CLASS,
               "User Controls",
               V4L2_CTRL_TYPE_CTRL_CLASS,
               0,
               0,
               0,
               0,
               0,
               V4L2_CTRL_FLAG_READ_ONLY | V4L2_CTRL_FLAG_WRITE_ONLY,
               {}});
  c.push_back(
      {V4L2_CID_BRIGHTNESS, "Brightness", V4L2_CTRL_TYPE_INTEGER, 0, 255, 1, 128, 128, 0, {}});
  c.push_back({V4L2_CID_AUTO_WHITE_BALANCE,
               "White Balance, Automatic",
               V4L2_CTRL_TYPE_BOOLEAN,
               0,
               1,
               1,
               1,
               1,
               0,
               {}});
  c.push_back({V4L2_CID_WHITE_BALANCE_TEMPERATURE,
               "White Balance Temperature",
               V4L2_CTRL_TYPE_INTEGER,
               2800,
               6500,
               10,
               4600,
               4600,
               V4L2_CTRL_FLAG_INACTIVE,
               {}});
  c.push_back({V4L2_CID_CAMERA_CLASS,
               "Camera Controls",
               V4L2_CTRL_TYPE_CTRL_CLASS,
               0,
               0,
               0,
               0,
               0,
               V4L2_CTRL_FLAG_READ_ONLY | V4L2_CTRL_FLAG_WRITE_ONLY,
               {}});
  c.push_back({V4L2_CID_EXPOSURE_AUTO,
               "Auto Exposure",
               V4L2_CTRL_TYPE_MENU,
               0,
               3,
               1,
               3,
               3,
               0,
               {"", "Manual Mode", "", "Aperture Priority Mode"}});  // UVC: 0 and 2 are gaps
  c.push_back({V4L2_CID_EXPOSURE_ABSOLUTE,
               "Exposure Time, Absolute",
               V4L2_CTRL_TYPE_INTEGER,
               3,
               2047,
               1,
               250,
               250,
               V4L2_CTRL_FLAG_INACTIVE,
               {}});
  c.push_back({V4L2_CID_EXPOSURE_AUTO_PRIORITY,
               "Exposure, Dynamic Framerate",
               V4L2_CTRL_TYPE_BOOLEAN,
               0,
               1,
               1,
               0,
               1,
               0,
               {}});
  c.push_back({V4L2_CID_FOCUS_ABSOLUTE,
               "Focus, Absolute",
               V4L2_CTRL_TYPE_INTEGER,
               0,
               250,
               5,
               0,
               30,
               V4L2_CTRL_FLAG_INACTIVE,
               {}});
  c.push_back({V4L2_CID_FOCUS_AUTO,
               "Focus, Automatic Continuous",
               V4L2_CTRL_TYPE_BOOLEAN,
               0,
               1,
               1,
               1,
               1,
               0,
               {}});
  std::sort(c.begin(), c.end(),
            [](const EmulatedControl& a, const EmulatedControl& b) { return a.id < b.id; });
  return c;
}

std::uint8_t EmulatedLuma(std::uint32_t x, std::uint32_t y, std::uint32_t sequence) {
  return static_cast<std::uint8_t>((x + 3 * y + 5 * sequence) & 0xFF);
}

std::vector<std::uint8_t> EmulatedYuyv(std::uint32_t width, std::uint32_t height,
                                       std::uint32_t sequence) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(width) * height * 2);
  std::size_t i = 0;
  for (std::uint32_t y = 0; y < height; ++y)
    for (std::uint32_t x = 0; x < width; x += 2) {
      out[i++] = EmulatedLuma(x, y, sequence);
      out[i++] = 128;
      out[i++] = EmulatedLuma(x + 1, y, sequence);
      out[i++] = 128;
    }
  return out;
}

void EmulatedCellBgr(std::uint32_t x, std::uint32_t y, std::uint32_t sequence,
                     std::uint8_t bgr[3]) {
  const std::uint32_t cx = x / 16, cy = y / 16;
  bgr[0] = static_cast<std::uint8_t>(32 + ((cx * 37 + cy * 11 + sequence * 53) % 6) * 38);
  bgr[1] = static_cast<std::uint8_t>(32 + ((cx * 5 + cy * 29 + sequence * 7) % 6) * 38);
  bgr[2] = static_cast<std::uint8_t>(32 + ((cx * 13 + cy * 3 + sequence * 17) % 6) * 38);
}

std::vector<std::uint8_t> EmulatedJpeg(std::uint32_t width, std::uint32_t height,
                                       std::uint32_t sequence, int quality,
                                       bool without_huffman_tables) {
  cv::Mat image(static_cast<int>(height), static_cast<int>(width), CV_8UC3);
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x)
      EmulatedCellBgr(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y), sequence,
                      image.ptr<std::uint8_t>(y) + 3 * x);
  std::vector<std::uint8_t> jpeg;
  // Standard (not optimised) Huffman tables, so that leaving them out is what a webcam does.
  cv::imencode(".jpg", image, jpeg,
               {cv::IMWRITE_JPEG_QUALITY, quality, cv::IMWRITE_JPEG_OPTIMIZE, 0});
  if (!without_huffman_tables) return jpeg;
  std::vector<std::uint8_t> out(jpeg.begin(), jpeg.begin() + 2);  // SOI
  std::size_t i = 2;
  while (i + 4 <= jpeg.size() && jpeg[i] == 0xFF) {
    const int marker = jpeg[i + 1];
    const std::size_t length = (static_cast<std::size_t>(jpeg[i + 2]) << 8) | jpeg[i + 3];
    if (marker == 0xDA) break;  // start of scan: the rest is entropy-coded data and EOI
    if (marker != 0xC4) out.insert(out.end(), jpeg.begin() + i, jpeg.begin() + i + 2 + length);
    i += 2 + length;
  }
  MESHSTEER_CHECK(i + 4 <= jpeg.size() && jpeg[i + 1] == 0xDA);
  out.insert(out.end(), jpeg.begin() + i, jpeg.end());
  return out;
}

struct EmulatedV4l2::Device {
  EmulatedDeviceOptions o;
  std::uint32_t pixelformat = 0, width = 0, height = 0, rate_hz = 30;
  int owner_fd = -1;
  struct Buf {
    std::vector<std::uint8_t> memory;
    bool queued = false;
    int maps = 0;
    std::uint32_t bytesused = 0, sequence = 0, flags = 0;
    timeval timestamp{};
  };
  std::vector<Buf> bufs;
  std::deque<std::uint32_t> queue;   // queued (empty) buffer indices, oldest first
  std::deque<std::uint32_t> done;    // real time: filled buffers waiting for DQBUF, oldest first
  std::int64_t produced = 0;         // real time: frames the "sensor" filled into buffers
  std::int64_t overrun_dropped = 0;  // real time: frames that found no queued buffer
  bool streaming = false, gone = false;
  std::uint32_t next_sequence = 0;
  std::int64_t delivered = 0;
  bool eagain_done_for_next = false;
  std::chrono::steady_clock::time_point stream_start;
  std::vector<EmulatedControl> controls;

  std::uint32_t SizeImage() const { return width * height * 2; }
  std::uint32_t BytesPerLine() const { return pixelformat == V4L2_PIX_FMT_YUYV ? width * 2 : 0; }
  const EmulatedFormat* Format(std::uint32_t f) const {
    for (const auto& x : o.formats)
      if (x.pixelformat == f) return &x;
    return nullptr;
  }
  double TimeOf(std::uint32_t sequence) const {
    double t = o.start_time_s + static_cast<double>(sequence) / rate_hz;
    if (o.jitter_s > 0) {
      std::mt19937 rng(o.seed * 7919u + sequence);
      t += std::uniform_real_distribution<double>(-o.jitter_s, o.jitter_s)(rng);
    }
    return t;
  }
  EmulatedControl* Control(std::uint32_t id) {
    for (auto& c : controls)
      if (c.id == id) return &c;
    return nullptr;
  }
};

EmulatedV4l2::EmulatedV4l2() = default;
EmulatedV4l2::~EmulatedV4l2() = default;

void EmulatedV4l2::AddDevice(const EmulatedDeviceOptions& options) {
  std::lock_guard<std::mutex> lock(mutex_);
  MESHSTEER_CHECK(!options.formats.empty() && !options.formats[0].sizes.empty() &&
                  !options.formats[0].rates_hz.empty());
  auto d = std::make_unique<Device>();
  d->o = options;
  d->pixelformat = options.formats[0].pixelformat;
  d->width = options.formats[0].sizes[0].first;
  d->height = options.formats[0].sizes[0].second;
  d->rate_hz = options.formats[0].rates_hz[0];
  d->controls = options.controls;
  std::sort(d->controls.begin(), d->controls.end(),
            [](const EmulatedControl& a, const EmulatedControl& b) { return a.id < b.id; });
  devices_[options.path] = std::move(d);
}

std::vector<std::string> EmulatedV4l2::ListDevices() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::string> out;
  for (const auto& [path, d] : devices_)
    if (!d->gone) out.push_back(path);
  std::sort(out.begin(), out.end(), [](const std::string& a, const std::string& b) {
    return a.size() != b.size() ? a.size() < b.size() : a < b;
  });
  return out;
}

int EmulatedV4l2::Open(const char* path, int flags) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = devices_.find(path);
  if (it == devices_.end() || it->second->gone) return Fail(ENOENT);
  const int fd = next_fd_++;
  files_[fd] = OpenFile{it->second.get(), (flags & O_NONBLOCK) != 0};
  return fd;
}

int EmulatedV4l2::Close(int fd) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = files_.find(fd);
  if (it == files_.end()) return Fail(EBADF);
  Device& d = *it->second.device;
  if (d.owner_fd == fd) {  // the owner's close releases the queue (vb2_fop_release)
    d.streaming = false;
    d.queue.clear();
    d.done.clear();
    bool mapped = false;
    for (auto& b : d.bufs) mapped |= b.maps > 0;
    if (!mapped) d.bufs.clear();
    d.owner_fd = -1;
  }
  files_.erase(it);
  return 0;
}

std::int64_t EmulatedV4l2::FramesDelivered(const std::string& path) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = devices_.find(path);
  return it == devices_.end() ? -1 : it->second->delivered;
}
std::int64_t EmulatedV4l2::FramesOverrun(const std::string& path) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = devices_.find(path);
  return it == devices_.end() ? -1 : it->second->overrun_dropped;
}
std::int64_t EmulatedV4l2::OpenFiles() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<std::int64_t>(files_.size());
}
std::int64_t EmulatedV4l2::MappedBuffers() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return mapped_;
}
std::int64_t EmulatedV4l2::EintrInjected() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return eintr_injected_;
}
std::int64_t EmulatedV4l2::EagainInjected() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return eagain_injected_;
}
std::int64_t EmulatedV4l2::ControlValue(const std::string& path, std::uint32_t id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = devices_.find(path);
  if (it == devices_.end()) ThrowInputError(path, "", "no such emulated device");
  for (const auto& c : it->second->controls)
    if (c.id == id) return c.value;
  ThrowInputError(path, "", "no control " + std::to_string(id));
}

int EmulatedV4l2::Ioctl(int fd, unsigned long request, void* arg) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = files_.find(fd);
  if (it == files_.end()) return Fail(EBADF);
  Device& d = *it->second.device;
  ++ioctl_count_;
  if (d.o.eintr_every > 0 && ioctl_count_ % d.o.eintr_every == 0) {
    ++eintr_injected_;
    return Fail(EINTR);  // interrupted before doing anything, as a signal would
  }
  if (d.gone) return Fail(ENODEV);  // video_is_registered() fails after an unplug
  Advance(d);                       // real time: frames due before this call, first
  return IoctlLocked(fd, it->second, d, request, arg);
}

void EmulatedV4l2::Fill(Device& d, std::uint32_t index, std::uint32_t seq) {
  Device::Buf& buf = d.bufs[index];
  std::vector<std::uint8_t> payload =
      d.pixelformat == V4L2_PIX_FMT_MJPEG
          ? EmulatedJpeg(d.width, d.height, seq, d.o.jpeg_quality, d.o.jpeg_without_huffman_tables)
          : EmulatedYuyv(d.width, d.height, seq);
  std::size_t used = std::min(payload.size(), buf.memory.size());
  std::memcpy(buf.memory.data(), payload.data(), used);
  if (d.o.truncate_sequences.count(seq)) used /= 3;
  buf.bytesused = static_cast<std::uint32_t>(used);
  buf.sequence = seq;
  const double t = d.TimeOf(seq);
  buf.timestamp.tv_sec = static_cast<time_t>(std::floor(t));
  buf.timestamp.tv_usec = static_cast<suseconds_t>(std::lround((t - std::floor(t)) * 1e6));
  if (buf.timestamp.tv_usec >= 1000000) {
    buf.timestamp.tv_sec += 1;
    buf.timestamp.tv_usec -= 1000000;
  }
  buf.flags = d.o.timestamp_flags | V4L2_BUF_FLAG_TSTAMP_SRC_EOF |
              (buf.maps > 0 ? V4L2_BUF_FLAG_MAPPED : 0) |
              (d.o.error_sequences.count(seq) ? V4L2_BUF_FLAG_ERROR : 0);
}

void EmulatedV4l2::Advance(Device& d) {
  if (!d.o.real_time || !d.streaming) return;
  const double now_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - d.stream_start).count();
  // Every frame whose time has come goes into the oldest queued buffer, or is lost when the
  // application holds every buffer (as a driver overruns).
  while (static_cast<double>(d.next_sequence) / d.rate_hz <= now_s) {
    if (d.o.stall_after_frames >= 0 && d.produced >= d.o.stall_after_frames) return;
    const std::uint32_t seq = d.next_sequence++;
    if (d.o.drop_sequences.count(seq)) continue;
    if (d.queue.empty()) {
      ++d.overrun_dropped;
      continue;
    }
    const std::uint32_t index = d.queue.front();
    d.queue.pop_front();
    Fill(d, index, seq);
    d.done.push_back(index);
    ++d.produced;
  }
}

bool EmulatedV4l2::FrameReady(Device& d) {
  if (!d.streaming) return false;
  if (d.o.real_time) {
    Advance(d);
    return !d.done.empty();
  }
  if (d.queue.empty()) return false;
  if (d.o.stall_after_frames >= 0 && d.delivered >= d.o.stall_after_frames) return false;
  return true;
}

int EmulatedV4l2::IoctlLocked(int fd, OpenFile& file, Device& d, unsigned long request, void* arg) {
  auto owner_ok = [&] { return d.owner_fd == -1 || d.owner_fd == fd; };
  switch (request) {
    case VIDIOC_QUERYCAP: {
      auto* c = static_cast<v4l2_capability*>(arg);
      std::memset(c, 0, sizeof *c);
      CopyName(c->driver, sizeof c->driver, d.o.driver);
      CopyName(c->card, sizeof c->card, d.o.card);
      CopyName(c->bus_info, sizeof c->bus_info, d.o.bus_info);
      c->version = 0x060100;
      c->device_caps = d.o.video_capture
                           ? (V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING | V4L2_CAP_EXT_PIX_FORMAT)
                           : (V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING);
      c->capabilities = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_META_CAPTURE | V4L2_CAP_STREAMING |
                        V4L2_CAP_EXT_PIX_FORMAT | V4L2_CAP_DEVICE_CAPS;
      return 0;
    }
    case VIDIOC_ENUM_FMT: {
      auto* f = static_cast<v4l2_fmtdesc*>(arg);
      if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || f->index >= d.o.formats.size())
        return Fail(EINVAL);
      const EmulatedFormat& e = d.o.formats[f->index];
      f->pixelformat = e.pixelformat;
      f->flags = e.pixelformat == V4L2_PIX_FMT_MJPEG ? V4L2_FMT_FLAG_COMPRESSED : 0;
      CopyName(f->description, sizeof f->description, e.description);
      return 0;
    }
    case VIDIOC_ENUM_FRAMESIZES: {
      auto* s = static_cast<v4l2_frmsizeenum*>(arg);
      const EmulatedFormat* e = d.Format(s->pixel_format);
      if (!e || s->index >= e->sizes.size()) return Fail(EINVAL);
      s->type = V4L2_FRMSIZE_TYPE_DISCRETE;
      s->discrete.width = e->sizes[s->index].first;
      s->discrete.height = e->sizes[s->index].second;
      return 0;
    }
    case VIDIOC_ENUM_FRAMEINTERVALS: {
      auto* iv = static_cast<v4l2_frmivalenum*>(arg);
      const EmulatedFormat* e = d.Format(iv->pixel_format);
      if (!e || iv->index >= e->rates_hz.size()) return Fail(EINVAL);
      if (std::find(e->sizes.begin(), e->sizes.end(), std::make_pair(iv->width, iv->height)) ==
          e->sizes.end())
        return Fail(EINVAL);
      iv->type = V4L2_FRMIVAL_TYPE_DISCRETE;
      iv->discrete = {1, e->rates_hz[iv->index]};
      return 0;
    }
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT:
    case VIDIOC_TRY_FMT: {
      auto* f = static_cast<v4l2_format*>(arg);
      if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
      if (request != VIDIOC_G_FMT) {
        if (request == VIDIOC_S_FMT && (!owner_ok() || !d.bufs.empty()))
          return Fail(EBUSY);  // vb2_is_busy
        // Like a driver: an unknown pixel format becomes the first one; the size becomes the
        // nearest the format has.
        const EmulatedFormat* e = d.Format(f->fmt.pix.pixelformat);
        if (!e) e = &d.o.formats[0];
        auto best = e->sizes[0];
        long best_cost = -1;
        for (const auto& s : e->sizes) {
          const long cost =
              std::labs(static_cast<long>(s.first) - static_cast<long>(f->fmt.pix.width)) +
              std::labs(static_cast<long>(s.second) - static_cast<long>(f->fmt.pix.height));
          if (best_cost < 0 || cost < best_cost) {
            best_cost = cost;
            best = s;
          }
        }
        if (request == VIDIOC_S_FMT) {
          d.pixelformat = e->pixelformat;
          d.width = best.first;
          d.height = best.second;
          if (std::find(e->rates_hz.begin(), e->rates_hz.end(), d.rate_hz) == e->rates_hz.end())
            d.rate_hz = e->rates_hz[0];
        } else {
          std::memset(&f->fmt.pix, 0, sizeof f->fmt.pix);
          f->fmt.pix.pixelformat = e->pixelformat;
          f->fmt.pix.width = best.first;
          f->fmt.pix.height = best.second;
          f->fmt.pix.field = V4L2_FIELD_NONE;
          f->fmt.pix.bytesperline = e->pixelformat == V4L2_PIX_FMT_YUYV ? best.first * 2 : 0;
          f->fmt.pix.sizeimage = best.first * best.second * 2;
          f->fmt.pix.colorspace = V4L2_COLORSPACE_SRGB;
          return 0;
        }
      }
      std::memset(&f->fmt.pix, 0, sizeof f->fmt.pix);
      f->fmt.pix.pixelformat = d.pixelformat;
      f->fmt.pix.width = d.width;
      f->fmt.pix.height = d.height;
      f->fmt.pix.field = V4L2_FIELD_NONE;
      f->fmt.pix.bytesperline = d.BytesPerLine();
      f->fmt.pix.sizeimage = d.SizeImage();
      f->fmt.pix.colorspace = V4L2_COLORSPACE_SRGB;
      return 0;
    }
    case VIDIOC_G_PARM:
    case VIDIOC_S_PARM: {
      auto* p = static_cast<v4l2_streamparm*>(arg);
      if (p->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
      if (request == VIDIOC_S_PARM) {
        if (!owner_ok() || d.streaming) return Fail(EBUSY);
        const auto& tpf = p->parm.capture.timeperframe;
        const double want =
            tpf.numerator > 0 ? static_cast<double>(tpf.denominator) / tpf.numerator : 0;
        const EmulatedFormat* e = d.Format(d.pixelformat);
        std::uint32_t best = e->rates_hz[0];
        for (std::uint32_t r : e->rates_hz)
          if (std::fabs(r - want) < std::fabs(best - want)) best = r;
        if (want > 0) d.rate_hz = best;
      }
      std::memset(&p->parm, 0, sizeof p->parm);
      p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
      p->parm.capture.timeperframe = {1, d.rate_hz};
      p->parm.capture.readbuffers = 0;
      return 0;
    }
    case VIDIOC_REQBUFS: {
      auto* r = static_cast<v4l2_requestbuffers*>(arg);
      if (r->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || r->memory != V4L2_MEMORY_MMAP)
        return Fail(EINVAL);
      if (!owner_ok()) return Fail(EBUSY);
      if (d.streaming) return Fail(EBUSY);
      for (const auto& b : d.bufs)
        if (b.maps > 0) return Fail(EBUSY);  // "memory in use, cannot free"
      d.bufs.clear();
      d.queue.clear();
      d.done.clear();
      if (r->count == 0) {
        d.owner_fd = -1;
        return 0;
      }
      r->count = std::clamp<std::uint32_t>(r->count, 2, 32);
      d.bufs.resize(r->count);
      for (auto& b : d.bufs) b.memory.assign(d.SizeImage(), 0);
      d.owner_fd = fd;
      r->capabilities = V4L2_BUF_CAP_SUPPORTS_MMAP;
      return 0;
    }
    case VIDIOC_QUERYBUF:
    case VIDIOC_QBUF: {
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
      if (!owner_ok()) return Fail(EBUSY);
      if (b->index >= d.bufs.size()) return Fail(EINVAL);
      Device::Buf& buf = d.bufs[b->index];
      if (request == VIDIOC_QBUF) {
        if (b->memory != V4L2_MEMORY_MMAP || buf.queued) return Fail(EINVAL);  // already queued
        buf.queued = true;
        d.queue.push_back(b->index);
      }
      b->memory = V4L2_MEMORY_MMAP;
      b->length = static_cast<std::uint32_t>(buf.memory.size());
      b->m.offset = b->index * kOffsetStride;
      b->flags = (buf.queued ? V4L2_BUF_FLAG_QUEUED : 0) |
                 (buf.maps > 0 ? V4L2_BUF_FLAG_MAPPED : 0) | d.o.timestamp_flags;
      b->bytesused = buf.bytesused;
      return 0;
    }
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF: {
      if (*static_cast<int*>(arg) != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
      if (!owner_ok()) return Fail(EBUSY);
      if (request == VIDIOC_STREAMON) {
        if (d.bufs.empty()) return Fail(EINVAL);
        if (!d.streaming) {
          d.streaming = true;
          d.next_sequence = 0;
          d.produced = 0;
          d.done.clear();
          d.stream_start = std::chrono::steady_clock::now();
        }
      } else {
        d.streaming = false;
        d.queue.clear();
        d.done.clear();
        for (auto& b : d.bufs) b.queued = false;
      }
      return 0;
    }
    case VIDIOC_DQBUF: {
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP)
        return Fail(EINVAL);
      if (!owner_ok()) return Fail(EBUSY);
      if (!d.streaming) return Fail(EINVAL);
      if (d.o.disconnect_after_frames >= 0 && d.delivered >= d.o.disconnect_after_frames) {
        d.gone = true;  // unplugged: from now on every call on this device fails
        return Fail(ENODEV);
      }
      if (!FrameReady(d))
        return file.nonblocking ? Fail(EAGAIN) : Fail(EINVAL);  // (a blocking emulator would hang)
      if (d.o.eagain_every > 0 && (d.delivered + 1) % d.o.eagain_every == 0 &&
          !d.eagain_done_for_next) {
        d.eagain_done_for_next = true;
        ++eagain_injected_;
        return Fail(EAGAIN);
      }
      d.eagain_done_for_next = false;
      std::uint32_t index;
      if (d.o.real_time) {  // filled on the clock by Advance()
        index = d.done.front();
        d.done.pop_front();
      } else {  // filled now, with the next sequence number
        while (d.o.drop_sequences.count(d.next_sequence)) ++d.next_sequence;
        index = d.queue.front();
        d.queue.pop_front();
        Fill(d, index, d.next_sequence++);
      }
      Device::Buf& buf = d.bufs[index];
      buf.queued = false;
      const std::uint32_t seq = buf.sequence;
      ++d.delivered;
      b->index = index;
      b->bytesused = buf.bytesused;
      b->flags = buf.flags;
      b->field = V4L2_FIELD_NONE;
      b->timestamp = buf.timestamp;
      b->sequence = seq;
      b->length = static_cast<std::uint32_t>(buf.memory.size());
      b->m.offset = index * kOffsetStride;
      return 0;
    }
    case VIDIOC_QUERYCTRL:
    case VIDIOC_QUERY_EXT_CTRL: {
      const bool ext = request == VIDIOC_QUERY_EXT_CTRL;
      std::uint32_t id =
          ext ? static_cast<v4l2_query_ext_ctrl*>(arg)->id : static_cast<v4l2_queryctrl*>(arg)->id;
      const EmulatedControl* c = nullptr;
      if (id & (V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND)) {
        const std::uint32_t after = id & ~(V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND);
        for (const auto& x : d.controls)
          if (x.id > after) {
            c = &x;
            break;
          }
      } else {
        c = d.Control(id);
      }
      if (!c) return Fail(EINVAL);
      if (ext) {
        auto* q = static_cast<v4l2_query_ext_ctrl*>(arg);
        std::memset(q, 0, sizeof *q);
        q->id = c->id;
        q->type = c->type;
        CopyName(q->name, sizeof q->name, c->name);
        q->minimum = c->minimum;
        q->maximum = c->maximum;
        q->step = static_cast<std::uint64_t>(c->step);
        q->default_value = c->default_value;
        q->flags = c->flags;
        q->elem_size = 4;
        q->elems = 1;
      } else {
        auto* q = static_cast<v4l2_queryctrl*>(arg);
        std::memset(q, 0, sizeof *q);
        q->id = c->id;
        q->type = c->type;
        CopyName(q->name, sizeof q->name, c->name);
        q->minimum = static_cast<std::int32_t>(c->minimum);
        q->maximum = static_cast<std::int32_t>(c->maximum);
        q->step = static_cast<std::int32_t>(c->step);
        q->default_value = static_cast<std::int32_t>(c->default_value);
        q->flags = c->flags;
      }
      return 0;
    }
    case VIDIOC_QUERYMENU: {
      auto* m = static_cast<v4l2_querymenu*>(arg);
      const EmulatedControl* c = d.Control(m->id);
      if (!c || c->type != V4L2_CTRL_TYPE_MENU) return Fail(EINVAL);
      const std::int64_t i = static_cast<std::int64_t>(m->index) - c->minimum;
      if (i < 0 || i >= static_cast<std::int64_t>(c->menu.size()) || c->menu[i].empty())
        return Fail(EINVAL);
      CopyName(m->name, sizeof m->name, c->menu[i]);
      return 0;
    }
    case VIDIOC_G_CTRL:
    case VIDIOC_S_CTRL: {
      auto* v = static_cast<v4l2_control*>(arg);
      EmulatedControl* c = d.Control(v->id);
      if (!c || c->type == V4L2_CTRL_TYPE_CTRL_CLASS) return Fail(EINVAL);
      if (request == VIDIOC_G_CTRL) {
        v->value = static_cast<std::int32_t>(c->value);
        return 0;
      }
      if (c->flags & V4L2_CTRL_FLAG_READ_ONLY) return Fail(EACCES);
      if (v->value < c->minimum || v->value > c->maximum) return Fail(ERANGE);
      if (c->type == V4L2_CTRL_TYPE_MENU) {
        const std::int64_t i = v->value - c->minimum;
        if (i >= static_cast<std::int64_t>(c->menu.size()) || c->menu[i].empty())
          return Fail(EINVAL);
      }
      c->value = v->value;
      // Turning an automatic mode off makes its manual control active (as UVC does).
      auto activate = [&](std::uint32_t manual_id, bool active) {
        if (EmulatedControl* m = d.Control(manual_id)) {
          if (active)
            m->flags &= ~V4L2_CTRL_FLAG_INACTIVE;
          else
            m->flags |= V4L2_CTRL_FLAG_INACTIVE;
        }
      };
      if (c->id == V4L2_CID_EXPOSURE_AUTO)
        activate(V4L2_CID_EXPOSURE_ABSOLUTE, c->value == V4L2_EXPOSURE_MANUAL);
      if (c->id == V4L2_CID_FOCUS_AUTO) activate(V4L2_CID_FOCUS_ABSOLUTE, c->value == 0);
      if (c->id == V4L2_CID_AUTO_WHITE_BALANCE)
        activate(V4L2_CID_WHITE_BALANCE_TEMPERATURE, c->value == 0);
      return 0;
    }
    default:
      return Fail(ENOTTY);
  }
}

void* EmulatedV4l2::Mmap(std::size_t length, int prot, int flags, int fd, off_t offset) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = files_.find(fd);
  if (it == files_.end()) {
    errno = EBADF;
    return MAP_FAILED;
  }
  Device& d = *it->second.device;
  if (d.gone) {
    errno = ENODEV;
    return MAP_FAILED;
  }
  if (!(flags & MAP_SHARED) || offset % kOffsetStride != 0) {
    errno = EINVAL;
    return MAP_FAILED;
  }
  const std::size_t index = static_cast<std::size_t>(offset / kOffsetStride);
  if (index >= d.bufs.size() || length != d.bufs[index].memory.size()) {
    errno = EINVAL;
    return MAP_FAILED;
  }
  ++d.bufs[index].maps;
  ++mapped_;
  return d.bufs[index].memory.data();
}

int EmulatedV4l2::Munmap(void* address, std::size_t length) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (auto& [path, d] : devices_)
    for (auto& b : d->bufs)
      if (b.memory.data() == address && b.maps > 0) {
        if (length != b.memory.size()) return Fail(EINVAL);
        --b.maps;
        --mapped_;
        return 0;
      }
  return Fail(EINVAL);
}

int EmulatedV4l2::Poll(struct pollfd* fds, nfds_t count, int timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    int ready = 0;
    double wait_s = 0;     // real time: until the next frame is due
    bool waiting = false;  // a real-time device may still deliver before the deadline
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (nfds_t i = 0; i < count; ++i) {
        fds[i].revents = 0;
        auto it = files_.find(fds[i].fd);
        if (it == files_.end()) {
          fds[i].revents = POLLNVAL;
        } else {
          Device& d = *it->second.device;
          if (d.gone ||
              (d.o.disconnect_after_frames >= 0 && d.delivered >= d.o.disconnect_after_frames)) {
            fds[i].revents = POLLERR | POLLHUP;
          } else if (!d.streaming) {
            fds[i].revents = POLLERR;
          } else if (FrameReady(d)) {
            fds[i].revents = fds[i].events & (POLLIN | POLLRDNORM);
          } else if (d.o.real_time) {
            waiting = true;
            const bool stalled =
                d.o.stall_after_frames >= 0 && d.produced >= d.o.stall_after_frames;
            const double remaining_s =
                std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
            if (d.queue.empty() || stalled) {
              wait_s = std::max(wait_s, remaining_s);  // nothing can come: a real timeout
            } else {
              const double due_s = static_cast<double>(d.next_sequence) / d.rate_hz;
              const double now_s =
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - d.stream_start)
                      .count();
              wait_s = std::max(wait_s, std::min(due_s - now_s, remaining_s));
            }
          }
        }
        if (fds[i].revents) ++ready;
      }
    }
    if (ready > 0) return ready;
    const auto now = std::chrono::steady_clock::now();
    // Not in real time nothing will come: an immediate timeout, so that tests stay fast.
    if (!waiting || now >= deadline) return 0;
    const auto wake = std::min(
        deadline,
        now + std::chrono::microseconds(static_cast<long>(std::max(wait_s, 0.0) * 1e6) + 100));
    std::this_thread::sleep_until(wake);
  }
}

}  // namespace meshsteer::capture
