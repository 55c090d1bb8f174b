// meshsteer record: several V4L2 cameras at once into a take folder.
//
//   meshsteer record --camera /dev/video0 --camera /dev/video2 -o take/ [--size 1280x720]
//                    [--rate 30] [--format mjpg|yuyv] [--frames N | --seconds S] [--force]
//
// A take:
//   take/cam0.avi   the frames of --camera 1: MJPEG payloads exactly as the camera sent them, or
//                   raw YUY2 for --format yuyv (vision/capture/avi_writer.h)
//   take/cam0.csv   one line a frame, written as it comes:
//                   frame,video_frame,sequence,kernel_timestamp_s,wall_clock_s,bytes,dropped_before,flags,status
//   take/take.txt   the settings at the start, the counts and how each camera ended at the end
// Every camera runs on its own thread. The video and the CSV are flushed frame by frame, so an
// unplugged camera, a crash or SIGKILL leaves files that OpenFrameSource reads up to the last
// frame written. SIGINT/SIGTERM stop cleanly. Dropped frames (gaps in the driver's sequence
// numbers) and corrupt payloads (MJPEG without SOI/EOI, short YUYV) are counted and reported;
// a corrupt payload is not put in the video (its CSV line says so, video_frame = -1).
#include <linux/videodev2.h>
#include <signal.h>
#include <time.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <regex>
#include <thread>

#include "apps/command_util.h"
#include "apps/commands.h"
#include "apps/progress_bar.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "vision/capture/avi_writer.h"
#include "vision/capture/v4l2_device.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;
using capture::FourccToString;

// Set by the handler, read by the camera threads: a lock-free atomic is safe in both roles.
std::atomic<int> g_stop_signal{0};
static_assert(std::atomic<int>::is_always_lock_free, "the signal flag must be lock-free");
extern "C" void OnStopSignal(int signal_number) { g_stop_signal = signal_number; }

// SIGINT and SIGTERM set g_stop_signal while recording; the previous handlers come back after.
class ScopedStopSignals {
 public:
  ScopedStopSignals() {
    g_stop_signal = 0;
    struct sigaction sa;
    std::memset(&sa, 0, sizeof sa);
    sa.sa_handler = OnStopSignal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;  // no SA_RESTART: a blocking poll returns EINTR
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~ScopedStopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }

 private:
  struct sigaction old_int_, old_term_;
};

double WallClock() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::string UtcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm;
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

std::string Fixed(double v, int digits) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

struct Camera {
  std::string path, name;  // /dev/video0, cam0
  std::unique_ptr<capture::V4l2Device> device;
  capture::V4l2Negotiated got;
  std::vector<capture::V4l2LockResult> locks;
  std::unique_ptr<capture::AviWriter> video;
  std::FILE* csv = nullptr;
  std::string csv_path;
  // Written by the camera's thread; read by the main thread after join (frames also live).
  std::atomic<std::int64_t> frames{0};
  std::int64_t video_frames = 0, corrupt = 0, error_flagged = 0, dropped = 0;
  double first_t = 0, last_t = 0;
  bool stopped_early = false;
  std::string end;  // why it stopped early
};

// The payload to store, or why it is corrupt. MJPEG: trailing zero padding cut off.
std::string CheckPayload(const Camera& cam, const std::vector<std::uint8_t>& data,
                         std::size_t* size) {
  if (cam.got.pixelformat == V4L2_PIX_FMT_MJPEG) {
    std::size_t n = data.size();
    while (n > 2 && data[n - 1] == 0) --n;
    if (n < 4 || data[0] != 0xFF || data[1] != 0xD8) return "corrupt_no_soi";
    if (data[n - 2] != 0xFF || data[n - 1] != 0xD9) return "corrupt_truncated";
    *size = n;
    return "";
  }
  const std::size_t need = static_cast<std::size_t>(cam.got.width) * cam.got.height * 2;
  const std::size_t stride = cam.got.bytes_per_line ? cam.got.bytes_per_line : cam.got.width * 2;
  if (data.size() < stride * (cam.got.height - 1) + cam.got.width * 2) return "corrupt_short";
  *size = need;
  return "";
}

