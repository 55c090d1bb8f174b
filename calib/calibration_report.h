// The calibration report: plain text for people, coverage pictures per camera.
#ifndef MESHSTEER_CALIB_CALIBRATION_REPORT_H_
#define MESHSTEER_CALIB_CALIBRATION_REPORT_H_

#include <string>

#include "calib/board.h"
#include "calib/calibrate.h"

namespace meshsteer::calib {

// The report as text (what `meshsteer calibrate` prints and writes to report.txt): per camera
// RMS, views, detections, coverage, focal/principal point with 1-sigma, depth range, position
// uncertainty; per pair shared views, spread, baseline, rigidity; rig RMS, board rigidity in
// mm; warnings in plain words.
std::string FormatReport(const RigSummary& summary, const Board& board);

// The same as Markdown (report.md): the rig figures and warnings first, tables per camera and
// pair, the coverage pictures, then the text report.
std::string FormatReportMarkdown(const RigSummary& summary, const Board& board);

// Writes DIR/report.txt, DIR/report.md and DIR/coverage_<camera>.png (every detected corner drawn over the
// image area, with the 8 x 6 cells that count for coverage). Creates DIR if needed;
// InputError if it cannot be written.
void WriteReport(const std::string& dir, const RigSummary& summary, const Board& board);

}  // namespace meshsteer::calib

#endif  // MESHSTEER_CALIB_CALIBRATION_REPORT_H_
