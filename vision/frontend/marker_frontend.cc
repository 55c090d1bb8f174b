#include "vision/frontend/marker_frontend.h"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <map>
#include <mutex>
#include <thread>

#include "core/error.h"
#include "vision/detect/apriltag_detector.h"
#include "vision/detect/colour_marker_detector.h"
#include "vision/reconstruct/tag_centre.h"

namespace meshsteer::frontend {

std::string FrontEndOptions::Check() const {
  if (!(decimate >= 1.0)) return "decimate must be >= 1";
  if (max_hamming < 0 || max_hamming > 3) return "max_hamming must be 0..3";
  if (full_search_interval < 1) return "full_search_interval must be >= 1";
  if (full_search_slices < 1 || full_search_slices > 16) return "full_search_slices must be 1..16";
  if (slice_overlap_px < 0 || slice_overlap_px > 4096) return "slice_overlap_px must be 0..4096";
  if (full_search_slices > 1 && !tracking_mode)
    return "full_search_slices > 1 needs tracking_mode (without it every frame is searched whole)";
  if (full_search_slices > 1 && background_full_search)
    return "full_search_slices > 1 and background_full_search exclude each other";
  return triangulation.Check();
}

namespace {

using Corners = std::array<Eigen::Vector2d, 4>;

// One camera's background full-frame search (FrontEndOptions::background_full_search): a worker
// thread with its own detector, a copy of the frame it searches, and the last finished result.
class BackgroundSearch {
 public:
  BackgroundSearch(const detect::AprilTagDetectorOptions& options, const Camera* camera)
      : detector_(detect::AprilTagDetector::Create(options)), camera_(camera) {
    thread_ = std::thread([this] { Run(); });
  }
  ~BackgroundSearch() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }
  BackgroundSearch(const BackgroundSearch&) = delete;
  BackgroundSearch& operator=(const BackgroundSearch&) = delete;

  // Starts a search of a copy of `image` unless one is running; false if one is.
  bool Start(const ImageView& image) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (busy_) return false;
    const std::size_t row = static_cast<std::size_t>(image.width) * image.channels;
    pixels_.resize(row * image.height);
    for (int y = 0; y < image.height; ++y)
      std::memcpy(pixels_.data() + y * row, image.data + y * image.stride_bytes, row);
    view_ = ImageView{image.width, image.height, image.channels, row, pixels_.data()};
    busy_ = true;
    changed_.notify_all();
    return true;
  }
  // The finished search's result, once.
  std::optional<detect::TagDetectionResult> Take() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!result_) return std::nullopt;
    std::optional<detect::TagDetectionResult> r = std::move(result_);
    result_.reset();
    return r;
  }
  void Wait() {
    std::unique_lock<std::mutex> lock(mutex_);
    changed_.wait(lock, [this] { return !busy_; });
  }

 private:
  void Run() {
    // Below the camera threads: their windows come first. Best effort (may be refused).
    setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      changed_.wait(lock, [this] { return stop_ || busy_; });
      if (stop_) return;
      lock.unlock();
      std::optional<detect::TagDetectionResult> r;
      try {
        r = detector_->Detect(view_, camera_);
      } catch (const std::exception&) {
        // The frame was checked when it arrived; a failure here loses one search, nothing else.
      }
      lock.lock();
      result_ = std::move(r);
      busy_ = false;
      changed_.notify_all();
    }
  }

  std::unique_ptr<detect::AprilTagDetector> detector_;
  const Camera* camera_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<std::uint8_t> pixels_;
  ImageView view_;
  bool busy_ = false, stop_ = false;
  std::optional<detect::TagDetectionResult> result_;
  std::thread thread_;  // last: started after the members above exist
};

struct CameraState {
  std::unique_ptr<detect::AprilTagDetector> tags;
  std::unique_ptr<detect::ColourMarkerDetector> colours;
  CameraFrameResult result;
  CameraCounts counts;
  // Tracking mode: the spec tags of the last two frames (id -> corners).
  std::map<int, Corners> last, before_last;
  int frames_since_full = 0;
  std::unique_ptr<BackgroundSearch> background;
  int frames_since_background_start = 0;
  int next_slice = -1;  // sliced full searches: the band this frame searches (-1: no sweep)
};

}  // namespace

struct MarkerFrontEnd::Impl {
  CameraRig rig;
  reconstruct::TrackingSpec spec;
  FrontEndOptions options;
  std::vector<CameraState> cameras;
  std::optional<reconstruct::ColourMarkerTracker> colour_tracker;

