#include "vision/capture/v4l2_device.h"

#include <dirent.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "core/error.h"

namespace meshsteer::capture {
namespace {

std::string FormatDouble(double v, int decimals) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", decimals, v);
  return b;
}

class RealSyscalls : public V4l2Syscalls {
 public:
  int Open(const char* path, int flags) override { return ::open(path, flags); }
  int Close(int fd) override { return ::close(fd); }
  int Ioctl(int fd, unsigned long request, void* arg) override { return ::ioctl(fd, request, arg); }
  void* Mmap(std::size_t length, int prot, int flags, int fd, off_t offset) override {
    return ::mmap(nullptr, length, prot, flags, fd, offset);
  }
  int Munmap(void* address, std::size_t length) override { return ::munmap(address, length); }
  int Poll(struct pollfd* fds, nfds_t count, int timeout_ms) override {
    return ::poll(fds, count, timeout_ms);
  }
  std::vector<std::string> ListDevices() override {
    std::vector<std::pair<long, std::string>> found;
    if (DIR* dir = ::opendir("/dev")) {
      while (const dirent* e = ::readdir(dir)) {
        const std::string name = e->d_name;
        if (name.size() > 5 && name.compare(0, 5, "video") == 0 &&
            std::all_of(name.begin() + 5, name.end(),
                        [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }))
          found.emplace_back(std::stol(name.substr(5)), "/dev/" + name);
      }
      ::closedir(dir);
    }
    std::sort(found.begin(), found.end());
    std::vector<std::string> out;
    for (auto& f : found) out.push_back(f.second);
    return out;
  }
};

V4l2Syscalls* g_syscalls = nullptr;

std::string CString(const unsigned char* s, std::size_t n) {
  std::size_t len = 0;
  while (len < n && s[len] != 0) ++len;
  return std::string(reinterpret_cast<const char*>(s), len);
}

std::string ErrnoText(int e) { return std::strerror(e); }

}  // namespace

V4l2Syscalls& RealV4l2Syscalls() {
  static RealSyscalls real;
  return real;
}
V4l2Syscalls& CurrentV4l2Syscalls() { return g_syscalls ? *g_syscalls : RealV4l2Syscalls(); }
void SetV4l2Syscalls(V4l2Syscalls* syscalls) { g_syscalls = syscalls; }

std::string FourccToString(std::uint32_t f) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((f >> (8 * i)) & 0xFF);
    s += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  }
  if (f & (1u << 31)) s[3] = static_cast<char>(s[3] & 0x7F);
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

std::uint32_t ParseFourcc(const std::string& text) {
  std::string t = text;
  for (char& c : t) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (t == "MJPEG") t = "MJPG";
  if (t.size() < 1 || t.size() > 4)
    ThrowInputError(
        "--format", "",
        "'" + text + "' is not a pixel format (expected a four-character code like MJPG or YUYV)");
  while (t.size() < 4) t += ' ';
  return v4l2_fourcc(t[0], t[1], t[2], t[3]);
}

bool V4l2Capabilities::video_capture() const { return device_caps & V4L2_CAP_VIDEO_CAPTURE; }
bool V4l2Capabilities::streaming() const { return device_caps & V4L2_CAP_STREAMING; }

std::vector<std::string> V4l2Capabilities::Names() const {
  static const std::pair<std::uint32_t, const char*> kNames[] = {
      {V4L2_CAP_VIDEO_CAPTURE, "video_capture"},
      {V4L2_CAP_VIDEO_OUTPUT, "video_output"},
      {V4L2_CAP_VIDEO_OVERLAY, "video_overlay"},
      {V4L2_CAP_VBI_CAPTURE, "vbi_capture"},
      {V4L2_CAP_VIDEO_CAPTURE_MPLANE, "video_capture_mplane"},
      {V4L2_CAP_VIDEO_OUTPUT_MPLANE, "video_output_mplane"},
      {V4L2_CAP_VIDEO_M2M, "video_m2m"},
      {V4L2_CAP_VIDEO_M2M_MPLANE, "video_m2m_mplane"},
      {V4L2_CAP_TUNER, "tuner"},
      {V4L2_CAP_AUDIO, "audio"},
      {V4L2_CAP_RADIO, "radio"},
      {V4L2_CAP_SDR_CAPTURE, "sdr_capture"},
      {V4L2_CAP_EXT_PIX_FORMAT, "ext_pix_format"},
      {V4L2_CAP_META_CAPTURE, "meta_capture"},
      {V4L2_CAP_READWRITE, "readwrite"},
      {V4L2_CAP_STREAMING, "streaming"},
      {V4L2_CAP_META_OUTPUT, "meta_output"},
      {V4L2_CAP_TOUCH, "touch"},
      {V4L2_CAP_IO_MC, "io_mc"}};
  std::vector<std::string> out;
  for (const auto& [bit, name] : kNames)
    if (device_caps & bit) out.push_back(name);
  return out;
}

