#include "core/formats/marker_io.h"

#include <cmath>
#include <filesystem>
#include <set>

#include "core/error.h"
#include "core/formats/asf_amc.h"
#include "core/formats/bvh.h"
#include "core/formats/c3d.h"
#include "core/formats/marker_csv.h"
#include "core/formats/text_lines.h"
#include "core/formats/trc.h"

namespace meshsteer {
namespace {

struct FormatEntry {
  MarkerFormat format;
  const char* name;
  const char* extension;
  bool writable;
};

constexpr FormatEntry kFormats[] = {
    {MarkerFormat::kC3d, "c3d", ".c3d", true},  {MarkerFormat::kTrc, "trc", ".trc", true},
    {MarkerFormat::kCsv, "csv", ".csv", true},  {MarkerFormat::kVhdcCsv, "vhdc", ".txt", false},
    {MarkerFormat::kBvh, "bvh", ".bvh", false}, {MarkerFormat::kAmc, "amc", ".amc", false},
};

const FormatEntry& Entry(MarkerFormat format) {
  for (const FormatEntry& e : kFormats) {
    if (e.format == format) return e;
  }
  MESHSTEER_CHECK(false) << "unknown MarkerFormat " << static_cast<int>(format);
  return kFormats[0];
}

std::string KnownExtensions() {
  std::string s;
  for (const FormatEntry& e : kFormats) s += (s.empty() ? "" : " ") + std::string(e.extension);
  return s;
}

MarkerFormat ResolveFormat(const std::string& path, std::optional<MarkerFormat> format) {
  if (format) return *format;
  const std::optional<MarkerFormat> from_path = MarkerFormatFromPath(path);
  if (!from_path) {
    ThrowInputError(path, "",
                    "unknown marker file extension " +
                        text::Quote(std::filesystem::path(path).extension().string()) +
                        " (known: " + KnownExtensions() + "); name the format explicitly");
  }
  return *from_path;
}

}  // namespace

std::string MarkerFormatName(MarkerFormat format) { return Entry(format).name; }

std::optional<MarkerFormat> MarkerFormatFromName(const std::string& name) {
  for (const FormatEntry& e : kFormats) {
    if (text::EqualsIgnoreCase(name, e.name)) return e.format;
  }
  return std::nullopt;
}

std::optional<MarkerFormat> MarkerFormatFromPath(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  for (const FormatEntry& e : kFormats) {
    if (text::EqualsIgnoreCase(ext, e.extension)) return e.format;
  }
  return std::nullopt;
}

bool CanWriteMarkerFormat(MarkerFormat format) { return Entry(format).writable; }

std::string MarkerReadOptions::Check() const {
  if (!std::isfinite(rate_hz) || rate_hz < 0) {
    return "rate_hz must be a finite number >= 0 (0 = not given), got " +
           text::FormatDouble(rate_hz);
  }
  if (rate_hz != 0 && (rate_hz < text::kMinRateHz || rate_hz > text::kMaxRateHz)) {
    return "rate_hz " + text::FormatDouble(rate_hz) + " is outside " +
           text::FormatDouble(text::kMinRateHz) + " .. " + text::FormatDouble(text::kMaxRateHz) +
           " Hz";
  }
  if (!std::isfinite(skeleton_scale_m) || skeleton_scale_m < 0) {
    return "skeleton_scale_m must be a finite number >= 0 (0 = guess), got " +
           text::FormatDouble(skeleton_scale_m);
  }
  std::set<std::string> seen;
  for (const std::string& n : names) {
    if (n.empty()) return "names: a marker name is empty";
    if (!seen.insert(n).second) return "names: " + text::Quote(n) + " appears twice";
  }
  return "";
}

MarkerTrajectories ReadMarkers(const std::string& path, const MarkerReadOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) ThrowInputError(path, "", "invalid read options: " + problem);
  switch (ResolveFormat(path, options.format)) {
    case MarkerFormat::kC3d:
      return ReadC3d(path);
    case MarkerFormat::kTrc:
      return ReadTrc(path);
    case MarkerFormat::kCsv:
      return ReadMarkerCsv(path, options.rate_hz);
    case MarkerFormat::kVhdcCsv:
      return ReadVhdcCsv(path, options.rate_hz, options.names);
    case MarkerFormat::kBvh: {
      BvhReadOptions bvh;
      bvh.scale_m = options.skeleton_scale_m;
      return ReadBvh(path, bvh);
    }
    case MarkerFormat::kAmc: {
      AmcReadOptions amc;
      amc.rate_hz = options.rate_hz;
      amc.scale_m = options.skeleton_scale_m;
      return ReadAmc(path, options.asf_path, amc);
    }
  }
  MESHSTEER_CHECK(false) << "unhandled format";
  return {};
}

void WriteMarkers(const std::string& path, const MarkerTrajectories& markers,
                  std::optional<MarkerFormat> format) {
  const MarkerFormat f = ResolveFormat(path, format);
  switch (f) {
    case MarkerFormat::kC3d:
      WriteC3d(path, markers);
      return;
    case MarkerFormat::kTrc:
      WriteTrc(path, markers);
      return;
    case MarkerFormat::kCsv:
      WriteMarkerCsv(path, markers);
      return;
    case MarkerFormat::kVhdcCsv:
    case MarkerFormat::kBvh:
    case MarkerFormat::kAmc:
      break;
  }
  ThrowInputError(
      path, "",
      "cannot write " + MarkerFormatName(f) + " (read only); write .c3d, .trc or .csv instead");
}

}  // namespace meshsteer
