// Reading and writing marker trajectories in every supported format, chosen by file
// extension (or forced with MarkerReadOptions::format).
//
//   .c3d            C3D (all encodings; write: Intel float)
//   .trc            OpenSim TRC text
//   .csv            meshsteer CSV: header "time,NAME.x,NAME.y,NAME.z,..." (time optional)
//   .txt / vhdc     headerless VHDC horse CSV (7 markers x xyz = 21 columns), read only
//   .bvh            BVH skeleton: joint world positions as markers, read only
//   .amc            ASF/AMC skeleton motion (the .asf beside it, or asf_path), read only
#ifndef MESHSTEER_CORE_FORMATS_MARKER_IO_H_
#define MESHSTEER_CORE_FORMATS_MARKER_IO_H_

#include <optional>
#include <string>
#include <vector>

#include "core/marker_trajectories.h"

namespace meshsteer {

enum class MarkerFormat { kC3d, kTrc, kCsv, kVhdcCsv, kBvh, kAmc };

// "c3d", "trc", "csv", "vhdc", "bvh", "amc"
std::string MarkerFormatName(MarkerFormat format);
std::optional<MarkerFormat> MarkerFormatFromName(const std::string& name);
// From the extension of `path`; nullopt if unknown.
std::optional<MarkerFormat> MarkerFormatFromPath(const std::string& path);
bool CanWriteMarkerFormat(MarkerFormat format);

struct MarkerReadOptions {
  std::optional<MarkerFormat> format;  // default: from the extension
  // Frame rate for files that do not carry one (CSV without a time column, VHDC). 0 = none
  // given: reading such a file then throws InputError asking for it.
  double rate_hz = 0.0;
  // Marker names for headerless files (VHDC); empty = the VHDC names of shared/data/README.md.
  std::vector<std::string> names;
  // BVH/AMC: metres per file unit; 0 = guess from the skeleton's size (reported in
  // MarkerTrajectories::description).
  double skeleton_scale_m = 0.0;
  // ASF skeleton for .amc files; empty = the .asf beside the .amc with the same prefix.
  std::string asf_path;

  // Empty if valid, else what is wrong.
  std::string Check() const;
};

MarkerTrajectories ReadMarkers(const std::string& path, const MarkerReadOptions& options = {});

// Writes in the format of the extension (or `format`). Throws InputError for read-only formats,
// unknown extensions or data the format cannot hold. Atomic: no partial file on failure.
void WriteMarkers(const std::string& path, const MarkerTrajectories& markers,
                  std::optional<MarkerFormat> format = std::nullopt);

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_FORMATS_MARKER_IO_H_
