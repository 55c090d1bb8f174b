// Small helpers shared by the text marker formats (TRC, CSV, VHDC, BVH, ASF/AMC): a line reader
// that counts lines, strict number parsing (the whole token must be a number), cell splitting,
// shortest round-trip number formatting and the size limits every reader enforces.
#ifndef MESHSTEER_CORE_FORMATS_TEXT_LINES_H_
#define MESHSTEER_CORE_FORMATS_TEXT_LINES_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/marker_trajectories.h"

namespace meshsteer::text {

// Frame rates a reader accepts, in Hz (anything else is treated as bad input).
inline constexpr double kMinRateHz = 1e-3;
inline constexpr double kMaxRateHz = 1e6;
// Largest accepted |timestamp| in seconds (about 31700 years).
inline constexpr double kMaxAbsTimeS = 1e12;
// Smallest accepted difference between consecutive timestamps, in seconds (1 / kMaxRateHz).
inline constexpr double kMinFrameIntervalS = 1.0 / kMaxRateHz;
// Largest frames x markers a reader builds (2^25 values, about 0.8 GB as MarkerTrajectories).
inline constexpr std::int64_t kMaxMarkerValues = std::int64_t{1} << 25;

// Reads a whole file into memory. Throws InputError naming the file if it cannot be opened or
// read.
std::string ReadTextFile(const std::string& path);

// Splits text into lines. Accepts "\n" and "\r\n" line ends (a lone "\r" before the end of a
// line is removed too) and skips a UTF-8 byte order mark at the start.
class LineReader {
 public:
  explicit LineReader(std::string_view text);
  // The next line without its terminator; false at the end of the text.
  bool Next(std::string_view* line);
  // 1-based number of the line last returned by Next() (0 before the first call).
  std::uint64_t line_number() const { return line_number_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0;
  std::uint64_t line_number_ = 0;
};

// Without leading and trailing spaces, tabs, '\r', '\v', '\f'.
std::string_view Trim(std::string_view s);
bool IsBlank(std::string_view s);
// Cells between delimiters, empty cells kept ("a,,b" -> "a", "", "b"; "" -> one empty cell).
std::vector<std::string_view> Split(std::string_view line, char delimiter);
// Tokens separated by runs of whitespace (no empty tokens).
std::vector<std::string_view> SplitWhitespace(std::string_view line);
bool EqualsIgnoreCase(std::string_view a, std::string_view b);
bool StartsWithIgnoreCase(std::string_view s, std::string_view prefix);

// What one numeric cell holds.
enum class CellKind {
  kNumber,    // a finite number, stored in *value
  kMissing,   // empty (after trimming) or "nan" in any case, optionally signed
  kInfinite,  // "inf", "infinity" (any case, signed)
  kInvalid,   // anything else: garbage, trailing characters, out of the range of double
};
// Parses a cell (surrounding whitespace ignored): the whole token must be a decimal number.
CellKind ParseCell(std::string_view cell, double* value);
// A finite number and nothing else (no empty, nan or inf).
bool ParseDouble(std::string_view token, double* value);
// A decimal integer (optional sign) and nothing else.
bool ParseInt(std::string_view token, std::int64_t* value);

// The token as shown in an error message: in single quotes, at most 40 characters, bytes
// outside printable ASCII as \xNN.
std::string Quote(std::string_view token);

// "line 12, column 3 'LFHD.y'": `column` is 0-based, header[column] (if present) is its label.
std::string AtLineCol(std::uint64_t line, std::size_t column,
                      const std::vector<std::string_view>& header);

// Reads cells[first .. first + 2] as x, y, z (header labels the columns for messages; may be
// empty). Returns false if any of the three is missing (empty or nan); throws InputError naming
// file, line and column for garbage or infinite values.
bool ParseTriple(const std::vector<std::string_view>& cells, std::size_t first,
                 const std::vector<std::string_view>& header, const std::string& file,
                 std::uint64_t line, Eigen::Vector3d* xyz);

// Makes names unique by appending "#2", "#3", ... to later duplicates. Returns a note for the
// description ("" if all names were unique).
std::string MakeNamesUnique(std::vector<std::string>* names);

// Shortest decimal text that reads back as exactly the same double (std::to_chars).
std::string FormatDouble(double value);
void AppendDouble(double value, std::string* out);
// Six significant digits ("%.6g"), for descriptions and messages.
std::string FormatShort(double value);

// Throws InputError(file, "", ...) if frames x markers exceeds kMaxMarkerValues.
void CheckMarkerBudget(std::int64_t num_frames, std::int64_t num_markers, const std::string& file);

// A frame rate read from text (1 / frame time) snapped to the nearest integer when within a
// relative 1e-4 of it: BVH "Frame Time: .0083333" gives 120 Hz, not 120.0005 Hz.
double SnapRateHz(double rate_hz);

// Number of decimal places a number token is written with ("0.017" -> 3, "1.5e-3" -> 4,
// "12" -> 0), clamped to 0..30.
int CountDecimals(std::string_view token);

// Gives `markers` (num_frames() == times.size()) the timestamps of a file's time column
// (seconds, strictly increasing by at least kMinFrameIntervalS: the caller checked). The stamps
// were printed with `decimals` decimal places (the most of any stamp), so each may be off by
// half a unit in the last place: tolerance = 1.01 * 10^-decimals (+ a few ulps), at most a
// quarter of the frame interval. The rate becomes uniform when the stamps allow it:
//   1. declared_rate_hz > 0 (e.g. TRC DataRate) and every stamp within tolerance of
//      t0 + f / declared_rate_hz: that rate;
//   2. every stamp within tolerance of t0 + f / r for r = SnapRateHz(1 / dt) or r = 1 / dt,
//      dt = the mean interval: r;
//   3. otherwise the stamps themselves (rate_hz() == 0 unless uniform within 1e-9 s).
// Stamps written with full precision (as meshsteer's writers do) therefore come back exactly.
// Returns a note for MarkerTrajectories::description ("" when nothing is worth saying).
std::string ApplyTimeColumn(const std::vector<double>& times, int decimals, double declared_rate_hz,
                            MarkerTrajectories* markers);

}  // namespace meshsteer::text

#endif  // MESHSTEER_CORE_FORMATS_TEXT_LINES_H_
