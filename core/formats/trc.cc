#include "core/formats/trc.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <utility>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/formats/text_lines.h"

namespace meshsteer {
namespace {

// File units per metre for a TRC Units value, or 0 if unknown.
double UnitsPerMetre(std::string_view units) {
  using text::EqualsIgnoreCase;
  if (EqualsIgnoreCase(units, "mm") || EqualsIgnoreCase(units, "millimeters") ||
      EqualsIgnoreCase(units, "millimetres")) {
    return 1000.0;
  }
  if (EqualsIgnoreCase(units, "cm") || EqualsIgnoreCase(units, "centimeters") ||
      EqualsIgnoreCase(units, "centimetres")) {
    return 100.0;
  }
  if (EqualsIgnoreCase(units, "m") || EqualsIgnoreCase(units, "meters") ||
      EqualsIgnoreCase(units, "metres")) {
    return 1.0;
  }
  return 0.0;
}

// The next non-blank line, or throws "expected WHAT" at the end of the text.
std::string_view NextNonBlank(text::LineReader* reader, const std::string& file,
                              const std::string& what) {
  std::string_view line;
  while (reader->Next(&line)) {
    if (!text::IsBlank(line)) return line;
  }
  ThrowInputError(file, AtLine(reader->line_number() + 1), "file ends early: expected " + what);
}

// Cells of a TRC row: tab separated; a row without tabs but with several space-separated
// tokens (some tools) is split on whitespace.
std::vector<std::string_view> TrcCells(std::string_view line) {
  std::vector<std::string_view> cells = text::Split(line, '\t');
  if (cells.size() == 1) {
    std::vector<std::string_view> tokens = text::SplitWhitespace(line);
    if (tokens.size() > 1) return tokens;
  }
  return cells;
}

void CheckTrcName(const std::string& marker, const std::string& file) {
  if (marker.empty()) ThrowInputError(file, "", "a marker has an empty name");
  if (marker.find_first_of("\t\r\n") != std::string::npos) {
    ThrowInputError(file, "marker " + text::Quote(marker),
                    "name contains a tab or line break, which TRC cannot hold");
  }
  if (text::Trim(marker) != marker) {
    ThrowInputError(file, "marker " + text::Quote(marker),
                    "name has leading or trailing whitespace, which TRC would not keep");
  }
}

}  // namespace

MarkerTrajectories ParseTrc(std::string_view contents, const std::string& file, TrcInfo* info) {
  text::LineReader reader(contents);
  TrcInfo header;

  // Line 1: PathFileType.
  std::string_view line = NextNonBlank(&reader, file, "'PathFileType' (a TRC header)");
  if (!text::StartsWithIgnoreCase(text::Trim(line), "PathFileType")) {
    ThrowInputError(
        file, AtLine(reader.line_number()),
        "not a TRC file: expected 'PathFileType', found " + text::Quote(text::Trim(line)));
  }

  // Lines 2 and 3: header keys and their values, paired by position.
  line = NextNonBlank(&reader, file, "the header keys (DataRate CameraRate NumFrames ...)");
  const std::uint64_t keys_line = reader.line_number();
  const std::vector<std::string_view> keys = text::SplitWhitespace(line);
  line = NextNonBlank(&reader, file, "the header values");
  const std::uint64_t values_line = reader.line_number();
  const std::vector<std::string_view> values = text::SplitWhitespace(line);
  bool have_rate = false;
  bool have_units = false;
  std::vector<std::string> notes;
  for (std::size_t k = 0; k < keys.size(); ++k) {
    const std::string_view key = keys[k];
    const bool known =
        text::EqualsIgnoreCase(key, "DataRate") || text::EqualsIgnoreCase(key, "CameraRate") ||
        text::EqualsIgnoreCase(key, "NumFrames") || text::EqualsIgnoreCase(key, "NumMarkers") ||
        text::EqualsIgnoreCase(key, "Units");
    if (!known) continue;
    if (k >= values.size()) {
      ThrowInputError(file, AtLine(values_line),
                      "no value for header key " + text::Quote(key) + " (line " +
                          std::to_string(keys_line) + " has " + std::to_string(keys.size()) +
                          " keys, this line " + std::to_string(values.size()) + " values)");
    }
    const std::string_view value = values[k];
    if (text::EqualsIgnoreCase(key, "DataRate") || text::EqualsIgnoreCase(key, "CameraRate")) {
      double rate = 0.0;
      if (!text::ParseDouble(value, &rate)) {
        ThrowInputError(file, AtLine(values_line),
                        std::string(key) + ": expected a number, found " + text::Quote(value));
      }
      if (text::EqualsIgnoreCase(key, "DataRate")) {
        header.data_rate_hz = rate;
        have_rate = true;
      } else {
        header.camera_rate_hz = rate;
      }
    } else if (text::EqualsIgnoreCase(key, "Units")) {
      header.units = std::string(value);
      header.metres_per_unit = UnitsPerMetre(value);
      if (header.metres_per_unit == 0.0) {
        ThrowInputError(file, AtLine(values_line),
                        "Units: expected mm, cm or m, found " + text::Quote(value));
      }
      header.metres_per_unit = 1.0 / header.metres_per_unit;
      have_units = true;
    } else {
      std::int64_t n = -1;
      const bool ok = text::ParseInt(value, &n) && n >= 0 && n <= std::numeric_limits<int>::max();
      if (!ok) notes.push_back("unreadable " + std::string(key) + " " + text::Quote(value));
      (text::EqualsIgnoreCase(key, "NumFrames") ? header.declared_frames
                                                : header.declared_markers) =
          ok ? static_cast<int>(n) : -1;
    }
  }
  if (!have_rate || !have_units) {
    ThrowInputError(file, AtLine(keys_line),
                    std::string("header lacks ") + (have_rate ? "Units" : "DataRate") +
                        ": expected the keys DataRate CameraRate NumFrames NumMarkers Units "
                        "OrigDataRate OrigDataStartFrame OrigNumFrames");
  }
  const double units_per_metre = UnitsPerMetre(header.units);

  // Line 4: Frame# Time Name1 <tab> <tab> Name2 ...
  line = NextNonBlank(&reader, file, "the marker name row (Frame# Time NAME ...)");
  const std::uint64_t names_line = reader.line_number();
  const std::vector<std::string_view> name_cells = TrcCells(line);
  if (name_cells.size() < 2 || !text::EqualsIgnoreCase(text::Trim(name_cells[0]), "Frame#") ||
      !text::EqualsIgnoreCase(text::Trim(name_cells[1]), "Time")) {
    ThrowInputError(file, AtLine(names_line),
                    "expected the marker name row starting 'Frame#<tab>Time', found " +
                        text::Quote(text::Trim(line)));
  }
  std::vector<std::string> names;
  for (std::size_t c = 2; c < name_cells.size(); ++c) {
    const std::string_view n = text::Trim(name_cells[c]);
    if (!n.empty()) names.emplace_back(n);
  }
  if (names.empty()) ThrowInputError(file, AtLine(names_line), "no marker names");

  // Line 5: X1 Y1 Z1 X2 ...
  line = NextNonBlank(&reader, file, "the coordinate row (X1 Y1 Z1 ...)");
  const std::uint64_t xyz_line = reader.line_number();
  std::vector<std::string_view> xyz;
  for (std::string_view c : TrcCells(line)) {
    if (!text::IsBlank(c)) xyz.push_back(text::Trim(c));
  }
  if (xyz.size() != 3 * names.size()) {
    ThrowInputError(file, AtLine(xyz_line),
                    "expected " + std::to_string(3 * names.size()) +
                        " coordinate labels (X1 Y1 Z1 "
                        "... for the " +
                        std::to_string(names.size()) + " names on line " +
                        std::to_string(names_line) + "), found " + std::to_string(xyz.size()));
  }
  for (std::size_t c = 0; c < xyz.size(); ++c) {
    const char expected = "XYZ"[c % 3];
    if (!(xyz[c][0] == expected || xyz[c][0] == expected - 'A' + 'a')) {
      ThrowInputError(file, AtLine(xyz_line),
                      "coordinate label " + std::to_string(c + 1) + ": expected " + expected +
                          std::to_string(c / 3 + 1) + ", found " + text::Quote(xyz[c]));
    }
  }
  const std::size_t num_markers = names.size();
  if (header.declared_markers >= 0 &&
      static_cast<std::size_t>(header.declared_markers) != num_markers) {
    notes.push_back("header NumMarkers " + std::to_string(header.declared_markers) + " but " +
                    std::to_string(num_markers) + " marker columns; using the columns");
  }
  std::string rename_note = text::MakeNamesUnique(&names);
  if (!rename_note.empty()) notes.push_back(rename_note);

  // Data rows.
  const std::size_t expected_cells = 2 + 3 * num_markers;
  std::vector<double> times;
  int time_decimals = 0;
  std::vector<Eigen::Vector3d> positions;  // frame-major, metres, NaN where missing
  const std::vector<std::string_view> no_labels;
  while (reader.Next(&line)) {
    if (text::IsBlank(line)) continue;
    const std::uint64_t n = reader.line_number();
    const std::vector<std::string_view> cells = TrcCells(line);
    if (cells.size() < expected_cells) {
      ThrowInputError(file, AtLine(n),
                      "expected " + std::to_string(expected_cells) + " cells (Frame#, Time and " +
                          std::to_string(num_markers) + " x,y,z triples), found " +
                          std::to_string(cells.size()));
    }
    for (std::size_t c = expected_cells; c < cells.size(); ++c) {
      if (!text::IsBlank(cells[c])) {
        ThrowInputError(file, text::AtLineCol(n, c, no_labels),
                        "extra cell " + text::Quote(text::Trim(cells[c])) + " beyond the " +
                            std::to_string(num_markers) + " markers of the header");
      }
    }
    text::CheckMarkerBudget(static_cast<std::int64_t>(times.size()) + 1,
                            static_cast<std::int64_t>(num_markers), file);
    double frame_number = 0.0;
    if (!text::ParseDouble(cells[0], &frame_number)) {
      ThrowInputError(file, text::AtLineCol(n, 0, no_labels),
                      "Frame#: expected a number, found " + text::Quote(text::Trim(cells[0])));
    }
    double t = 0.0;
    if (!text::ParseDouble(cells[1], &t) || std::abs(t) > text::kMaxAbsTimeS) {
      ThrowInputError(
          file, text::AtLineCol(n, 1, no_labels),
          "Time: expected a time in seconds, found " + text::Quote(text::Trim(cells[1])));
    }
    if (!times.empty() && !(t - times.back() >= text::kMinFrameIntervalS)) {
      ThrowInputError(file, text::AtLineCol(n, 1, no_labels),
                      "times must increase (by at least 1 us): " + text::FormatDouble(t) +
                          " s follows " + text::FormatDouble(times.back()) + " s");
    }
    times.push_back(t);
    time_decimals = std::max(time_decimals, text::CountDecimals(cells[1]));
    for (std::size_t m = 0; m < num_markers; ++m) {
      Eigen::Vector3d p;
      if (text::ParseTriple(cells, 2 + 3 * m, no_labels, file, n, &p)) {
        p /= units_per_metre;
      } else {
        p.setConstant(std::numeric_limits<double>::quiet_NaN());
      }
      positions.push_back(p);
    }
  }

  const int num_frames = static_cast<int>(times.size());
  if (header.declared_frames >= 0 && header.declared_frames != num_frames) {
    notes.push_back("header NumFrames " + std::to_string(header.declared_frames) + " but " +
                    std::to_string(num_frames) + " data rows; using the rows");
  }
  MarkerTrajectories markers(names, num_frames, 0.0);
  for (int f = 0; f < num_frames; ++f) {
    for (std::size_t m = 0; m < num_markers; ++m) {
      const Eigen::Vector3d& p = positions[static_cast<std::size_t>(f) * num_markers + m];
      if (p.allFinite()) markers.Set(f, static_cast<int>(m), p);
    }
  }
  const std::string time_note =
      text::ApplyTimeColumn(times, time_decimals, header.data_rate_hz, &markers);
  if (!time_note.empty() && num_frames > 1) notes.push_back(time_note);

  markers.description = "TRC '" + file + "': " + std::to_string(num_markers) + " markers, " +
                        std::to_string(num_frames) + " frames, units " + header.units +
                        " (converted to metres)";
  if (markers.rate_hz() > 0) {
    markers.description += ", " + text::FormatShort(markers.rate_hz()) + " Hz";
  } else if (num_frames > 1) {
    markers.description += ", per-frame timestamps";
  }
  for (const std::string& note : notes) markers.description += "; " + note;
  if (info) *info = header;
  return markers;
}

MarkerTrajectories ReadTrc(const std::string& path, TrcInfo* info) {
  return ParseTrc(text::ReadTextFile(path), path, info);
}

std::string FormatTrc(const MarkerTrajectories& markers, const std::string& name,
                      const TrcWriteOptions& options) {
  if (markers.num_markers() == 0) ThrowInputError(name, "", "no markers to write");
  for (const std::string& n : markers.names()) CheckTrcName(n, name);
  const bool mm = options.units == TrcUnits::kMillimetres;
  const double units_per_metre = mm ? 1000.0 : 1.0;
  const int num_frames = markers.num_frames();
  double rate = markers.rate_hz();
  if (rate <= 0 && num_frames >= 2) {
    rate = (num_frames - 1) / (markers.timestamp_s(num_frames - 1) - markers.timestamp_s(0));
  }
  const std::string rate_text = text::FormatDouble(rate);
  const std::string frames_text = std::to_string(num_frames);
  std::string out;
  out += "PathFileType\t4\t(X/Y/Z)\t" + std::filesystem::path(name).filename().string() + "\n";
  out +=
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
      "\tOrigNumFrames\n";
  out += rate_text + "\t" + rate_text + "\t" + frames_text + "\t" +
         std::to_string(markers.num_markers()) + "\t" + (mm ? "mm" : "m") + "\t" + rate_text +
         "\t1\t" + frames_text + "\n";
  out += "Frame#\tTime\t";
  for (const std::string& n : markers.names()) out += n + "\t\t\t";
  out += "\n\t\t";
  for (int m = 1; m <= markers.num_markers(); ++m) {
    const std::string i = std::to_string(m);
    out += "X" + i + "\tY" + i + "\tZ" + i + "\t";
  }
  out += "\n\n";
  for (int f = 0; f < num_frames; ++f) {
    out += std::to_string(f + 1) + "\t";
    text::AppendDouble(markers.timestamp_s(f), &out);
    out += '\t';
    for (int m = 0; m < markers.num_markers(); ++m) {
      if (!markers.valid(f, m)) {
        out += "\t\t\t";
        continue;
      }
      const Eigen::Vector3d p = markers.position(f, m) * units_per_metre;
      if (!p.allFinite()) {
        ThrowInputError(name, "marker " + text::Quote(markers.name(m)) + ", " + AtFrame(f + 1),
                        "value too large to write in " + std::string(mm ? "mm" : "m"));
      }
      for (int k = 0; k < 3; ++k) {
        text::AppendDouble(p[k], &out);
        out += '\t';
      }
    }
    out += '\n';
  }
  return out;
}

void WriteTrc(const std::string& path, const MarkerTrajectories& markers,
              const TrcWriteOptions& options) {
  const std::string contents = FormatTrc(markers, path, options);
  AtomicOutputFile out(path);
  out.stream().write(contents.data(), static_cast<std::streamsize>(contents.size()));
  out.Commit();
}

}  // namespace meshsteer
