// Frame sources (issue 6, vision/capture): one interface for the places frames come from.
// This file has the stored ones: video files (OpenCV/FFmpeg), image folders (files in natural
// name order) and single images. Live V4L2 cameras join it with the capture work.
//
//   auto source = OpenFrameSource("take/cam0.avi");
//   Frame frame;
//   while (source->Next(&frame)) Use(frame.view());
//   if (!source->end_message().empty()) Warn(source->end_message());  // truncated, corrupt
//
// A source never throws mid-stream for a bad frame of a video: it stops and says where and why
// in end_message(), so that everything before the bad frame is processed. Image folders throw
// InputError naming an unreadable image file.
#ifndef MESHSTEER_VISION_CAPTURE_FRAME_SOURCE_H_
#define MESHSTEER_VISION_CAPTURE_FRAME_SOURCE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/image_view.h"

namespace meshsteer::capture {

struct Frame {
  std::int64_t index = 0;     // 0-based position in the source
  double timestamp_s = 0.0;   // from the container (video) or index / rate
  std::string path;           // the file the frame came from (the image, or the video)
  int width = 0;
  int height = 0;
  int channels = 3;           // BGR
  std::vector<std::uint8_t> pixels;  // row-major, width * channels bytes per row
  ImageView view() const {
    return ImageView{width, height, channels, static_cast<std::size_t>(width) * channels, pixels.data()};
  }
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual const std::string& name() const = 0;  // the path
  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual double rate_hz() const = 0;           // 0 if unknown
  virtual std::int64_t frame_count() const = 0; // -1 if unknown
  // The next frame (BGR); false at the end of the source or at a frame that cannot be read.
  virtual bool Next(Frame* frame) = 0;
  // Empty after a normal end; otherwise why the source stopped early (e.g. "stopped at frame 41
  // of 300: the file is truncated or corrupt").
  virtual const std::string& end_message() const = 0;
};

// A video file, an image folder or a single image, judged by the path; a V4L2 device path
// ("/dev/videoN") opens the live camera with default options (v4l2_frame_source.h). Throws InputError for a
// missing path, a file OpenCV cannot open, an empty folder or images of different sizes.
std::unique_ptr<FrameSource> OpenFrameSource(const std::string& path);

// True if the extension is an image format OpenCV reads (.png .jpg .jpeg .bmp .pgm .ppm .tif .tiff).
bool IsImagePath(const std::string& path);

}  // namespace meshsteer::capture

#endif  // MESHSTEER_VISION_CAPTURE_FRAME_SOURCE_H_
