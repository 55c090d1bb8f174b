#include "vision/detect/apriltag_detector.h"

#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h10.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagCircle21h7.h>
#include <apriltag/tagCircle49h12.h>
#include <apriltag/tagCustom48h12.h>
#include <apriltag/tagStandard41h12.h>
#include <apriltag/tagStandard52h13.h>
}

#include "core/error.h"

namespace meshsteer::detect {
namespace {

struct FamilyEntry {
  TagFamily family;
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};

const FamilyEntry kFamilies[] = {
    {TagFamily::kTag36h11, "tag36h11", tag36h11_create, tag36h11_destroy},
    {TagFamily::kTag36h10, "tag36h10", tag36h10_create, tag36h10_destroy},
    {TagFamily::kTag25h9, "tag25h9", tag25h9_create, tag25h9_destroy},
    {TagFamily::kTag16h5, "tag16h5", tag16h5_create, tag16h5_destroy},
    {TagFamily::kTagCircle21h7, "tagCircle21h7", tagCircle21h7_create, tagCircle21h7_destroy},
    {TagFamily::kTagCircle49h12, "tagCircle49h12", tagCircle49h12_create, tagCircle49h12_destroy},
    {TagFamily::kTagStandard41h12, "tagStandard41h12", tagStandard41h12_create,
     tagStandard41h12_destroy},
    {TagFamily::kTagStandard52h13, "tagStandard52h13", tagStandard52h13_create,
     tagStandard52h13_destroy},
    {TagFamily::kTagCustom48h12, "tagCustom48h12", tagCustom48h12_create, tagCustom48h12_destroy},
};

const FamilyEntry& Entry(TagFamily family) {
  for (const FamilyEntry& e : kFamilies) {
    if (e.family == family) return e;
  }
  MESHSTEER_CHECK(false) << "unknown TagFamily " << static_cast<int>(family);
  return kFamilies[0];
}

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Owns a zarray_t of apriltag_detection_t* from apriltag_detector_detect.
struct Detections {
  explicit Detections(zarray_t* z) : z_(z) {}
  ~Detections() {
    if (z_) apriltag_detections_destroy(z_);
  }
  Detections(const Detections&) = delete;
  Detections& operator=(const Detections&) = delete;
  int size() const { return z_ ? zarray_size(z_) : 0; }
  const apriltag_detection_t* operator[](int i) const {
    apriltag_detection_t* d = nullptr;
    zarray_get(z_, i, &d);
    return d;
  }

