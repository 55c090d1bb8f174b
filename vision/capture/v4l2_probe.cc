// meshsteer_v4l2_probe: opens a V4L2 capture device through the meshsteer device code, streams a
// few frames and prints what it got as `key=value` lines (one per line), for the kernel test tier
// (a real driver, e.g. vivid in qemu). Links the device library and core only (no OpenCV).
//
//   meshsteer_v4l2_probe --device /dev/video0 [--format YUYV|MJPG] [--size WxH] [--rate R]
//   [--frames N]
//
// Exit status: 0 when every requested frame arrived; 1 on bad arguments or a device error
// (message on stderr and as error=... on stdout); 2 when the stream stopped early.
#include <linux/videodev2.h>

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "core/error.h"
#include "vision/capture/v4l2_device.h"

namespace {

using meshsteer::capture::FourccToString;

void Usage() {
  std::fprintf(stderr,
               "usage: meshsteer_v4l2_probe --device /dev/videoN [--format YUYV|MJPG] [--size WxH] "
               "[--rate R] "
               "[--frames N]\n");
}

std::string Join(const std::vector<std::string>& v, const char* sep) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

std::string Fmt(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.6f", v);
  return b;
}

int Probe(int argc, char** argv) {
  std::string device_path;
  meshsteer::capture::V4l2StreamOptions options;
  options.lock_exposure = options.lock_focus = options.lock_white_balance = false;
  long frames_wanted = 30;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        Usage();
        std::exit(1);
      }
      return argv[++i];
    };
    if (a == "--device") {
      device_path = value();
    } else if (a == "--format") {
      options.pixelformat = meshsteer::capture::ParseFourcc(value());
    } else if (a == "--size") {
      const std::string s = value();
      unsigned w = 0, h = 0;
      if (std::sscanf(s.c_str(), "%ux%u", &w, &h) != 2 || w == 0 || h == 0)
        meshsteer::ThrowInputError("--size", "", "'" + s + "' is not WIDTHxHEIGHT");
      options.width = w;
      options.height = h;
    } else if (a == "--rate") {
      options.rate_hz = std::atof(value().c_str());
    } else if (a == "--frames") {
      frames_wanted = std::atol(value().c_str());
      if (frames_wanted < 1) meshsteer::ThrowInputError("--frames", "", "must be at least 1");
    } else if (a == "--help" || a == "-h") {
      Usage();
      return 0;
    } else {
      Usage();
      meshsteer::ThrowInputError(a, "", "unknown argument");
    }
  }
  if (device_path.empty()) {
    Usage();
    meshsteer::ThrowInputError("--device", "", "required");
  }
  std::printf("device=%s\n", device_path.c_str());
  auto device = meshsteer::capture::V4l2Device::Open(device_path);
  const auto& caps = device->capabilities();
  std::printf("driver=%s\ncard=%s\nbus_info=%s\n", caps.driver.c_str(), caps.card.c_str(),
              caps.bus_info.c_str());
  std::printf("capabilities=%s\n", Join(caps.Names(), ",").c_str());
  std::vector<std::string> names;
  for (const auto& f : device->EnumerateFormats()) {
    names.push_back(FourccToString(f.pixelformat));
    std::string sizes;
    for (const auto& s : f.sizes) {
      std::string one = std::to_string(s.width) + "x" + std::to_string(s.height);
      if (s.stepwise)
        one = std::to_string(s.min_width) + "x" + std::to_string(s.min_height) + "-" + one;
      std::string rates;
      for (const auto& iv : s.intervals) rates += (rates.empty() ? "" : "/") + Fmt(iv.rate_hz());
      sizes += (sizes.empty() ? "" : " ") + one + (rates.empty() ? "" : "@" + rates);
    }
    std::printf("format.%s=%s; %s\n", names.back().c_str(), f.description.c_str(), sizes.c_str());
  }
  std::printf("formats=%s\n", Join(names, ",").c_str());
  std::printf("controls=%zu\n", device->EnumerateControls().size());

  const auto got = device->Negotiate(options);
  std::printf("negotiated_format=%s\n", FourccToString(got.pixelformat).c_str());
  std::printf("negotiated_size=%ux%u\n", got.width, got.height);
  std::printf("negotiated_bytes_per_line=%u\nnegotiated_size_image=%u\n", got.bytes_per_line,
              got.size_image);
  std::printf("negotiated_rate=%s\n", Fmt(got.interval.rate_hz()).c_str());
  std::printf("rate_settable=%s\n", got.rate_settable ? "yes" : "no");

  device->StartStreaming();
  meshsteer::capture::V4l2Frame frame;
  long received = 0, wrong_size = 0, empty = 0;
  std::uint32_t min_bytes = 0xFFFFFFFFu, max_bytes = 0;
  double min_dt = 1e300, max_dt = 0, prev_t = 0;
  std::uint32_t all_flags_or = 0;
  std::string end = "ok";
  int status = 0;
  while (received < frames_wanted) {
    const auto r = device->Read(&frame);
    if (r.status != meshsteer::capture::V4l2ReadStatus::kFrame) {
      end = r.message;
      status = 2;
      break;
    }
    const std::uint32_t used = static_cast<std::uint32_t>(frame.data.size());
    if (received < 5 || received == frames_wanted - 1)
      std::printf("frame.%ld=sequence:%u timestamp:%s flags:0x%x bytesused:%u dropped_before:%u\n",
                  received, frame.sequence, Fmt(frame.timestamp_s).c_str(), frame.flags, used,
                  frame.dropped_before);
    if (used == 0) ++empty;
    if (got.pixelformat == V4L2_PIX_FMT_YUYV && used != got.width * got.height * 2) ++wrong_size;
    min_bytes = std::min(min_bytes, used);
    max_bytes = std::max(max_bytes, used);
    all_flags_or |= frame.flags;
    if (received > 0) {
      const double dt = frame.timestamp_s - prev_t;
      min_dt = std::min(min_dt, dt);
      max_dt = std::max(max_dt, dt);
    }
    prev_t = frame.timestamp_s;
    ++received;
  }
  const auto& st = device->stats();
  std::printf("frames_requested=%ld\nframes_received=%ld\n", frames_wanted, received);
  std::printf("dropped_by_sequence_gap=%lld\n", static_cast<long long>(st.dropped));
  std::printf("error_flag_frames=%lld\n", static_cast<long long>(st.error_frames));
  std::printf("first_sequence=%u\nlast_sequence=%u\n", st.first_sequence, st.last_sequence);
  std::printf("timestamps_monotonic=%s\n", st.timestamps_monotonic ? "yes" : "no");
  std::printf("timestamp_type=%s\n", st.TimestampType().c_str());
  std::printf("timestamp_source=%s\n",
              (all_flags_or & V4L2_BUF_FLAG_TSTAMP_SRC_SOE) ? "soe" : "eof");
  if (received > 1) {
    std::printf("interval_min_s=%s\ninterval_max_s=%s\n", Fmt(min_dt).c_str(), Fmt(max_dt).c_str());
    std::printf("measured_rate=%s\n",
                Fmt((received - 1) / (st.last_timestamp_s - st.first_timestamp_s)).c_str());
  }
  if (received > 0) std::printf("bytesused_min=%u\nbytesused_max=%u\n", min_bytes, max_bytes);
  std::printf("empty_frames=%ld\n", empty);
  if (got.pixelformat == V4L2_PIX_FMT_YUYV) std::printf("yuyv_wrong_size_frames=%ld\n", wrong_size);
  std::printf("end=%s\n", end.c_str());
  device->StopStreaming();
  std::printf("result=%s\n", status == 0 ? "ok" : "stopped_early");
  if (status != 0) std::fprintf(stderr, "meshsteer_v4l2_probe: %s\n", end.c_str());
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Probe(argc, argv);
  } catch (const std::exception& e) {
    std::printf("error=%s\nresult=error\n", e.what());
    std::fprintf(stderr, "meshsteer_v4l2_probe: error: %s\n", e.what());
    return 1;
  }
}