void Record(Camera& cam, const RecordOptions& options,
            std::chrono::steady_clock::time_point deadline, std::mutex& print_mutex) {
  capture::V4l2Frame frame;
  std::vector<std::uint8_t> packed;  // YUYV rows without padding
  try {
    for (;;) {
      if (g_stop_signal != 0) break;
      if (options.frames > 0 && cam.frames >= options.frames) break;
      if (options.seconds > 0 && std::chrono::steady_clock::now() >= deadline) break;
      const capture::V4l2ReadResult r = cam.device->Read(&frame);
      if (r.status != capture::V4l2ReadStatus::kFrame) {
        if (g_stop_signal != 0) break;
        cam.stopped_early = true;
        cam.end = r.message;
        break;
      }
      const double wall = WallClock();
      std::size_t size = 0;
      std::string status = CheckPayload(cam, frame.data, &size);
      std::int64_t video_frame = -1;
      if (status.empty()) {
        const std::uint8_t* data = frame.data.data();
        const std::size_t stride = cam.got.bytes_per_line;
        if (cam.got.pixelformat == V4L2_PIX_FMT_YUYV && stride != 0 &&
            stride != cam.got.width * 2u) {
          packed.resize(size);
          for (std::uint32_t y = 0; y < cam.got.height; ++y)
            std::memcpy(&packed[y * cam.got.width * 2u], &frame.data[y * stride],
                        cam.got.width * 2u);
          data = packed.data();
        }
        const std::string err = cam.video->WriteFrame(data, size);
        if (!err.empty()) {
          cam.stopped_early = true;
          cam.end = err;
          break;
        }
        video_frame = cam.video_frames++;
        status = frame.error_flag() ? "error_flag" : "ok";
        if (frame.error_flag()) ++cam.error_flagged;
      } else {
        ++cam.corrupt;
      }
      cam.dropped += frame.dropped_before;
      if (cam.frames == 0) cam.first_t = frame.timestamp_s;
      cam.last_t = frame.timestamp_s;
      const int written = std::fprintf(
          cam.csv, "%lld,%lld,%u,%.6f,%.6f,%zu,%u,0x%x,%s\n", static_cast<long long>(frame.index),
          static_cast<long long>(video_frame), frame.sequence, frame.timestamp_s, wall,
          frame.data.size(), frame.dropped_before, frame.flags, status.c_str());
      // fflush: into the kernel's page cache, which survives SIGKILL.
      if (written < 0 || std::fflush(cam.csv) != 0) {
        cam.stopped_early = true;
        cam.end = cam.csv_path + ": cannot write frame " + std::to_string(frame.index + 1) + ": " +
                  std::strerror(errno);
        break;
      }
      ++cam.frames;
      if (video_frame < 0) {
        std::lock_guard<std::mutex> lock(print_mutex);
        std::fprintf(stderr, "\nmeshsteer record: %s (%s) frame %lld: %s payload, not stored\n",
                     cam.name.c_str(), cam.path.c_str(), static_cast<long long>(frame.index),
                     status.c_str());
      }
    }
  } catch (const std::exception& e) {
    cam.stopped_early = true;
    cam.end = cam.path + ": " + e.what();
  }
  cam.device->StopStreaming();
  if (cam.stopped_early) {
    std::lock_guard<std::mutex> lock(print_mutex);
    std::fprintf(stderr, "\nmeshsteer record: %s stopped: %s\n", cam.name.c_str(), cam.end.c_str());
  }
}

