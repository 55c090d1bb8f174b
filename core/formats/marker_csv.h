// Comma-separated marker files.
//
// meshsteer CSV (read and write):
//   time,LFHD.x,LFHD.y,LFHD.z,RFHD.x,RFHD.y,RFHD.z
//   0,0.1025,0.2311,1.6012,,,
//   0.01,0.1027,0.2309,1.6013,nan,nan,nan
// One x,y,z triple per marker, in metres; time in seconds. The time column is optional: without
// it the caller gives the rate. An empty cell or "nan" (any case) marks a missing value; a marker
// is missing in a frame if any of its three cells is. CRLF line ends, a UTF-8 byte order mark,
// spaces around cells and blank lines are accepted. The writer always writes the time column,
// the shortest text that reads back exactly (std::to_chars) and empty cells for missing values.
//
// VHDC horse CSV (read only; shared/data/vhdc-horse-markers/*.txt):
//   no header, one frame per line, 21 comma-separated numbers = x,y,z in metres of the 7 markers
//   Head, Withers, Sacrum, hoof FL, FR, HL, HR. z-up, x forward, +y = the horse's left. The frame
//   rate is not in the file and must be given.
#ifndef MESHSTEER_CORE_FORMATS_MARKER_CSV_H_
#define MESHSTEER_CORE_FORMATS_MARKER_CSV_H_

#include <string>
#include <string_view>
#include <vector>

#include "core/marker_trajectories.h"

namespace meshsteer {

// Reads meshsteer CSV. `rate_hz` (> 0) is required when the file has no time column (InputError
// asking for a rate otherwise) and is used for a file with a time column only if it holds a
// single frame. A time column that is uniform up to printing precision (every stamp within
// min(1 us, dt / 1000) of t0 + f * dt) gives a uniform rate; otherwise the per-frame timestamps
// are kept (rate_hz() == 0). Throws InputError naming the file, line and column on anything
// malformed: wrong column counts, garbage or infinite numbers, incomplete x/y/z triples,
// duplicate markers, non-increasing times.
MarkerTrajectories ReadMarkerCsv(const std::string& path, double rate_hz = 0.0);
// The same from memory; `name` is used in error messages.
MarkerTrajectories ParseMarkerCsv(std::string_view text, const std::string& name,
                                  double rate_hz = 0.0);

// Writes meshsteer CSV with a time column (timestamps_s()). Throws InputError if a marker name
// cannot be stored (empty, contains ',', '"', a line break, or leading/trailing whitespace).
// Atomic: no partial file on failure.
void WriteMarkerCsv(const std::string& path, const MarkerTrajectories& markers);
// The file contents WriteMarkerCsv() writes; `name` is used in error messages.
std::string FormatMarkerCsv(const MarkerTrajectories& markers, const std::string& name = "");

// The VHDC marker names in file order: head, withers, sacrum, hoof_fl, hoof_fr, hoof_hl, hoof_hr.
std::vector<std::string> DefaultVhdcMarkerNames();

// Reads a headerless VHDC CSV. `rate_hz` must be > 0 (the file has none; InputError otherwise).
// `names` empty = DefaultVhdcMarkerNames(); each line must hold 3 * names.size() values.
MarkerTrajectories ReadVhdcCsv(const std::string& path, double rate_hz,
                               const std::vector<std::string>& names = {});
MarkerTrajectories ParseVhdcCsv(std::string_view text, const std::string& name, double rate_hz,
                                const std::vector<std::string>& names = {});

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_FORMATS_MARKER_CSV_H_
