// Coloured-sphere (blob) markers: HSV thresholds per marker colour, connected components,
// size and roundness gating, coverage-weighted sub-pixel centroids.
//
// Centroid: pixels well inside the blob (the thresholded component eroded by 2 px) weigh 1,
// pixels in a 2 px band on both sides of its outline weigh their coverage
//   alpha = clamp((s - s_background) / (s_inside - s_background), 0, 1),
// where s is the pixel's colour score (its BGR value, minus its grey mean, projected on the
// marker colour's chroma direction), s_inside the mean score of interior pixels within 3 px
// and s_background the median score of a ring 3-4 px outside the outline. So the centroid is
// that of the silhouette, not of the brightness. But under a directional light the shading
// changes fastest just inside the silhouette, so s_inside (from 2-5 px inside) is too high on
// the shaded side and too low on the lit side, and the centroid moves towards the light (by
// ~0.17 px for 5-13 px spheres). So a shaded blob (interior scores spread by more than
// shading_spread) is instead unmixed: a band pixel is alpha * (marker colour at some unknown
// shade) + (1 - alpha) * background, the marker's score-to-grey ratio q (interior median) does
// not depend on its shade, hence
//   alpha = 1 - (q g - s) / (q g_bg - s_bg)      (g: the pixel's grey mean)
// with g_bg, s_bg from the nearest pixels 3 px outside the thresholded blob, outwards from its
// centre (averaged along that 1 px ring over 3 x 3). This needs a background brighter than
// min_unmix_contrast_dn (else the local interior reference is kept) and is off by (1 - alpha)
// times the relative difference between the background just outside the silhouette and the
// one behind it (a background edge there).
//
// Perspective (optional, with a camera): a sphere's silhouette is an ellipse whose centre lies
// radially outside the projection of the sphere's centre by about sin(theta) * A / pi in
// normalised coordinates (theta: angle off the optical axis, A: silhouette area, normalised
// units), up to ~0.1-0.3 px for 15 mm spheres at 1 m. With a camera the centroid is moved back
// by the exact offset for a sphere (no radius needed: A gives the angular radius).
#ifndef MESHSTEER_VISION_DETECT_COLOUR_MARKER_DETECTOR_H_
#define MESHSTEER_VISION_DETECT_COLOUR_MARKER_DETECTOR_H_

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/observations.h"
#include "core/image_view.h"

namespace meshsteer::detect {

// One marker colour. Hue in degrees (0 red, 60 yellow, 120 green, 180 cyan, 240 blue,
// 300 magenta); saturation and value in [0, 1] (HSV of the 8-bit BGR pixel).
struct ColourRange {
  int id = 0;                       // reported as the detection's colour_id / MarkerId
  std::string name;
  double hue_deg = 0.0;             // centre of the hue range, [0, 360)
  double hue_tolerance_deg = 20.0;  // accepted |hue - hue_deg| (wrapping), (0, 180]
  double min_saturation = 0.4;
  double min_value = 0.12;
  std::string Check() const;
};

struct ColourMarkerDetectorOptions {
  std::vector<ColourRange> colours;  // at least one
  double min_area_px = 8.0;          // thresholded pixels of a blob
  double max_area_px = 40000.0;
  double min_roundness = 0.6;        // sqrt(minor / major second moment), 1 = circle
  double min_fill = 0.6;             // area / (pi * a * b) of the moment ellipse, (0, 1]
  bool coverage_weighted = true;     // false: plain centroid of the thresholded pixels
  bool shading_unmixing = true;      // shaded blobs: coverage by unmixing (see above)
  double shading_spread = 0.1;       // relative spread of interior scores (10-90 %) above
                                     // which a blob counts as shaded
  double min_unmix_contrast_dn = 15.0;  // q g_bg - s_bg below this (dark ground): no unmixing
  bool perspective_correction = true;  // only with a camera
  // Colour fringes: a sphere's antialiased rim blends its colour with what is behind it, and the
  // blend can fall in another colour's hue window (magenta over brown skin reads red). A blob
  // smaller than this fraction of a blob of another colour that it touches (centroids closer
  // than the sum of their equivalent radii plus 1.5 px) is taken for such a fringe and dropped
  // (0: keep every blob). Two touching spheres of similar size are both kept; a sphere mostly
  // hidden behind another one is dropped too (its centroid would be that of a sliver).
  double max_fringe_area_ratio = 0.5;
  // A blob touching the image border is cut by it (a sphere partly outside the image): its
  // centroid is off by up to its radius. Dropped unless false.
  bool drop_clipped = true;
  std::string Check() const;
};

struct ColourMarkerDetection {
  int colour_id = 0;
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // OpenCV convention
  double area_px = 0.0;           // coverage-weighted area
  double roundness = 0.0;
  double perspective_offset_px = 0.0;  // size of the correction applied (0 without camera)
};

struct ColourMarkerResult {
  std::vector<ColourMarkerDetection> markers;  // sorted by colour_id, then area (largest first)
  int num_rejected_size = 0;
  int num_rejected_shape = 0;
  int num_rejected_fringe = 0;  // touching a larger blob of another colour (see the options)
  int num_rejected_clipped = 0;  // touching the image border
  double detect_ms = 0.0;
};

class ColourMarkerDetector {
 public:
  static std::unique_ptr<ColourMarkerDetector> Create(const ColourMarkerDetectorOptions& options);
  ~ColourMarkerDetector();
  ColourMarkerDetector(const ColourMarkerDetector&) = delete;
  ColourMarkerDetector& operator=(const ColourMarkerDetector&) = delete;

  // image: BGR or BGRA (InputError otherwise). camera: optional, for perspective correction.
  ColourMarkerResult Detect(const ImageView& image, const Camera* camera = nullptr);

  struct Impl;

 private:
  explicit ColourMarkerDetector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The centre offset of a sphere's silhouette (ellipse centre minus the projection of the
// sphere's centre), in normalised image coordinates, radial: exact for a sphere whose centre
// is at angle theta_rad off the optical axis and whose angular radius is alpha_rad.
double SphereSilhouetteOffset(double theta_rad, double alpha_rad);

// One Observation2D per blob: marker = colour id, quality = roundness, size_px = the radius of
// a disc of the blob's area.
FrameObservations ToFrameObservations(const ColourMarkerResult& result, CameraId camera,
                                      std::int64_t frame_index, double timestamp_s);

}  // namespace meshsteer::detect

#endif  // MESHSTEER_VISION_DETECT_COLOUR_MARKER_DETECTOR_H_