  // Tracking mode: windows around the tags of the last frame, moved at constant velocity when
  // the tag was also seen the frame before.
  static std::vector<detect::TagPrediction> Predictions(const CameraState& s) {
    std::vector<detect::TagPrediction> predictions;
    for (const auto& [id, corners] : s.last) {
      detect::TagPrediction p;
      p.id = id;
      p.corners_px = corners;
      if (const auto it = s.before_last.find(id); it != s.before_last.end())
        for (int k = 0; k < 4; ++k) p.corners_px[k] += corners[k] - it->second[k];
      predictions.push_back(p);
    }
    return predictions;
  }

  int SpecTags(const detect::TagDetectionResult& found) const {
    int n = 0;
    for (const detect::TagDetection& t : found.tags) n += spec.FindTag(t.id) ? 1 : 0;
    return n;
  }

  // The last frame's spec tags that `found` lacks, searched in windows and added to it.
  void RecoverLost(const Camera& camera, const ImageView& image, const CameraState& s,
                   detect::TagDetectionResult* found) const {
    std::vector<detect::TagPrediction> lost;
    for (const detect::TagPrediction& p : Predictions(s)) {
      bool seen = false;
      for (const detect::TagDetection& t : found->tags) seen = seen || t.id == p.id;
      if (!seen) lost.push_back(p);
    }
    if (lost.empty()) return;
    for (const detect::TagDetection& t : s.tags->Track(image, lost, &camera).tags) {
      bool seen = false;
      for (const detect::TagDetection& k : found->tags) seen = seen || k.id == t.id;
      if (!seen) found->tags.push_back(t);
    }
  }

  // Sliced full searches: camera frame's band `slice` of the current sweep, rows [begin, end).
  std::pair<int, int> SliceRows(const CameraState& s, int height, int slice) const {
    double tallest = 0.0;
    for (const auto& [id, corners] : s.last) {
      double lo = corners[0].y(), hi = lo;
      for (const Eigen::Vector2d& p : corners) {
        lo = std::min(lo, p.y());
        hi = std::max(hi, p.y());
      }
      tallest = std::max(tallest, hi - lo);
    }
    const int overlap =
        std::max(options.slice_overlap_px, static_cast<int>(std::ceil(1.25 * tallest)));
    const int n = options.full_search_slices;
    const int begin = (slice * height) / n - overlap / 2;
    const int end = ((slice + 1) * height) / n + (overlap + 1) / 2;
    return {std::max(0, begin), std::min(height, end)};
  }

  // Tracking mode, sliced full searches: the windows, plus this frame's band of a sweep.
  detect::TagDetectionResult DetectSliced(const Camera& camera, const ImageView& image,
                                          bool scheduled, CameraState* s) {
    CameraFrameResult& r = s->result;
    detect::TagDetectionResult found;
    bool lost = s->last.empty();
    if (!s->last.empty()) {
      found = s->tags->Track(image, Predictions(*s), &camera);
      lost = SpecTags(found) < static_cast<int>(s->last.size());
    }
    if (s->next_slice < 0 && (scheduled || (options.full_search_on_loss && lost))) {
      s->next_slice = 0;
      s->frames_since_full = 0;
    } else {
      ++s->frames_since_full;
    }
    if (s->next_slice >= 0) {
      const auto [begin, end] = SliceRows(*s, image.height, s->next_slice);
      std::vector<int> known;
      for (const detect::TagDetection& t : found.tags) known.push_back(t.id);
      for (detect::TagDetection& t : s->tags->DetectRows(image, begin, end, &camera, known).tags)
        found.tags.push_back(std::move(t));
      r.search_slice = s->next_slice;
      if (++s->next_slice == options.full_search_slices) {
        s->next_slice = -1;
        ++s->counts.full_searches;
      }
    }
    return found;
  }

