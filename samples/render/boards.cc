#include "samples/render/boards.h"

#include <cmath>
#include <sstream>

#include "core/error.h"

namespace meshsteer::render {
namespace {

std::string Join(const std::ostringstream& why) {
  std::string s = why.str();
  if (s.size() >= 2) s.resize(s.size() - 2);
  return s;
}

bool Positive(double v) { return std::isfinite(v) && v > 0; }
bool NonNegative(double v) { return std::isfinite(v) && v >= 0; }

}  // namespace

std::string ChessboardSpec::Check() const {
  std::ostringstream why;
  if (inner_cols < 2 || inner_rows < 2 || inner_cols > 200 || inner_rows > 200) {
    why << "chessboard needs 2..200 inner corners per side (got " << inner_cols << " x "
        << inner_rows << "); ";
  }
  if (!Positive(square_m)) why << "square_m must be positive (got " << square_m << "); ";
  if (!NonNegative(margin_m)) why << "margin_m must be >= 0 (got " << margin_m << "); ";
  return Join(why);
}

std::string CharucoSpec::Check() const {
  std::ostringstream why;
  if (squares_x < 2 || squares_y < 2 || squares_x > 100 || squares_y > 100) {
    why << "ChArUco needs 2..100 squares per side (got " << squares_x << " x " << squares_y
        << "); ";
  }
  if (!Positive(square_m)) why << "square_m must be positive (got " << square_m << "); ";
  if (!Positive(marker_m) || !(marker_m < square_m)) {
    why << "marker_m must be in (0, square_m) (got " << marker_m << "); ";
  }
  // DICT_4X4_50 .. DICT_APRILTAG_36h11 in OpenCV 4.6.
  if (dictionary < 0 || dictionary > 20) {
    why << "dictionary must be an OpenCV predefined dictionary 0..20 (got " << dictionary
        << "); ";
  }
  if (!NonNegative(margin_m)) why << "margin_m must be >= 0 (got " << margin_m << "); ";
  return Join(why);
}

std::string AprilGridSpec::Check() const {
  std::ostringstream why;
  if (cols < 1 || rows < 1 || cols > 100 || rows > 100) {
    why << "AprilGrid needs 1..100 tags per side (got " << cols << " x " << rows << "); ";
  }
  if (!Positive(tag_size_m)) why << "tag_size_m must be positive (got " << tag_size_m << "); ";
  if (!(std::isfinite(spacing_ratio) && spacing_ratio >= 0.25)) {
    why << "spacing_ratio must be >= 0.25 (two white cells of 1/8 between tags; got "
        << spacing_ratio << "); ";
  }
  if (first_id < 0 || static_cast<long>(first_id) + static_cast<long>(cols) * rows > 587) {
    why << "tag ids first_id .. first_id + rows * cols - 1 must lie in tag36h11's 0..586 (got "
        << "first_id " << first_id << ", " << cols * rows << " tags); ";
  }
  if (!(std::isfinite(margin_m) && margin_m >= tag_size_m / 8)) {
    why << "margin_m must be >= tag_size_m / 8 (the tags' white ring; got " << margin_m << "); ";
  }
  return Join(why);
}

std::string CheckBoardSpec(const BoardSpec& spec) {
  return std::visit([](const auto& s) { return s.Check(); }, spec);
}

std::string BoardKindName(const BoardSpec& spec) {
  if (std::holds_alternative<ChessboardSpec>(spec)) return "chessboard";
  if (std::holds_alternative<CharucoSpec>(spec)) return "charuco";
  return "aprilgrid";
}

BoardGeometry MakeBoardGeometry(const BoardSpec& spec) {
  const std::string why = CheckBoardSpec(spec);
  if (!why.empty()) ThrowInputError("", BoardKindName(spec), why);
  BoardGeometry g;
  if (const auto* c = std::get_if<ChessboardSpec>(&spec)) {
    const int n = c->inner_cols * c->inner_rows;
    g.points_in_board_m.resize(3, n);
    for (int r = 0; r < c->inner_rows; ++r) {
      for (int k = 0; k < c->inner_cols; ++k) {
        const int id = r * c->inner_cols + k;
        g.points_in_board_m.col(id) << k * c->square_m, r * c->square_m, 0.0;
        g.point_ids.push_back(id);
      }
    }
    g.x_min_m = -c->square_m - c->margin_m;
    g.y_min_m = -c->square_m - c->margin_m;
    g.x_max_m = c->inner_cols * c->square_m + c->margin_m;
    g.y_max_m = c->inner_rows * c->square_m + c->margin_m;
  } else if (const auto* c = std::get_if<CharucoSpec>(&spec)) {
    const int nx = c->squares_x - 1, ny = c->squares_y - 1;
    g.points_in_board_m.resize(3, nx * ny);
    for (int r = 0; r < ny; ++r) {
      for (int k = 0; k < nx; ++k) {
        const int id = r * nx + k;
        g.points_in_board_m.col(id) << (k + 1) * c->square_m, (r + 1) * c->square_m, 0.0;
        g.point_ids.push_back(id);
      }
    }
    g.x_min_m = -c->margin_m;
    g.y_min_m = -c->margin_m;
    g.x_max_m = c->squares_x * c->square_m + c->margin_m;
    g.y_max_m = c->squares_y * c->square_m + c->margin_m;
  } else {
    const auto& a = std::get<AprilGridSpec>(spec);
    const double s = a.tag_size_m, p = a.tag_size_m * (1 + a.spacing_ratio);
    const int pc = 2 * a.cols, pr = 2 * a.rows;
    g.points_in_board_m.resize(3, pc * pr);
    for (int i = 0; i < pr; ++i) {
      for (int j = 0; j < pc; ++j) {
        const int id = i * pc + j;
        g.points_in_board_m.col(id) << (j / 2) * p + (j % 2) * s, (i / 2) * p + (i % 2) * s, 0.0;
        g.point_ids.push_back(id);
      }
    }
    // Pattern frame = (x, -y).
    g.x_min_m = -a.margin_m;
    g.x_max_m = (a.cols - 1) * p + s + a.margin_m;
    g.y_min_m = -((a.rows - 1) * p + s + a.margin_m);
    g.y_max_m = a.margin_m;
  }
  return g;
}

}  // namespace meshsteer::render
