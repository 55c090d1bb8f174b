#include "calib/board_detect.h"

#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "core/error.h"

namespace meshsteer::calib {
namespace {

cv::Mat WrapImage(const ImageView& v) {
  CheckImageOrThrow(v, "board detector", 1u << 1);  // grey images only
  return cv::Mat(v.height, v.width, CV_8UC1, const_cast<std::uint8_t*>(v.data), v.stride_bytes);
}

// Sorts by id and keeps only ids seen once.
BoardDetection Finish(std::vector<std::pair<int, Eigen::Vector2d>> points, int num_markers,
                      int min_points) {
  std::sort(points.begin(), points.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  BoardDetection d;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const bool dup = (i > 0 && points[i - 1].first == points[i].first) ||
                     (i + 1 < points.size() && points[i + 1].first == points[i].first);
    if (dup || !points[i].second.allFinite()) continue;
    d.point_ids.push_back(points[i].first);
    d.pixels_px.push_back(points[i].second);
  }
  d.num_markers = num_markers;
  if (d.size() < min_points) return BoardDetection();
  return d;
}

// Largest cornerSubPix half window that stays inside one square: 0.4 x the smallest distance
// between neighbouring corners, at most the option.
int SubPixHalfWindow(const std::vector<cv::Point2f>& corners, int cols, int option) {
  double min_d = 1e9;
  for (std::size_t i = 0; i + 1 < corners.size(); ++i) {
    if ((i + 1) % cols != 0) min_d = std::min(min_d, cv::norm(corners[i] - corners[i + 1]));
    if (i + cols < corners.size()) min_d = std::min(min_d, cv::norm(corners[i] - corners[i + cols]));
  }
  return std::max(2, std::min(option, static_cast<int>(0.4 * min_d)));
}

class ChessboardDetector : public BoardDetector {
 public:
  ChessboardDetector(const Board& board, const DetectOptions& options)
      : BoardDetector(board, options) {}

  BoardDetection Detect(const ImageView& view) override {
    const cv::Mat image = WrapImage(view);
    const cv::Size pattern(board_.cols, board_.rows);
    std::vector<cv::Point2f> corners;
    bool found = false;
    if (options_.chessboard_sector_based) {
      found = cv::findChessboardCornersSB(image, pattern, corners,
                                          cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE |
                                              cv::CALIB_CB_ACCURACY);
    } else {
      const int flags =
          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK;
      const int search = options_.chessboard_search_width_px;
      if (search > 0 && image.cols > search) {
        const double scale = static_cast<double>(search) / image.cols;
        cv::resize(image, small_, cv::Size(), scale, scale, cv::INTER_AREA);
        found = cv::findChessboardCorners(small_, pattern, corners, flags);
        if (found) {
          for (cv::Point2f& p : corners) {
            p = cv::Point2f(static_cast<float>((p.x + 0.5) / scale - 0.5),
                            static_cast<float>((p.y + 0.5) / scale - 0.5));
          }
        }
      } else {
        found = cv::findChessboardCorners(image, pattern, corners, flags);
      }
      if (found) {
        const int w = SubPixHalfWindow(corners, board_.cols, options_.subpix_half_window_px);
        cv::cornerSubPix(image, corners, cv::Size(w, w), cv::Size(-1, -1),
                         cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
      }
    }
    if (!found || static_cast<int>(corners.size()) != board_.cols * board_.rows) {
      return BoardDetection();
    }
    std::vector<std::pair<int, Eigen::Vector2d>> points;
    for (std::size_t i = 0; i < corners.size(); ++i) {
      points.emplace_back(static_cast<int>(i), Eigen::Vector2d(corners[i].x, corners[i].y));
    }
    return Finish(std::move(points), 0, options_.min_points);
  }

 private:
  cv::Mat small_;
};

class CharucoDetector : public BoardDetector {
 public:
  CharucoDetector(const Board& board, const DetectOptions& options)
      : BoardDetector(board, options) {
    dictionary_ = cv::aruco::getPredefinedDictionary(ArucoDictionaryIndex(board.dictionary));
    charuco_ = cv::aruco::CharucoBoard::create(board.squares_x, board.squares_y,
                                               static_cast<float>(board.square_m),
                                               static_cast<float>(board.marker_m), dictionary_);
    if (board.legacy && board.squares_y % 2 == 0) UseLegacyLayout();
    params_ = cv::aruco::DetectorParameters::create();
    params_->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;
  }