void WriteTakeFile(const fs::path& path, const std::vector<std::unique_ptr<Camera>>& cameras,
                   const std::string& status, const std::string& started, const RecordOptions& o) {
  AtomicOutputFile file(path);
  std::ostream& s = file.stream();
  s << "# meshsteer take (meshsteer record); per-frame timestamps in camK.csv\n";
  s << "status: " << status << "\n";
  s << "started_utc: " << started << "\n";
  s << "cameras: " << cameras.size() << "\n";
  s << "requested: format=" << (o.format.empty() ? "auto" : o.format)
    << " size=" << (o.size.empty() ? "auto" : o.size)
    << " rate=" << (o.rate_hz > 0 ? Fixed(o.rate_hz, 3) : "auto") << " frames=" << o.frames
    << " seconds=" << o.seconds << "\n";
  for (const auto& c : cameras) {
    const std::string k = c->name;
    s << k << ".device: " << c->path << "\n";
    s << k << ".card: " << c->device->capabilities().card << "\n";
    s << k << ".bus_info: " << c->device->capabilities().bus_info << "\n";
    s << k << ".format: " << FourccToString(c->got.pixelformat) << "\n";
    s << k << ".size: " << c->got.width << "x" << c->got.height << "\n";
    s << k << ".rate_hz: " << Fixed(c->got.interval.rate_hz(), 3) << "\n";
    s << k << ".video: " << c->name << ".avi\n";
    s << k << ".timestamps: " << c->name << ".csv\n";
    for (const auto& l : c->locks) s << k << ".lock." << l.what << ": " << l.message << "\n";
    if (status != "recording") {
      s << k << ".frames: " << c->frames << "\n";
      s << k << ".video_frames: " << c->video_frames << "\n";
      s << k << ".dropped: " << c->dropped << "\n";
      s << k << ".corrupt: " << c->corrupt << "\n";
      s << k << ".error_flagged: " << c->error_flagged << "\n";
      s << k << ".duration_s: " << Fixed(c->last_t - c->first_t, 6) << "\n";
      s << k
        << ".timestamps_monotonic: " << (c->device->stats().timestamps_monotonic ? "yes" : "no")
        << "\n";
      s << k << ".timestamp_type: " << c->device->stats().TimestampType() << "\n";
      s << k << ".end: " << (c->stopped_early ? c->end : "ok") << "\n";
    }
  }
  file.Commit();
}

}  // namespace

void RecordOptions::Check() const {
  if (cameras.empty())
    ThrowInputError("--camera", "", "give at least one camera (e.g. --camera /dev/video0)");
  for (std::size_t i = 0; i < cameras.size(); ++i)
    for (std::size_t j = i + 1; j < cameras.size(); ++j)
      if (cameras[i] == cameras[j]) ThrowInputError(cameras[i], "", "given twice as --camera");
  if (output.empty()) ThrowInputError("-o", "", "the take folder is required");
  if (!format.empty() && format != "mjpg" && format != "yuyv" && format != "MJPG" &&
      format != "YUYV")
    ThrowInputError("--format", "", "'" + format + "' (expected mjpg or yuyv)");
  if (!size.empty() && !std::regex_match(size, std::regex("[1-9][0-9]{0,4}x[1-9][0-9]{0,4}")))
    ThrowInputError("--size", "", "'" + size + "' is not WIDTHxHEIGHT (e.g. 1280x720)");
  if (!(rate_hz >= 0 && rate_hz <= 1000)) ThrowInputError("--rate", "", "must be 0..1000 frames/s");
  if (frames < 0) ThrowInputError("--frames", "", "must be >= 0");
  if (!(seconds >= 0)) ThrowInputError("--seconds", "", "must be >= 0");
  if (frames > 0 && seconds > 0)
    ThrowInputError("--frames", "", "give --frames or --seconds, not both");
  if (buffers < 2 || buffers > 32) ThrowInputError("--buffers", "", "must be 2..32");
  if (timeout_ms < 10) ThrowInputError("--timeout", "", "must be at least 10 ms");
}

