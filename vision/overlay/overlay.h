// Overlay videos (issue 6, `meshsteer track ... --overlay DIR`): each camera frame with what the
// tracker made of it drawn on top, for a person to check the result by eye.
//
//   OverlayWriter writer(dir);                                  // once
//   for each frame, for each camera c:                          // any thread
//     OverlayImage img = DrawOverlay({}, frame.view(), rig.cameras[c], observations[c],
//                                    triangulation.markers, marker_names,
//                                    OverlayHeader(rig.cameras[c].name, frame.index,
//                                                  frame.timestamp_s));
//     if (std::string why = writer.Write(rig.cameras[c].name, img.view()); !why.empty()) Warn(why);
//   OverlayWriterSummary s = writer.Close();                    // DIR/<camera>_overlay.avi
//
// What is drawn (colours are BGR, saturated so that they stand out on grey and colour images):
//   detection        green ring around the observed pixel, the marker's name beside it, and the
//                    tag's outline when corners are given;
//   2D only          orange ring (instead of green): this camera saw the marker but it has no
//                    valid 3D point in this frame (seen by fewer than 2 cameras, or rejected);
//   reprojection     magenta cross at each valid 3D marker projected into this camera;
//   residual         yellow line from a detection to the reprojection of the same marker
//                    (optionally magnified: OverlayOptions::residual_scale);
//   header + legend  a dark band at the top: the header text, then counts and the residual.
// A valid 3D marker that this camera did not detect is a magenta cross with its name (no ring).
// Sizes (rings, lines, text) scale with the image's smaller side (720 px = scale 1).
//
// OpenCV stays private: images cross as ImageView, results are owned BGR byte vectors.
#ifndef MESHSTEER_VISION_OVERLAY_OVERLAY_H_
#define MESHSTEER_VISION_OVERLAY_OVERLAY_H_

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/camera_rig.h"
#include "core/ids.h"
#include "core/image_view.h"
#include "core/observations.h"

namespace meshsteer::overlay {

// The colours of the overlay, BGR.
struct Bgr {
  std::uint8_t b = 0, g = 0, r = 0;
  friend bool operator==(const Bgr& x, const Bgr& y) {
    return x.b == y.b && x.g == y.g && x.r == y.r;
  }
  friend bool operator!=(const Bgr& x, const Bgr& y) { return !(x == y); }
};
inline constexpr Bgr kDetectionColour{0, 255, 0};         // green
inline constexpr Bgr kUntriangulatedColour{0, 140, 255};  // orange
inline constexpr Bgr kReprojectionColour{255, 0, 255};    // magenta
inline constexpr Bgr kResidualColour{0, 255, 255};        // yellow

struct OverlayOptions {
  // The residual line goes from the detection d to d + residual_scale * (reprojection - d)
  // (> 0; 1 = to the cross itself; e.g. 10 makes sub-pixel residuals visible).
  double residual_scale = 1.0;
  // Ring radius and cross half-size in pixels; 0 = automatic (10 px at 720 px, at least 5).
  int marker_radius_px = 0;
  bool draw_names = true;   // marker names beside rings and crosses
  bool draw_legend = true;  // the header band

  std::string Check() const;  // empty if valid, else what is wrong (names the field)
};

// A detected tag's outline: corners in the image (pixels, OpenCV convention, any winding).
struct TagOutline {
  MarkerId marker;
  std::array<Eigen::Vector2d, 4> corners_px;
};

// Counts of what was drawn.
struct OverlayStats {
  int detections = 0;      // observations (rings), green + orange
  int untriangulated = 0;  // of them, orange: no valid 3D point of that marker
  int reprojected = 0;     // valid 3D markers in front of the camera projecting into the image
  int residuals = 0;       // detections with a reprojection of the same marker (yellow lines)
  double mean_residual_px = 0.0;  // over those; 0 if none
  double max_residual_px = 0.0;
};

// An overlay frame: BGR, rows width * 3 bytes apart, the size of the input frame.
struct OverlayImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> bgr;
  OverlayStats stats;
  int marker_radius_px = 0;  // the ring radius / cross half-size used

  ImageView view() const {
    return ImageView{width, height, 3, static_cast<std::size_t>(width) * 3, bgr.data()};
  }
  Bgr at(int x, int y) const;  // MESHSTEER_CHECK inside the image
};

// "cam0  frame 12  0.400 s" (frame_index 0-based, shown 0-based as in FrameObservations).
std::string OverlayHeader(const std::string& camera_name, std::int64_t frame_index,
                          double timestamp_s);

