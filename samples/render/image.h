// An 8-bit image owned by value, so that the renderer's public API needs no OpenCV.
//
// Layout: row-major, `channels` interleaved bytes per pixel, no row padding. Colour images are
// BGR (OpenCV's order), so `cv::Mat(height, width, CV_8UC3, data.data())` wraps one without a
// copy. Pixel (0, 0) is the top-left pixel; its centre is at pixel coordinate (0, 0) (OpenCV).
#ifndef MESHSTEER_SAMPLES_RENDER_IMAGE_H_
#define MESHSTEER_SAMPLES_RENDER_IMAGE_H_

#include <cstddef>
#include <cstdint>
#include <vector>

namespace meshsteer::render {

struct Image8 {
  int width = 0;
  int height = 0;
  int channels = 3;  // 3 = BGR, 1 = grey
  std::vector<std::uint8_t> data;

  Image8() = default;
  Image8(int w, int h, int c) : width(w), height(h), channels(c),
      data(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * static_cast<std::size_t>(c), 0) {}
  bool empty() const { return data.empty(); }
  std::uint8_t* row(int y) { return data.data() + static_cast<std::size_t>(y) * width * channels; }
  const std::uint8_t* row(int y) const {
    return data.data() + static_cast<std::size_t>(y) * width * channels;
  }
  std::uint8_t& at(int x, int y, int c) { return row(y)[x * channels + c]; }
  std::uint8_t at(int x, int y, int c) const { return row(y)[x * channels + c]; }
};

}  // namespace meshsteer::render

#endif  // MESHSTEER_SAMPLES_RENDER_IMAGE_H_