  void DetectTags(int c, const ImageView& frame, CameraState* s) {
    const Camera& camera = rig.cameras[c].camera;
    const ImageView image = s->tags->Grey(frame);  // converted once for all of its searches
    CameraFrameResult& r = s->result;
    detect::TagDetectionResult found;
    bool full = true;
    const bool first = s->counts.frames == 0;  // counted by Detect after this
    const bool scheduled = first || s->frames_since_full + 1 >= options.full_search_interval;
    if (s->background && !first) {
      full = false;
      // A finished search's new tags join the windows.
      if (std::optional<detect::TagDetectionResult> done = s->background->Take()) {
        ++s->counts.full_searches;
        for (const detect::TagDetection& t : done->tags) {
          if (!spec.FindTag(t.id) || s->last.count(t.id)) continue;
          s->last[t.id] = t.corners_px;
          s->before_last.erase(t.id);  // no velocity from an older sighting
          ++r.background_tags_added;
        }
      }
      bool search = scheduled || s->last.empty();
      if (!s->last.empty()) {
        found = s->tags->Track(image, Predictions(*s), &camera);
        search = search || (options.full_search_on_loss &&
                            SpecTags(found) < static_cast<int>(s->last.size()));
      }
      r.background_search_started = search && s->background->Start(image);
      s->frames_since_background_start =
          r.background_search_started ? 0 : s->frames_since_background_start + 1;
      // Starved (a loaded machine): the running search began full_search_interval frames ago or
      // more, so its tags would come stale; this frame is searched at once instead.
      if (search && !r.background_search_started &&
          s->frames_since_background_start >= options.full_search_interval) {
        found = s->tags->Detect(image, &camera);
        if (options.recover_lost_in_windows) RecoverLost(camera, image, *s, &found);
        full = true;
      }
      s->frames_since_full = r.background_search_started || full ? 0 : s->frames_since_full + 1;
    } else if (options.full_search_slices > 1 && !first) {
      found = DetectSliced(camera, image, scheduled, s);
      full = false;
    } else {
      if (options.tracking_mode && !scheduled && s->last.empty()) {
        // Nothing to track: search the whole frame now, or (full_search_on_loss == false) wait
        // for the next scheduled full search.
        full = options.full_search_on_loss;
      } else if (options.tracking_mode && !scheduled) {
        found = s->tags->Track(image, Predictions(*s), &camera);
        full = options.full_search_on_loss && SpecTags(found) < static_cast<int>(s->last.size());
      }
      if (full) {
        found = s->tags->Detect(image, &camera);
        if (options.recover_lost_in_windows) RecoverLost(camera, image, *s, &found);
      }
      s->frames_since_full = full ? 0 : s->frames_since_full + 1;
    }
    r.full_search = full;
    // Staggered schedules: camera c's second full search comes c * interval / cameras frames
    // later than camera 0's, so that the cameras take their full searches in turn.
    if (full && first && options.stagger_full_searches)
      s->frames_since_full = -(c * options.full_search_interval) / static_cast<int>(cameras.size());
    if (full) ++s->counts.full_searches;
    s->before_last = std::move(s->last);
    s->last.clear();
    for (const detect::TagDetection& t : found.tags) {
      const std::optional<int> m = spec.FindTag(t.id);
      if (!m) {
        ++s->counts.foreign_tags;
        continue;
      }
      const std::optional<Eigen::Vector2d> centre = reconstruct::TagCentrePx(camera, t.corners_px);
      r.observations.observations.push_back(
          Observation2D{MarkerId(*m), centre ? *centre : t.centre_px, t.decision_margin});
      r.tag_corners.push_back(t.corners_px);
      s->last[t.id] = t.corners_px;
    }
  }
};

MarkerFrontEnd::MarkerFrontEnd(const CameraRig& rig, const reconstruct::TrackingSpec& spec,
                               const Eigen::Matrix3Xd& reference_layout,
                               const FrontEndOptions& options)
    : impl_(std::make_unique<Impl>()) {
  if (const std::string why = options.Check(); !why.empty())
    ThrowInputError("", "front end options", why);
  if (rig.num_cameras() < 1) ThrowInputError("", "rig", "the rig has no camera");
  impl_->rig = rig;
  impl_->spec = spec;
  impl_->options = options;
  impl_->cameras.resize(rig.num_cameras());
  if (spec.spheres()) {
    detect::ColourMarkerDetectorOptions colour_options;
    for (int c = 0; c < spec.num_colours(); ++c) {
      detect::ColourRange range;
      range.id = c;
      range.name = spec.ColourName(c);
      range.hue_deg = spec.ColourHue(c);
      range.hue_tolerance_deg = spec.ColourTolerance(c);
      colour_options.colours.push_back(range);
    }
    std::vector<int> marker_colour;
    for (const reconstruct::TrackedMarker& m : spec.markers) marker_colour.push_back(m.colour_id);
    reconstruct::ColourTrackerOptions tracker_options;
    tracker_options.triangulation = options.triangulation;
    tracker_options.sphere_radius_m = spec.sphere_radius_m;
    impl_->colour_tracker.emplace(rig, marker_colour, reference_layout, tracker_options);
    for (CameraState& s : impl_->cameras)
      s.colours = detect::ColourMarkerDetector::Create(colour_options);
  } else {
    detect::AprilTagDetectorOptions det;
    det.family = detect::ParseTagFamily(
        !options.family.empty() ? options.family
                                : (spec.tag_family.empty() ? "tag36h11" : spec.tag_family));
    det.quad_decimate = options.decimate;
    det.max_hamming = options.max_hamming;
    // Windows correct a second bit of the spec's tags (detect::AprilTagDetectorOptions).
    for (const reconstruct::TrackedMarker& m : spec.markers)
      if (m.tag_id >= 0) det.track_ids.push_back(m.tag_id);
    for (int c = 0; c < rig.num_cameras(); ++c) {
      CameraState& s = impl_->cameras[c];
      s.tags = detect::AprilTagDetector::Create(det);
      if (options.tracking_mode && options.background_full_search)
        s.background = std::make_unique<BackgroundSearch>(det, &impl_->rig.cameras[c].camera);
    }
  }
}

