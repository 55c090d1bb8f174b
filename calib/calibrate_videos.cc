#include "calib/calibrate_videos.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <filesystem>
#include <mutex>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "core/error.h"

namespace meshsteer::calib {
namespace {

bool IsImageFile(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e == ".png" || e == ".jpg" || e == ".jpeg" || e == ".bmp" || e == ".tif" || e == ".tiff" || e == ".pgm";
}

CameraDetections DetectOne(const DetectInputsOptions& o, const Board& board, const std::string& input,
                           const std::string& name, std::mutex* progress_mutex) {
  CameraDetections cd;
  cd.name = name;
  auto detector = BoardDetector::Create(board, o.detect);
  std::error_code ec;
  std::vector<std::string> files;
  cv::VideoCapture video;
  int total = 0;
  if (std::filesystem::is_directory(input, ec)) {
    for (const auto& e : std::filesystem::directory_iterator(input, ec))
      if (e.is_regular_file() && IsImageFile(e.path())) files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    if (files.empty()) ThrowInputError(input, "", "folder holds no images (png, jpg, bmp, tif, pgm)");
    total = static_cast<int>(files.size());
  } else {
    if (!std::filesystem::is_regular_file(input, ec)) ThrowInputError(input, "", "no such video file or image folder");
    bool opened = false;
    try {
      opened = video.open(input);
    } catch (const cv::Exception&) {
    }
    if (!opened) ThrowInputError(input, "", "cannot open as a video (unsupported or corrupt)");
    total = static_cast<int>(video.get(cv::CAP_PROP_FRAME_COUNT));
  }
  int stride = o.stride;
  if (o.max_frames > 0 && total > 0) stride = std::max(stride, (total + o.max_frames - 1) / o.max_frames);
  cv::Mat frame, gray;
  for (int k = 0;; ++k) {
    if (!files.empty()) {
      if (k >= static_cast<int>(files.size())) break;
      if (k % stride != 0) continue;
      gray = cv::imread(files[k], cv::IMREAD_GRAYSCALE);
      if (gray.empty()) ThrowInputError(files[k], "", "cannot read image");
    } else {
      if (k % stride != 0) {
        if (!video.grab()) break;
        continue;
      }
      if (!video.read(frame) || frame.empty()) break;
      if (frame.channels() == 3) cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
      else gray = frame;
    }
    if (cd.image_width_px == 0) {
      cd.image_width_px = gray.cols, cd.image_height_px = gray.rows;
    } else if (gray.cols != cd.image_width_px || gray.rows != cd.image_height_px) {
      ThrowInputError(files.empty() ? input : files[k], AtFrame(k + 1),
                      "image size " + std::to_string(gray.cols) + " x " + std::to_string(gray.rows) +
                          " differs from the first frame's");
    }
    ++cd.num_frames_searched;
    ImageView v{gray.cols, gray.rows, 1, gray.step[0], gray.data};
    BoardDetection d = detector->Detect(v);
    if (!d.empty()) cd.views.push_back({k, std::move(d)});
    if (o.progress) {
      std::lock_guard<std::mutex> lock(*progress_mutex);
      o.progress(CalibrationProgress{"detect", name, k + 1, total});
    }
  }
  if (cd.num_frames_searched == 0) ThrowInputError(input, "", "no frame could be read");
  return cd;
}

}  // namespace

std::string DetectInputsOptions::Check() const {
  std::string why = detect.Check();
  if (stride < 1) why += (why.empty() ? "" : "; ") + std::string("stride must be >= 1");
  if (max_frames < 0) why += (why.empty() ? "" : "; ") + std::string("max_frames must be >= 0");
  if (num_threads < 1) why += (why.empty() ? "" : "; ") + std::string("num_threads must be >= 1");
  return why;
}

std::vector<CameraDetections> DetectBoardInInputs(const DetectInputsOptions& options,
                                                  const Board& board,
                                                  const std::vector<std::string>& inputs,
                                                  const std::vector<std::string>& names) {
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("detection options", "", why);
  if (inputs.empty()) ThrowInputError("calibration", "", "no camera inputs given");
  if (!names.empty() && names.size() != inputs.size())
    ThrowInputError("calibration", "", "got " + std::to_string(names.size()) + " camera names for " +
                                           std::to_string(inputs.size()) + " inputs");
  std::vector<std::string> n(inputs.size());
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    n[i] = names.empty() ? std::filesystem::path(inputs[i]).stem().string() : names[i];
    if (n[i].empty()) n[i] = "cam" + std::to_string(i);
    for (std::size_t j = 0; j < i; ++j)
      if (n[j] == n[i]) n[i] += "_" + std::to_string(i);
  }
  std::vector<CameraDetections> out(inputs.size());
  std::vector<std::exception_ptr> errors(inputs.size());
  std::atomic<std::size_t> next{0};
  std::mutex progress_mutex;
  auto work = [&]() {
    for (std::size_t i; (i = next++) < inputs.size();) {
      try {
        out[i] = DetectOne(options, board, inputs[i], n[i], &progress_mutex);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> threads;
  const int nt = std::min<int>(options.num_threads, static_cast<int>(inputs.size()));
  for (int t = 1; t < nt; ++t) threads.emplace_back(work);
  work();
  for (std::thread& t : threads) t.join();
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (out[i].views.empty()) {
      std::string hint;
      switch (board.kind) {
        case BoardKind::kChessboard: hint = "check cols/rows: they count inner corners (squares - 1)"; break;
        case BoardKind::kCharuco: hint = "check squares_x/squares_y, the dictionary (" + board.dictionary + ") and the legacy layout switch"; break;
        case BoardKind::kAprilGrid: hint = "check the tag family (" + board.family + "), first_id and rows/cols"; break;
      }
      ThrowInputError(inputs[i], "", "the board " + board.ToSpec() + " was found in none of " +
                                         std::to_string(out[i].num_frames_searched) + " frames searched; " + hint);
    }
  }
  return out;
}

}  // namespace meshsteer::calib