// Draws one camera's frame with its detections and the frame's 3D markers.
//   frame         grey, BGR or BGRA; its size must be the camera's calibrated size;
//   camera        the rig camera that took it (intrinsics + cam_from_world) for reprojection;
//   observations  this camera's 2D observations of the frame; Observation2D::marker indexes
//                 `markers` and `marker_names`;
//   markers       the frame's 3D markers (world, metres): column m = marker m, valid[m] says if
//                 it is there. With no columns (no 3D at all) every detection is green and
//                 nothing is reprojected; otherwise a detection of a marker that is not valid is
//                 orange;
//   marker_names  names by marker index; a marker without one is labelled "#<index>";
//   header        the first legend line (e.g. OverlayHeader(...));
//   tags          optional tag outlines to draw (e.g. AprilTag corners).
// InputError (core/error.h) for an unusable image, a frame whose size is not the camera's,
// invalid options or a MarkerFrame whose valid has not one entry per column.
OverlayImage DrawOverlay(const OverlayOptions& options, const ImageView& frame,
                         const RigCamera& camera, const FrameObservations& observations,
                         const MarkerFrame& markers, const std::vector<std::string>& marker_names,
                         const std::string& header, const std::vector<TagOutline>& tags = {});

struct OverlayWriterOptions {
  // Frames wider than this are scaled down (aspect kept) before encoding; 0 = never.
  int max_width = 1280;
  int jpeg_quality = 85;  // 1..100
  double rate_hz = 30.0;  // frame rate written in the AVI header (> 0)

  std::string Check() const;  // empty if valid, else what is wrong (names the field)
};

// One video written by OverlayWriter.
struct OverlayVideo {
  std::string camera_name;
  std::string path;
  int width = 0, height = 0;  // as written (after any downscale)
  std::int64_t frames = 0;
  std::string error;  // "" or the first write error (the file is readable up to it)
};

struct OverlayWriterSummary {
  std::vector<OverlayVideo> videos;  // in the order the cameras first appeared
  std::int64_t frames = 0;           // over all videos
  bool ok() const;                   // no video had an error
  std::string Message() const;       // one line per video: "PATH: N frames, WxH[, error]"
};

// Writes DIR/<camera name>_overlay.avi per camera: Motion-JPEG AVI through capture::AviWriter,
// readable at every moment (a run cut short leaves valid videos of the frames so far).
// Existing files of the same names are replaced. Characters of the camera name other than
// letters, digits, '-', '_' and '.' become '_' in the file name ("/dev/video0" ->
// "_dev_video0_overlay.avi").
// Thread-safe: Write may be called from several threads at once (frames of one camera are
// written in the order of the calls).
class OverlayWriter {
 public:
  // Creates DIR and its parents if needed. InputError naming DIR if it cannot be created, is
  // not a folder, or the options are invalid.
  explicit OverlayWriter(const std::string& dir, const OverlayWriterOptions& options = {});
  ~OverlayWriter();  // Close()s, ignoring errors
  OverlayWriter(const OverlayWriter&) = delete;
  OverlayWriter& operator=(const OverlayWriter&) = delete;

  // Appends a frame (grey, BGR or BGRA) to the camera's video; the first frame of a camera
  // fixes its size. InputError for an unusable image, a frame whose size differs from the
  // camera's first frame, a camera name that makes an empty file name or that maps to the same
  // file as another camera's, a file that cannot be created, or a call after Close().
  // Returns "" or why the frame could not be appended (disk full, 4 GB AVI limit); after such an
  // error the camera's later frames are dropped and the error is in the summary.
  std::string Write(const std::string& camera_name, const ImageView& image);

  // Finishes every video (AVI index) and says what was written. Idempotent.
  OverlayWriterSummary Close();

  const std::string& dir() const { return dir_; }

 private:
  struct Video;
  Video* FindOrOpen(const std::string& camera_name, const ImageView& image);

  std::string dir_;
  OverlayWriterOptions options_;
  std::mutex mutex_;  // guards videos_, order_, closed_, summary_
  std::map<std::string, std::unique_ptr<Video>> videos_;  // by camera name
  std::vector<Video*> order_;
  bool closed_ = false;
  OverlayWriterSummary summary_;
};

}  // namespace meshsteer::overlay

#endif  // MESHSTEER_VISION_OVERLAY_OVERLAY_H_