MarkerFrontEnd::~MarkerFrontEnd() = default;

int MarkerFrontEnd::num_cameras() const { return impl_->rig.num_cameras(); }
int MarkerFrontEnd::num_markers() const { return static_cast<int>(impl_->spec.markers.size()); }
const CameraRig& MarkerFrontEnd::rig() const { return impl_->rig; }
const reconstruct::TrackingSpec& MarkerFrontEnd::spec() const { return impl_->spec; }

const CameraFrameResult& MarkerFrontEnd::Detect(int camera, const ImageView& image,
                                                std::int64_t frame_index, double timestamp_s) {
  MESHSTEER_CHECK(camera >= 0 && camera < num_cameras());
  CameraState& s = impl_->cameras[camera];
  const RigCamera& rc = impl_->rig.cameras[camera];
  if (image.width != rc.camera.width_px() || image.height != rc.camera.height_px())
    ThrowInputError("", "camera " + rc.name,
                    "a frame of " + std::to_string(image.width) + "x" +
                        std::to_string(image.height) + " arrived, but the rig camera is calibrated for " +
                        std::to_string(rc.camera.width_px()) + "x" +
                        std::to_string(rc.camera.height_px()));
  const auto start = std::chrono::steady_clock::now();
  CameraFrameResult& r = s.result;
  r = CameraFrameResult();
  r.has_frame = true;
  if (s.colours) {
    const detect::ColourMarkerResult found = s.colours->Detect(image, &rc.camera);
    r.observations = detect::ToFrameObservations(found, CameraId(camera), frame_index, timestamp_s);
  } else {
    r.observations.camera = CameraId(camera);
    r.observations.frame_index = frame_index;
    r.observations.timestamp_s = timestamp_s;
    impl_->DetectTags(camera, image, &s);
  }
  r.detect_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ++s.counts.frames;
  s.counts.detections += static_cast<std::int64_t>(r.observations.observations.size());
  s.counts.detect_ms += r.detect_ms;
  return r;
}

void MarkerFrontEnd::Skip(int camera) {
  MESHSTEER_CHECK(camera >= 0 && camera < num_cameras());
  impl_->cameras[camera].result = CameraFrameResult();
}

const CameraFrameResult& MarkerFrontEnd::last(int camera) const {
  MESHSTEER_CHECK(camera >= 0 && camera < num_cameras());
  return impl_->cameras[camera].result;
}

void MarkerFrontEnd::WaitForBackgroundSearches() {
  for (CameraState& s : impl_->cameras)
    if (s.background) s.background->Wait();
}

reconstruct::FrameTriangulation MarkerFrontEnd::Reconstruct(double dt_s) {
  std::vector<FrameObservations> per_camera;
  for (const CameraState& s : impl_->cameras)
    if (s.result.has_frame) per_camera.push_back(s.result.observations);
  return Reconstruct(per_camera, dt_s);
}

reconstruct::FrameTriangulation MarkerFrontEnd::Reconstruct(
    const std::vector<FrameObservations>& per_camera, double dt_s) {
  if (impl_->colour_tracker) return impl_->colour_tracker->Track(per_camera, dt_s);
  return reconstruct::TriangulateFrame(impl_->rig, per_camera, num_markers(),
                                       impl_->options.triangulation);
}

const CameraCounts& MarkerFrontEnd::counts(int camera) const {
  MESHSTEER_CHECK(camera >= 0 && camera < num_cameras());
  return impl_->cameras[camera].counts;
}

const reconstruct::ColourMarkerTracker* MarkerFrontEnd::colour_tracker() const {
  return impl_->colour_tracker ? &*impl_->colour_tracker : nullptr;
}

std::string SizeMismatch(const CameraRig& rig, int camera, int width, int height,
                         const std::string& rig_path) {
  const RigCamera& rc = rig.cameras[camera];
  if (width == rc.camera.width_px() && height == rc.camera.height_px()) return "";
  return "the video is " + std::to_string(width) + "x" + std::to_string(height) +
         " but rig camera '" + rc.name + "' (" + rig_path + ") is calibrated for " +
         std::to_string(rc.camera.width_px()) + "x" + std::to_string(rc.camera.height_px());
}

}  // namespace meshsteer::frontend
