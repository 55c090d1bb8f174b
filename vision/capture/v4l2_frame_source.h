// A live V4L2 camera as a FrameSource (issue 6): MJPEG decoded and YUYV converted to BGR (OpenCV,
// private to meshsteer_capture). OpenFrameSource("/dev/videoN") opens one with default options.
#ifndef MESHSTEER_VISION_CAPTURE_V4L2_FRAME_SOURCE_H_
#define MESHSTEER_VISION_CAPTURE_V4L2_FRAME_SOURCE_H_

#include <memory>
#include <string>
#include <vector>

#include "vision/capture/frame_source.h"
#include "vision/capture/v4l2_device.h"

namespace meshsteer::capture {

class V4l2FrameSource : public FrameSource {
 public:
  // Opens, negotiates, applies the control locks and starts streaming (InputError on failure).
  V4l2FrameSource(const std::string& path, const V4l2StreamOptions& options);
  const std::string& name() const override { return path_; }
  int width() const override;
  int height() const override;
  double rate_hz() const override;
  std::int64_t frame_count() const override { return -1; }
  // The next frame, BGR; timestamp_s is the kernel's buffer timestamp. A frame that does not
  // decode (truncated MJPEG, wrong YUYV size) is skipped and counted; the source ends when the
  // camera stops (unplug, stall) with end_message() naming the device and the frame.
  bool Next(Frame* frame) override;
  const std::string& end_message() const override { return end_; }

  const V4l2Device& device() const { return *device_; }
  const V4l2Negotiated& negotiated() const { return device_->negotiated(); }
  const std::vector<V4l2LockResult>& locks() const { return locks_; }
  std::int64_t undecodable_frames() const { return undecodable_; }
  // The sequence number of the last frame returned.
  std::uint32_t last_sequence() const { return last_sequence_; }

 private:
  std::string path_, end_;
  std::unique_ptr<V4l2Device> device_;
  std::vector<V4l2LockResult> locks_;
  V4l2Frame raw_;
  std::int64_t undecodable_ = 0;
  std::uint32_t last_sequence_ = 0;
  bool done_ = false;
};

std::unique_ptr<V4l2FrameSource> OpenV4l2FrameSource(
    const std::string& path, const V4l2StreamOptions& options = V4l2StreamOptions());

// Decodes one captured payload to BGR (MJPEG, YUYV; also GREY). False if it does not decode.
bool DecodeV4l2Payload(const std::vector<std::uint8_t>& data, std::uint32_t pixelformat,
                       std::uint32_t width, std::uint32_t height, std::uint32_t bytes_per_line,
                       Frame* frame);

// True for paths that name a V4L2 device node ("/dev/video0", "/dev/v4l/by-id/...").
bool IsV4l2DevicePath(const std::string& path);

}  // namespace meshsteer::capture

#endif  // MESHSTEER_VISION_CAPTURE_V4L2_FRAME_SOURCE_H_
