// Detection of a calibration board in one grey image: board-point ids and their pixels.
//
// Pixels use OpenCV's convention (the centre of the top-left pixel is (0, 0)). AprilTag reports
// corners with pixel centres at (0.5, 0.5); the AprilGrid detector subtracts 0.5 px.
#ifndef MESHSTEER_CALIB_BOARD_DETECT_H_
#define MESHSTEER_CALIB_BOARD_DETECT_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "calib/board.h"
#include "core/image_view.h"

namespace meshsteer::calib {

struct DetectOptions {
  // Chessboard: OpenCV's findChessboardCorners + cornerSubPix (classic, what OpenCV's samples
  // use) or findChessboardCornersSB (sector based: slower, more robust to blur).
  bool chessboard_sector_based = false;
  // cornerSubPix half window (chessboard and ChArUco corners), pixels. OpenCV's samples use 5
  // (an 11 x 11 window); it must stay below half a square's size in the image.
  int subpix_half_window_px = 5;
  // Images wider than this are searched at a reduced size first (chessboard only), then
  // refined at full resolution. 0 = never.
  int chessboard_search_width_px = 1000;
  // AprilTag: quad_decimate (1 = full resolution, most accurate; 2 = faster) and refine_edges.
  double apriltag_decimate = 1.0;
  bool apriltag_refine_edges = true;
  int apriltag_threads = 1;
  // ChArUco: corners need at least this many adjacent markers found (OpenCV's minMarkers).
  int charuco_min_markers = 2;
  // A detection with fewer points than this is dropped (PnP needs 4; 6 is safer).
  int min_points = 6;

  std::string Check() const;  // empty if valid
};

struct BoardDetection {
  std::vector<int> point_ids;             // ascending, ids of Board::PointsInBoard()
  std::vector<Eigen::Vector2d> pixels_px;  // same order, OpenCV convention
  int num_markers = 0;                     // ArUco markers / AprilTags found (0 for chessboards)
  bool empty() const { return point_ids.empty(); }
  int size() const { return static_cast<int>(point_ids.size()); }
};

// Detects one board. Not thread-safe (owns scratch state): one detector per thread.
class BoardDetector {
 public:
  // InputError if the board or the options are invalid.
  static std::unique_ptr<BoardDetector> Create(const Board& board, const DetectOptions& options);
  virtual ~BoardDetector() = default;

  // Empty if the board is not found (or fewer than min_points). InputError if the image view is
  // invalid (null data, non-positive size, stride < width).
  virtual BoardDetection Detect(const ImageView& image) = 0;

  const Board& board() const { return board_; }
  const DetectOptions& options() const { return options_; }

 protected:
  BoardDetector(const Board& board, const DetectOptions& options)
      : board_(board), options_(options) {}
  Board board_;
  DetectOptions options_;
};

// Reads an image file (any format OpenCV reads) as grey and detects the board. InputError if
// the file cannot be read.
BoardDetection DetectBoardInFile(BoardDetector& detector, const std::string& path);

}  // namespace meshsteer::calib

#endif  // MESHSTEER_CALIB_BOARD_DETECT_H_
