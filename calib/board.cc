#include "calib/board.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace meshsteer::calib {
namespace {

struct DictionaryInfo {
  const char* name;
  int index;
  int size;
};

constexpr DictionaryInfo kDictionaries[] = {
    {"DICT_4X4_50", 0, 50},        {"DICT_4X4_100", 1, 100},
    {"DICT_4X4_250", 2, 250},      {"DICT_4X4_1000", 3, 1000},
    {"DICT_5X5_50", 4, 50},        {"DICT_5X5_100", 5, 100},
    {"DICT_5X5_250", 6, 250},      {"DICT_5X5_1000", 7, 1000},
    {"DICT_6X6_50", 8, 50},        {"DICT_6X6_100", 9, 100},
    {"DICT_6X6_250", 10, 250},     {"DICT_6X6_1000", 11, 1000},
    {"DICT_7X7_50", 12, 50},       {"DICT_7X7_100", 13, 100},
    {"DICT_7X7_250", 14, 250},     {"DICT_7X7_1000", 15, 1000},
    {"DICT_ARUCO_ORIGINAL", 16, 1024}, {"DICT_APRILTAG_16h5", 17, 30},
    {"DICT_APRILTAG_25h9", 18, 35},    {"DICT_APRILTAG_36h10", 19, 2320},
    {"DICT_APRILTAG_36h11", 20, 587},
};

std::string Trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  std::string t = s.substr(b, e - b);
  // Strip one level of matching quotes (YAML strings).
  if (t.size() >= 2 && (t.front() == '\'' || t.front() == '"') && t.back() == t.front()) {
    t = t.substr(1, t.size() - 2);
  }
  return t;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// key -> (value, where it came from).
using KeyValues = std::map<std::string, std::pair<std::string, std::string>>;

// Reads and checks key/value pairs into a Board. `source` names the file or the spec.
class BoardBuilder {
 public:
  BoardBuilder(std::string source, const KeyValues& kv) : source_(std::move(source)), kv_(kv) {}

  Board Build(const std::string& kind_text, const std::string& kind_where) {
    const std::string kind = Lower(kind_text);
    Board b;
    b.name = source_;
    if (kind == "chessboard" || kind == "checkerboard") {
      b.kind = BoardKind::kChessboard;
      b.cols = Int({"cols", "targetcols", "inner_cols"});
      b.rows = Int({"rows", "targetrows", "inner_rows"});
      b.square_m = Double({"square", "square_m", "rowspacingmeters"});
      Optional({"colspacingmeters"});
    } else if (kind == "charuco") {
      b.kind = BoardKind::kCharuco;
      b.squares_x = Int({"squares_x"});
      b.squares_y = Int({"squares_y"});
      b.square_m = Double({"square", "square_m"});
      b.marker_m = Double({"marker", "marker_m"});
      if (auto v = Optional({"dict", "dictionary"})) b.dictionary = DictionaryName(*v);
      if (auto v = Optional({"legacy"})) b.legacy = Bool(*v, "legacy");
      // meshsteer synth's board.yaml: "layout: opencv-4.6" (or "legacy").
      if (auto v = Optional({"layout"})) b.legacy = Lower(*v) == "legacy";
    } else if (kind == "aprilgrid") {
      b.kind = BoardKind::kAprilGrid;
      b.tag_rows = Int({"rows", "tagrows"});
      b.tag_cols = Int({"cols", "tagcols"});
      b.tag_m = Double({"tag", "tag_m", "tagsize", "tag_size_m"});
      b.spacing_ratio = Double({"spacing", "tagspacing", "spacing_ratio"});
      if (auto v = Optional({"family", "tagfamily"})) b.family = *v;
      if (auto v = Optional({"first_id"})) b.first_id = ParseInt(*v, "first_id");
    } else {
      ThrowInputError(source_, kind_where,
                      "unknown board type '" + kind_text +
                          "' (expected chessboard, charuco or aprilgrid)");
    }
    Optional({"margin_m"});  // print margin (meshsteer synth's board.yaml): no geometry
    for (const auto& [key, value] : kv_) {
      if (!used_.count(key)) {
        ThrowInputError(source_, value.second,
                        "unknown key '" + key + "' for a " + BoardKindName(b.kind) + " board");
      }
    }
    const std::string why = b.Check();
    if (!why.empty()) ThrowInputError(source_, "", "invalid " + BoardKindName(b.kind) + ": " + why);
    return b;
  }