  BoardDetection Detect(const ImageView& view) override {
    const cv::Mat image = WrapImage(view);
    std::vector<std::vector<cv::Point2f>> marker_corners, rejected;
    std::vector<int> marker_ids;
    cv::aruco::detectMarkers(image, dictionary_, marker_corners, marker_ids, params_, rejected);
    // Keep only the board's markers.
    std::vector<std::vector<cv::Point2f>> mc;
    std::vector<int> mi;
    for (std::size_t i = 0; i < marker_ids.size(); ++i) {
      if (marker_ids[i] >= 0 && marker_ids[i] < static_cast<int>(charuco_->ids.size())) {
        mc.push_back(marker_corners[i]);
        mi.push_back(marker_ids[i]);
      }
    }
    if (mi.empty()) return BoardDetection();
    std::vector<cv::Point2f> corners;
    std::vector<int> ids;
    cv::aruco::interpolateCornersCharuco(mc, mi, image, charuco_, corners, ids, cv::noArray(),
                                         cv::noArray(), options_.charuco_min_markers);
    std::vector<std::pair<int, Eigen::Vector2d>> points;
    for (std::size_t i = 0; i < ids.size(); ++i) {
      points.emplace_back(ids[i], Eigen::Vector2d(corners[i].x, corners[i].y));
    }
    return Finish(std::move(points), static_cast<int>(mi.size()), options_.min_points);
  }

 private:
  // Pre-4.6 marker placement (OpenCV >= 4.7 setLegacyPattern): with an even number of rows a
  // square (x, y), y counted downwards, holds a marker when (y + 1) % 2 != x % 2.
  void UseLegacyLayout() {
    const float s = static_cast<float>(board_.square_m);
    const float m = static_cast<float>(board_.marker_m);
    const float d = (s - m) / 2;
    std::vector<std::vector<cv::Point3f>> obj;
    for (int y = 0; y < board_.squares_y; ++y) {
      for (int x = 0; x < board_.squares_x; ++x) {
        if ((y + 1) % 2 == x % 2) continue;
        const cv::Point3f tl(x * s + d, y * s + d, 0);
        obj.push_back({tl, tl + cv::Point3f(m, 0, 0), tl + cv::Point3f(m, m, 0), tl + cv::Point3f(0, m, 0)});
      }
    }
    MESHSTEER_CHECK(obj.size() == charuco_->ids.size()) << obj.size() << " vs " << charuco_->ids.size();
    charuco_->objPoints = obj;
    // Nearest markers of each chessboard corner (as CharucoBoard::_getNearestMarkerCorners).
    const auto& cc = charuco_->chessboardCorners;
    charuco_->nearestMarkerIdx.assign(cc.size(), {});
    charuco_->nearestMarkerCorners.assign(cc.size(), {});
    for (std::size_t i = 0; i < cc.size(); ++i) {
      double best = 1e30;
      std::vector<int> idx;
      for (std::size_t j = 0; j < obj.size(); ++j) {
        cv::Point3f c(0, 0, 0);
        for (const cv::Point3f& p : obj[j]) c += p;
        c *= 0.25f;
        const cv::Point3f dv = cc[i] - c;
        const double d2 = dv.x * dv.x + dv.y * dv.y;
        const double tol = 0.01 * s * 0.01 * s;
        if (std::abs(d2 - best) < tol) {
          idx.push_back(static_cast<int>(j));
        } else if (d2 < best) {
          best = d2;
          idx.assign(1, static_cast<int>(j));
        }
      }
      charuco_->nearestMarkerIdx[i] = idx;
      for (int j : idx) {
        int best_k = 0;
        double best_d = 1e30;
        for (int k = 0; k < 4; ++k) {
          const cv::Point3f dv = cc[i] - obj[j][k];
          const double d2 = dv.x * dv.x + dv.y * dv.y;
          if (d2 < best_d) best_d = d2, best_k = k;
        }
        charuco_->nearestMarkerCorners[i].push_back(best_k);
      }
    }
  }

