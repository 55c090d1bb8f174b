// Calibration boards the renderer draws: their specifications, and the board-frame geometry of
// the corner points whose 2D ground truth it reports.
//
// Every board is a planar rectangle. Each kind keeps the object-point frame of the toolbox that
// detects it, so that the 3D points here are exactly what that toolbox calls the object points:
//
//   Chessboard (OpenCV findChessboardCorners): x along a row of inner corners, y down the
//     columns, z = x cross y points *into* the board (the printed face looks along -z). Inner
//     corner (r, c) is at (c * square_m, r * square_m, 0); id = r * inner_cols + c. The square
//     whose top-left corner is (-square_m, -square_m) is black.
//   ChArUco (OpenCV 4.6 contrib cv::aruco::CharucoBoard::create + draw): the same frame as the
//     chessboard, origin at the outer corner of the top-left square (which is black); chessboard
//     corner id = r * (squares_x - 1) + c at ((c + 1) square_m, (r + 1) square_m, 0). The board
//     is drawn with CharucoBoard::draw, i.e. exactly OpenCV 4.6's layout. OpenCV 4.6 has no
//     "legacy pattern" switch (setLegacyPattern arrived in 4.7/4.8); 4.6's layout is what 4.8
//     calls the new one, so boards with an even number of rows differ from pre-4.6 boards.
//   AprilGrid (Kalibr, tag36h11): x right, y up, z out of the printed face (the face looks
//     along +z). Tag id first_id + r * cols + c is at tag row r (counted upwards) and column c;
//     its black square spans [c p, c p + s] x [r p, r p + s], s = tag_size_m,
//     p = s (1 + spacing_ratio). Corner points follow Kalibr's numbering: point
//     (2 r + i) * (2 cols) + (2 c + j), i, j in {0, 1}, at (c p + j s, r p + i s, 0); a tag's
//     four corners, in AprilTag's detection order (p[0..3]), are points
//     base, base + 1, base + 2 cols + 1, base + 2 cols with base = 2 r (2 cols) + 2 c,
//     i.e. bottom-left, bottom-right, top-right, top-left on the board. Kalibr's printed grids
//     also have small black squares in the gaps between tag corners; they are not drawn here.
//
// The tags of an AprilGrid have the family's white ring inside the spacing; spacing_ratio must
// leave at least one cell (1/8 of the tag size) of white between tags.
#ifndef MESHSTEER_SAMPLES_RENDER_BOARDS_H_
#define MESHSTEER_SAMPLES_RENDER_BOARDS_H_

#include <Eigen/Core>
#include <string>
#include <variant>
#include <vector>

namespace meshsteer::render {

struct ChessboardSpec {
  int inner_cols = 9;        // inner corners per row (OpenCV patternSize.width)
  int inner_rows = 6;        // inner corners per column (patternSize.height)
  double square_m = 0.025;   // side of a square
  double margin_m = 0.02;    // white margin around the squares
  std::string Check() const;  // empty if valid, else what is wrong
};

struct CharucoSpec {
  int squares_x = 5;          // squares along x
  int squares_y = 7;          // squares along y
  double square_m = 0.04;
  double marker_m = 0.03;     // ArUco marker side, < square_m
  // OpenCV predefined dictionary (cv::aruco::PREDEFINED_DICTIONARY_NAME value), e.g. 0 =
  // DICT_4X4_50, 10 = DICT_6X6_250.
  int dictionary = 0;
  double margin_m = 0.01;     // white margin around the squares
  std::string Check() const;
};

struct AprilGridSpec {
  int cols = 6;                 // tags per row
  int rows = 6;                 // tags per column
  double tag_size_m = 0.088;    // side of a tag's black square (Kalibr tagSize)
  double spacing_ratio = 0.3;   // gap between black squares / tag_size_m (Kalibr tagSpacing)
  int first_id = 0;             // id of the bottom-left tag
  double margin_m = 0.02;       // white margin outside the outermost black squares
  std::string Check() const;
};

using BoardSpec = std::variant<ChessboardSpec, CharucoSpec, AprilGridSpec>;

std::string CheckBoardSpec(const BoardSpec& spec);
// "chessboard", "charuco" or "aprilgrid".
std::string BoardKindName(const BoardSpec& spec);

// The corner points of a board, in its own frame (above).
struct BoardGeometry {
  Eigen::Matrix3Xd points_in_board_m;  // 3 x N, column k is the point with id point_ids[k]
  std::vector<int> point_ids;          // the toolbox's ids (see above), ascending
  // The printed rectangle in the pattern frame (x right, y down as seen from the front, metres;
  // equal to the board frame for chessboard/ChArUco and (x, -y) for the AprilGrid).
  double x_min_m = 0, x_max_m = 0, y_min_m = 0, y_max_m = 0;
};

// Throws InputError if the spec is invalid.
BoardGeometry MakeBoardGeometry(const BoardSpec& spec);

}  // namespace meshsteer::render

#endif  // MESHSTEER_SAMPLES_RENDER_BOARDS_H_