std::string V4l2Control::TypeName() const {
  switch (type) {
    case V4L2_CTRL_TYPE_INTEGER:
      return "int";
    case V4L2_CTRL_TYPE_BOOLEAN:
      return "bool";
    case V4L2_CTRL_TYPE_MENU:
      return "menu";
    case V4L2_CTRL_TYPE_INTEGER_MENU:
      return "intmenu";
    case V4L2_CTRL_TYPE_BUTTON:
      return "button";
    case V4L2_CTRL_TYPE_INTEGER64:
      return "int64";
    case V4L2_CTRL_TYPE_STRING:
      return "string";
    case V4L2_CTRL_TYPE_BITMASK:
      return "bitmask";
    default:
      return "type" + std::to_string(type);
  }
}

void V4l2StreamOptions::Check() const {
  if (buffers < 2 || buffers > 32)
    ThrowInputError("--buffers", "", "must be 2..32 (got " + std::to_string(buffers) + ")");
  if (timeout_ms < 1) ThrowInputError("timeout", "", "must be positive");
  if (!(rate_hz >= 0 && rate_hz <= 10000))
    ThrowInputError("--rate", "", "must be 0..10000 frames/s");
  if ((width == 0) != (height == 0)) ThrowInputError("--size", "", "give both width and height");
  if (width > 16384 || height > 16384) ThrowInputError("--size", "", "larger than 16384 pixels");
  if (!(exposure_ms >= 0 && exposure_ms <= 10000))
    ThrowInputError("--exposure-ms", "", "must be 0..10000 ms");
  if (exposure_ms > 0 && !lock_exposure)
    ThrowInputError("--exposure-ms", "", "needs the exposure locked (it is set in manual mode)");
}

bool V4l2Frame::error_flag() const { return flags & V4L2_BUF_FLAG_ERROR; }

std::string V4l2StreamStats::TimestampType() const {
  switch (timestamp_flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) {
    case V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC:
      return "monotonic";
    case V4L2_BUF_FLAG_TIMESTAMP_COPY:
      return "copy";
    default:
      return "unknown";
  }
}

std::unique_ptr<V4l2Device> V4l2Device::Open(const std::string& path) {
  V4l2Syscalls& sys = CurrentV4l2Syscalls();
  int fd;
  do {
    fd = sys.Open(path.c_str(), O_RDWR | O_NONBLOCK | O_CLOEXEC);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) {
    const int e = errno;
    if (e == ENOENT || e == ENODEV || e == ENXIO)
      ThrowInputError(path, "", "no such camera device (is it plugged in?)");
    if (e == EACCES || e == EPERM)
      ThrowInputError(path, "", "permission denied (add the user to the 'video' group)");
    if (e == EBUSY) ThrowInputError(path, "", "the camera is busy (another program is using it)");
    ThrowInputError(path, "", "cannot open: " + ErrnoText(e));
  }
  std::unique_ptr<V4l2Device> device(new V4l2Device(path, fd));
  v4l2_capability cap;
  std::memset(&cap, 0, sizeof cap);
  if (device->Xioctl(VIDIOC_QUERYCAP, &cap) < 0) {
    const int e = errno;
    if (e == ENOTTY || e == EINVAL) ThrowInputError(path, "", "not a V4L2 device");
    ThrowInputError(path, "", "VIDIOC_QUERYCAP failed: " + ErrnoText(e));
  }
  V4l2Capabilities& c = device->caps_;
  c.driver = CString(cap.driver, sizeof cap.driver);
  c.card = CString(cap.card, sizeof cap.card);
  c.bus_info = CString(cap.bus_info, sizeof cap.bus_info);
  c.version = cap.version;
  c.capabilities = cap.capabilities;
  c.device_caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  if (!c.video_capture()) {
    if (c.device_caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE)
      ThrowInputError(path, "",
                      "multi-planar capture devices are not supported yet (" + c.card + ")");
    ThrowInputError(path, "",
                    "not a video capture device (" + c.card +
                        "; its other nodes may be, e.g. metadata nodes are not)");
  }
  if (!c.streaming())
    ThrowInputError(path, "", "the device has no streaming I/O (mmap), which meshsteer needs");
  return device;
}

