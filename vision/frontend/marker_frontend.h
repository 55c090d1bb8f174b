// The per-frame marker front end shared by `meshsteer track`, `run` and `live` (issue 6):
// one camera frame -> its 2D marker observations (AprilTag or colour detection), then all the
// cameras' observations of one time step -> 3D markers (triangulation, or the colour tracker's
// identities across cameras and time).
//
//   MarkerFrontEnd fe(rig, spec, layout, options);
//   for each time step:
//     for each camera c (each on its own thread if wanted): fe.Detect(c, frame) or fe.Skip(c)
//     FrameTriangulation t = fe.Reconstruct(dt_s);
//
// Detect() of different cameras may run at the same time on different threads; Reconstruct()
// must not overlap with any Detect(). Nothing grows with the take's length: the front end keeps
// one frame's observations per camera (memory bounded by design).
#ifndef MESHSTEER_VISION_FRONTEND_MARKER_FRONTEND_H_
#define MESHSTEER_VISION_FRONTEND_MARKER_FRONTEND_H_

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera_rig.h"
#include "core/image_view.h"
#include "core/observations.h"
#include "vision/reconstruct/colour_tracker.h"
#include "vision/reconstruct/tracking_spec.h"
#include "vision/reconstruct/triangulate.h"

namespace meshsteer::frontend {

struct FrontEndOptions {
  std::string family;          // tag family; empty = the spec's, else tag36h11
  double decimate = 1.0;       // libapriltag quad_decimate for full-frame searches
  int max_hamming = 1;
  reconstruct::TriangulationOptions triangulation;
  // AprilTag tracking mode: after a full-frame search, the next frames search only windows around
  // the tags found in the previous frame, at full resolution (vision/detect/apriltag_detector.h);
  // a full frame is searched again every `full_search_interval` frames and, with
  // full_search_on_loss, whenever the windows found fewer spec tags than the frame before (a tag
  // lost or a new one may appear) or there is no tag to track. Without it a lost tag, or a tag
  // turning into view, waits for the next scheduled full search: the cost of a frame is then
  // bounded (live's latency budget), at the price of up to full_search_interval - 1 frames of
  // delay before such a tag is seen.
  bool tracking_mode = false;
  int full_search_interval = 10;
  bool full_search_on_loss = true;
  // The cameras' scheduled full searches in turn (camera c's shifted by c * interval / cameras
  // frames), not all in the same frame: a frame set's cost is then nearly the same every frame.
  bool stagger_full_searches = false;
  // Tracking mode: the full-frame searches run in the background instead, on a copy of the
  // frame, one worker thread per camera at a lower priority (nice +10). Detect() then returns
  // the windows' detections at once, so a frame never waits for a full search (live's latency):
  // the tags the search found that the windows do not track yet enter the windows of the first
  // frame after it finished, a frame or two later than a blocking search would see them. A
  // camera's first frame is still searched whole at once; with nothing to track, or (with
  // full_search_on_loss) a tag lost, a new search starts as soon as the worker is free. When
  // the worker is starved (a loaded machine: its search began full_search_interval frames ago
  // or more and has not finished), a search that is due runs at once in Detect(), as without
  // this option. The results depend on timing; WaitForBackgroundSearches() makes them
  // repeatable.
  bool background_full_search = false;
  // Tracking mode with blocking searches: a full search is spread over `full_search_slices`
  // consecutive frames (a sweep), each of which searches, besides the windows, one horizontal
  // band of the frame: 1/slices of its rows plus an overlap with the next band of
  // slice_overlap_px, or 1.25 x the tallest tag the camera tracked in the last frame if that is
  // more (a tag lies wholly inside some band if it is no taller than the overlap). A frame then
  // costs a slice instead of a whole frame (live's latency), and a tag a slice finds is used in
  // its own frame; the price is a tag turning into view being seen up to slices - 1 frames
  // later, plus the overlap's rows searched twice. A sweep starts whenever a full search would
  // (on schedule, or with full_search_on_loss on a loss or nothing to track) and none is running;
  // a camera's first frame is still searched whole. 1 = whole frames, as before.
  int full_search_slices = 1;
  int slice_overlap_px = 48;
  // After a blocking full search (every frame without tracking_mode), the last frame's tags
  // that it missed are searched in windows around their predicted corners (small tags' at
  // twice the resolution, detect::AprilTagDetectorOptions::track_upsample_below_px): a tag that
  // turns away or shrinks stays tracked for longer than the full search alone can find it.
  bool recover_lost_in_windows = true;

