#include "core/formats/text_lines.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <set>
#include <system_error>

#include "core/error.h"

namespace meshsteer::text {
namespace {

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

char LowerAscii(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }

}  // namespace

std::string ReadTextFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    ThrowInputError(path, "", "is a folder, expected a file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInputError(path, "", "cannot open for reading");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) ThrowInputError(path, "", "read error");
  return text;
}

LineReader::LineReader(std::string_view text) : text_(text) {
  if (text_.size() >= 3 && text_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;
}

bool LineReader::Next(std::string_view* line) {
  if (pos_ >= text_.size()) return false;
  const std::size_t end = text_.find('\n', pos_);
  const std::size_t stop = (end == std::string_view::npos) ? text_.size() : end;
  std::string_view l = text_.substr(pos_, stop - pos_);
  if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
  pos_ = (end == std::string_view::npos) ? text_.size() : end + 1;
  ++line_number_;
  *line = l;
  return true;
}

std::string_view Trim(std::string_view s) {
  std::size_t b = 0;
  std::size_t e = s.size();
  while (b < e && IsSpace(s[b])) ++b;
  while (e > b && IsSpace(s[e - 1])) --e;
  return s.substr(b, e - b);
}

bool IsBlank(std::string_view s) { return Trim(s).empty(); }

std::vector<std::string_view> Split(std::string_view line, char delimiter) {
  std::vector<std::string_view> cells;
  std::size_t start = 0;
  while (true) {
    const std::size_t d = line.find(delimiter, start);
    if (d == std::string_view::npos) {
      cells.push_back(line.substr(start));
      return cells;
    }
    cells.push_back(line.substr(start, d - start));
    start = d + 1;
  }
}

std::vector<std::string_view> SplitWhitespace(std::string_view line) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (IsSpace(line[i]) || line[i] == '\n')) ++i;
    const std::size_t b = i;
    while (i < line.size() && !IsSpace(line[i]) && line[i] != '\n') ++i;
    if (i > b) tokens.push_back(line.substr(b, i - b));
  }
  return tokens;
}

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (LowerAscii(a[i]) != LowerAscii(b[i])) return false;
  }
  return true;
}

bool StartsWithIgnoreCase(std::string_view s, std::string_view prefix) {
  return s.size() >= prefix.size() && EqualsIgnoreCase(s.substr(0, prefix.size()), prefix);
}

CellKind ParseCell(std::string_view cell, double* value) {
  std::string_view t = Trim(cell);
  if (t.empty()) return CellKind::kMissing;
  std::string_view unsigned_part = t;
  if (unsigned_part[0] == '+' || unsigned_part[0] == '-') unsigned_part.remove_prefix(1);
  if (EqualsIgnoreCase(unsigned_part, "nan")) return CellKind::kMissing;
  if (EqualsIgnoreCase(unsigned_part, "inf") || EqualsIgnoreCase(unsigned_part, "infinity")) {
    return CellKind::kInfinite;
  }
  // std::from_chars takes no leading '+'; it also accepts "nan(...)" and "inf", which were
  // handled above or are rejected below.
  if (t[0] == '+') {
    t.remove_prefix(1);
    if (t.empty() || t[0] == '-' || t[0] == '+') return CellKind::kInvalid;
  }
  const char first = (t[0] == '-' && t.size() > 1) ? t[1] : t[0];
  if (!((first >= '0' && first <= '9') || first == '.')) return CellKind::kInvalid;
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (ec != std::errc() || ptr != t.data() + t.size()) return CellKind::kInvalid;
  if (!std::isfinite(v)) return CellKind::kInfinite;
  *value = v;
  return CellKind::kNumber;
}

bool ParseDouble(std::string_view token, double* value) {
  return ParseCell(token, value) == CellKind::kNumber;
}

bool ParseInt(std::string_view token, std::int64_t* value) {
  std::string_view t = Trim(token);
  if (!t.empty() && t[0] == '+') t.remove_prefix(1);
  if (t.empty() || t[0] == '+') return false;
  std::int64_t v = 0;
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (ec != std::errc() || ptr != t.data() + t.size()) return false;
  *value = v;
  return true;
}