 private:
  std::optional<std::string> Optional(std::initializer_list<const char*> names) {
    for (const char* n : names) {
      auto it = kv_.find(n);
      if (it != kv_.end()) {
        used_.insert(n);
        where_ = it->second.second;
        return it->second.first;
      }
    }
    return std::nullopt;
  }
  std::string Required(std::initializer_list<const char*> names) {
    auto v = Optional(names);
    if (!v) ThrowInputError(source_, "", "missing key '" + std::string(*names.begin()) + "'");
    return *v;
  }
  int ParseInt(const std::string& v, const std::string& key) {
    errno = 0;
    char* end = nullptr;
    const long x = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || errno != 0 || x < -1000000 || x > 1000000) {
      ThrowInputError(source_, where_, "key '" + key + "': expected an integer, found '" + v + "'");
    }
    return static_cast<int>(x);
  }
  int Int(std::initializer_list<const char*> names) {
    return ParseInt(Required(names), *names.begin());
  }
  double Double(std::initializer_list<const char*> names) {
    const std::string v = Required(names);
    errno = 0;
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (v.empty() || *end != '\0' || errno != 0 || !std::isfinite(x)) {
      ThrowInputError(source_, where_,
                      "key '" + std::string(*names.begin()) + "': expected a number, found '" + v + "'");
    }
    return x;
  }
  bool Bool(const std::string& v, const std::string& key) {
    const std::string l = Lower(v);
    if (l == "1" || l == "true" || l == "yes") return true;
    if (l == "0" || l == "false" || l == "no") return false;
    ThrowInputError(source_, where_, "key '" + key + "': expected 0/1/true/false, found '" + v + "'");
  }

  // A dictionary name, or OpenCV's PREDEFINED_DICTIONARY_NAME number (meshsteer synth).
  std::string DictionaryName(const std::string& v) {
    if (v.empty() || !std::all_of(v.begin(), v.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); }))
      return v;
    const int index = ParseInt(v, "dictionary");
    for (const DictionaryInfo& d : kDictionaries)
      if (d.index == index) return d.name;
    ThrowInputError(source_, where_, "key 'dictionary': no OpenCV dictionary number " + v);
  }

  std::string source_;
  const KeyValues& kv_;
  std::set<std::string> used_;
  std::string where_;
};

void AddKey(const std::string& source, KeyValues* kv, std::string key, const std::string& value,
            const std::string& where) {
  key = Lower(Trim(key));
  if (key.empty()) ThrowInputError(source, where, "empty key");
  if (kv->count(key)) ThrowInputError(source, where, "key '" + key + "' given twice");
  (*kv)[key] = {Trim(value), where};
}

}  // namespace

std::string BoardKindName(BoardKind kind) {
  switch (kind) {
    case BoardKind::kChessboard: return "chessboard";
    case BoardKind::kCharuco: return "charuco";
    case BoardKind::kAprilGrid: return "aprilgrid";
  }
  return "unknown";
}

int ArucoDictionaryIndex(const std::string& name) {
  for (const DictionaryInfo& d : kDictionaries) {
    if (Lower(name) == Lower(d.name)) return d.index;
  }
  return -1;
}

int ArucoDictionarySize(const std::string& name) {
  for (const DictionaryInfo& d : kDictionaries) {
    if (Lower(name) == Lower(d.name)) return d.size;
  }
  return 0;
}

int AprilTagFamilySize(const std::string& family) {
  if (family == "tag36h11") return 587;
  if (family == "tag36h10") return 2320;
  if (family == "tag25h9") return 35;
  if (family == "tag16h5") return 30;
  return 0;
}

