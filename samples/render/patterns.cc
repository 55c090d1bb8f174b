#include "samples/render/patterns.h"

#include <algorithm>
#include <cmath>
#include <opencv2/aruco/charuco.hpp>

#include "core/error.h"
#include "samples/render/renderer.h"

namespace meshsteer::render::internal {

BoxTexture::BoxTexture(int width, int height, const std::vector<float>& values,
                       double outside_value)
    : width_(width), height_(height), outside_value_(outside_value) {
  MESHSTEER_CHECK(width > 0 && height > 0 &&
                  values.size() == static_cast<std::size_t>(width) * height);
  const int sw = width + 1;
  sat_.assign(static_cast<std::size_t>(sw) * (height + 1), 0.0);
  for (int j = 0; j < height; ++j) {
    double row_sum = 0.0;
    for (int i = 0; i < width; ++i) {
      row_sum += values[static_cast<std::size_t>(j) * width + i];
      sat_[static_cast<std::size_t>(j + 1) * sw + i + 1] =
          sat_[static_cast<std::size_t>(j) * sw + i + 1] + row_sum;
    }
  }
}

double BoxTexture::Sat(double u, double v) const {
  // The integral is bilinear within each texel, so bilinear interpolation is exact.
  const int i = std::min(static_cast<int>(u), width_ - 1);
  const int j = std::min(static_cast<int>(v), height_ - 1);
  const double a = u - i, b = v - j;
  const int sw = width_ + 1;
  const double* r0 = &sat_[static_cast<std::size_t>(j) * sw + i];
  const double* r1 = r0 + sw;
  return (1 - b) * ((1 - a) * r0[0] + a * r0[1]) + b * ((1 - a) * r1[0] + a * r1[1]);
}

void BoxTexture::ClippedIntegral(double u0, double u1, double v0, double v1, double* integral,
                                 double* area) const {
  const double cu0 = std::clamp(u0, 0.0, static_cast<double>(width_));
  const double cu1 = std::clamp(u1, 0.0, static_cast<double>(width_));
  const double cv0 = std::clamp(v0, 0.0, static_cast<double>(height_));
  const double cv1 = std::clamp(v1, 0.0, static_cast<double>(height_));
  if (cu1 <= cu0 || cv1 <= cv0) {
    *integral = 0.0;
    *area = 0.0;
    return;
  }
  *integral = Sat(cu1, cv1) - Sat(cu0, cv1) - Sat(cu1, cv0) + Sat(cu0, cv0);
  *area = (cu1 - cu0) * (cv1 - cv0);
}

double BoxTexture::BoxMean(double u0, double u1, double v0, double v1) const {
  const double total = (u1 - u0) * (v1 - v0);
  double integral, area;
  ClippedIntegral(u0, u1, v0, v1, &integral, &area);
  if (!(total > 1e-18)) {  // a point: the texel value
    if (area <= 0.0) {
      const double iu = std::floor(u0), iv = std::floor(v0);
      if (iu < 0 || iv < 0 || iu >= width_ || iv >= height_) return outside_value_;
      ClippedIntegral(iu, iu + 1, iv, iv + 1, &integral, &area);
    }
    return area > 0 ? integral / area : outside_value_;
  }
  return (integral + outside_value_ * (total - area)) / total;
}

double TexturePattern::BoxMean(double x0, double x1, double y0, double y1) const {
  return texture_.BoxMean((x0 - ox_) * scale_, (x1 - ox_) * scale_, (y0 - oy_) * scale_,
                          (y1 - oy_) * scale_);
}

TileGridPattern::TileGridPattern(std::vector<BoxTexture> tiles, int rows, int cols,
                                 double tile_m, double pitch_m, double origin_x_m,
                                 double origin_y_m)
    : tiles_(std::move(tiles)), rows_(rows), cols_(cols), tile_m_(tile_m), pitch_m_(pitch_m),
      ox_(origin_x_m), oy_(origin_y_m) {
  MESHSTEER_CHECK(static_cast<int>(tiles_.size()) == rows * cols);
}

double TileGridPattern::BoxMean(double x0, double x1, double y0, double y1) const {
  const double total = std::max((x1 - x0) * (y1 - y0), 1e-30);
  const int c0 = std::max(0, static_cast<int>(std::floor((x0 - ox_) / pitch_m_)));
  const int c1 = std::min(cols_ - 1, static_cast<int>(std::floor((x1 - ox_) / pitch_m_)));
  const int r0 = std::max(0, static_cast<int>(std::floor((y0 - oy_) / pitch_m_)));
  const int r1 = std::min(rows_ - 1, static_cast<int>(std::floor((y1 - oy_) / pitch_m_)));
  double sum = 0.0, covered = 0.0;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      const BoxTexture& t = tiles_[static_cast<std::size_t>(r) * cols_ + c];
      const double tx = ox_ + c * pitch_m_, ty = oy_ + r * pitch_m_;
      const double s = t.width() / tile_m_;  // texels per metre
      double integral, area;
      t.ClippedIntegral((x0 - tx) * s, (x1 - tx) * s, (y0 - ty) * s, (y1 - ty) * s, &integral,
                        &area);
      sum += integral / (s * s);
      covered += area / (s * s);
    }
  }
  if (total <= 1e-29) {  // degenerate footprint: point sample
    return covered > 0 ? sum / covered : 1.0;
  }
  return (sum + (total - covered)) / total;
}