 private:
  zarray_t* z_;
};

// Owns an apriltag_detector_t.
struct DetectorHandle {
  DetectorHandle() : td(apriltag_detector_create()) { MESHSTEER_CHECK(td != nullptr); }
  ~DetectorHandle() { apriltag_detector_destroy(td); }
  DetectorHandle(const DetectorHandle&) = delete;
  DetectorHandle& operator=(const DetectorHandle&) = delete;
  apriltag_detector_t* td;
};

// Intersection of the diagonals (the projective centre of a planar square).
Eigen::Vector2d DiagonalCentre(const std::array<Eigen::Vector2d, 4>& c) {
  const Eigen::Vector2d d0 = c[2] - c[0], d1 = c[3] - c[1];
  Eigen::Matrix2d a;
  a << d0, -d1;
  if (std::abs(a.determinant()) < 1e-9) return 0.25 * (c[0] + c[1] + c[2] + c[3]);
  const Eigen::Vector2d st = a.inverse() * (c[1] - c[0]);
  return c[0] + st.x() * d0;
}

constexpr int kMinSearchSizePx = 16;  // smallest (decimated) image handed to libapriltag

// AprilTagDetectorOptions::min_white_black_diff == 0: from the median absolute difference of
// horizontally adjacent pixels on every 8th row (for Gaussian noise of sigma s it is 0.954 s).
int NoiseWhiteBlackDiff(const GrayView& g) {
  std::array<std::int64_t, 256> histogram{};
  std::int64_t n = 0;
  for (int y = 0; y < g.height; y += 8) {
    const std::uint8_t* row = g.data + static_cast<std::size_t>(y) * g.stride;
    for (int x = 0; x + 1 < g.width; ++x) ++histogram[static_cast<std::size_t>(std::abs(row[x + 1] - row[x]))];
    n += std::max(0, g.width - 1);
  }
  std::int64_t below = 0;
  int median = 0;
  for (int k = 0; k < 256; ++k) {
    below += histogram[static_cast<std::size_t>(k)];
    if (2 * below >= n) {
      median = k;
      break;
    }
  }
  return std::clamp(static_cast<int>(std::lround(8.4 * median)), 5, 40);
}

struct Rect {
  int x0, y0, x1, y1;  // [x0, x1) x [y0, y1)
  bool Overlaps(const Rect& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
  bool Contains(const Eigen::Vector2d& p) const {
    return p.x() >= x0 && p.x() < x1 && p.y() >= y0 && p.y() < y1;
  }
};

}  // namespace

std::string TagFamilyName(TagFamily family) { return Entry(family).name; }

TagFamily ParseTagFamily(const std::string& name) {
  std::string names;
  for (const FamilyEntry& e : kFamilies) {
    if (name == e.name) return e.family;
    names += (names.empty() ? "" : ", ") + std::string(e.name);
  }
  ThrowInputError("tag family", "", "unknown family '" + name + "'; expected one of " + names);
}

std::string AprilTagDetectorOptions::Check() const {
  auto bad = [](double v) { return !std::isfinite(v); };
  bool known = false;
  for (const FamilyEntry& e : kFamilies) known = known || e.family == family;
  if (!known) return "family: unknown value " + std::to_string(static_cast<int>(family));
  if (bad(quad_decimate) || quad_decimate < 1.0 || quad_decimate > 16.0) {
    return "quad_decimate must be in [1, 16], found " + std::to_string(quad_decimate);
  }
  if (bad(quad_sigma) || quad_sigma < 0.0 || quad_sigma > 10.0) {
    return "quad_sigma must be in [0, 10], found " + std::to_string(quad_sigma);
  }
  if (bad(decode_sharpening) || decode_sharpening < 0.0 || decode_sharpening > 10.0) {
    return "decode_sharpening must be in [0, 10], found " + std::to_string(decode_sharpening);
  }
  if (nthreads < 1 || nthreads > 64) return "nthreads must be in [1, 64]";
  if (max_hamming < 0 || max_hamming > 3) return "max_hamming must be in [0, 3]";
  if (track_max_hamming < 0 || track_max_hamming > 2) return "track_max_hamming must be in [0, 2]";
  if (bad(min_decision_margin) || min_decision_margin < 0) return "min_decision_margin must be >= 0";
  if (bad(min_white_black_diff) || !(min_white_black_diff == 0 ||
                                     (min_white_black_diff >= 1 && min_white_black_diff <= 255))) {
    return "min_white_black_diff must be 0 (from the image's noise) or in [1, 255]";
  }
  if (refinement != CornerRefinement::kNone && refinement != CornerRefinement::kEdges &&
      refinement != CornerRefinement::kCornerSubPix) {
    return "refinement: unknown value";
  }
  const std::string e = edges.Check();
  if (!e.empty()) return "edges." + e;
  if (cornersubpix_half_window_px < 1 || cornersubpix_half_window_px > 10) {
    return "cornersubpix_half_window_px must be in [1, 10]";
  }
  if (bad(track_margin_fraction) || track_margin_fraction < 0 || track_margin_fraction > 10) {
    return "track_margin_fraction must be in [0, 10]";
  }
  if (bad(track_margin_px) || track_margin_px < 0 || track_margin_px > 1000) {
    return "track_margin_px must be in [0, 1000]";
  }
  if (bad(track_upsample_below_px) || track_upsample_below_px < 0 || track_upsample_below_px > 1000) {
    return "track_upsample_below_px must be in [0, 1000]";
  }
  return "";
}

// A family of some of `base`'s codes only, in the order of `ids` (its detections' ids index
// `ids`). It shares base's bit layout and name: `base` must outlive it. Freed by
// FreeSubsetFamily once no detector holds it.
apriltag_family_t* SubsetFamily(const apriltag_family_t& base, const std::vector<int>& ids) {
  auto* sub = static_cast<apriltag_family_t*>(std::calloc(1, sizeof(apriltag_family_t)));
  auto* codes = static_cast<std::uint64_t*>(std::calloc(ids.size(), sizeof(std::uint64_t)));
  MESHSTEER_CHECK(sub != nullptr && codes != nullptr);
  *sub = base;
  sub->impl = nullptr;
  sub->ncodes = static_cast<std::uint32_t>(ids.size());
  for (std::size_t k = 0; k < ids.size(); ++k) codes[k] = base.codes[ids[k]];
  sub->codes = codes;
  return sub;
}
void FreeSubsetFamily(apriltag_family_t* sub) {
  if (!sub) return;
  std::free(sub->codes);
  std::free(sub);
}

struct AprilTagDetector::Impl {
  AprilTagDetectorOptions options;
  const FamilyEntry* entry = nullptr;
  // One family object per detector: libapriltag keeps its decoding table inside the family.
  apriltag_family_t* family = nullptr;        // of `full`
  apriltag_family_t* track_family = nullptr;  // of `track`
  // Of `track` too, with track_max_hamming bits: the codes of track_ids only (ids indexing it).
  apriltag_family_t* track_subset = nullptr;
  std::vector<int> track_subset_ids;
  DetectorHandle full;   // full frame, options' decimation
  DetectorHandle track;  // tracking windows, no decimation
  cv::Mat gray_storage;
  cv::Mat upsampled_storage;
  int white_black_diff = 5;  // for the frame being searched (SetWhiteBlackDiff)

