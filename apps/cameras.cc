// meshsteer cameras: V4L2 devices, their capabilities, formats (sizes, rates) and controls.
#include <linux/videodev2.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <exception>

#include "apps/commands.h"
#include "core/error.h"
#include "vision/capture/v4l2_device.h"

namespace meshsteer {
namespace {

using capture::FourccToString;

std::string Rate(const capture::V4l2Fraction& f) {
  char b[32];
  const double r = f.rate_hz();
  if (std::fabs(r - std::round(r)) < 1e-6)
    std::snprintf(b, sizeof b, "%.0f", r);
  else
    std::snprintf(b, sizeof b, "%.3g", r);
  return b;
}

std::string ControlLine(const capture::V4l2Control& c) {
  char b[160];
  std::string line = "    " + c.name;
  if (line.size() < 36) line += std::string(36 - line.size(), ' ');
  line += " " + c.TypeName();
  if (line.size() < 45) line += std::string(45 - line.size(), ' ');
  if (c.type == V4L2_CTRL_TYPE_BUTTON) {
    line += " (button)";
  } else {
    std::snprintf(b, sizeof b, " %" PRId64 "..%" PRId64, c.minimum, c.maximum);
    line += b;
    if (c.step > 1) line += " step " + std::to_string(c.step);
    line += ", default " + std::to_string(c.default_value);
    line += c.has_current ? ", current " + std::to_string(c.current) : std::string(", current ?");
  }
  std::string flags;
  if (c.flags & V4L2_CTRL_FLAG_READ_ONLY) flags += " read-only";
  if (c.flags & V4L2_CTRL_FLAG_INACTIVE) flags += " inactive";
  if (c.flags & V4L2_CTRL_FLAG_GRABBED) flags += " grabbed";
  if (!flags.empty()) line += " [" + flags.substr(1) + "]";
  if (!c.menu.empty()) {
    line += ":";
    for (const auto& [i, name] : c.menu) line += " " + std::to_string(i) + "=" + name;
  }
  return line;
}

}  // namespace

int RunCameras(const CamerasOptions& options, std::ostream& out) {
  std::vector<std::string> devices = options.devices;
  if (devices.empty()) devices = capture::CurrentV4l2Syscalls().ListDevices();
  if (devices.empty()) {
    std::fprintf(
        stderr,
        "meshsteer cameras: no V4L2 device found (no /dev/video* node; is a camera plugged in?)\n");
    return 1;
  }
  int capture_devices = 0;
  for (const std::string& path : devices) {
    std::unique_ptr<capture::V4l2Device> device;
    try {
      device = capture::V4l2Device::Open(path);
    } catch (const InputError& e) {
      out << e.what() << "\n";
      continue;
    }
    ++capture_devices;
    const capture::V4l2Capabilities& caps = device->capabilities();
    out << path << ": " << caps.card << " (driver " << caps.driver << ", bus " << caps.bus_info
        << ", version " << ((caps.version >> 16) & 0xFF) << "." << ((caps.version >> 8) & 0xFF)
        << "." << (caps.version & 0xFF) << ")\n";
    std::string names;
    for (const auto& n : caps.Names()) names += " " + n;
    out << "  capabilities:" << names << "\n";
    out << "  formats:\n";
    for (const auto& f : device->EnumerateFormats()) {
      out << "    " << FourccToString(f.pixelformat) << " (" << f.description
          << (f.compressed ? ", compressed" : "") << "):";
      std::string sizes;
      for (const auto& s : f.sizes) {
        std::string one;
        if (s.stepwise) {
          one = std::to_string(s.min_width) + "x" + std::to_string(s.min_height) + " to " +
                std::to_string(s.width) + "x" + std::to_string(s.height) + " step " +
                std::to_string(s.step_width) + "x" + std::to_string(s.step_height);
        } else {
          one = std::to_string(s.width) + "x" + std::to_string(s.height);
        }
        if (!s.intervals.empty()) {
          one += " @";
          for (const auto& iv : s.intervals) one += " " + Rate(iv);
          one += " Hz";
        }
        sizes += (sizes.empty() ? " " : "; ") + one;
      }
      out << (sizes.empty() ? " (no sizes listed)" : sizes) << "\n";
    }
    if (options.controls) {
      const auto controls = device->EnumerateControls();
      out << "  controls:" << (controls.empty() ? " none" : "") << "\n";
      for (const auto& c : controls) out << ControlLine(c) << "\n";
    }
  }
  if (capture_devices == 0) {
    std::fprintf(
        stderr,
        "meshsteer cameras: none of the %zu device node(s) is a usable video capture device\n",
        devices.size());
    return 1;
  }
  return 0;
}

}  // namespace meshsteer
