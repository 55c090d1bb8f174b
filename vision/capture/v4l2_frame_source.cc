#include "vision/capture/v4l2_frame_source.h"

#include <linux/videodev2.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace meshsteer::capture {

bool IsV4l2DevicePath(const std::string& path) {
  return path.rfind("/dev/video", 0) == 0 || path.rfind("/dev/v4l/", 0) == 0;
}

bool DecodeV4l2Payload(const std::vector<std::uint8_t>& data, std::uint32_t pixelformat,
                       std::uint32_t width, std::uint32_t height, std::uint32_t bytes_per_line,
                       Frame* frame) {
  cv::Mat bgr;
  const int w = static_cast<int>(width), h = static_cast<int>(height);
  if (pixelformat == V4L2_PIX_FMT_MJPEG || pixelformat == V4L2_PIX_FMT_JPEG) {
    // A JPEG starts with SOI and, after any padding, ends with EOI; libjpeg would fill a
    // truncated one with grey without failing, so check both ends first.
    std::size_t n = data.size();
    while (n > 2 && data[n - 1] == 0) --n;
    if (n < 4 || data[0] != 0xFF || data[1] != 0xD8 || data[n - 2] != 0xFF || data[n - 1] != 0xD9)
      return false;
    try {
      bgr = cv::imdecode(
          cv::Mat(1, static_cast<int>(n), CV_8U, const_cast<std::uint8_t*>(data.data())),
          cv::IMREAD_COLOR);
    } catch (const cv::Exception&) {
      return false;
    }
    if (bgr.empty() || bgr.cols != w || bgr.rows != h) return false;
  } else if (pixelformat == V4L2_PIX_FMT_YUYV) {
    const std::size_t stride = bytes_per_line ? bytes_per_line : width * 2;
    if (data.size() < stride * (height - 1) + width * 2) return false;
    const cv::Mat yuyv(h, w, CV_8UC2, const_cast<std::uint8_t*>(data.data()), stride);
    cv::cvtColor(yuyv, bgr, cv::COLOR_YUV2BGR_YUYV);
  } else if (pixelformat == V4L2_PIX_FMT_GREY) {
    const std::size_t stride = bytes_per_line ? bytes_per_line : width;
    if (data.size() < stride * (height - 1) + width) return false;
    const cv::Mat grey(h, w, CV_8UC1, const_cast<std::uint8_t*>(data.data()), stride);
    cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  } else {
    return false;
  }
  frame->width = bgr.cols;
  frame->height = bgr.rows;
  frame->channels = 3;
  if (!bgr.isContinuous()) bgr = bgr.clone();
  frame->pixels.assign(bgr.data, bgr.data + bgr.total() * 3);
  return true;
}

V4l2FrameSource::V4l2FrameSource(const std::string& path, const V4l2StreamOptions& options)
    : path_(path), device_(V4l2Device::Open(path)) {
  const std::uint32_t f = options.pixelformat;
  if (f != 0 && f != V4L2_PIX_FMT_MJPEG && f != V4L2_PIX_FMT_JPEG && f != V4L2_PIX_FMT_YUYV &&
      f != V4L2_PIX_FMT_GREY)
    ThrowInputError(path, "",
                    "pixel format " + FourccToString(f) + " cannot be decoded (use MJPG or YUYV)");
  device_->Negotiate(options);
  const std::uint32_t got = device_->negotiated().pixelformat;
  if (got != V4L2_PIX_FMT_MJPEG && got != V4L2_PIX_FMT_JPEG && got != V4L2_PIX_FMT_YUYV &&
      got != V4L2_PIX_FMT_GREY)
    ThrowInputError(path, "",
                    "the device's format " + FourccToString(got) +
                        " cannot be decoded (use --format MJPG or YUYV)");
  locks_ = device_->LockControls(options);
  device_->StartStreaming();
}

int V4l2FrameSource::width() const { return static_cast<int>(device_->negotiated().width); }
int V4l2FrameSource::height() const { return static_cast<int>(device_->negotiated().height); }
double V4l2FrameSource::rate_hz() const { return device_->negotiated().interval.rate_hz(); }

bool V4l2FrameSource::Next(Frame* frame) {
  while (!done_) {
    const V4l2ReadResult r = device_->Read(&raw_);
    if (r.status != V4l2ReadStatus::kFrame) {
      done_ = true;
      end_ = r.message;
      device_->StopStreaming();
      return false;
    }
    const V4l2Negotiated& n = device_->negotiated();
    if (!DecodeV4l2Payload(raw_.data, n.pixelformat, n.width, n.height, n.bytes_per_line, frame)) {
      ++undecodable_;
      continue;
    }
    frame->index = raw_.index;
    frame->timestamp_s = raw_.timestamp_s;
    frame->path = path_;
    last_sequence_ = raw_.sequence;
    return true;
  }
  return false;
}

std::unique_ptr<V4l2FrameSource> OpenV4l2FrameSource(const std::string& path,
                                                     const V4l2StreamOptions& options) {
  return std::make_unique<V4l2FrameSource>(path, options);
}

}  // namespace meshsteer::capture
