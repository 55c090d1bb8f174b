#include "vision/capture/frame_source.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "vision/capture/v4l2_frame_source.h"

namespace meshsteer::capture {
namespace {

namespace fs = std::filesystem;

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Natural order: digit runs compare as numbers ("img2" < "img10").
bool NaturalLess(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      size_t ei = i, ej = j;
      while (ei < a.size() && std::isdigit(static_cast<unsigned char>(a[ei]))) ++ei;
      while (ej < b.size() && std::isdigit(static_cast<unsigned char>(b[ej]))) ++ej;
      const std::string na = a.substr(i, ei - i), nb = b.substr(j, ej - j);
      const size_t za = na.find_first_not_of('0'), zb = nb.find_first_not_of('0');
      const std::string ta = za == std::string::npos ? "" : na.substr(za);
      const std::string tb = zb == std::string::npos ? "" : nb.substr(zb);
      if (ta.size() != tb.size()) return ta.size() < tb.size();
      if (ta != tb) return ta < tb;
      i = ei;
      j = ej;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

void ToFrame(const cv::Mat& image, std::int64_t index, double t, Frame* frame) {
  cv::Mat bgr;
  if (image.channels() == 1) cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  else if (image.channels() == 4) cv::cvtColor(image, bgr, cv::COLOR_BGRA2BGR);
  else bgr = image;
  if (bgr.depth() != CV_8U) bgr.convertTo(bgr, CV_8U);
  if (!bgr.isContinuous()) bgr = bgr.clone();
  frame->index = index;
  frame->timestamp_s = t;
  frame->width = bgr.cols;
  frame->height = bgr.rows;
  frame->channels = 3;
  frame->pixels.assign(bgr.data, bgr.data + bgr.total() * 3);
}

class VideoSource : public FrameSource {
 public:
  explicit VideoSource(const std::string& path) : name_(path) {
    if (!capture_.open(path, cv::CAP_FFMPEG))
      ThrowInputError(path, "", "cannot open the video (unknown format or not a video)");
    width_ = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_WIDTH));
    height_ = static_cast<int>(capture_.get(cv::CAP_PROP_FRAME_HEIGHT));
    rate_ = capture_.get(cv::CAP_PROP_FPS);
    if (!(rate_ > 0 && rate_ < 10000)) rate_ = 0.0;
    const double n = capture_.get(cv::CAP_PROP_FRAME_COUNT);
    count_ = n > 0 ? static_cast<std::int64_t>(n) : -1;
    if (width_ <= 0 || height_ <= 0) ThrowInputError(path, "", "the video has no image size (corrupt header?)");
  }
  const std::string& name() const override { return name_; }
  int width() const override { return width_; }
  int height() const override { return height_; }
  double rate_hz() const override { return rate_; }
  std::int64_t frame_count() const override { return count_; }
  const std::string& end_message() const override { return end_; }
  bool Next(Frame* frame) override {
    if (done_) return false;
    cv::Mat image;
    bool ok = false;
    try {
      ok = capture_.read(image) && !image.empty();
    } catch (const cv::Exception& e) {
      ok = false;
    }
    if (!ok) {
      done_ = true;
      if (count_ > 0 && next_ < count_)
        end_ = name_ + ": stopped at frame " + std::to_string(next_ + 1) + " of " + std::to_string(count_) +
               ": the file is truncated or corrupt (the frames before were read)";
      return false;
    }
    if (image.cols != width_ || image.rows != height_) {
      done_ = true;
      end_ = name_ + ": frame " + std::to_string(next_ + 1) + " changes the image size; stopped there";
      return false;
    }
    const double t = rate_ > 0 ? next_ / rate_ : 0.0;
    ToFrame(image, next_, t, frame);
    frame->path = name_;
    ++next_;
    return true;
  }

 private:
  std::string name_, end_;
  cv::VideoCapture capture_;
  int width_ = 0, height_ = 0;
  double rate_ = 0.0;
  std::int64_t count_ = -1, next_ = 0;
  bool done_ = false;
};

class ImageListSource : public FrameSource {
 public:
  ImageListSource(std::string name, std::vector<std::string> files)
      : name_(std::move(name)), files_(std::move(files)) {
    const cv::Mat first = Read(0);
    width_ = first.cols;
    height_ = first.rows;
  }
  const std::string& name() const override { return name_; }
  int width() const override { return width_; }
  int height() const override { return height_; }
  double rate_hz() const override { return 0.0; }
  std::int64_t frame_count() const override { return static_cast<std::int64_t>(files_.size()); }
  const std::string& end_message() const override { return end_; }
  bool Next(Frame* frame) override {
    if (next_ >= files_.size()) return false;
    const cv::Mat image = Read(next_);
    if (image.cols != width_ || image.rows != height_)
      ThrowInputError(files_[next_], "", "image size " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                                             " differs from the folder's first image (" + std::to_string(width_) +
                                             "x" + std::to_string(height_) + ")");
    ToFrame(image, static_cast<std::int64_t>(next_), 0.0, frame);
    frame->path = files_[next_];
    ++next_;
    return true;
  }

 private:
  cv::Mat Read(size_t i) const {
    const cv::Mat image = cv::imread(files_[i], cv::IMREAD_UNCHANGED);
    if (image.empty()) ThrowInputError(files_[i], "", "cannot read the image (corrupt or not an image)");
    return image;
  }
  std::string name_, end_;
  std::vector<std::string> files_;
  int width_ = 0, height_ = 0;
  size_t next_ = 0;
};

}  // namespace

bool IsImagePath(const std::string& path) {
  const std::string ext = Lower(fs::path(path).extension().string());
  for (const char* e : {".png", ".jpg", ".jpeg", ".bmp", ".pgm", ".ppm", ".tif", ".tiff"})
    if (ext == e) return true;
  return false;
}

std::unique_ptr<FrameSource> OpenFrameSource(const std::string& path) {
  if (IsV4l2DevicePath(path)) return OpenV4l2FrameSource(path);  // a live camera (v4l2_frame_source.h)
  std::error_code ec;
  if (!fs::exists(path, ec)) ThrowInputError(path, "", "no such file or folder");
  if (fs::is_directory(path, ec)) {
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(path, ec))
      if (e.is_regular_file() && IsImagePath(e.path().string())) files.push_back(e.path().string());
    if (files.empty()) ThrowInputError(path, "", "the folder holds no images (.png .jpg .bmp .pgm .ppm .tif)");
    std::sort(files.begin(), files.end(), [](const std::string& a, const std::string& b) {
      return NaturalLess(fs::path(a).filename().string(), fs::path(b).filename().string());
    });
    return std::make_unique<ImageListSource>(path, std::move(files));
  }
  if (IsImagePath(path)) return std::make_unique<ImageListSource>(path, std::vector<std::string>{path});
  return std::make_unique<VideoSource>(path);
}

}  // namespace meshsteer::capture