  void SetWhiteBlackDiff(const GrayView& g, TagDetectionResult* result) {
    white_black_diff = options.min_white_black_diff > 0
                           ? static_cast<int>(std::lround(options.min_white_black_diff))
                           : NoiseWhiteBlackDiff(g);
    result->min_white_black_diff = white_black_diff;
  }

  ~Impl() {
    // The detectors reference the families: remove them before they are destroyed.
    apriltag_detector_clear_families(full.td);
    apriltag_detector_clear_families(track.td);
    FreeSubsetFamily(track_subset);
    if (family) entry->destroy(family);
    if (track_family) entry->destroy(track_family);
  }

  int TrackBits() const {
    return track_subset ? std::max(options.max_hamming, options.track_max_hamming)
                        : options.max_hamming;
  }

  void Configure(apriltag_detector_t* td, apriltag_family_t* fam, double decimate, int bits) const {
    td->quad_decimate = static_cast<float>(decimate);
    td->quad_sigma = static_cast<float>(options.quad_sigma);
    td->refine_edges = options.refine_edges;
    td->decode_sharpening = options.decode_sharpening;
    td->nthreads = options.nthreads;
    td->debug = false;
    apriltag_detector_add_family_bits(td, fam, bits);
  }

  GrayView Gray(const ImageView& image) {
    CheckImageOrThrow(image, "AprilTagDetector", (1u << 1) | (1u << 3) | (1u << 4));
    if (image.channels == 1) {
      return GrayView{image.width, image.height, image.stride_bytes, image.data};
    }
    const cv::Mat colour(image.height, image.width, CV_8UC(image.channels),
                         const_cast<std::uint8_t*>(image.data), image.stride_bytes);
    cv::cvtColor(colour, gray_storage, image.channels == 3 ? cv::COLOR_BGR2GRAY : cv::COLOR_BGRA2GRAY);
    return GrayView{gray_storage.cols, gray_storage.rows, gray_storage.step[0], gray_storage.data};
  }

