// Calibration boards: their definition (a small board file or an inline spec) and the
// board-frame geometry of the points a detector reports.
//
// Inline spec: KIND:key=value,key=value,... (lengths in metres), for example
//   chessboard:cols=9,rows=6,square=0.025
//   charuco:squares_x=5,squares_y=7,square=0.04,marker=0.03,dict=DICT_4X4_50,legacy=1
//   aprilgrid:rows=6,cols=6,tag=0.088,spacing=0.3,family=tag36h11,first_id=0
// Board file: the same keys, one `key: value` a line, with `type: KIND` (or Kalibr's
// `target_type: 'aprilgrid'` / `'checkerboard'` and its keys tagCols, tagRows, tagSize,
// tagSpacing, targetCols, targetRows, rowSpacingMeters). `#` starts a comment.
//
// Board frames (the same as samples/render/boards.h, i.e. each toolbox's object-point frame):
//   Chessboard (OpenCV findChessboardCorners): inner corner (r, c) is at (c s, r s, 0), id
//     r * cols + c; x along a row, y down the columns, z into the board (the printed face looks
//     along -z).
//   ChArUco (OpenCV 4.6 aruco): origin at the outer corner of the top-left square; chessboard
//     corner id r * (squares_x - 1) + c at ((c + 1) s, (r + 1) s, 0). Same axes as the chessboard.
//     legacy=1 selects the pre-4.6 marker layout (differs only for an even squares_y: then the
//     top-left square is white and holds marker 0), i.e. OpenCV >= 4.7's setLegacyPattern(true).
//   AprilGrid (Kalibr): x right, y up, z out of the printed face. Tag first_id + r * cols + c
//     is at tag row r (counted upwards from the bottom) and column c; point
//     (2 r + i) * (2 cols) + (2 c + j), i, j in {0, 1}, is at (c p + j t, r p + i t, 0) with
//     t = tag size (black square side), p = t (1 + spacing).
#ifndef MESHSTEER_CALIB_BOARD_H_
#define MESHSTEER_CALIB_BOARD_H_

#include <Eigen/Core>
#include <string>
#include <vector>

namespace meshsteer::calib {

enum class BoardKind { kChessboard, kCharuco, kAprilGrid };

// "chessboard", "charuco" or "aprilgrid".
std::string BoardKindName(BoardKind kind);

struct Board {
  BoardKind kind = BoardKind::kChessboard;
  std::string name;  // free text (the file name or the inline spec); not used for geometry

  // Chessboard: inner corners per row (OpenCV patternSize.width) and per column.
  int cols = 9;
  int rows = 6;
  // Chessboard and ChArUco: side of a square, metres.
  double square_m = 0.025;

  // ChArUco: squares (not corners) along x and y, marker side (< square_m), dictionary name
  // (OpenCV's predefined names, e.g. DICT_4X4_50, DICT_5X5_100, DICT_6X6_250, DICT_ARUCO_ORIGINAL)
  // and the pre-OpenCV-4.6 layout switch.
  int squares_x = 5;
  int squares_y = 7;
  double marker_m = 0.03;
  std::string dictionary = "DICT_4X4_50";
  bool legacy = false;

  // AprilGrid: tags per row and per column, tag (black square) side in metres, gap / tag side,
  // AprilTag family (libapriltag name: tag36h11, tag25h9, tag16h5, tagStandard41h12, ...), id of
  // the bottom-left tag.
  int tag_cols = 6;
  int tag_rows = 6;
  double tag_m = 0.088;
  double spacing_ratio = 0.3;
  std::string family = "tag36h11";
  int first_id = 0;

  // Empty if usable, else what is wrong in words (sizes, ratios, unknown dictionary/family,
  // more tags than the family or dictionary holds).
  std::string Check() const;

  // Number of board points (chessboard corners, ChArUco corners, 4 per AprilGrid tag).
  int NumPoints() const;
  // 3 x NumPoints(), column k is point id k, board frame (above), metres.
  Eigen::Matrix3Xd PointsInBoard() const;
  // Edge length of the smallest feature (square or tag), metres: a natural length scale.
  double FeatureSize() const;
  // The printed rectangle in the board frame, metres: x in [x_min, x_max], y in [y_min, y_max]
  // (AprilGrid: y up). Includes no margin.
  void Extent(double* x_min, double* x_max, double* y_min, double* y_max) const;

  // The inline spec of this board (round-trips through ParseBoardSpec).
  std::string ToSpec() const;
};

// Parses an inline spec "KIND:key=value,...". Throws InputError naming the spec and the key on
// an unknown kind or key, a missing key, a malformed number or an invalid board.
Board ParseBoardSpec(const std::string& spec);

// Reads a board file (format above). Throws InputError naming the file and the line.
Board ReadBoardFile(const std::string& path);
// Writes a board file (atomic).
void WriteBoardFile(const std::string& path, const Board& board);

// `spec_or_path` is a file if one exists at that path, else an inline spec.
Board LoadBoard(const std::string& spec_or_path);

// OpenCV's cv::aruco::PREDEFINED_DICTIONARY_NAME value of a dictionary name (DICT_4X4_50 = 0,
// ...), or -1 if unknown; and the number of markers it holds (0 if unknown).
int ArucoDictionaryIndex(const std::string& name);
int ArucoDictionarySize(const std::string& name);
// Number of codes of a supported AprilTag family (tag36h11 587, tag36h10 2320, tag25h9 35,
// tag16h5 30), 0 if unsupported.
int AprilTagFamilySize(const std::string& family);

}  // namespace meshsteer::calib

#endif  // MESHSTEER_CALIB_BOARD_H_