std::string Quote(std::string_view token) {
  constexpr std::size_t kMaxShown = 40;
  std::string out = "'";
  const char* hex = "0123456789abcdef";
  for (std::size_t i = 0; i < token.size() && i < kMaxShown; ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
  }
  if (token.size() > kMaxShown) out += "...";
  out += "'";
  return out;
}

std::string AtLineCol(std::uint64_t line, std::size_t column,
                      const std::vector<std::string_view>& header) {
  std::string s = AtLine(line) + ", column " + std::to_string(column + 1);
  if (column < header.size()) s += " " + Quote(Trim(header[column]));
  return s;
}

bool ParseTriple(const std::vector<std::string_view>& cells, std::size_t first,
                 const std::vector<std::string_view>& header, const std::string& file,
                 std::uint64_t line, Eigen::Vector3d* xyz) {
  bool complete = true;
  for (std::size_t k = 0; k < 3; ++k) {
    const std::size_t c = first + k;
    MESHSTEER_CHECK(c < cells.size()) << c << " of " << cells.size();
    double v = 0.0;
    switch (ParseCell(cells[c], &v)) {
      case CellKind::kNumber:
        (*xyz)[static_cast<Eigen::Index>(k)] = v;
        break;
      case CellKind::kMissing:
        complete = false;
        break;
      case CellKind::kInfinite:
        ThrowInputError(file, AtLineCol(line, c, header),
                        "infinite value " + Quote(Trim(cells[c])) +
                            " (write an empty cell or nan for a missing value)");
      case CellKind::kInvalid:
        ThrowInputError(file, AtLineCol(line, c, header),
                        "expected a number, found " + Quote(Trim(cells[c])));
    }
  }
  return complete;
}

std::string MakeNamesUnique(std::vector<std::string>* names) {
  std::set<std::string> taken(names->begin(), names->end());
  std::set<std::string> seen;
  std::map<std::string, int> next_suffix;  // keeps the search linear for many duplicates
  std::string renamed;
  int count = 0;
  for (std::string& n : *names) {
    if (seen.insert(n).second) continue;
    // A duplicate: the first free "name#k".
    int& k0 = next_suffix.try_emplace(n, 2).first->second;
    for (int k = k0;; ++k) {
      std::string candidate = n + "#" + std::to_string(k);
      if (taken.insert(candidate).second) {
        k0 = k + 1;
        if (count < 5) renamed += (count ? ", " : "") + Quote(n) + " -> " + Quote(candidate);
        ++count;
        n = candidate;
        seen.insert(n);
        break;
      }
    }
  }
  if (count == 0) return "";
  return std::to_string(count) + " duplicate marker name(s) renamed (" + renamed +
         (count > 5 ? ", ..." : "") + ")";
}

void AppendDouble(double value, std::string* out) {
  char buffer[64];
  const auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  MESHSTEER_CHECK(ec == std::errc()) << "to_chars failed";
  out->append(buffer, ptr);
}

std::string FormatShort(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6g", value);
  return buffer;
}

std::string FormatDouble(double value) {
  std::string s;
  AppendDouble(value, &s);
  return s;
}

void CheckMarkerBudget(std::int64_t num_frames, std::int64_t num_markers, const std::string& file) {
  if (num_frames < 0 || num_markers < 0 ||
      (num_markers > 0 && num_frames > kMaxMarkerValues / num_markers)) {
    ThrowInputError(file, "",
                    std::to_string(num_frames) + " frames x " + std::to_string(num_markers) +
                        " markers is more than this reader accepts (" +
                        std::to_string(kMaxMarkerValues) + " values)");
  }
}

double SnapRateHz(double rate_hz) {
  const double r = std::round(rate_hz);
  if (r >= 1.0 && std::abs(rate_hz - r) <= 1e-4 * rate_hz) return r;
  return rate_hz;
}

