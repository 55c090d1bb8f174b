// C3D motion capture files (https://www.c3d.org/ specification), written from the public
// specification: all three processor types (Intel, DEC, SGI/MIPS) with integer or float data.
#ifndef MESHSTEER_CORE_FORMATS_C3D_H_
#define MESHSTEER_CORE_FORMATS_C3D_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/marker_trajectories.h"

namespace meshsteer {

enum class C3dProcessor { kIntel, kDec, kMips };

// What a C3D file held besides the point trajectories (for `meshsteer info`).
struct C3dInfo {
  C3dProcessor processor = C3dProcessor::kIntel;
  bool float_data = true;          // POINT:SCALE < 0
  double point_scale = 1.0;        // |POINT:SCALE| (integer data is multiplied by it)
  std::string units;               // POINT:UNITS as stored ("mm", "m", ...)
  double rate_hz = 0.0;            // POINT:RATE
  int first_frame = 1;             // header word 4 (1-based frame numbers)
  int analog_channels = 0;         // ANALOG:USED (analog samples are skipped)
  int analog_samples_per_frame = 0;
  int data_start_block = 0;        // POINT:DATA_START (1-based 512-byte block)
};

// Reads a C3D file: markers named by POINT:LABELS (+ LABELS2, ...; trimmed), converted to
// metres, invalid points (negative residual) missing. Throws InputError naming the file and byte
// offset on anything malformed.
MarkerTrajectories ReadC3d(const std::string& path, C3dInfo* info = nullptr);
// The same from memory; `name` is used in error messages.
MarkerTrajectories ParseC3d(const std::uint8_t* data, std::size_t size, const std::string& name,
                            C3dInfo* info = nullptr);

// Writes an Intel float C3D (units "mm" as most software expects; missing -> residual -1).
// Timestamps must be uniform (rate_hz() > 0); throws InputError otherwise. Atomic: no partial
// file on failure.
void WriteC3d(const std::string& path, const MarkerTrajectories& markers);

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_FORMATS_C3D_H_
