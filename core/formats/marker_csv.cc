#include "core/formats/marker_csv.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <utility>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/formats/text_lines.h"

namespace meshsteer {
namespace {

using text::CellKind;

// Throws unless `rate_hz` is a usable frame rate.
void CheckGivenRate(double rate_hz, const std::string& file) {
  if (!(rate_hz >= text::kMinRateHz && rate_hz <= text::kMaxRateHz)) {
    ThrowInputError(file, "", "frame rate " + text::FormatDouble(rate_hz) + " Hz is out of range");
  }
}

// Marker names given by the caller: non-empty and unique.
void CheckGivenNames(const std::vector<std::string>& names, const std::string& file) {
  std::set<std::string> seen;
  for (const std::string& n : names) {
    if (n.empty()) ThrowInputError(file, "", "an empty marker name was given");
    if (!seen.insert(n).second) {
      ThrowInputError(file, "", "marker name " + text::Quote(n) + " was given twice");
    }
  }
}

// Checks that a marker name can be written to CSV unchanged and read back.
void CheckCsvName(const std::string& marker, const std::string& file) {
  if (marker.empty()) ThrowInputError(file, "", "a marker has an empty name");
  if (marker.find_first_of(",\"\r\n") != std::string::npos) {
    ThrowInputError(file, "marker " + text::Quote(marker),
                    "name contains a comma, quote or line break, which CSV cannot hold");
  }
  if (text::Trim(marker) != marker) {
    ThrowInputError(file, "marker " + text::Quote(marker),
                    "name has leading or trailing whitespace, which CSV would not keep");
  }
}

}  // namespace

MarkerTrajectories ParseMarkerCsv(std::string_view contents, const std::string& file,
                                  double rate_hz) {
  text::LineReader reader(contents);
  std::string_view line;
  // Header: the first non-blank line.
  bool have_header = false;
  while (reader.Next(&line)) {
    if (!text::IsBlank(line)) {
      have_header = true;
      break;
    }
  }
  if (!have_header) {
    ThrowInputError(file, "", "empty file: expected a header 'time,NAME.x,NAME.y,NAME.z,...'");
  }
  const std::uint64_t header_line = reader.line_number();
  const std::vector<std::string_view> header = text::Split(line, ',');
  std::size_t first_marker_column = 0;
  const std::string_view first = text::Trim(header[0]);
  const bool has_time =
      text::EqualsIgnoreCase(first, "time") || text::EqualsIgnoreCase(first, "time_s");
  if (has_time) first_marker_column = 1;
  const std::size_t marker_columns = header.size() - first_marker_column;
  if (marker_columns == 0) {
    ThrowInputError(file, AtLine(header_line),
                    "no marker columns: expected 'time,NAME.x,NAME.y,NAME.z,...'");
  }
  if (marker_columns % 3 != 0) {
    ThrowInputError(file, AtLine(header_line),
                    "expected x,y,z triples of marker columns, found " +
                        std::to_string(marker_columns) + " columns after " +
                        (has_time ? "the time column" : "the start"));
  }
  std::vector<std::string> names;
  std::set<std::string> seen;
  for (std::size_t c = first_marker_column; c < header.size(); c += 3) {
    std::string name;
    for (int k = 0; k < 3; ++k) {
      const std::string_view cell = text::Trim(header[c + k]);
      const std::size_t dot = cell.rfind('.');
      const std::string_view axis =
          (dot == std::string_view::npos) ? std::string_view() : cell.substr(dot + 1);
      const std::string_view base = (dot == std::string_view::npos) ? cell : cell.substr(0, dot);
      const char* expected_axis[] = {"x", "y", "z"};
      if (dot == std::string_view::npos || base.empty() ||
          !text::EqualsIgnoreCase(axis, expected_axis[k]) || (k > 0 && base != name)) {
        const std::string expected = k == 0 ? "NAME.x" : "'" + name + "." + expected_axis[k] + "'";
        ThrowInputError(
            file, text::AtLineCol(header_line, c + k, header),
            "expected " + expected + " (one x,y,z triple per marker), found " + text::Quote(cell));
      }
      if (k == 0) name = std::string(base);
    }
    if (!seen.insert(name).second) {
      ThrowInputError(file, text::AtLineCol(header_line, c, header),
                      "marker " + text::Quote(name) + " appears twice");
    }
    names.push_back(std::move(name));
  }
  if (rate_hz != 0.0) CheckGivenRate(rate_hz, file);
  if (!has_time && !(rate_hz > 0)) {
    ThrowInputError(file, "",
                    "the CSV has no time column, so the frame rate must be given "
                    "(--rate HZ, MarkerReadOptions::rate_hz)");
  }

  // Data rows: collect values first (the frame count is known only at the end).
  const std::size_t num_markers = names.size();
  std::vector<double> times;
  int time_decimals = 0;
  std::vector<Eigen::Vector3d> values;  // frame-major, NaN where missing
  while (reader.Next(&line)) {
    if (text::IsBlank(line)) continue;
    const std::uint64_t n = reader.line_number();
    const std::vector<std::string_view> cells = text::Split(line, ',');
    if (cells.size() != header.size()) {
      ThrowInputError(file, AtLine(n),
                      "expected " + std::to_string(header.size()) +
                          " comma-separated cells (as in "
                          "the header), found " +
                          std::to_string(cells.size()));
    }
    text::CheckMarkerBudget(static_cast<std::int64_t>(times.size()) + 1,
                            static_cast<std::int64_t>(num_markers), file);
    if (has_time) {
      double t = 0.0;
      const CellKind kind = text::ParseCell(cells[0], &t);
      if (kind != CellKind::kNumber) {
        ThrowInputError(
            file, text::AtLineCol(n, 0, header),
            "expected a finite time in seconds, found " + text::Quote(text::Trim(cells[0])));
      }
      if (std::abs(t) > text::kMaxAbsTimeS) {
        ThrowInputError(file, text::AtLineCol(n, 0, header),
                        "time " + text::Quote(text::Trim(cells[0])) + " s is out of range");
      }
      if (!times.empty() && !(t - times.back() >= text::kMinFrameIntervalS)) {
        ThrowInputError(file, text::AtLineCol(n, 0, header),
                        "times must increase (by at least 1 us): " + text::FormatDouble(t) +
                            " s follows " + text::FormatDouble(times.back()) + " s");
      }
      times.push_back(t);
      time_decimals = std::max(time_decimals, text::CountDecimals(cells[0]));
    } else {
      times.push_back(0.0);
    }
    for (std::size_t m = 0; m < num_markers; ++m) {
      Eigen::Vector3d p;
      if (!text::ParseTriple(cells, first_marker_column + 3 * m, header, file, n, &p)) {
        p.setConstant(std::numeric_limits<double>::quiet_NaN());
      }
      values.push_back(p);
    }
  }

  const int num_frames = static_cast<int>(times.size());
  MarkerTrajectories markers(names, num_frames, 0.0);
  for (int f = 0; f < num_frames; ++f) {
    for (std::size_t m = 0; m < num_markers; ++m) {
      const Eigen::Vector3d& p = values[static_cast<std::size_t>(f) * num_markers + m];
      if (p.allFinite()) markers.Set(f, static_cast<int>(m), p);
    }
  }
  std::string time_note;
  if (!has_time) {
    if (num_frames > 0) markers.SetRate(rate_hz);
    time_note = "no time column; rate " + text::FormatDouble(rate_hz) + " Hz given";
  } else if (num_frames == 1 && rate_hz > 0) {
    markers.SetRate(rate_hz, times[0]);
  } else {
    time_note = text::ApplyTimeColumn(times, time_decimals, 0.0, &markers);
  }
  markers.description = "meshsteer CSV '" + file + "': " + std::to_string(num_markers) +
                        " markers, " + std::to_string(num_frames) + " frames, metres";
  if (markers.rate_hz() > 0) {
    markers.description += ", " + text::FormatShort(markers.rate_hz()) + " Hz";
  } else if (num_frames > 1) {
    markers.description += ", per-frame timestamps";
  }
  if (!time_note.empty()) markers.description += "; " + time_note;
  return markers;
}

MarkerTrajectories ReadMarkerCsv(const std::string& path, double rate_hz) {
  return ParseMarkerCsv(text::ReadTextFile(path), path, rate_hz);
}

std::string FormatMarkerCsv(const MarkerTrajectories& markers, const std::string& file) {
  for (const std::string& n : markers.names()) CheckCsvName(n, file);
  if (markers.num_markers() == 0) ThrowInputError(file, "", "no markers to write");
  std::string out = "time";
  for (const std::string& n : markers.names()) out += "," + n + ".x," + n + ".y," + n + ".z";
  out += "\n";
  for (int f = 0; f < markers.num_frames(); ++f) {
    text::AppendDouble(markers.timestamp_s(f), &out);
    for (int m = 0; m < markers.num_markers(); ++m) {
      if (!markers.valid(f, m)) {
        out += ",,,";
        continue;
      }
      const Eigen::Vector3d p = markers.position(f, m);
      for (int k = 0; k < 3; ++k) {
        out += ',';
        text::AppendDouble(p[k], &out);
      }
    }
    out += '\n';
  }
  return out;
}

void WriteMarkerCsv(const std::string& path, const MarkerTrajectories& markers) {
  const std::string contents = FormatMarkerCsv(markers, path);
  AtomicOutputFile out(path);
  out.stream().write(contents.data(), static_cast<std::streamsize>(contents.size()));
  out.Commit();
}

std::vector<std::string> DefaultVhdcMarkerNames() {
  return {"head", "withers", "sacrum", "hoof_fl", "hoof_fr", "hoof_hl", "hoof_hr"};
}

MarkerTrajectories ParseVhdcCsv(std::string_view contents, const std::string& file, double rate_hz,
                                const std::vector<std::string>& names_in) {
  const std::vector<std::string> names = names_in.empty() ? DefaultVhdcMarkerNames() : names_in;
  if (!(rate_hz > 0) || !std::isfinite(rate_hz)) {
    ThrowInputError(file, "",
                    "VHDC files carry no frame rate: give one (--rate HZ, "
                    "MarkerReadOptions::rate_hz). shared/data README: the reprocessing assumed "
                    "120 Hz, but stride counts fit horse gaits only at about 240 Hz");
  }
  CheckGivenRate(rate_hz, file);
  CheckGivenNames(names, file);
  const std::size_t num_markers = names.size();
  const std::size_t expected_cells = 3 * num_markers;
  text::LineReader reader(contents);
  std::string_view line;
  std::vector<Eigen::Vector3d> values;
  int num_frames = 0;
  const std::vector<std::string_view> no_header;
  while (reader.Next(&line)) {
    if (text::IsBlank(line)) continue;
    const std::uint64_t n = reader.line_number();
    const std::vector<std::string_view> cells = text::Split(line, ',');
    if (cells.size() != expected_cells) {
      std::string message = "expected " + std::to_string(expected_cells) +
                            " comma-separated values (" + std::to_string(num_markers) +
                            " markers x 3), found " + std::to_string(cells.size());
      if (cells.size() % 3 != 0) {
        message += " (not a multiple of 3)";
      } else if (!names_in.empty()) {
        message += " (" + std::to_string(cells.size() / 3) + " markers; " +
                   std::to_string(num_markers) + " names were given)";
      }
      ThrowInputError(file, AtLine(n), message);
    }
    text::CheckMarkerBudget(num_frames + 1, static_cast<std::int64_t>(num_markers), file);
    for (std::size_t m = 0; m < num_markers; ++m) {
      Eigen::Vector3d p;
      if (!text::ParseTriple(cells, 3 * m, no_header, file, n, &p)) {
        p.setConstant(std::numeric_limits<double>::quiet_NaN());
      }
      values.push_back(p);
    }
    ++num_frames;
  }
  if (num_frames == 0)
    ThrowInputError(file, "",
                    "no data: expected rows of " + std::to_string(expected_cells) + " numbers");
  MarkerTrajectories markers(names, num_frames, rate_hz);
  for (int f = 0; f < num_frames; ++f) {
    for (std::size_t m = 0; m < num_markers; ++m) {
      const Eigen::Vector3d& p = values[static_cast<std::size_t>(f) * num_markers + m];
      if (p.allFinite()) markers.Set(f, static_cast<int>(m), p);
    }
  }
  markers.description = "VHDC horse CSV '" + file + "': " + std::to_string(num_markers) +
                        " markers, " + std::to_string(num_frames) +
                        " frames, metres, z-up (x forward, +y left); rate " +
                        text::FormatDouble(rate_hz) + " Hz given (not stored in the file)";
  return markers;
}

MarkerTrajectories ReadVhdcCsv(const std::string& path, double rate_hz,
                               const std::vector<std::string>& names) {
  return ParseVhdcCsv(text::ReadTextFile(path), path, rate_hz, names);
}

}  // namespace meshsteer
