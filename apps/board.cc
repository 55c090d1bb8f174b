// meshsteer board: describe a calibration board, or write a printable PNG / PDF of it.
#include <iomanip>

#include "apps/commands.h"
#include "calib/board.h"
#include "calib/board_print.h"
#include "core/error.h"

namespace meshsteer {
namespace {

bool EndsWithNoCase(std::string s, const std::string& suffix) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

int RunBoard(const BoardCommandOptions& options, std::ostream& out) {
  using namespace calib;  // NOLINT: the calibration API
  if (options.board.empty()) ThrowInputError("", "", "board needs a board file or an inline spec");
  const Board board = LoadBoard(options.board);
  double x0, x1, y0, y1;
  board.Extent(&x0, &x1, &y0, &y1);
  out << std::fixed << std::setprecision(4);
  out << "board:    " << board.ToSpec() << "\n";
  switch (board.kind) {
    case BoardKind::kChessboard:
      out << "kind:     chessboard, " << board.cols << " x " << board.rows << " inner corners ("
          << board.cols + 1 << " x " << board.rows + 1 << " squares), squares " << 1000 * board.square_m
          << " mm\n";
      break;
    case BoardKind::kCharuco:
      out << "kind:     ChArUco, " << board.squares_x << " x " << board.squares_y << " squares of "
          << 1000 * board.square_m << " mm, markers " << 1000 * board.marker_m << " mm, "
          << board.dictionary << (board.legacy ? ", legacy (pre-4.6) layout" : ", OpenCV 4.6 layout")
          << "\n";
      break;
    case BoardKind::kAprilGrid:
      out << "kind:     AprilGrid, " << board.tag_cols << " x " << board.tag_rows << " " << board.family
          << " tags of " << 1000 * board.tag_m << " mm, spacing " << board.spacing_ratio
          << ", ids " << board.first_id << "-" << board.first_id + board.tag_cols * board.tag_rows - 1
          << "\n";
      break;
  }
  out << "points:   " << board.NumPoints() << "\n";
  out << "pattern:  " << 1000 * (x1 - x0) << " x " << 1000 * (y1 - y0) << " mm (without margin)\n";
  if (!options.print) {
    if (!options.output.empty()) ThrowInputError("", "", "-o needs --print (board --print B -o board.pdf)");
    return 0;
  }
  if (options.output.empty()) ThrowInputError("", "", "board --print needs -o board.png or -o board.pdf");

  BoardPrintOptions print;
  print.dots_per_inch = options.dots_per_inch;
  print.margin_m = options.margin_m;
  BoardPrintSummary s;
  if (EndsWithNoCase(options.output, ".pdf")) {
    s = WriteBoardPdf(options.output, board, print);
  } else if (EndsWithNoCase(options.output, ".png")) {
    s = WriteBoardPng(options.output, board, print);
  } else {
    ThrowInputError(options.output, "", "unknown picture format: write a .png or a .pdf");
  }
  out << "wrote " << options.output << ": " << s.width_px << " x " << s.height_px << " px, "
      << std::setprecision(1) << 1000 * s.width_m << " x " << 1000 * s.height_m << " mm at "
      << std::setprecision(0) << options.dots_per_inch
      << " dpi; print at 100 % (no fit to page) and check one square with a ruler\n";
  return 0;
}

}  // namespace meshsteer