BoxTexture Tag36h11Texture(int id) {
  int total = 0, border = 0;
  const std::vector<std::uint8_t> cells = Tag36h11Cells(id, &total, &border);
  std::vector<float> v(cells.begin(), cells.end());
  return BoxTexture(total, total, v, 1.0);
}

namespace {

std::unique_ptr<PlanarPattern> MakeChessboard(const ChessboardSpec& s) {
  const int w = s.inner_cols + 1, h = s.inner_rows + 1;
  std::vector<float> v(static_cast<std::size_t>(w) * h);
  for (int j = 0; j < h; ++j) {
    for (int i = 0; i < w; ++i) v[static_cast<std::size_t>(j) * w + i] = ((i + j) % 2 == 0) ? 0.f : 1.f;
  }
  return std::make_unique<TexturePattern>(BoxTexture(w, h, v, 1.0), 1.0 / s.square_m,
                                          -s.square_m, -s.square_m);
}

std::unique_ptr<PlanarPattern> MakeCharuco(const CharucoSpec& s) {
  // Draw with OpenCV 4.6 at an integer number of pixels per square, so that square edges fall
  // on texel edges exactly (marker cells may be rounded by OpenCV by up to half a texel).
  cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(s.dictionary);
  cv::Ptr<cv::aruco::CharucoBoard> board = cv::aruco::CharucoBoard::create(
      s.squares_x, s.squares_y, static_cast<float>(s.square_m), static_cast<float>(s.marker_m),
      dict);
  const int cells = dict->markerSize + 2;
  // About 12 texels per marker cell, at least 48 per square.
  const int px = std::max(48, static_cast<int>(std::ceil(12.0 * cells * s.square_m / s.marker_m)));
  cv::Mat img;
  board->draw(cv::Size(s.squares_x * px, s.squares_y * px), img, 0, 1);
  MESHSTEER_CHECK(img.type() == CV_8UC1 && img.cols == s.squares_x * px &&
                  img.rows == s.squares_y * px);
  std::vector<float> v(static_cast<std::size_t>(img.cols) * img.rows);
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      v[static_cast<std::size_t>(y) * img.cols + x] = img.at<std::uint8_t>(y, x) / 255.0f;
    }
  }
  return std::make_unique<TexturePattern>(BoxTexture(img.cols, img.rows, v, 1.0),
                                          px / s.square_m, 0.0, 0.0);
}

std::unique_ptr<PlanarPattern> MakeAprilGrid(const AprilGridSpec& s) {
  // Tiles are the tags' black squares (the inner width_at_border cells); the family's white
  // ring lies in the white spacing.
  std::vector<BoxTexture> tiles;
  const double pitch = s.tag_size_m * (1.0 + s.spacing_ratio);
  for (int k = 0; k < s.rows; ++k) {          // tile row k from the top
    const int r = s.rows - 1 - k;             // Kalibr row, from the bottom
    for (int c = 0; c < s.cols; ++c) {
      int total = 0, border = 0;
      const std::vector<std::uint8_t> cells = Tag36h11Cells(s.first_id + r * s.cols + c, &total, &border);
      const int start = (total - border) / 2;
      std::vector<float> v(static_cast<std::size_t>(border) * border);
      for (int y = 0; y < border; ++y) {
        for (int x = 0; x < border; ++x) {
          v[static_cast<std::size_t>(y) * border + x] = cells[static_cast<std::size_t>(y + start) * total + x + start];
        }
      }
      tiles.emplace_back(border, border, v, 1.0);
    }
  }
  const double top = -((s.rows - 1) * pitch + s.tag_size_m);
  return std::make_unique<TileGridPattern>(std::move(tiles), s.rows, s.cols, s.tag_size_m,
                                           pitch, 0.0, top);
}

}  // namespace

std::unique_ptr<PlanarPattern> MakeBoardPattern(const BoardSpec& spec) {
  const std::string why = CheckBoardSpec(spec);
  if (!why.empty()) ThrowInputError("", "board", why);
  if (const auto* c = std::get_if<ChessboardSpec>(&spec)) return MakeChessboard(*c);
  if (const auto* c = std::get_if<CharucoSpec>(&spec)) return MakeCharuco(*c);
  return MakeAprilGrid(std::get<AprilGridSpec>(spec));
}

}  // namespace meshsteer::render::internal
