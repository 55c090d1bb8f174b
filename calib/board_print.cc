#include "calib/board_print.h"

#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/aruco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"

namespace meshsteer::calib {

std::string BoardPrintOptions::Check() const {
  if (!(dots_per_inch >= 10 && dots_per_inch <= 2400)) return "dots_per_inch must be in 10..2400";
  if (!(margin_m >= 0 && margin_m < 1)) return "margin_m must be in [0, 1)";
  return "";
}

namespace {

// The board picture (grey, 8 bit, white margin) and its sizes.
cv::Mat RenderBoard(const std::string& path, const Board& board, const BoardPrintOptions& options,
                    BoardPrintSummary* summary) {
  std::string why = board.Check();
  if (!why.empty()) ThrowInputError(board.name, "", "invalid board: " + why);
  why = options.Check();
  if (!why.empty()) ThrowInputError("board print options", "", why);
  const double ppm = options.dots_per_inch / 0.0254;  // pixels per metre
  double x0, x1, y0, y1;
  board.Extent(&x0, &x1, &y0, &y1);
  const double w_m = x1 - x0 + 2 * options.margin_m, h_m = y1 - y0 + 2 * options.margin_m;
  BoardPrintSummary& s = *summary;
  s.width_px = static_cast<int>(std::lround(w_m * ppm));
  s.height_px = static_cast<int>(std::lround(h_m * ppm));
  if (s.width_px > 40000 || s.height_px > 40000)
    ThrowInputError(path, "", "the picture would exceed 40000 pixels; lower dots_per_inch");
  s.width_m = s.width_px / ppm, s.height_m = s.height_px / ppm, s.metres_per_pixel = 1 / ppm;
  cv::Mat img(s.height_px, s.width_px, CV_8UC1, cv::Scalar(255));
  // Pattern coordinates (x right, y down as seen from the front) to pixel corners.
  auto px = [&](double x) { return static_cast<int>(std::lround((x - x0 + options.margin_m) * ppm)); };
  auto py_down = [&](double y) { return static_cast<int>(std::lround((y - y0 + options.margin_m) * ppm)); };
  auto fill = [&](double xa, double ya, double xb, double yb) {  // y down
    cv::rectangle(img, cv::Point(px(xa), py_down(ya)), cv::Point(px(xb) - 1, py_down(yb) - 1), cv::Scalar(0), cv::FILLED);
  };
  switch (board.kind) {
    case BoardKind::kChessboard: {
      const double q = board.square_m;
      for (int r = 0; r <= board.rows; ++r)
        for (int c = 0; c <= board.cols; ++c)
          if ((r + c) % 2 == 0) fill((c - 1) * q, (r - 1) * q, c * q, r * q);
      break;
    }
    case BoardKind::kCharuco: {
      const double q = board.square_m, m = board.marker_m, d = (q - m) / 2;
      const bool legacy = board.legacy && board.squares_y % 2 == 0;
      cv::Ptr<cv::aruco::Dictionary> dict =
          cv::aruco::getPredefinedDictionary(ArucoDictionaryIndex(board.dictionary));
      int id = 0;
      for (int y = 0; y < board.squares_y; ++y) {
        for (int x = 0; x < board.squares_x; ++x) {
          const bool black = legacy ? (y + 1) % 2 == x % 2 : y % 2 == x % 2;
          if (black) {
            fill(x * q, y * q, (x + 1) * q, (y + 1) * q);
            continue;
          }
          const int side = px(x * q + d + m) - px(x * q + d);
          cv::Mat marker;
          cv::aruco::drawMarker(dict, id++, side, marker, 1);
          marker.copyTo(img(cv::Rect(px(x * q + d), py_down(y * q + d), side, side)));
        }
      }
      break;
    }
    case BoardKind::kAprilGrid: {
      apriltag_family_t* fam = board.family == "tag36h11"   ? tag36h11_create()
                               : board.family == "tag36h10" ? tag36h10_create()
                               : board.family == "tag25h9"  ? tag25h9_create()
                                                            : tag16h5_create();
      const double t = board.tag_m, p = t * (1 + board.spacing_ratio);
      const double cell = t / fam->width_at_border;
      const int border = (fam->total_width - fam->width_at_border) / 2;
      for (int r = 0; r < board.tag_rows; ++r) {
        for (int c = 0; c < board.tag_cols; ++c) {
          image_u8_t* tag = apriltag_to_image(fam, board.first_id + r * board.tag_cols + c);
          // Board y is up: tag row r spans y in [r p, r p + t]; in the picture (y down) its top
          // edge is at y_max - (r p + t).
          const double left = c * p - border * cell, top = (y1 - (r * p + t)) - border * cell;
          for (int i = 0; i < tag->height; ++i)
            for (int j = 0; j < tag->width; ++j)
              if (tag->buf[i * tag->stride + j] < 128)
                fill(left + j * cell, y0 + top + i * cell, left + (j + 1) * cell, y0 + top + (i + 1) * cell);
          free(tag->buf);  // image_u8_destroy() is not exported by Debian's libapriltag 3.3
          free(tag);
        }
      }
      if (board.family == "tag36h11") tag36h11_destroy(fam);
      else if (board.family == "tag36h10") tag36h10_destroy(fam);
      else if (board.family == "tag25h9") tag25h9_destroy(fam);
      else tag16h5_destroy(fam);
      break;
    }
  }
  return img;
}

}  // namespace

BoardPrintSummary WriteBoardPng(const std::string& path, const Board& board,
                                const BoardPrintOptions& options) {
  BoardPrintSummary s;
  const cv::Mat img = RenderBoard(path, board, options, &s);
  // Atomic: write a temporary PNG, then rename.
  const std::string tmp = path + ".partial.png";
  bool ok = false;
  try {
    ok = cv::imwrite(tmp, img);
  } catch (const cv::Exception& e) {
    ok = false;
  }
  std::error_code ec;
  if (!ok) {
    std::filesystem::remove(tmp, ec);
    ThrowInputError(path, "", "cannot write the PNG");
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) ThrowInputError(path, "", "cannot write the PNG (" + ec.message() + ")");
  return s;
}

std::string MakeBoardPdf(const std::vector<unsigned char>& jpeg, int width_px, int height_px,
                         double width_pt, double height_pt) {
  MESHSTEER_CHECK(width_px > 0 && height_px > 0 && width_pt > 0 && height_pt > 0);
  std::ostringstream num;
  num.setf(std::ios::fixed);
  num.precision(4);
  num << width_pt << " " << height_pt;
  const std::string size = num.str();
  // Scale the unit square the image occupies to the page: [w 0 0 h 0 0] cm.
  const std::string content = "q " + size.substr(0, size.find(' ')) + " 0 0 " +
                              size.substr(size.find(' ') + 1) + " 0 0 cm /Im0 Do Q\n";
  std::string pdf = "%PDF-1.4\n%\xE2\xE3\xCF\xD3\n";
  std::vector<std::size_t> offsets;
  auto object = [&](const std::string& body) {
    offsets.push_back(pdf.size());
    pdf += std::to_string(offsets.size()) + " 0 obj\n" + body + "\nendobj\n";
  };
  object("<< /Type /Catalog /Pages 2 0 R >>");
  object("<< /Type /Pages /Kids [3 0 R] /Count 1 >>");
  object("<< /Type /Page /Parent 2 0 R /MediaBox [0 0 " + size +
         "] /Resources << /XObject << /Im0 4 0 R >> >> /Contents 5 0 R >>");
  object("<< /Type /XObject /Subtype /Image /Width " + std::to_string(width_px) + " /Height " +
         std::to_string(height_px) +
         " /ColorSpace /DeviceGray /BitsPerComponent 8 /Filter /DCTDecode /Length " +
         std::to_string(jpeg.size()) + " >>\nstream\n" +
         std::string(jpeg.begin(), jpeg.end()) + "\nendstream");
  object("<< /Length " + std::to_string(content.size()) + " >>\nstream\n" + content +
         "endstream");
  const std::size_t xref = pdf.size();
  pdf += "xref\n0 " + std::to_string(offsets.size() + 1) + "\n0000000000 65535 f \n";
  for (std::size_t o : offsets) {
    char line[32];
    std::snprintf(line, sizeof line, "%010zu 00000 n \n", o);
    pdf += line;
  }
  pdf += "trailer\n<< /Size " + std::to_string(offsets.size() + 1) +
         " /Root 1 0 R >>\nstartxref\n" + std::to_string(xref) + "\n%%EOF\n";
  return pdf;
}

BoardPrintSummary WriteBoardPdf(const std::string& path, const Board& board,
                                const BoardPrintOptions& options) {
  BoardPrintSummary s;
  const cv::Mat img = RenderBoard(path, board, options, &s);
  std::vector<unsigned char> jpeg;
  bool ok = false;
  try {
    // Quality 100: a black and white pattern rings visibly at lower qualities.
    ok = cv::imencode(".jpg", img, jpeg, {cv::IMWRITE_JPEG_QUALITY, 100});
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok || jpeg.empty()) ThrowInputError(path, "", "cannot encode the board picture as JPEG");
  // 1 pt = 1/72 inch: the page is the board's true size.
  const double to_pt = 72.0 / 0.0254;
  const std::string pdf = MakeBoardPdf(jpeg, s.width_px, s.height_px, s.width_m * to_pt,
                                       s.height_m * to_pt);
  AtomicOutputFile out(path);
  out.stream().write(pdf.data(), static_cast<std::streamsize>(pdf.size()));
  out.Commit();
  return s;
}

}  // namespace meshsteer::calib