std::string Board::Check() const {
  std::ostringstream why;
  auto positive = [&](double v, const char* what) {
    if (!(v > 0) || !std::isfinite(v)) why << what << " must be positive (found " << v << "); ";
  };
  switch (kind) {
    case BoardKind::kChessboard:
      if (cols < 2 || rows < 2 || cols > 200 || rows > 200) {
        why << "cols and rows (inner corners) must be in 2..200 (found " << cols << " x " << rows
            << "); ";
      }
      positive(square_m, "square");
      break;
    case BoardKind::kCharuco: {
      if (squares_x < 2 || squares_y < 2 || squares_x > 200 || squares_y > 200) {
        why << "squares_x and squares_y must be in 2..200 (found " << squares_x << " x "
            << squares_y << "); ";
      }
      positive(square_m, "square");
      positive(marker_m, "marker");
      if (marker_m >= square_m) why << "marker (" << marker_m << ") must be smaller than square (" << square_m << "); ";
      const int size = ArucoDictionarySize(dictionary);
      if (size == 0) {
        why << "unknown dictionary '" << dictionary << "' (expected e.g. DICT_4X4_50, DICT_6X6_250); ";
      } else if (squares_x * squares_y / 2 > size) {
        why << "the board needs " << squares_x * squares_y / 2 << " markers but " << dictionary
            << " holds " << size << "; ";
      }
      break;
    }
    case BoardKind::kAprilGrid: {
      if (tag_cols < 1 || tag_rows < 1 || tag_cols > 100 || tag_rows > 100 ||
          tag_cols * tag_rows < 2) {
        why << "rows and cols (tags) must be in 1..100 with at least 2 tags (found " << tag_rows
            << " x " << tag_cols << "); ";
      }
      positive(tag_m, "tag");
      // The family's white ring (one cell of the tag's 8 for tag36h11) must fit in the gap.
      if (!(spacing_ratio >= 0.125) || !(spacing_ratio <= 10)) {
        why << "spacing must be in [0.125, 10] of the tag size so that the tags' white border "
               "fits between them (found " << spacing_ratio << "); ";
      }
      const int size = AprilTagFamilySize(family);
      if (size == 0) {
        why << "unsupported AprilTag family '" << family
            << "' (expected tag36h11, tag36h10, tag25h9 or tag16h5); ";
      } else if (first_id < 0 || first_id + tag_rows * tag_cols > size) {
        why << "tag ids " << first_id << ".." << first_id + tag_rows * tag_cols - 1
            << " do not fit in " << family << " (" << size << " codes); ";
      }
      break;
    }
  }
  std::string s = why.str();
  if (!s.empty()) s.resize(s.size() - 2);
  return s;
}

int Board::NumPoints() const {
  switch (kind) {
    case BoardKind::kChessboard: return cols * rows;
    case BoardKind::kCharuco: return (squares_x - 1) * (squares_y - 1);
    case BoardKind::kAprilGrid: return 4 * tag_cols * tag_rows;
  }
  return 0;
}

Eigen::Matrix3Xd Board::PointsInBoard() const {
  Eigen::Matrix3Xd p(3, NumPoints());
  switch (kind) {
    case BoardKind::kChessboard:
      for (int r = 0; r < rows; ++r)
        for (int c = 0; c < cols; ++c) p.col(r * cols + c) << c * square_m, r * square_m, 0;
      break;
    case BoardKind::kCharuco:
      for (int r = 0; r < squares_y - 1; ++r)
        for (int c = 0; c < squares_x - 1; ++c)
          p.col(r * (squares_x - 1) + c) << (c + 1) * square_m, (r + 1) * square_m, 0;
      break;
    case BoardKind::kAprilGrid: {
      const double pitch = tag_m * (1 + spacing_ratio);
      for (int r = 0; r < tag_rows; ++r)
        for (int c = 0; c < tag_cols; ++c)
          for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j)
              p.col((2 * r + i) * (2 * tag_cols) + (2 * c + j)) << c * pitch + j * tag_m,
                  r * pitch + i * tag_m, 0;
      break;
    }
  }
  return p;
}

double Board::FeatureSize() const {
  return kind == BoardKind::kAprilGrid ? tag_m : square_m;
}

void Board::Extent(double* x_min, double* x_max, double* y_min, double* y_max) const {
  switch (kind) {
    case BoardKind::kChessboard:
      *x_min = -square_m, *x_max = cols * square_m, *y_min = -square_m, *y_max = rows * square_m;
      break;
    case BoardKind::kCharuco:
      *x_min = 0, *x_max = squares_x * square_m, *y_min = 0, *y_max = squares_y * square_m;
      break;
    case BoardKind::kAprilGrid: {
      const double pitch = tag_m * (1 + spacing_ratio);
      *x_min = 0, *x_max = (tag_cols - 1) * pitch + tag_m;
      *y_min = 0, *y_max = (tag_rows - 1) * pitch + tag_m;
      break;
    }
  }
}

std::string Board::ToSpec() const {
  std::ostringstream s;
  s.precision(10);
  switch (kind) {
    case BoardKind::kChessboard:
      s << "chessboard:cols=" << cols << ",rows=" << rows << ",square=" << square_m;
      break;
    case BoardKind::kCharuco:
      s << "charuco:squares_x=" << squares_x << ",squares_y=" << squares_y
        << ",square=" << square_m << ",marker=" << marker_m << ",dict=" << dictionary
        << ",legacy=" << (legacy ? 1 : 0);
      break;
    case BoardKind::kAprilGrid:
      s << "aprilgrid:rows=" << tag_rows << ",cols=" << tag_cols << ",tag=" << tag_m
        << ",spacing=" << spacing_ratio << ",family=" << family << ",first_id=" << first_id;
      break;
  }
  return s.str();
}