  // Runs libapriltag on a window of the grey image, at `upsample` times its resolution;
  // appends detections (full-image pixels).
  void Run(apriltag_detector_t* td, const GrayView& g, const Rect& r, std::vector<TagDetection>* out,
           int upsample, int max_hamming) {
    // libapriltag 3.3 crashes (apriltag_quad_thresh) on tiny images; no tag fits in them anyway.
    const double min_size = kMinSearchSizePx * std::max(1.0f, td->quad_decimate);
    if (r.x1 - r.x0 < min_size || r.y1 - r.y0 < min_size) return;
    std::uint8_t* window = const_cast<std::uint8_t*>(g.data) +
                           static_cast<std::size_t>(r.y0) * g.stride + static_cast<std::size_t>(r.x0);
    cv::Mat searched(r.y1 - r.y0, r.x1 - r.x0, CV_8UC1, window, g.stride);
    if (upsample > 1) {
      cv::resize(searched, upsampled_storage, cv::Size(), upsample, upsample, cv::INTER_LANCZOS4);
      searched = upsampled_storage;
    }
    image_u8_t im{searched.cols, searched.rows, static_cast<int32_t>(searched.step[0]), searched.data};
    td->qtp.min_white_black_diff = white_black_diff;
    const Detections dets(apriltag_detector_detect(td, &im));
    for (int i = 0; i < dets.size(); ++i) {
      const apriltag_detection_t* d = dets[i];
      if (d->hamming > max_hamming || d->decision_margin < options.min_decision_margin) continue;
      TagDetection t;
      t.id = d->family == track_subset ? track_subset_ids[static_cast<std::size_t>(d->id)] : d->id;
      t.hamming = d->hamming;
      t.decision_margin = d->decision_margin;
      // libapriltag: pixel centres at +0.5, so its coordinates scale with the upsampling.
      const Eigen::Vector2d offset(r.x0 - 0.5, r.y0 - 0.5);
      const double s = 1.0 / upsample;
      for (int k = 0; k < 4; ++k) {
        t.corners_px[static_cast<std::size_t>(k)] = s * Eigen::Vector2d(d->p[k][0], d->p[k][1]) + offset;
      }
      t.centre_px = s * Eigen::Vector2d(d->c[0], d->c[1]) + offset;
      out->push_back(t);
    }
  }

  void Refine(const GrayView& g, const Camera* camera, TagDetectionResult* result) const {
    const auto t0 = Clock::now();
    if (options.refinement == CornerRefinement::kEdges) {
      for (TagDetection& t : result->tags) {
        const QuadRefinement q = RefineQuadEdges(g, t.corners_px, family->width_at_border,
                                                 options.edges, camera);
        t.refined = q.ok;
        if (q.ok) {
          t.corners_px = q.corners_px;
          t.edge_rms_px = q.edge_rms_px;
          t.centre_px = DiagonalCentre(t.corners_px);
        } else {
          ++result->num_refine_failed;
        }
      }
    } else if (options.refinement == CornerRefinement::kCornerSubPix && !result->tags.empty()) {
      const cv::Mat gray(g.height, g.width, CV_8UC1, const_cast<std::uint8_t*>(g.data), g.stride);
      std::vector<cv::Point2f> pts;
      for (const TagDetection& t : result->tags) {
        for (const auto& c : t.corners_px) pts.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
      }
      const int h = options.cornersubpix_half_window_px;
      cv::cornerSubPix(gray, pts, cv::Size(h, h), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 1e-3));
      std::size_t j = 0;
      for (TagDetection& t : result->tags) {
        bool ok = true;
        std::array<Eigen::Vector2d, 4> c;
        for (int k = 0; k < 4; ++k, ++j) {
          c[static_cast<std::size_t>(k)] = Eigen::Vector2d(pts[j].x, pts[j].y);
          ok = ok && c[static_cast<std::size_t>(k)].allFinite() &&
               (c[static_cast<std::size_t>(k)] - t.corners_px[static_cast<std::size_t>(k)]).norm() <=
                   options.edges.max_corner_shift_px;
        }
        t.refined = ok;
        if (ok) {
          t.corners_px = c;
          t.centre_px = DiagonalCentre(c);
        } else {
          ++result->num_refine_failed;
        }
      }
    }
    result->refine_ms = MsSince(t0);
  }