  std::string Check() const;  // empty if valid, else what is wrong
};

// One camera's result for one frame.
struct CameraFrameResult {
  bool has_frame = false;
  FrameObservations observations;  // marker = spec index
  // Tags: the corners of each observation (same order as observations); empty for colour blobs.
  std::vector<std::array<Eigen::Vector2d, 4>> tag_corners;
  bool full_search = true;         // tags: the whole frame was searched (not tracking windows)
  int search_slice = -1;           // tags: the band of a sliced full search searched (-1: none)
  bool background_search_started = false;  // tags: a background full search of this frame began
  int background_tags_added = 0;   // tags: windows opened from a finished background search
  double detect_ms = 0.0;
};

// Per camera over the whole run.
struct CameraCounts {
  std::int64_t frames = 0;
  std::int64_t detections = 0;    // detections of spec markers (tags or blobs)
  std::int64_t foreign_tags = 0;  // tags whose id the spec does not name
  std::int64_t full_searches = 0; // tags: frames searched whole (the rest: tracking windows),
                                  // background searches counted when they finish, sliced ones
                                  // when their last band is searched
  double detect_ms = 0.0;         // total
};

class MarkerFrontEnd {
 public:
  // reference_layout: 3 x M marker layout for telling same-coloured markers apart (colour specs;
  // may be empty when every colour is unique). InputError for bad options or a layout that
  // cannot label the spec's markers.
  MarkerFrontEnd(const CameraRig& rig, const reconstruct::TrackingSpec& spec,
                 const Eigen::Matrix3Xd& reference_layout, const FrontEndOptions& options);
  ~MarkerFrontEnd();
  MarkerFrontEnd(const MarkerFrontEnd&) = delete;
  MarkerFrontEnd& operator=(const MarkerFrontEnd&) = delete;

  int num_cameras() const;
  int num_markers() const;
  const CameraRig& rig() const;
  const reconstruct::TrackingSpec& spec() const;

  // Detects the markers of camera `camera`'s frame (grey/BGR/BGRA). InputError when the image
  // size is not the rig camera's.
  const CameraFrameResult& Detect(int camera, const ImageView& image, std::int64_t frame_index,
                                  double timestamp_s);
  // The camera delivered no frame for this time step.
  void Skip(int camera);
  const CameraFrameResult& last(int camera) const;
  // Blocks until no background full search is running (background_full_search); a finished
  // search's tags enter the windows at that camera's next Detect().
  void WaitForBackgroundSearches();

  // The 3D markers of this time step from the cameras' last Detect() (not Skip()); dt_s is the
  // time since the previous step (the colour tracker's prediction).
  reconstruct::FrameTriangulation Reconstruct(double dt_s);
  // The same from observations the caller gathered (e.g. copied from Detect() results on camera
  // threads and matched by timestamp): one entry per camera that delivered a frame.
  reconstruct::FrameTriangulation Reconstruct(const std::vector<FrameObservations>& per_camera,
                                              double dt_s);

  const CameraCounts& counts(int camera) const;
  // Colour specs only (else nullptr).
  const reconstruct::ColourMarkerTracker* colour_tracker() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Empty if a video of width x height matches rig camera `camera`'s calibration, else what is
// wrong ("the video is WxH but rig camera 'cam0' (RIG_PATH) is calibrated for ...").
std::string SizeMismatch(const CameraRig& rig, int camera, int width, int height,
                         const std::string& rig_path);

}  // namespace meshsteer::frontend

#endif  // MESHSTEER_VISION_FRONTEND_MARKER_FRONTEND_H_
