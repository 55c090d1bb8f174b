// AprilTag detection through libapriltag, with sub-pixel corner refinement of our own.
//
// Corner convention (the same as libapriltag's p[0..3], and as the renderer's ground truth):
// corners[k] is the tag's corner at tag coordinates (-1, 1), (1, 1), (1, -1), (-1, -1) for
// k = 0..3, i.e. bottom-left, bottom-right, top-right, top-left of the tag as printed (tag
// image row 0 at the top); counter-clockwise in the image when the tag is seen from the front.
// Pixels are in OpenCV's convention: the centre of pixel (0, 0) is at (0, 0). libapriltag puts
// pixel centres at (0.5, 0.5); its corners are shifted by -0.5 px here.
//
// Refinement (Options::refinement):
//  kEdges        (default) edge_refine.h: each side's step edge located along many normals with
//                 sub-pixel accuracy, a robust line per side, corners = line intersections;
//                 with a camera (Detect's argument) the lines are fitted undistorted.
//  kCornerSubPix  OpenCV's cv::cornerSubPix on each corner (a baseline).
//  kNone          libapriltag's corners as they are (refine_edges applies).
// A tag whose refinement fails keeps libapriltag's corners and has refined == false.
//
// Tracking mode (Track): libapriltag runs at full resolution (no decimation) only inside a
// window around each predicted tag, which is faster than a full frame and finds small, distant
// tags that a decimated full frame misses.
//
// Not thread-safe: one detector per thread (libapriltag's detector holds scratch state).
#ifndef MESHSTEER_VISION_DETECT_APRILTAG_DETECTOR_H_
#define MESHSTEER_VISION_DETECT_APRILTAG_DETECTOR_H_

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/observations.h"
#include "vision/detect/edge_refine.h"
#include "core/image_view.h"

namespace meshsteer::detect {

enum class TagFamily {
  kTag36h11,
  kTag36h10,
  kTag25h9,
  kTag16h5,
  kTagCircle21h7,
  kTagCircle49h12,
  kTagStandard41h12,
  kTagStandard52h13,
  kTagCustom48h12,
};
// libapriltag's names ("tag36h11", "tagStandard41h12", ...). Parse throws InputError naming
// the accepted names.
std::string TagFamilyName(TagFamily family);
TagFamily ParseTagFamily(const std::string& name);

enum class CornerRefinement { kNone, kEdges, kCornerSubPix };

struct AprilTagDetectorOptions {
  TagFamily family = TagFamily::kTag36h11;
  // libapriltag's settings (apriltag_detector_t), with its defaults.
  double quad_decimate = 2.0;      // >= 1; quads found on an image decimated by this factor
  double quad_sigma = 0.0;         // >= 0; Gaussian blur (px) before quad finding
  bool refine_edges = true;        // libapriltag's own edge snapping (before ours)
  double decode_sharpening = 0.25; // >= 0
  int nthreads = 1;                // 1..64
  int max_hamming = 1;             // bits corrected and accepted, 0..3 (libapriltag allows <= 3)
  double min_decision_margin = 0.0;  // detections below this are dropped
  // libapriltag's qtp.min_white_black_diff: image tiles whose grey range is below this are not
  // segmented into quads. 0 (default): from the frame's noise, 8.4 x the median absolute
  // difference of horizontally adjacent pixels (about 8 sigma of Gaussian noise), clamped to
  // [5, 40]: 5 (libapriltag's default) on clean images, about 34 at 4 DN of sensor noise, where
  // the noise no longer becomes quads to fit (half the detection time or less, the same tags;
  // docs/detection.md). A tag whose black-white contrast is below the value is not found.
  double min_white_black_diff = 0.0;
  // Our refinement.
  CornerRefinement refinement = CornerRefinement::kEdges;
  EdgeRefineOptions edges;
  int cornersubpix_half_window_px = 2;  // kCornerSubPix: window (2 h + 1)^2, 1..10
  // Tracking mode: the search window around a predicted tag is its predicted bounding box
  // grown by track_margin_fraction of the tag's size plus track_margin_px on each side.
  double track_margin_fraction = 0.5;
  double track_margin_px = 8.0;
  // A window holding a predicted tag whose shortest side is below track_upsample_below_px is
  // searched at twice its resolution (Lanczos), which decodes small and tilted tags that
  // libapriltag misses at 1.5-2.5 px per cell (0: never). The corners are refined on the image
  // itself. Measured on the synthetic trot (90 frames, 3 cameras, windows around the true
  // tags): tags whose shortest side is 8-12 px found 105 times instead of 41, 12-16 px 267
  // instead of 206, 16-20 px 201 instead of 187 (docs/detection.md).
  double track_upsample_below_px = 20.0;
  // Tracking windows: bits corrected for the ids of track_ids (the tags a tracker expects, e.g.
  // a marker spec's) when a window predicts that id; every other id, and windows predicting any
  // id (-1), keep max_hamming. A window already says which tag to expect, so a second corrected
  // bit (a cell blurred or lit into the wrong shade) is safe there: a random quad matches one
  // given id within 2 bits with odds of about 1e-8 (tag36h11). libapriltag's decoding table
  // for 2 bits takes about 60 kB per id of track_ids (36 MB for all of tag36h11's 587, hence
  // the list). The larger of this and max_hamming applies; 0..2. Create() refuses ids that
  // the family does not have.
  int track_max_hamming = 2;
  std::vector<int> track_ids;