V4l2Device::V4l2Device(std::string path, int fd)
    : path_(std::move(path)), fd_(fd), sys_(&CurrentV4l2Syscalls()) {}

V4l2Device::~V4l2Device() {
  StopStreaming();
  if (fd_ >= 0) sys_->Close(fd_);
}

int V4l2Device::Xioctl(unsigned long request, void* arg) {
  int r;
  do {
    r = sys_->Ioctl(fd_, request, arg);
  } while (r < 0 && errno == EINTR);
  return r;
}

std::string V4l2Device::Where() const {
  if (stats_.frames == 0) return "before the first frame";
  char t[64];
  std::snprintf(t, sizeof t, "%.3f", stats_.last_timestamp_s - stats_.first_timestamp_s);
  return "after frame " + std::to_string(stats_.frames) + " (sequence " +
         std::to_string(stats_.last_sequence) + ", " + t + " s into the stream)";
}

std::vector<V4l2FormatInfo> V4l2Device::EnumerateFormats() {
  std::vector<V4l2FormatInfo> formats;
  for (std::uint32_t i = 0; i < 256; ++i) {
    v4l2_fmtdesc d;
    std::memset(&d, 0, sizeof d);
    d.index = i;
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (Xioctl(VIDIOC_ENUM_FMT, &d) < 0) break;
    V4l2FormatInfo f;
    f.pixelformat = d.pixelformat;
    f.description = CString(d.description, sizeof d.description);
    f.compressed = d.flags & V4L2_FMT_FLAG_COMPRESSED;
    for (std::uint32_t j = 0; j < 1024; ++j) {
      v4l2_frmsizeenum s;
      std::memset(&s, 0, sizeof s);
      s.index = j;
      s.pixel_format = d.pixelformat;
      if (Xioctl(VIDIOC_ENUM_FRAMESIZES, &s) < 0) break;
      V4l2FrameSize size;
      if (s.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
        size.width = s.discrete.width;
        size.height = s.discrete.height;
        for (std::uint32_t k = 0; k < 256; ++k) {
          v4l2_frmivalenum iv;
          std::memset(&iv, 0, sizeof iv);
          iv.index = k;
          iv.pixel_format = d.pixelformat;
          iv.width = size.width;
          iv.height = size.height;
          if (Xioctl(VIDIOC_ENUM_FRAMEINTERVALS, &iv) < 0) break;
          if (iv.type == V4L2_FRMIVAL_TYPE_DISCRETE) {
            size.intervals.push_back({iv.discrete.numerator, iv.discrete.denominator});
          } else {
            // Stepwise/continuous: report the fastest and slowest ends.
            size.intervals.push_back({iv.stepwise.min.numerator, iv.stepwise.min.denominator});
            size.intervals.push_back({iv.stepwise.max.numerator, iv.stepwise.max.denominator});
            break;
          }
        }
        f.sizes.push_back(size);
      } else {
        size.stepwise = true;
        size.width = s.stepwise.max_width;
        size.height = s.stepwise.max_height;
        size.min_width = s.stepwise.min_width;
        size.min_height = s.stepwise.min_height;
        size.step_width = s.stepwise.step_width;
        size.step_height = s.stepwise.step_height;
        f.sizes.push_back(size);
        break;
      }
    }
    formats.push_back(std::move(f));
  }
  return formats;
}

