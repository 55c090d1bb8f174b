#include "samples/render/writers.h"

#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace meshsteer::render {
namespace {

cv::Mat Wrap(const Image8& image) {
  return cv::Mat(image.height, image.width, image.channels == 3 ? CV_8UC3 : CV_8UC1,
                 const_cast<std::uint8_t*>(image.data.data()));
}

}  // namespace

struct MjpegAviWriter::Impl {
  std::filesystem::path path, temp_path;
  int width = 0, height = 0;
  cv::VideoWriter writer;
  bool committed = false;
};

MjpegAviWriter::MjpegAviWriter(const std::filesystem::path& path, int width, int height,
                               double fps, int quality)
    : impl_(std::make_unique<Impl>()) {
  if (width <= 0 || height <= 0 || !(fps > 0) || !std::isfinite(fps) || quality < 1 ||
      quality > 100) {
    ThrowInputError(path.string(), "", "video needs a positive size and frame rate and quality 1..100");
  }
  impl_->path = path;
  impl_->temp_path = TemporarySibling(path);
  impl_->temp_path += ".avi";
  impl_->width = width;
  impl_->height = height;
  // OpenCV's own AVI/MJPEG muxer and encoder: no FFmpeg dependency, same output everywhere.
  impl_->writer.open(impl_->temp_path.string(), cv::CAP_OPENCV_MJPEG,
                     cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, cv::Size(width, height),
                     {cv::VIDEOWRITER_PROP_QUALITY, quality, cv::VIDEOWRITER_PROP_IS_COLOR, 1});
  if (!impl_->writer.isOpened()) {
    ThrowInputError(path.string(), "", "cannot create an MJPG AVI file here");
  }
}

MjpegAviWriter::~MjpegAviWriter() {
  if (!impl_->committed) {
    impl_->writer.release();
    std::error_code ec;
    std::filesystem::remove(impl_->temp_path, ec);
  }
}

void MjpegAviWriter::Write(const Image8& image) {
  if (image.width != impl_->width || image.height != impl_->height) {
    ThrowInputError(impl_->path.string(), AtFrame(num_frames_ + 1),
                    "frame size " + std::to_string(image.width) + " x " +
                        std::to_string(image.height) + " differs from the video's " +
                        std::to_string(impl_->width) + " x " + std::to_string(impl_->height));
  }
  cv::Mat m = Wrap(image);
  if (image.channels == 1) {
    cv::Mat c;
    cv::merge(std::vector<cv::Mat>{m, m, m}, c);
    impl_->writer.write(c);
  } else {
    impl_->writer.write(m);
  }
  ++num_frames_;
}

void MjpegAviWriter::Commit() {
  impl_->writer.release();
  std::error_code ec;
  std::filesystem::rename(impl_->temp_path, impl_->path, ec);
  if (ec) ThrowInputError(impl_->path.string(), "", "cannot rename into place: " + ec.message());
  impl_->committed = true;
}

struct ImageFolderWriter::Impl {
  std::unique_ptr<AtomicOutputDir> dir;
  std::string extension;
  int quality = 95;
};

ImageFolderWriter::ImageFolderWriter(const std::filesystem::path& folder,
                                     const std::string& extension, int jpeg_quality,
                                     bool allow_replace)
    : impl_(std::make_unique<Impl>()) {
  if (extension != "png" && extension != "jpg") {
    ThrowInputError(folder.string(), "", "image extension must be png or jpg (got '" + extension + "')");
  }
  if (jpeg_quality < 1 || jpeg_quality > 100) {
    ThrowInputError(folder.string(), "", "jpeg quality must be 1..100");
  }
  impl_->dir = std::make_unique<AtomicOutputDir>(folder, allow_replace);
  impl_->extension = extension;
  impl_->quality = jpeg_quality;
}

ImageFolderWriter::~ImageFolderWriter() = default;

void ImageFolderWriter::Write(const Image8& image) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06d.%s", num_frames_ + 1, impl_->extension.c_str());
  const std::filesystem::path p = impl_->dir->temp_path() / name;
  std::vector<int> params;
  if (impl_->extension == "jpg") params = {cv::IMWRITE_JPEG_QUALITY, impl_->quality};
  if (!cv::imwrite(p.string(), Wrap(image), params)) {
    ThrowInputError(p.string(), "", "cannot write image");
  }
  ++num_frames_;
}

void ImageFolderWriter::Commit() { impl_->dir->Commit(); }

void WriteTimestampsCsv(const std::filesystem::path& path,
                        const std::vector<std::pair<int, double>>& frames) {
  AtomicOutputFile file(path);
  std::ostream& s = file.stream();
  s << "frame_index,timestamp_s\n";
  char line[64];
  for (const auto& [index, t] : frames) {
    std::snprintf(line, sizeof(line), "%d,%.9f\n", index, t);
    s << line;
  }
  file.Commit();
}

void WriteTruthCsv(const std::filesystem::path& path, const std::vector<FrameTruth>& frames) {
  AtomicOutputFile file(path);
  std::ostream& s = file.stream();
  s << "frame,target,point,u,v,visible\n";
  char line[128];
  for (const FrameTruth& f : frames) {
    for (const PointTruth& p : f.points) {
      if (p.target.find_first_of(",\"\n\r") != std::string::npos) {
        ThrowInputError(path.string(), AtFrame(f.frame_index + 1),
                        "target name '" + p.target + "' contains a comma, quote or newline");
      }
      std::snprintf(line, sizeof(line), ",%d,%.6f,%.6f,%d\n", p.point_index, p.pixel.x(),
                    p.pixel.y(), p.visible ? 1 : 0);
      s << f.frame_index << ',' << p.target << line;
    }
  }
  file.Commit();
}

}  // namespace meshsteer::render