  std::string Check() const;  // empty if valid, else what is wrong (names the field)
};

struct TagDetection {
  int id = -1;
  int hamming = 0;                    // bits corrected
  double decision_margin = 0.0;       // libapriltag's quality, higher is better
  std::array<Eigen::Vector2d, 4> corners_px;  // see the corner convention above
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // libapriltag's centre (homography
                                      // image of the tag centre), re-computed from the corners
  bool refined = false;               // our refinement succeeded
  std::array<double, 4> edge_rms_px{};  // kEdges: RMS residual of each side's line fit
};

struct TagDetectionResult {
  std::vector<TagDetection> tags;
  int num_refine_failed = 0;  // tags that kept libapriltag's corners
  int num_regions = 0;        // Track: windows searched
  double detect_ms = 0.0;     // libapriltag
  double refine_ms = 0.0;     // our refinement
  int min_white_black_diff = 0;  // the value libapriltag used (see the options)
};

// A predicted tag for tracking mode: its id (or -1 for any) and predicted corners (any order).
struct TagPrediction {
  int id = -1;
  std::array<Eigen::Vector2d, 4> corners_px;
};

class AprilTagDetector {
 public:
  // InputError if options.Check() fails.
  static std::unique_ptr<AprilTagDetector> Create(const AprilTagDetectorOptions& options);
  ~AprilTagDetector();
  AprilTagDetector(const AprilTagDetector&) = delete;
  AprilTagDetector& operator=(const AprilTagDetector&) = delete;

  const AprilTagDetectorOptions& options() const;

  // The grey image the detector searches: `image` itself when it is grey, else its conversion,
  // held by the detector until the next call given a colour image. Passing it to several
  // searches of one frame (windows, then a band) converts the frame once. InputError as Detect.
  ImageView Grey(const ImageView& image);

  // All tags in a frame (grey, BGR or BGRA). camera: optional intrinsics of the image, used by
  // kEdges to fit the sides in undistorted coordinates. InputError for an empty or unusable
  // image. Tags are sorted by id, then by centre (x, y).
  TagDetectionResult Detect(const ImageView& image, const Camera* camera = nullptr);

  // The same search restricted to the rows [row_begin, row_end) of the frame (clipped to it), at
  // the options' decimation: one slice of a full search spread over several frames
  // (frontend::FrontEndOptions::full_search_slices). Only tags lying wholly inside the band are
  // found. Tags whose id is in `skip_ids` (already found, e.g. by tracking windows) are dropped
  // before refinement. The corners are refined on the whole frame.
  TagDetectionResult DetectRows(const ImageView& image, int row_begin, int row_end,
                                const Camera* camera = nullptr,
                                const std::vector<int>& skip_ids = {});

  // Tracking mode: searches only windows around the predicted tags, at full resolution
  // (overlapping windows are merged). A tag found in several windows is reported once.
  // Tags with predicted id >= 0 are only accepted with that id.
  TagDetectionResult Track(const ImageView& image, const std::vector<TagPrediction>& predictions,
                           const Camera* camera = nullptr);

  struct Impl;

 private:
  explicit AprilTagDetector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// One Observation2D per tag: marker = tag id, pixel = centre, quality = decision margin.
FrameObservations ToFrameObservations(const TagDetectionResult& result, CameraId camera,
                                      std::int64_t frame_index, double timestamp_s);

}  // namespace meshsteer::detect

#endif  // MESHSTEER_VISION_DETECT_APRILTAG_DETECTOR_H_
