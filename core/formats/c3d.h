// C3D motion capture files (https://www.c3d.org/ specification), written from the public
// specification: all three processor types (Intel, DEC, SGI/MIPS) with integer or float data.
//
// Conventions of the reader:
// - Markers are the 3D points, named by POINT:LABELS (+ LABELS2, LABELS3, ...), trimmed of
//   spaces. Empty labels become "M<number>" (1-based, e.g. "M012"); a repeated label gets a
//   suffix ("LFHD_2"); control characters become '_'. Points beyond the labels are "M<number>".
// - Validity follows the specification only: a point is valid iff its residual word is >= 0
//   (integer data: the signed 16-bit word; float data: the float, NaN counts as negative).
//   A valid point at exactly (0, 0, 0) stays valid: the specification gives zeros no meaning and
//   some systems do record a marker at the origin. Non-finite coordinates are missing.
// - Positions are converted to metres from POINT:UNITS ("mm", "cm", "dm", "m", "in"); unknown or
//   absent units are taken as millimetres, and the description says so.
// - Frame f (0-based) is at (first_frame - 1 + f) / rate seconds, first_frame from header
//   word 4, rate from POINT:RATE (header word 11 as fallback).
// - The header and the parameters must agree on the data layout (point count, analog values per
//   frame, data start block, integer vs float): a disagreement is an InputError rather than a
//   guess, since a wrong guess would decode silent garbage. The frame count comes from the
//   header (last - first + 1) unless POINT:FRAMES (int16 read unsigned, or float) is larger and
//   fits in the file, as in files with more frames than a 16-bit header word holds.
// - Analog samples (ANALOG:USED channels x ANALOG:RATE / POINT:RATE per frame) are skipped.
// - A parameter "next record" pointer beyond the parameter section ends the parameter list
//   (the c3d.org SGI integer sample stores its last pointer in the wrong byte order); a
//   negative pointer is an error.
#ifndef MESHSTEER_CORE_FORMATS_C3D_H_
#define MESHSTEER_CORE_FORMATS_C3D_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/marker_trajectories.h"

namespace meshsteer {

enum class C3dProcessor { kIntel, kDec, kMips };

// "Intel", "DEC" or "SGI/MIPS".
const char* C3dProcessorName(C3dProcessor processor);

// What a C3D file held besides the point trajectories (for `meshsteer info`).
struct C3dInfo {
  C3dProcessor processor = C3dProcessor::kIntel;
  bool float_data = true;      // POINT:SCALE < 0
  double point_scale = 1.0;    // |POINT:SCALE| (integer data is multiplied by it)
  std::string units;           // POINT:UNITS as stored ("mm", "m", ...), trimmed
  bool units_assumed = false;  // true if `units` was absent or unknown and mm was assumed
  double rate_hz = 0.0;        // POINT:RATE
  int first_frame = 1;         // header word 4 (1-based frame numbers)
  int num_frames = 0;          // frames decoded
  int num_points = 0;          // 3D points per frame (header word 2 = POINT:USED)
  int analog_channels = 0;     // ANALOG:USED (analog samples are skipped)
  int analog_samples_per_frame = 0;
  int data_start_block = 0;  // POINT:DATA_START (1-based 512-byte block)
};

// Reads a C3D file: markers named by POINT:LABELS (+ LABELS2, ...; trimmed), converted to
// metres, invalid points (negative residual) missing. Throws InputError naming the file and byte
// offset on anything malformed.
MarkerTrajectories ReadC3d(const std::string& path, C3dInfo* info = nullptr);
// The same from memory; `name` is used in error messages.
MarkerTrajectories ParseC3d(const std::uint8_t* data, std::size_t size, const std::string& name,
                            C3dInfo* info = nullptr);

// Writes an Intel float C3D (units "mm" as most software expects; missing -> residual -1,
// valid -> residual 0, i.e. "processed" in the specification's terms; no analog data).
// POINT:SCALE is -(largest |coordinate| in mm) / 32000, as the specification recommends.
// Labels longer than the file can hold (255 characters) or more than 65535 markers are an
// InputError. The first timestamp is kept as the header's first frame when it is a whole
// number of frame periods (>= 0) and the frame numbers fit in 16 bits; otherwise the file
// starts at frame 1 (time 0). More than 65535 frames: POINT:FRAMES is stored as a float.
// Timestamps must be uniform (rate_hz() > 0); throws InputError otherwise. Atomic: no partial
// file on failure.
void WriteC3d(const std::string& path, const MarkerTrajectories& markers);

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_FORMATS_C3D_H_
