#include "core/image_view.h"

#include "core/error.h"

namespace meshsteer {

std::string ImageView::Check() const {
  if (data == nullptr) return "no pixel data (empty image)";
  if (width <= 0 || height <= 0) {
    return "size " + std::to_string(width) + " x " + std::to_string(height) + " (empty image)";
  }
  if (channels != 1 && channels != 3 && channels != 4) {
    return "8-bit images with 1, 3 or 4 channels expected, found " + std::to_string(channels) +
           " channels";
  }
  if (stride_bytes < static_cast<std::size_t>(width) * static_cast<std::size_t>(channels)) {
    return "row stride " + std::to_string(stride_bytes) + " bytes is shorter than a row (" +
           std::to_string(width * channels) + " bytes)";
  }
  return "";
}

void CheckImageOrThrow(const ImageView& image, const char* who, unsigned allowed_channel_mask) {
  std::string problem = image.Check();
  if (problem.empty() && !(allowed_channel_mask & (1u << image.channels))) {
    problem = std::to_string(image.channels) + "-channel images are not supported here";
  }
  if (!problem.empty()) ThrowInputError(who, "image", problem);
}

}  // namespace meshsteer