std::vector<V4l2Control> V4l2Device::EnumerateControls() {
  std::vector<V4l2Control> controls;
  bool extended = true;
  std::uint32_t next = V4L2_CTRL_FLAG_NEXT_CTRL;
  for (int guard = 0; guard < 4096; ++guard) {
    V4l2Control c;
    if (extended) {
      v4l2_query_ext_ctrl q;
      std::memset(&q, 0, sizeof q);
      q.id = next;
      if (Xioctl(VIDIOC_QUERY_EXT_CTRL, &q) < 0) {
        if (guard == 0 && errno == ENOTTY) {  // old driver: plain QUERYCTRL
          extended = false;
          --guard;
          continue;
        }
        break;
      }
      c.id = q.id;
      c.name = std::string(q.name, strnlen(q.name, sizeof q.name));
      c.type = q.type;
      c.minimum = q.minimum;
      c.maximum = q.maximum;
      c.step = static_cast<std::int64_t>(q.step);
      c.default_value = q.default_value;
      c.flags = q.flags;
    } else {
      v4l2_queryctrl q;
      std::memset(&q, 0, sizeof q);
      q.id = next;
      if (Xioctl(VIDIOC_QUERYCTRL, &q) < 0) break;
      c.id = q.id;
      c.name = CString(q.name, sizeof q.name);
      c.type = q.type;
      c.minimum = q.minimum;
      c.maximum = q.maximum;
      c.step = q.step;
      c.default_value = q.default_value;
      c.flags = q.flags;
    }
    next = c.id | V4L2_CTRL_FLAG_NEXT_CTRL;
    if (c.type == V4L2_CTRL_TYPE_CTRL_CLASS || (c.flags & V4L2_CTRL_FLAG_DISABLED)) continue;
    if (c.type == V4L2_CTRL_TYPE_MENU || c.type == V4L2_CTRL_TYPE_INTEGER_MENU) {
      for (std::int64_t i = c.minimum; i <= c.maximum && i - c.minimum < 256; ++i) {
        v4l2_querymenu m;
        std::memset(&m, 0, sizeof m);
        m.id = c.id;
        m.index = static_cast<std::uint32_t>(i);
        if (Xioctl(VIDIOC_QUERYMENU, &m) < 0) continue;  // gaps in a menu are normal
        c.menu.emplace_back(i, c.type == V4L2_CTRL_TYPE_MENU
                                   ? CString(m.name, sizeof m.name)
                                   : std::to_string(static_cast<long long>(m.value)));
      }
    }
    const bool simple = c.type == V4L2_CTRL_TYPE_INTEGER || c.type == V4L2_CTRL_TYPE_BOOLEAN ||
                        c.type == V4L2_CTRL_TYPE_MENU || c.type == V4L2_CTRL_TYPE_INTEGER_MENU ||
                        c.type == V4L2_CTRL_TYPE_BITMASK;
    if (simple && !(c.flags & V4L2_CTRL_FLAG_WRITE_ONLY)) {
      v4l2_control g;
      std::memset(&g, 0, sizeof g);
      g.id = c.id;
      if (Xioctl(VIDIOC_G_CTRL, &g) == 0) {
        c.current = g.value;
        c.has_current = true;
      }
    } else if (c.type == V4L2_CTRL_TYPE_INTEGER64 && !(c.flags & V4L2_CTRL_FLAG_WRITE_ONLY)) {
      v4l2_ext_control e;
      std::memset(&e, 0, sizeof e);
      e.id = c.id;
      v4l2_ext_controls es;
      std::memset(&es, 0, sizeof es);
      es.which = V4L2_CTRL_WHICH_CUR_VAL;
      es.count = 1;
      es.controls = &e;
      if (Xioctl(VIDIOC_G_EXT_CTRLS, &es) == 0) {
        c.current = e.value64;
        c.has_current = true;
      }
    }
    controls.push_back(std::move(c));
  }
  return controls;
}