  static void Sort(std::vector<TagDetection>* tags) {
    std::sort(tags->begin(), tags->end(), [](const TagDetection& a, const TagDetection& b) {
      if (a.id != b.id) return a.id < b.id;
      if (a.centre_px.x() != b.centre_px.x()) return a.centre_px.x() < b.centre_px.x();
      return a.centre_px.y() < b.centre_px.y();
    });
  }
};

AprilTagDetector::AprilTagDetector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
AprilTagDetector::~AprilTagDetector() = default;

std::unique_ptr<AprilTagDetector> AprilTagDetector::Create(const AprilTagDetectorOptions& options) {
  const std::string problem = options.Check();
  if (!problem.empty()) ThrowInputError("AprilTagDetectorOptions", "", problem);
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->entry = &Entry(options.family);
  impl->family = impl->entry->create();
  impl->track_family = impl->entry->create();
  MESHSTEER_CHECK(impl->family != nullptr && impl->track_family != nullptr);
  impl->Configure(impl->full.td, impl->family, options.quad_decimate, options.max_hamming);
  impl->Configure(impl->track.td, impl->track_family, 1.0, options.max_hamming);
  if (!options.track_ids.empty() && options.track_max_hamming > options.max_hamming) {
    std::vector<int> ids = options.track_ids;
    std::sort(ids.begin(), ids.end());
    ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
    for (int id : ids) {
      if (id < 0 || id >= static_cast<int>(impl->family->ncodes))
        ThrowInputError("AprilTagDetectorOptions", "track_ids",
                        "tag id " + std::to_string(id) + " is not in " +
                            TagFamilyName(options.family) + " (ids 0.." +
                            std::to_string(impl->family->ncodes - 1) + ")");
    }
    impl->track_subset_ids = ids;
    impl->track_subset = SubsetFamily(*impl->family, ids);
    impl->Configure(impl->track.td, impl->track_subset, 1.0, options.track_max_hamming);
  }
  return std::unique_ptr<AprilTagDetector>(new AprilTagDetector(std::move(impl)));
}

const AprilTagDetectorOptions& AprilTagDetector::options() const { return impl_->options; }

ImageView AprilTagDetector::Grey(const ImageView& image) {
  const GrayView g = impl_->Gray(image);
  return ImageView{g.width, g.height, 1, g.stride, g.data};
}

TagDetectionResult AprilTagDetector::Detect(const ImageView& image, const Camera* camera) {
  return DetectRows(image, 0, image.height, camera);
}

TagDetectionResult AprilTagDetector::DetectRows(const ImageView& image, int row_begin, int row_end,
                                                const Camera* camera,
                                                const std::vector<int>& skip_ids) {
  const GrayView g = impl_->Gray(image);
  TagDetectionResult result;
  const auto t0 = Clock::now();
  impl_->SetWhiteBlackDiff(g, &result);
  const Rect rows{0, std::clamp(row_begin, 0, g.height), g.width, std::clamp(row_end, 0, g.height)};
  if (rows.y1 > rows.y0) impl_->Run(impl_->full.td, g, rows, &result.tags, 1, impl_->options.max_hamming);
  if (!skip_ids.empty()) {
    result.tags.erase(std::remove_if(result.tags.begin(), result.tags.end(),
                                     [&](const TagDetection& t) {
                                       return std::find(skip_ids.begin(), skip_ids.end(), t.id) !=
                                              skip_ids.end();
                                     }),
                      result.tags.end());
  }
  result.detect_ms = MsSince(t0);
  result.num_regions = 1;
  impl_->Refine(g, camera, &result);
  Impl::Sort(&result.tags);
  return result;
}

TagDetectionResult AprilTagDetector::Track(const ImageView& image,
                                           const std::vector<TagPrediction>& predictions,
                                           const Camera* camera) {
  const GrayView g = impl_->Gray(image);
  TagDetectionResult result;
  // One window per prediction, grown, clipped; overlapping windows merged.
  std::vector<Rect> rects;
  std::vector<char> small;  // per window: holds a tag whose shortest side is below the threshold
  std::vector<std::pair<Rect, int>> accept;  // (grown window, id) per prediction
  for (const TagPrediction& p : predictions) {
    bool finite = true;
    for (const auto& c : p.corners_px) finite = finite && c.allFinite();
    if (!finite) ThrowInputError("AprilTagDetector::Track", "prediction", "non-finite corner");
    Eigen::Vector2d lo = p.corners_px[0], hi = p.corners_px[0];
    for (const auto& c : p.corners_px) {
      lo = lo.cwiseMin(c);
      hi = hi.cwiseMax(c);
    }
    const double size = (hi - lo).maxCoeff();
    const double grow = impl_->options.track_margin_fraction * size + impl_->options.track_margin_px;
    Rect r{static_cast<int>(std::floor(std::max(0.0, lo.x() - grow))),
           static_cast<int>(std::floor(std::max(0.0, lo.y() - grow))),
           static_cast<int>(std::ceil(std::min<double>(g.width, hi.x() + grow + 1))),
           static_cast<int>(std::ceil(std::min<double>(g.height, hi.y() + grow + 1)))};
    if (r.x1 - r.x0 < kMinSearchSizePx || r.y1 - r.y0 < kMinSearchSizePx) continue;  // outside
    accept.emplace_back(r, p.id);
    rects.push_back(r);
    double shortest = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 4; ++k)
      shortest = std::min(shortest, (p.corners_px[static_cast<std::size_t>((k + 1) % 4)] -
                                     p.corners_px[static_cast<std::size_t>(k)]).norm());
    small.push_back(shortest < impl_->options.track_upsample_below_px);
  }
  for (bool merged = true; merged;) {
    merged = false;
    for (std::size_t i = 0; i < rects.size() && !merged; ++i) {
      for (std::size_t j = i + 1; j < rects.size() && !merged; ++j) {
        if (rects[i].Overlaps(rects[j])) {
          rects[i] = Rect{std::min(rects[i].x0, rects[j].x0), std::min(rects[i].y0, rects[j].y0),
                          std::max(rects[i].x1, rects[j].x1), std::max(rects[i].y1, rects[j].y1)};
          rects.erase(rects.begin() + static_cast<std::ptrdiff_t>(j));
          small[i] = small[i] || small[j];
          small.erase(small.begin() + static_cast<std::ptrdiff_t>(j));
          merged = true;
        }
      }
    }
  }
  const auto t0 = Clock::now();
  impl_->SetWhiteBlackDiff(g, &result);
  std::vector<TagDetection> found;
  for (std::size_t i = 0; i < rects.size(); ++i)
    impl_->Run(impl_->track.td, g, rects[i], &found, small[i] ? 2 : 1, impl_->TrackBits());
  result.detect_ms = MsSince(t0);
  result.num_regions = static_cast<int>(rects.size());
  for (const TagDetection& t : found) {
    bool ok = false;
    // A window predicting an id takes that id with up to TrackBits() bits corrected; one
    // predicting any id takes any with max_hamming.
    for (const auto& [r, id] : accept)
      ok = ok || (r.Contains(t.centre_px) && (id < 0 ? t.hamming <= impl_->options.max_hamming
                                                     : id == t.id));
    if (!ok) continue;
    bool duplicate = false;
    for (TagDetection& k : result.tags) {
      const double size = (k.corners_px[0] - k.corners_px[2]).norm();
      if (k.id == t.id && (k.centre_px - t.centre_px).norm() < 0.5 * size) {
        duplicate = true;
        if (t.decision_margin > k.decision_margin) k = t;
      }
    }
    if (!duplicate) result.tags.push_back(t);
  }
  impl_->Refine(g, camera, &result);
  Impl::Sort(&result.tags);
  return result;
}

FrameObservations ToFrameObservations(const TagDetectionResult& result, CameraId camera,
                                      std::int64_t frame_index, double timestamp_s) {
  FrameObservations obs;
  obs.camera = camera;
  obs.frame_index = frame_index;
  obs.timestamp_s = timestamp_s;
  for (const TagDetection& t : result.tags) {
    obs.observations.push_back(Observation2D{MarkerId(t.id), t.centre_px, t.decision_margin});
  }
  return obs;
}

}  // namespace meshsteer::detect