int RunRecord(const RecordOptions& options, std::ostream& out) {
  options.Check();
  capture::V4l2StreamOptions stream;
  if (!options.format.empty()) stream.pixelformat = capture::ParseFourcc(options.format);
  if (!options.size.empty()) {
    const auto x = options.size.find('x');
    stream.width = static_cast<std::uint32_t>(std::stoul(options.size.substr(0, x)));
    stream.height = static_cast<std::uint32_t>(std::stoul(options.size.substr(x + 1)));
  }
  stream.rate_hz = options.rate_hz;
  stream.buffers = options.buffers;
  stream.timeout_ms = options.timeout_ms;
  stream.lock_exposure = stream.lock_focus = stream.lock_white_balance = options.lock_controls;
  stream.exposure_ms = options.exposure_ms;
  stream.Check();

  // Open and negotiate every camera before touching the take folder.
  std::vector<std::unique_ptr<Camera>> cameras;
  for (std::size_t i = 0; i < options.cameras.size(); ++i) {
    auto cam = std::make_unique<Camera>();
    cam->path = options.cameras[i];
    cam->name = "cam" + std::to_string(i);
    cam->device = capture::V4l2Device::Open(cam->path);
    cam->got = cam->device->Negotiate(stream);
    if (cam->got.pixelformat != V4L2_PIX_FMT_MJPEG && cam->got.pixelformat != V4L2_PIX_FMT_YUYV)
      ThrowInputError(cam->path, "",
                      "the device gave pixel format " + FourccToString(cam->got.pixelformat) +
                          "; record stores MJPG or YUYV (use --format)");
    if (options.lock_controls) cam->locks = cam->device->LockControls(stream);
    cameras.push_back(std::move(cam));
  }

  const fs::path take = options.output;
  RefuseToOverwrite(take.string(), options.force);
  std::error_code ec;
  if (fs::exists(take, ec) && !fs::is_directory(take, ec)) {
    if (!options.force) ThrowInputError(take.string(), "", "exists and is not a folder");
    fs::remove(take, ec);
  }
  if (fs::is_directory(take, ec)) {  // --force: remove what a previous take wrote, nothing else
    const std::regex ours("cam[0-9]+\\.(avi|csv)|take\\.txt");
    for (const auto& e : fs::directory_iterator(take, ec))
      if (std::regex_match(e.path().filename().string(), ours)) fs::remove(e.path(), ec);
  }
  fs::create_directories(take, ec);
  if (!fs::is_directory(take))
    ThrowInputError(take.string(), "", "cannot create the take folder: " + ec.message());

  for (auto& cam : cameras) {
    capture::AviWriterOptions v;
    v.width = cam->got.width;
    v.height = cam->got.height;
    v.codec = cam->got.pixelformat == V4L2_PIX_FMT_MJPEG ? "MJPG" : "YUY2";
    if (cam->got.interval.numerator > 0 && cam->got.interval.denominator > 0) {
      v.rate_numerator = cam->got.interval.denominator;
      v.rate_denominator = cam->got.interval.numerator;
    } else if (options.rate_hz > 0) {
      v.rate_numerator = static_cast<std::uint32_t>(std::lround(options.rate_hz * 1000));
      v.rate_denominator = 1000;
    }
    cam->video = std::make_unique<capture::AviWriter>((take / (cam->name + ".avi")).string(), v);
    cam->csv_path = (take / (cam->name + ".csv")).string();
    cam->csv = std::fopen(cam->csv_path.c_str(), "w");
    if (!cam->csv)
      ThrowInputError(cam->csv_path, "", std::string("cannot create: ") + std::strerror(errno));
    std::fprintf(cam->csv,
                 "frame,video_frame,sequence,kernel_timestamp_s,wall_clock_s,bytes,dropped_before,"
                 "flags,status\n");
    std::fflush(cam->csv);
    const std::uint32_t w = cam->got.width, h = cam->got.height;
    out << cam->name << ": " << cam->path << " " << cam->device->capabilities().card << ": "
        << FourccToString(cam->got.pixelformat) << " " << w << "x" << h << " @ "
        << Fixed(cam->got.interval.rate_hz(), 2) << " Hz";
    if (stream.width && (w != stream.width || h != stream.height))
      out << " (asked " << stream.width << "x" << stream.height << ")";
    if (options.rate_hz > 0 && std::fabs(cam->got.interval.rate_hz() - options.rate_hz) > 1e-3)
      out << " (asked " << Fixed(options.rate_hz, 2) << " Hz)";
    if (stream.pixelformat && stream.pixelformat != cam->got.pixelformat)
      out << " (asked " << options.format << ")";
    out << "\n";
    for (const auto& l : cam->locks) out << "  " << l.what << ": " << l.message << "\n";
  }
  const std::string started = UtcNow();
  WriteTakeFile(take / "take.txt", cameras, "recording", started, options);
  out.flush();

  std::mutex print_mutex;
  int signal_seen = 0;
  {
    ScopedStopSignals signals;
    for (auto& cam : cameras) cam->device->StartStreaming();
    const auto start = std::chrono::steady_clock::now();
    const auto deadline =
        start + std::chrono::microseconds(static_cast<std::int64_t>(options.seconds * 1e6));
    std::vector<std::thread> threads;
    std::atomic<int> finished{0};
    for (auto& cam : cameras)
      threads.emplace_back([&, c = cam.get()] {
        Record(*c, options, deadline, print_mutex);
        ++finished;
      });
    const bool bounded = options.frames > 0 || options.seconds > 0;
    {
      std::unique_ptr<ProgressBar> bar;
      if (options.progress && bounded) bar = std::make_unique<ProgressBar>("record");
      if (options.progress && !bounded)
        std::fprintf(stderr, "meshsteer record: recording until Ctrl-C\n");
      while (finished < static_cast<int>(threads.size())) {
        if (bar) {
          std::int64_t least = -1;
          for (auto& cam : cameras)
            least = least < 0 ? cam->frames.load() : std::min(least, cam->frames.load());
          const double elapsed =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          const double fraction = options.frames > 0 ? static_cast<double>(least) / options.frames
                                                     : elapsed / options.seconds;
          std::lock_guard<std::mutex> lock(print_mutex);
          bar->Update(fraction, std::to_string(least) + " frames");
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      for (auto& t : threads) t.join();
      if (bar) bar->Update(1.0, "done");
    }
    signal_seen = g_stop_signal;
  }

  bool early = false;
  for (auto& cam : cameras) {
    const std::string err = cam->video->Close();
    if (!err.empty() && !cam->stopped_early) {
      cam->stopped_early = true;
      cam->end = err;
    }
    std::fclose(cam->csv);
    cam->csv = nullptr;
    early |= cam->stopped_early;
  }
  const std::string status =
      signal_seen ? std::string("stopped by ") + (signal_seen == SIGINT ? "SIGINT" : "SIGTERM")
      : early     ? "camera stopped early"
                  : "complete";
  WriteTakeFile(take / "take.txt", cameras, status, started, options);

  out << "take " << take.string() << ": " << status << "\n";
  for (auto& cam : cameras) {
    const double span = cam->last_t - cam->first_t;
    out << "  " << cam->name << " (" << cam->path << "): " << cam->video_frames << " frames in "
        << cam->name << ".avi";
    if (cam->frames > 1 && span > 0)
      out << ", " << Fixed(span, 2) << " s, " << Fixed((cam->frames - 1) / span, 2)
          << " frames/s measured";
    out << "; dropped " << cam->dropped << " (sequence gaps)";
    out << ", corrupt " << cam->corrupt;
    if (cam->error_flagged) out << ", flagged as errors by the driver " << cam->error_flagged;
    if (!cam->device->stats().timestamps_monotonic) out << "; kernel timestamps went backwards";
    if (cam->stopped_early) out << "\n    stopped early: " << cam->end;
    out << "\n";
  }
  return early ? 2 : 0;
}

}  // namespace meshsteer