V4l2Negotiated V4l2Device::Negotiate(const V4l2StreamOptions& options) {
  options.Check();
  if (streaming_) StopStreaming();
  buffers_requested_ = options.buffers;
  timeout_ms_ = options.timeout_ms;
  const std::vector<V4l2FormatInfo> formats = EnumerateFormats();
  if (formats.empty()) ThrowInputError(path_, "", "the device lists no capture formats");
  std::uint32_t want = options.pixelformat;
  auto offered = [&](std::uint32_t f) {
    return std::any_of(formats.begin(), formats.end(),
                       [f](const V4l2FormatInfo& i) { return i.pixelformat == f; });
  };
  if (want == 0) {
    want = offered(V4L2_PIX_FMT_MJPEG)  ? V4L2_PIX_FMT_MJPEG
           : offered(V4L2_PIX_FMT_YUYV) ? V4L2_PIX_FMT_YUYV
                                        : formats[0].pixelformat;
  }
  std::string list;
  for (const auto& f : formats) list += (list.empty() ? "" : " ") + FourccToString(f.pixelformat);
  if (!offered(want))
    ThrowInputError(path_, "",
                    "the device does not offer pixel format " + FourccToString(want) +
                        " (it offers: " + list + ")");

  v4l2_format fmt;
  std::memset(&fmt, 0, sizeof fmt);
  fmt.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Xioctl(VIDIOC_G_FMT, &fmt) < 0)
    ThrowInputError(path_, "", "VIDIOC_G_FMT failed: " + ErrnoText(errno));
  fmt.fmt.pix.pixelformat = want;
  if (options.width > 0) {
    fmt.fmt.pix.width = options.width;
    fmt.fmt.pix.height = options.height;
  }
  fmt.fmt.pix.field = V4L2_FIELD_NONE;
  fmt.fmt.pix.bytesperline = 0;
  fmt.fmt.pix.sizeimage = 0;
  if (Xioctl(VIDIOC_S_FMT, &fmt) < 0) {
    if (errno == EBUSY)
      ThrowInputError(path_, "", "the camera is busy (another program is streaming from it)");
    if (errno == ENODEV) ThrowInputError(path_, "", "the camera was unplugged");
    ThrowInputError(path_, "",
                    "VIDIOC_S_FMT refused " + FourccToString(want) + ": " + ErrnoText(errno));
  }
  if (fmt.fmt.pix.pixelformat != want)
    ThrowInputError(path_, "",
                    "the driver replaced pixel format " + FourccToString(want) + " by " +
                        FourccToString(fmt.fmt.pix.pixelformat));
  negotiated_ = V4l2Negotiated();
  negotiated_.pixelformat = fmt.fmt.pix.pixelformat;
  negotiated_.width = fmt.fmt.pix.width;
  negotiated_.height = fmt.fmt.pix.height;
  negotiated_.bytes_per_line = fmt.fmt.pix.bytesperline;
  negotiated_.size_image = fmt.fmt.pix.sizeimage;
  if (negotiated_.width == 0 || negotiated_.height == 0)
    ThrowInputError(path_, "", "the driver set an empty image size");

  v4l2_streamparm parm;
  std::memset(&parm, 0, sizeof parm);
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Xioctl(VIDIOC_G_PARM, &parm) == 0) {
    negotiated_.rate_settable = parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME;
    if (options.rate_hz > 0 && negotiated_.rate_settable) {
      // timeperframe = 1 / rate, as an exact fraction for integer rates and 1/1000 s otherwise.
      const double r = options.rate_hz;
      if (std::fabs(r - std::round(r)) < 1e-9) {
        parm.parm.capture.timeperframe = {1, static_cast<std::uint32_t>(std::lround(r))};
      } else {
        parm.parm.capture.timeperframe = {1000, static_cast<std::uint32_t>(std::lround(r * 1000))};
      }
      if (Xioctl(VIDIOC_S_PARM, &parm) < 0 && errno == EBUSY)
        ThrowInputError(path_, "", "the camera is busy (cannot set the frame rate)");
      std::memset(&parm, 0, sizeof parm);
      parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      Xioctl(VIDIOC_G_PARM, &parm);
    }
    negotiated_.interval = {parm.parm.capture.timeperframe.numerator,
                            parm.parm.capture.timeperframe.denominator};
  }
  return negotiated_;
}