  cv::Ptr<cv::aruco::Dictionary> dictionary_;
  cv::Ptr<cv::aruco::CharucoBoard> charuco_;
  cv::Ptr<cv::aruco::DetectorParameters> params_;
};

class AprilGridDetector : public BoardDetector {
 public:
  AprilGridDetector(const Board& board, const DetectOptions& options)
      : BoardDetector(board, options) {
    if (board.family == "tag36h11") {
      family_ = tag36h11_create(), destroy_ = tag36h11_destroy;
    } else if (board.family == "tag36h10") {
      family_ = tag36h10_create(), destroy_ = tag36h10_destroy;
    } else if (board.family == "tag25h9") {
      family_ = tag25h9_create(), destroy_ = tag25h9_destroy;
    } else {
      family_ = tag16h5_create(), destroy_ = tag16h5_destroy;
    }
    detector_ = apriltag_detector_create();
    apriltag_detector_add_family_bits(detector_, family_, 1);
    detector_->quad_decimate = static_cast<float>(options.apriltag_decimate);
    detector_->refine_edges = options.apriltag_refine_edges;
    detector_->nthreads = options.apriltag_threads;
    detector_->quad_sigma = 0.0f;
  }
  ~AprilGridDetector() override {
    apriltag_detector_destroy(detector_);
    destroy_(family_);
  }

  BoardDetection Detect(const ImageView& view) override {
    WrapImage(view);  // validates
    image_u8_t im{view.width, view.height, static_cast<int32_t>(view.stride_bytes),
                  const_cast<std::uint8_t*>(view.data)};
    zarray_t* detections = apriltag_detector_detect(detector_, &im);
    std::vector<std::pair<int, Eigen::Vector2d>> points;
    const int n_tags = board_.tag_rows * board_.tag_cols;
    const int row_points = 2 * board_.tag_cols;
    int num_tags = 0;
    for (int i = 0; i < zarray_size(detections); ++i) {
      apriltag_detection_t* det = nullptr;
      zarray_get(detections, i, &det);
      const int k = det->id - board_.first_id;
      if (k < 0 || k >= n_tags) continue;
      ++num_tags;
      const int r = k / board_.tag_cols, c = k % board_.tag_cols;
      const int base = 2 * r * row_points + 2 * c;
      const int ids[4] = {base, base + 1, base + row_points + 1, base + row_points};
      for (int j = 0; j < 4; ++j) {
        // AprilTag's pixel centres are at (0.5, 0.5); OpenCV's at (0, 0).
        points.emplace_back(ids[j], Eigen::Vector2d(det->p[j][0] - 0.5, det->p[j][1] - 0.5));
      }
    }
    apriltag_detections_destroy(detections);
    return Finish(std::move(points), num_tags, options_.min_points);
  }

 private:
  apriltag_family_t* family_ = nullptr;
  void (*destroy_)(apriltag_family_t*) = nullptr;
  apriltag_detector_t* detector_ = nullptr;
};

}  // namespace

std::string DetectOptions::Check() const {
  std::ostringstream why;
  if (subpix_half_window_px < 1 || subpix_half_window_px > 50)
    why << "subpix_half_window_px must be in 1..50; ";
  if (chessboard_search_width_px < 0) why << "chessboard_search_width_px must be >= 0; ";
  if (!(apriltag_decimate >= 1.0) || apriltag_decimate > 8) why << "apriltag_decimate must be in [1, 8]; ";
  if (apriltag_threads < 1 || apriltag_threads > 64) why << "apriltag_threads must be in 1..64; ";
  if (charuco_min_markers < 1 || charuco_min_markers > 2) why << "charuco_min_markers must be 1 or 2; ";
  if (min_points < 4) why << "min_points must be >= 4; ";
  std::string s = why.str();
  if (!s.empty()) s.resize(s.size() - 2);
  return s;
}

std::unique_ptr<BoardDetector> BoardDetector::Create(const Board& board,
                                                     const DetectOptions& options) {
  std::string why = board.Check();
  if (!why.empty()) ThrowInputError(board.name, "", "invalid board: " + why);
  why = options.Check();
  if (!why.empty()) ThrowInputError("detection options", "", why);
  switch (board.kind) {
    case BoardKind::kChessboard: return std::make_unique<ChessboardDetector>(board, options);
    case BoardKind::kCharuco: return std::make_unique<CharucoDetector>(board, options);
    case BoardKind::kAprilGrid: return std::make_unique<AprilGridDetector>(board, options);
  }
  return nullptr;
}

BoardDetection DetectBoardInFile(BoardDetector& detector, const std::string& path) {
  cv::Mat gray;
  try {
    gray = cv::imread(path, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    ThrowInputError(path, "", "cannot read image (" + std::string(e.msg) + ")");
  }
  if (gray.empty()) ThrowInputError(path, "", "cannot read image (missing or not an image)");
  ImageView v{gray.cols, gray.rows, 1, gray.step[0], gray.data};
  return detector.Detect(v);
}

}  // namespace meshsteer::calib
