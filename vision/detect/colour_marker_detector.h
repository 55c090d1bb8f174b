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
// one behind it. Where a background edge runs along the silhouette (a floor-wall line just
// under a sphere), the ring outwards lies across the edge; so with background_choice the ring
// pixels along the 8 compass directions are tried too, and the one taken whose colour makes
// the pixel's colour a blend a m + b bg (m the marker's colour direction, a, b >= 0) with a
// residual smaller than the outward one's by background_choice_margin times the blob's median
// outward residual (the noise), and by background_choice_min_dn at least.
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

// Partly hidden spheres: a sphere whose silhouette is cut by something in front of it (or whose
// shaded side falls below the colour thresholds) gives a blob that is only part of its
// silhouette, and the blob's centroid lies towards the visible part, by up to the radius. A
// sphere's silhouette is seen along a circular cone of rays around the ray to its centre (in
// pixels an ellipse, elongated radially off the optical axis, and distorted by the lens). The
// part of the blob's outline that is the sphere's own silhouette lies on that cone; the rest
// (the occluder's edge, the shaded side's threshold line) lies inside it. FitOccludedSphere
// finds the cone from the outline's viewing rays: RANSAC over triples of rays (three points on
// the unit sphere span one circle, the plane through them) for the cone with the most rays on
// it (within the tolerance) and the fewest outside it, then a total-least-squares plane fit to
// those rays. Its axis is the ray to the sphere's centre, exactly (no perspective correction).
struct OccludedSphereOptions {
  int iterations = 200;
  double inlier_tolerance_px = 0.75;   // (an angle of this over fx)
  double min_radius_px = 3.0;          // smaller blobs keep their centroid
  double max_radius_ratio = 2.5;       // silhouette radius over the blob's equivalent radius
  double min_arc_deg = 160.0;          // angular extent of the outline points on the cone
  double min_inlier_fraction = 0.5;    // of the outline points
  double max_outside_fraction = 0.05;  // outline points outside the cone
};

struct OccludedSphereFit {
  bool ok = false;  // the options' conditions hold
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // unit ray to the sphere's centre
  double angle_rad = 0.0;                           // the cone's half angle
  double arc_deg = 0.0;
  double inlier_fraction = 0.0, outside_fraction = 0.0;
};

// rays: unit viewing rays (camera coordinates) of points on a blob's outline; tolerance_rad:
// the inlier band; cones with a half angle outside [min_angle_rad, max_angle_rad] are not tried.
OccludedSphereFit FitOccludedSphere(const std::vector<Eigen::Vector3d>& rays, double tolerance_rad,
                                    double min_angle_rad, double max_angle_rad,
                                    const OccludedSphereOptions& options = {});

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
  bool background_choice = true;       // unmixing: the background behind a pixel chosen by colour (above)
  double background_choice_margin = 8.0;  // times the median outward residual, >= 0
  double background_choice_min_dn = 2.0;  // and at least this residual (DN), >= 0
  bool perspective_correction = true;  // only with a camera
  // Colour fringes: a sphere's antialiased rim blends its colour with what is behind it, and the
  // blend can fall in another colour's hue window (magenta over brown skin reads red). A blob
  // smaller than this fraction of a blob of another colour that it touches (centroids closer
  // than the sum of their equivalent radii plus 1.5 px) is taken for such a fringe and dropped
  // (0: keep every blob). Two touching spheres of similar size are both kept; a sphere mostly
  // hidden behind another one is dropped too (its centroid would be that of a sliver).
  double max_fringe_area_ratio = 0.5;
  // A blob touching the image border is cut by it (a sphere partly outside the image): its
  // centroid is off by up to its radius. Dropped unless false; with a camera and the fit below
  // on, it is kept when its outline off the border lies on a sphere's silhouette cone (placed
  // there, circle_fit; the shape gates do not apply to it, the cut makes it unround).
  bool drop_clipped = true;
  // With a camera: a blob less than max_visible_fraction of the silhouette that
  // FitOccludedSphere finds on its outline (crack points: midpoints between a blob pixel and a
  // 4-neighbour outside it) is a partly hidden sphere, placed at the cone's axis, its radius
  // that of the silhouette (0: off).
  double max_visible_fraction = 0.85;
  OccludedSphereOptions occluded_sphere;
  std::string Check() const;
};

struct ColourMarkerDetection {
  int colour_id = 0;
  Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();  // OpenCV convention
  double area_px = 0.0;           // coverage-weighted area
  double roundness = 0.0;
  double perspective_offset_px = 0.0;  // size of the correction applied (0 without camera)
  // The sphere's silhouette radius: that of a disc of the fitted silhouette's area for a partly
  // hidden sphere (circle_fit), else that of a disc of area_px.
  double radius_px = 0.0;
  bool circle_fit = false;
};

struct ColourMarkerResult {
  std::vector<ColourMarkerDetection> markers;  // sorted by colour_id, then area (largest first)
  int num_rejected_size = 0;
  int num_rejected_shape = 0;
  int num_rejected_fringe = 0;  // touching a larger blob of another colour (see the options)
  int num_rejected_clipped = 0;  // touching the image border
  int num_circle_fits = 0;       // partly hidden spheres placed by their outline's silhouette cone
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

// One Observation2D per blob: marker = colour id, quality = roundness, size_px = radius_px.
FrameObservations ToFrameObservations(const ColourMarkerResult& result, CameraId camera,
                                      std::int64_t frame_index, double timestamp_s);

}  // namespace meshsteer::detect

#endif  // MESHSTEER_VISION_DETECT_COLOUR_MARKER_DETECTOR_H_