std::vector<V4l2LockResult> V4l2Device::LockControls(const V4l2StreamOptions& options) {
  std::vector<V4l2LockResult> results;
  const std::vector<V4l2Control> controls = EnumerateControls();
  auto find = [&](std::uint32_t id) -> const V4l2Control* {
    for (const auto& c : controls)
      if (c.id == id) return &c;
    return nullptr;
  };
  // Sets one control; returns "" or why it failed.
  auto set = [&](const V4l2Control& c, std::int64_t value) -> std::string {
    if (c.flags & V4L2_CTRL_FLAG_READ_ONLY) return "read-only";
    if (c.flags & V4L2_CTRL_FLAG_GRABBED) return "grabbed (in use)";
    v4l2_control s;
    std::memset(&s, 0, sizeof s);
    s.id = c.id;
    s.value = static_cast<std::int32_t>(value);
    if (Xioctl(VIDIOC_S_CTRL, &s) < 0) return ErrnoText(errno);
    return "";
  };
  auto lock = [&](const char* what, bool wanted, std::uint32_t id, std::int64_t off_value,
                  const char* off_name, std::uint32_t alt_id, std::int64_t alt_off,
                  const char* alt_name) {
    if (!wanted) return;
    V4l2LockResult r;
    r.what = what;
    const V4l2Control* c = find(id);
    std::int64_t off = off_value;
    const char* off_text = off_name;
    if (!c && alt_id) {
      c = find(alt_id);
      off = alt_off;
      off_text = alt_name;
    }
    if (!c) {
      r.message = std::string("no automatic ") + what + " control (left as the device has it)";
      results.push_back(r);
      return;
    }
    r.present = true;
    const std::string before = c->has_current ? std::to_string(c->current) : "?";
    const std::string err = set(*c, off);
    r.locked = err.empty();
    r.message = "'" + c->name + "' " + before + " -> " + std::to_string(off) + " (" + off_text +
                ")" + (err.empty() ? "" : ": failed: " + err);
    results.push_back(r);
  };
  lock("exposure", options.lock_exposure, V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL, "manual",
       V4L2_CID_AUTOGAIN, 0, "off");
  if (options.lock_exposure) {
    // Keep the frame rate constant in low light (UVC's "exposure, dynamic framerate").
    if (const V4l2Control* p = find(V4L2_CID_EXPOSURE_AUTO_PRIORITY)) set(*p, 0);
  }
  if (options.lock_exposure && options.exposure_ms > 0) {
    V4l2LockResult r;
    r.what = "exposure_time";
    const V4l2Control* c = find(V4L2_CID_EXPOSURE_ABSOLUTE);
    if (!c) {
      r.message = "no exposure time control: " + FormatDouble(options.exposure_ms, 1) +
                  " ms not set (left as the device has it)";
    } else {
      r.present = true;
      const auto ms = [](std::int64_t v) { return FormatDouble(v / 10.0, 1) + " ms"; };
      std::int64_t v = std::llround(options.exposure_ms * 10.0);  // 100 us units
      v = std::clamp(v, c->minimum, c->maximum);
      if (c->step > 1) v = c->minimum + (v - c->minimum + c->step / 2) / c->step * c->step;
      v = std::min(v, c->maximum);
      const std::string before = c->has_current ? ms(c->current) : "?";
      const std::string err = set(*c, v);
      r.locked = err.empty();
      r.message = "'" + c->name + "' " + before + " -> " + ms(v);
      if (std::abs(v / 10.0 - options.exposure_ms) > 0.05)
        r.message += " (asked " + FormatDouble(options.exposure_ms, 1) + " ms; the device takes " +
                     ms(c->minimum) + " to " + ms(c->maximum) + ")";
      if (!err.empty()) r.message += ": failed: " + err;
    }
    results.push_back(r);
  }
  lock("focus", options.lock_focus, V4L2_CID_FOCUS_AUTO, 0, "off", 0, 0, "");
  lock("white_balance", options.lock_white_balance, V4L2_CID_AUTO_WHITE_BALANCE, 0, "off",
       V4L2_CID_AUTO_N_PRESET_WHITE_BALANCE, V4L2_WHITE_BALANCE_MANUAL, "manual");
  return results;
}