int CountDecimals(std::string_view token) {
  const std::string_view t = Trim(token);
  const std::size_t e = t.find_first_of("eE");
  const std::string_view mantissa = t.substr(0, e);
  const std::size_t dot = mantissa.find('.');
  std::int64_t decimals =
      dot == std::string_view::npos ? 0 : static_cast<std::int64_t>(mantissa.size() - dot - 1);
  std::int64_t exponent = 0;
  if (e != std::string_view::npos && ParseInt(t.substr(e + 1), &exponent)) {
    exponent = std::clamp<std::int64_t>(exponent, -1000, 1000);
    decimals -= exponent;
  }
  return static_cast<int>(std::clamp<std::int64_t>(decimals, 0, 30));
}

namespace {

// Largest |times[f] - (t0 + f * interval)|.
double MaxDeviation(const std::vector<double>& times, double interval_s) {
  double d = 0.0;
  for (std::size_t f = 0; f < times.size(); ++f) {
    d = std::max(d, std::abs(times[f] - (times[0] + static_cast<double>(f) * interval_s)));
  }
  return d;
}

// Whether t0 + f * interval_s can stand for the stamps `times` (tolerance as documented).
bool FitsUniform(const std::vector<double>& times, double interval_s, double printed_tolerance,
                 double max_abs_s) {
  // Recomputed stamps t0 + f * interval carry rounding errors of about eps * |t|; the intervals
  // between them must stay clear of the readers' minimum, and all stamps in range, so that a
  // file written from the result reads back.
  const double rounding = 4 * std::numeric_limits<double>::epsilon() * max_abs_s;
  if (!std::isfinite(interval_s) || !(interval_s - rounding >= 1.01 * kMinFrameIntervalS)) {
    return false;
  }
  const double last = times[0] + static_cast<double>(times.size() - 1) * interval_s;
  if (!(std::abs(last) <= kMaxAbsTimeS / 2 && std::abs(times[0]) <= kMaxAbsTimeS / 2)) {
    return false;
  }
  const double tolerance = std::min(printed_tolerance, 0.25 * interval_s);
  return MaxDeviation(times, interval_s) <= tolerance;
}

bool RateInRange(double rate_hz) {
  return std::isfinite(rate_hz) && rate_hz >= kMinRateHz && rate_hz <= kMaxRateHz;
}

}  // namespace

std::string ApplyTimeColumn(const std::vector<double>& times, int decimals, double declared_rate_hz,
                            MarkerTrajectories* markers) {
  MESHSTEER_CHECK(static_cast<int>(times.size()) == markers->num_frames())
      << times.size() << " vs " << markers->num_frames();
  if (times.empty()) return "";
  const double t0 = times[0];
  double max_abs = 0.0;
  for (double t : times) max_abs = std::max(max_abs, std::abs(t));
  const double printed_tolerance =
      1.01 * std::pow(10.0, -decimals) + 8 * std::numeric_limits<double>::epsilon() * max_abs;
  if (RateInRange(declared_rate_hz) &&
      FitsUniform(times, 1.0 / declared_rate_hz, printed_tolerance, max_abs)) {
    markers->SetRate(declared_rate_hz, t0);
    return "";
  }
  std::string note;
  if (declared_rate_hz > 0 && times.size() >= 2) {
    note = "time column does not match the declared rate " + FormatShort(declared_rate_hz) +
           " Hz; using the time column";
  }
  if (times.size() >= 2) {
    const double dt = (times.back() - t0) / static_cast<double>(times.size() - 1);
    const double rate = 1.0 / dt;
    const double snapped = SnapRateHz(rate);
    if (RateInRange(snapped) && FitsUniform(times, 1.0 / snapped, printed_tolerance, max_abs)) {
      markers->SetRate(snapped, t0);
      return note;
    }
    if (RateInRange(rate) && FitsUniform(times, dt, printed_tolerance, max_abs)) {
      markers->SetRate(rate, t0);
      return note;
    }
  }
  markers->SetTimestamps(times);
  return note;
}

}  // namespace meshsteer::text
