// A non-owning view of an 8-bit image: the pixels on the arrow from capture to detection and
// calibration, without OpenCV in any public header.
//
// Layout: row-major, `channels` interleaved bytes per pixel (1 = grey, 3 = BGR, 4 = BGRA),
// rows `stride_bytes` apart (>= width * channels). From a cv::Mat `m` of type CV_8UC1/3/4:
//   ImageView{m.cols, m.rows, m.channels(), m.step[0], m.data}
// Pixel convention (OpenCV's): the centre of pixel (0, 0) is at pixel coordinate (0, 0).
#ifndef MESHSTEER_CORE_IMAGE_VIEW_H_
#define MESHSTEER_CORE_IMAGE_VIEW_H_

#include <cstddef>
#include <cstdint>
#include <string>

namespace meshsteer {

struct ImageView {
  int width = 0;
  int height = 0;
  int channels = 1;
  std::size_t stride_bytes = 0;
  const std::uint8_t* data = nullptr;

  bool empty() const { return width <= 0 || height <= 0 || data == nullptr; }
  // Empty if the view is usable, else what is wrong (empty image, channels not 1/3/4, stride
  // shorter than a row).
  std::string Check() const;
};

// Throws InputError "WHO: image: PROBLEM" if image.Check() fails or the channel count is not one
// of `allowed_channel_mask` (bit mask: 1 << channels).
void CheckImageOrThrow(const ImageView& image, const char* who, unsigned allowed_channel_mask);

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_IMAGE_VIEW_H_
