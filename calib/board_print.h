// A printable image of a board (`meshsteer board --print`).
#ifndef MESHSTEER_CALIB_BOARD_PRINT_H_
#define MESHSTEER_CALIB_BOARD_PRINT_H_

#include <string>
#include <vector>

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

// Writes a one-page PDF of the same picture, embedded as a JPEG (DCTDecode) image on a page of
// the board's true size (1 pt = 1/72 inch, margins included): printed at 100 % (no "fit to
// page"), squares and tags have their true sizes. Atomic; InputError as WriteBoardPng.
BoardPrintSummary WriteBoardPdf(const std::string& path, const Board& board,
                                const BoardPrintOptions& options = BoardPrintOptions());

// The PDF bytes of one page width_pt x height_pt showing a grey JPEG of width_px x height_px
// stretched over the page (objects: catalog, pages, page, image XObject, content stream;
// a cross-reference table with exact byte offsets).
std::string MakeBoardPdf(const std::vector<unsigned char>& jpeg, int width_px, int height_px,
                         double width_pt, double height_pt);

}  // namespace meshsteer::calib

#endif  // MESHSTEER_CALIB_BOARD_PRINT_H_