void V4l2Device::StartStreaming() {
  if (streaming_) return;
  if (disconnected_) ThrowInputError(path_, "", "the camera was unplugged");
  if (negotiated_.width == 0) Negotiate(V4l2StreamOptions());
  v4l2_requestbuffers req;
  std::memset(&req, 0, sizeof req);
  req.count = static_cast<std::uint32_t>(buffers_requested_);
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (Xioctl(VIDIOC_REQBUFS, &req) < 0) {
    if (errno == EBUSY)
      ThrowInputError(path_, "", "the camera is busy (another program is streaming from it)");
    ThrowInputError(path_, "", "VIDIOC_REQBUFS (mmap) failed: " + ErrnoText(errno));
  }
  if (req.count < 2)
    ThrowInputError(
        path_, "", "the driver gave " + std::to_string(req.count) + " buffers (at least 2 needed)");
  buffers_.assign(req.count, Buffer());
  auto mmap_buffer = [](std::uint32_t i) {
    v4l2_buffer b;
    std::memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = i;
    return b;
  };
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b = mmap_buffer(i);
    if (Xioctl(VIDIOC_QUERYBUF, &b) < 0) {
      const int e = errno;
      StopStreaming();
      ThrowInputError(path_, "", "VIDIOC_QUERYBUF failed: " + ErrnoText(e));
    }
    void* p = sys_->Mmap(b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
    if (p == MAP_FAILED) {
      const int e = errno;
      StopStreaming();
      ThrowInputError(path_, "",
                      "mmap of buffer " + std::to_string(i) + " failed: " + ErrnoText(e));
    }
    buffers_[i] = {p, b.length};
  }
  for (std::uint32_t i = 0; i < req.count; ++i) {
    v4l2_buffer b = mmap_buffer(i);
    if (Xioctl(VIDIOC_QBUF, &b) < 0) {
      const int e = errno;
      StopStreaming();
      ThrowInputError(path_, "", "VIDIOC_QBUF failed: " + ErrnoText(e));
    }
  }
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (Xioctl(VIDIOC_STREAMON, &type) < 0) {
    const int e = errno;
    StopStreaming();
    ThrowInputError(path_, "", "VIDIOC_STREAMON failed: " + ErrnoText(e));
  }
  streaming_ = true;
  stats_ = V4l2StreamStats();
}

