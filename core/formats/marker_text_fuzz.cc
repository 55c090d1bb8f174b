// libFuzzer target for the text marker readers. The first byte selects the format
// (0 TRC, 1 meshsteer CSV, 2 VHDC CSV, 3 BVH, 4 ASF + AMC, modulo 5); the rest is the file
// contents (for ASF + AMC: the ASF, a NUL byte, the AMC).
// Bad input may throw meshsteer::InputError and nothing else; a crash, hang, sanitizer report
// or any other exception is a bug. Whatever parses is also written back (TRC/CSV) and read
// again: the positions must survive exactly.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "core/error.h"
#include "core/formats/asf_amc.h"
#include "core/formats/bvh.h"
#include "core/formats/marker_csv.h"
#include "core/formats/trc.h"

namespace {

using meshsteer::InputError;
using meshsteer::MarkerTrajectories;

// Writes `m` as meshsteer CSV and reads it back; traps if the data changed or the reader
// rejects what the writer wrote.
void CheckCsvRoundTrip(const MarkerTrajectories& m) {
  std::string csv;
  try {
    csv = meshsteer::FormatMarkerCsv(m, "fuzz-out.csv");
  } catch (const InputError&) {
    return;  // names CSV cannot hold
  }
  const MarkerTrajectories back = meshsteer::ParseMarkerCsv(csv, "fuzz-out.csv");
  if (meshsteer::MaxAbsDifference(m, back) != 0.0) __builtin_trap();
}

void CheckTrcRoundTrip(const MarkerTrajectories& m) {
  std::string trc;
  try {
    meshsteer::TrcWriteOptions options;
    options.units = meshsteer::TrcUnits::kMetres;  // no unit conversion: exact
    trc = meshsteer::FormatTrc(m, "fuzz-out.trc", options);
  } catch (const InputError&) {
    return;
  }
  const MarkerTrajectories back = meshsteer::ParseTrc(trc, "fuzz-out.trc");
  if (meshsteer::MaxAbsDifference(m, back) != 0.0) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const int selector = data[0] % 5;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  MarkerTrajectories m;
  try {
    switch (selector) {
      case 0:
        m = meshsteer::ParseTrc(text, "fuzz.trc");
        break;
      case 1:
        m = meshsteer::ParseMarkerCsv(text, "fuzz.csv", (data[0] & 4) ? 100.0 : 0.0);
        break;
      case 2:
        m = meshsteer::ParseVhdcCsv(
            text, "fuzz.txt", 120.0,
            (data[0] & 4) ? std::vector<std::string>{"a", "b"} : std::vector<std::string>{});
        break;
      case 3:
        m = meshsteer::ParseBvh(text, "fuzz.bvh");
        break;
      default: {
        const std::size_t nul = text.find('\0');
        const std::string_view asf = text.substr(0, nul);
        const std::string_view amc =
            nul == std::string_view::npos ? std::string_view() : text.substr(nul + 1);
        meshsteer::AmcReadOptions options;
        options.rate_hz = 120.0;
        m = meshsteer::ParseAsfAmc(asf, "fuzz.asf", amc, "fuzz.amc", options);
        break;
      }
    }
  } catch (const InputError&) {
    return 0;
  }
  // What was read must be writable (or rejected with InputError) and read back unchanged. An
  // InputError from the second reading escapes and ends the run: the writer wrote something
  // its own reader rejects.
  CheckCsvRoundTrip(m);
  CheckTrcRoundTrip(m);
  return 0;
}