Board ParseBoardSpec(const std::string& spec) {
  const std::string source = "board spec '" + spec + "'";
  const std::size_t colon = spec.find(':');
  if (colon == std::string::npos) {
    ThrowInputError(source, "",
                    "expected KIND:key=value,... (e.g. chessboard:cols=9,rows=6,square=0.025) "
                    "or the path of a board file");
  }
  KeyValues kv;
  std::stringstream rest(spec.substr(colon + 1));
  std::string item;
  while (std::getline(rest, item, ',')) {
    if (Trim(item).empty()) continue;
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos) {
      ThrowInputError(source, "item '" + item + "'", "expected key=value");
    }
    AddKey(source, &kv, item.substr(0, eq), item.substr(eq + 1), "key '" + Trim(item.substr(0, eq)) + "'");
  }
  BoardBuilder builder(source, kv);
  Board b = builder.Build(Trim(spec.substr(0, colon)), "");
  b.name = spec;
  return b;
}

Board ReadBoardFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) ThrowInputError(path, "", "cannot open board file");
  KeyValues kv;
  std::string line, kind, kind_where;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    if (Trim(line).empty() || Trim(line)[0] == '%' || Trim(line) == "---") continue;
    const std::size_t colon = line.find(':');
    if (colon == std::string::npos) {
      ThrowInputError(path, AtLine(n), "expected 'key: value', found '" + Trim(line) + "'");
    }
    const std::string key = Lower(Trim(line.substr(0, colon)));
    const std::string value = line.substr(colon + 1);
    if (key == "type" || key == "target_type" || key == "kind") {
      if (!kind.empty()) ThrowInputError(path, AtLine(n), "board type given twice");
      kind = Trim(value);
      kind_where = AtLine(n);
      continue;
    }
    if (key == "name") continue;
    AddKey(path, &kv, key, value, AtLine(n));
  }
  if (kind.empty()) {
    ThrowInputError(path, "", "no 'type:' line (expected chessboard, charuco or aprilgrid)");
  }
  BoardBuilder builder(path, kv);
  Board b = builder.Build(kind, kind_where);
  b.name = std::filesystem::path(path).filename().string();
  return b;
}

void WriteBoardFile(const std::string& path, const Board& board) {
  const std::string why = board.Check();
  if (!why.empty()) ThrowInputError(path, "", "refusing to write an invalid board: " + why);
  std::ostringstream s;
  s.precision(10);
  s << "# meshsteer calibration board (lengths in metres)\n";
  s << "type: " << BoardKindName(board.kind) << "\n";
  switch (board.kind) {
    case BoardKind::kChessboard:
      s << "cols: " << board.cols << "    # inner corners per row\n"
        << "rows: " << board.rows << "    # inner corners per column\n"
        << "square: " << board.square_m << "\n";
      break;
    case BoardKind::kCharuco:
      s << "squares_x: " << board.squares_x << "\nsquares_y: " << board.squares_y
        << "\nsquare: " << board.square_m << "\nmarker: " << board.marker_m
        << "\ndict: " << board.dictionary << "\nlegacy: " << (board.legacy ? 1 : 0)
        << "    # 1 = pre-OpenCV-4.6 layout\n";
      break;
    case BoardKind::kAprilGrid:
      s << "rows: " << board.tag_rows << "    # tags per column\ncols: " << board.tag_cols
        << "    # tags per row\ntag: " << board.tag_m << "    # black square side\nspacing: "
        << board.spacing_ratio << "    # gap / tag side (Kalibr tagSpacing)\nfamily: "
        << board.family << "\nfirst_id: " << board.first_id << "\n";
      break;
  }
  AtomicOutputFile out(path);
  out.stream() << s.str();
  out.Commit();
}

Board LoadBoard(const std::string& spec_or_path) {
  std::error_code ec;
  if (std::filesystem::is_regular_file(spec_or_path, ec)) return ReadBoardFile(spec_or_path);
  const std::size_t colon = spec_or_path.find(':');
  if (colon == std::string::npos) {
    ThrowInputError(spec_or_path, "",
                    "no such board file, and not an inline spec KIND:key=value,... "
                    "(e.g. chessboard:cols=9,rows=6,square=0.025)");
  }
  return ParseBoardSpec(spec_or_path);
}

}  // namespace meshsteer::calib