V4l2ReadResult V4l2Device::Read(V4l2Frame* frame) {
  V4l2ReadResult result;
  if (disconnected_) {
    result.status = V4l2ReadStatus::kDisconnected;
    result.message = path_ + ": the camera was unplugged " + Where();
    return result;
  }
  if (!streaming_) {
    result.status = V4l2ReadStatus::kStopped;
    result.message = path_ + ": not streaming";
    return result;
  }
  auto disconnect = [&](int e) {
    disconnected_ = true;
    result.status = V4l2ReadStatus::kDisconnected;
    result.message = path_ + ": the camera stopped (" +
                     (e ? ErrnoText(e) : std::string("poll error")) + "; unplugged?) " + Where() +
                     "; the frames before were kept";
    return result;
  };
  v4l2_buffer b;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms_);
  auto timeout = [&] {
    result.status = V4l2ReadStatus::kTimeout;
    result.message = path_ + ": no frame within " + std::to_string(timeout_ms_) + " ms " + Where();
    return result;
  };
  for (int attempt = 0;; ++attempt) {
    // A driver that says "ready" in poll but EAGAIN in DQBUF must not spin forever.
    if (attempt > 0 && std::chrono::steady_clock::now() >= deadline) return timeout();
    std::memset(&b, 0, sizeof b);
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    if (Xioctl(VIDIOC_DQBUF, &b) == 0) break;
    const int e = errno;
    if (e == ENODEV || e == EIO || e == EPIPE) return disconnect(e);
    if (e != EAGAIN) {
      result.status = V4l2ReadStatus::kError;
      result.message = path_ + ": VIDIOC_DQBUF failed " + Where() + ": " + ErrnoText(e);
      return result;
    }
    // No frame ready: wait for one until the deadline (EINTR goes on waiting; a signal handler
    // that wants to stop sets its flag and the caller checks it between frames).
    pollfd p{fd_, POLLIN, 0};
    int n;
    do {
      p.revents = 0;
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      n = sys_->Poll(&p, 1, static_cast<int>(std::max<std::int64_t>(0, left.count())));
    } while (n < 0 && errno == EINTR);
    if (n < 0) {
      result.status = V4l2ReadStatus::kError;
      result.message = path_ + ": poll failed " + Where() + ": " + ErrnoText(errno);
      return result;
    }
    if (n == 0) return timeout();
    if (p.revents & (POLLERR | POLLHUP | POLLNVAL)) {
      // Ask the driver why (ENODEV after an unplug); a queue error with no errno is a stop too.
      std::memset(&b, 0, sizeof b);
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      if (Xioctl(VIDIOC_DQBUF, &b) == 0) break;
      if (errno == EAGAIN) {
        result.status = V4l2ReadStatus::kError;
        result.message = path_ + ": poll reported an error but the driver has no frame " + Where() +
                         " (no buffers queued?)";
        return result;
      }
      return disconnect(errno);
    }
  }
  if (b.index >= buffers_.size()) {
    result.status = V4l2ReadStatus::kError;
    result.message = path_ + ": the driver returned buffer " + std::to_string(b.index) + " of " +
                     std::to_string(buffers_.size());
    return result;
  }
  const Buffer& buf = buffers_[b.index];
  const std::size_t used = std::min<std::size_t>(b.bytesused, buf.length);
  const auto* bytes = static_cast<const std::uint8_t*>(buf.start);
  frame->data.assign(bytes, bytes + used);
  frame->sequence = b.sequence;
  frame->flags = b.flags;
  frame->buffer_length = static_cast<std::uint32_t>(buf.length);
  frame->timestamp_s =
      static_cast<double>(b.timestamp.tv_sec) + 1e-6 * static_cast<double>(b.timestamp.tv_usec);
  frame->index = stats_.frames;
  frame->dropped_before = 0;
  if (stats_.frames == 0) {
    stats_.first_sequence = b.sequence;
    stats_.first_timestamp_s = frame->timestamp_s;
  } else {
    const std::uint32_t gap = b.sequence - stats_.last_sequence;  // wraps correctly at 2^32
    if (gap > 1 && gap < 0x80000000u) {
      frame->dropped_before = gap - 1;
      stats_.dropped += gap - 1;
    }
    if (frame->timestamp_s < stats_.last_timestamp_s) stats_.timestamps_monotonic = false;
  }
  stats_.last_sequence = b.sequence;
  stats_.last_timestamp_s = frame->timestamp_s;
  stats_.timestamp_flags = b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK;
  if (b.flags & V4L2_BUF_FLAG_ERROR) ++stats_.error_frames;
  ++stats_.frames;
  // Give the buffer back at once (the data was copied).
  const std::uint32_t index = b.index;
  std::memset(&b, 0, sizeof b);
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  b.index = index;
  if (Xioctl(VIDIOC_QBUF, &b) < 0 && (errno == ENODEV || errno == EIO)) {
    // The frame is good; the next Read reports the unplug.
    disconnected_ = true;
  }
  return result;
}

void V4l2Device::StopStreaming() {
  if (streaming_ && !disconnected_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    Xioctl(VIDIOC_STREAMOFF, &type);
  }
  streaming_ = false;
  for (Buffer& b : buffers_)
    if (b.start) sys_->Munmap(b.start, b.length);
  if (!buffers_.empty() && !disconnected_) {
    v4l2_requestbuffers req;
    std::memset(&req, 0, sizeof req);
    req.count = 0;
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    Xioctl(VIDIOC_REQBUFS, &req);
  }
  buffers_.clear();
}

}  // namespace meshsteer::capture
