// A printable image of a board (`meshsteer board --print`).
#ifndef MESHSTEER_CALIB_BOARD_PRINT_H_
#define MESHSTEER_CALIB_BOARD_PRINT_H_

#include <string>

#include "calib/board.h"

namespace meshsteer::calib {

struct BoardPrintOptions {
  double dots_per_inch = 300;  // print at 100 % scale at this resolution for true sizes
  double margin_m = 0.01;      // white border around the pattern
  std::string Check() const;
};

struct BoardPrintSummary {
  int width_px = 0, height_px = 0;
  double width_m = 0, height_m = 0;  // printed size at dots_per_inch, margins included
  double metres_per_pixel = 0;
};

// Writes a PNG (grey, 8 bit) of the board, as seen from the front: the detectors' conventions
// of board.h hold for this picture. Atomic; InputError on a bad board, options or path.
BoardPrintSummary WriteBoardPng(const std::string& path, const Board& board,
                                const BoardPrintOptions& options = BoardPrintOptions());

}  // namespace meshsteer::calib

#endif  // MESHSTEER_CALIB_BOARD_PRINT_H_
