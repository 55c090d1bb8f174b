// Output of synthetic camera streams: MJPG AVI or image folder, timestamps CSV, truth CSV.
// Every writer is atomic: it writes into a temporary sibling and renames on Commit(); without
// Commit() (e.g. an exception) nothing is left behind.
#ifndef MESHSTEER_SAMPLES_RENDER_WRITERS_H_
#define MESHSTEER_SAMPLES_RENDER_WRITERS_H_

#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "samples/render/image.h"
#include "samples/render/renderer.h"

namespace meshsteer::render {

// Motion-JPEG in an AVI container, written by OpenCV's built-in MJPEG encoder
// (cv::CAP_OPENCV_MJPEG, no FFmpeg involved). All frames must have the size given at Open.
class MjpegAviWriter {
 public:
  // Throws InputError if the file cannot be created. quality 1..100.
  MjpegAviWriter(const std::filesystem::path& path, int width, int height, double fps,
                 int quality = 95);
  ~MjpegAviWriter();
  MjpegAviWriter(const MjpegAviWriter&) = delete;
  MjpegAviWriter& operator=(const MjpegAviWriter&) = delete;
  void Write(const Image8& image);  // BGR or grey
  int num_frames() const { return num_frames_; }
  void Commit();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int num_frames_ = 0;
};

// 000001.png, 000002.png, ... (or .jpg) in a folder; the n-th written frame is number n.
class ImageFolderWriter {
 public:
  // extension "png" or "jpg"; allow_replace: an existing folder of such images may be replaced.
  ImageFolderWriter(const std::filesystem::path& folder, const std::string& extension = "png",
                    int jpeg_quality = 95, bool allow_replace = false);
  ~ImageFolderWriter();
  ImageFolderWriter(const ImageFolderWriter&) = delete;
  ImageFolderWriter& operator=(const ImageFolderWriter&) = delete;
  void Write(const Image8& image);
  int num_frames() const { return num_frames_; }
  void Commit();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int num_frames_ = 0;
};

// "frame_index,timestamp_s" then one line per written frame: its 0-based position in the
// written stream (video frame / image number - 1) and its capture time in seconds (%.9f).
void WriteTimestampsCsv(const std::filesystem::path& path,
                        const std::vector<std::pair<int, double>>& frames);

// One camera's ground truth: "frame,target,point,u,v,visible" then one line per point; frame
// is the 0-based position in the written stream, point 0 = marker centre, 1..4 = tag corners
// (AprilTag order), board corner ids for boards; u, v in OpenCV pixels (nan if behind the
// camera); visible 0/1.
struct FrameTruth {
  int frame_index = 0;
  std::vector<PointTruth> points;
};
void WriteTruthCsv(const std::filesystem::path& path, const std::vector<FrameTruth>& frames);

}  // namespace meshsteer::render

#endif  // MESHSTEER_SAMPLES_RENDER_WRITERS_H_
