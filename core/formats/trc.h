// OpenSim / Motion Analysis TRC ("track row column") marker files. Tab separated:
//
//   PathFileType 4 (X/Y/Z) walk.trc
//   DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame OrigNumFrames
//   60 60 150 41 mm 60 1 150
//   Frame# Time LASI <tab> <tab> RASI <tab> <tab> ...
//   <tab> <tab> X1 Y1 Z1 X2 Y2 Z2 ...
//   (blank line)
//   1 0 x y z x y z ...
//
// Reading: the header keys may come in any order (values pair with keys by position, empty cells
// ignored); Units "mm", "cm" or "m" (any case; also spelt out) are converted to metres; a blank
// (or "nan") cell is a missing value, and a marker is missing when any of its 3 cells is. Real
// files are accepted with trailing tabs, blank lines, CRLF line ends and a NumFrames/NumMarkers
// that disagrees with the data (the data wins; the disagreement is noted in the description).
// The Time column gives the timestamps; when it matches DataRate to within 5 % of a frame
// interval the rate is DataRate exactly.
// Writing: the layout above (the one OpenSim's TRCFileAdapter reads and writes), every cell
// followed by a tab, missing values as empty cells, numbers as the shortest text that reads back
// exactly.
#ifndef MESHSTEER_CORE_FORMATS_TRC_H_
#define MESHSTEER_CORE_FORMATS_TRC_H_

#include <string>
#include <string_view>

#include "core/marker_trajectories.h"

namespace meshsteer {

// Header values of a TRC file as read (for `meshsteer info`).
struct TrcInfo {
  double data_rate_hz = 0.0;    // DataRate
  double camera_rate_hz = 0.0;  // CameraRate (0 if absent)
  int declared_frames = -1;     // NumFrames (-1 if absent or unreadable)
  int declared_markers = -1;    // NumMarkers (-1 if absent or unreadable)
  std::string units;            // Units as written
  double metres_per_unit = 1.0;
};

// Reads a TRC file. Throws InputError naming the file and line on anything malformed.
MarkerTrajectories ReadTrc(const std::string& path, TrcInfo* info = nullptr);
// The same from memory; `name` is used in error messages.
MarkerTrajectories ParseTrc(std::string_view contents, const std::string& name,
                            TrcInfo* info = nullptr);

enum class TrcUnits { kMillimetres, kMetres };

struct TrcWriteOptions {
  TrcUnits units = TrcUnits::kMillimetres;  // what most TRC consumers expect
};

// Writes a TRC file. DataRate is rate_hz(), or for per-frame timestamps the mean rate (the Time
// column keeps the exact stamps). Throws InputError for marker names a TRC cannot hold (empty,
// tab, line break, leading/trailing whitespace) or values too large for the units. Atomic.
void WriteTrc(const std::string& path, const MarkerTrajectories& markers,
              const TrcWriteOptions& options = {});
// The file contents WriteTrc() writes; `name` goes into the PathFileType line and messages.
std::string FormatTrc(const MarkerTrajectories& markers, const std::string& name,
                      const TrcWriteOptions& options = {});

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_FORMATS_TRC_H_
