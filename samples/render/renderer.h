// Software renderer of synthetic webcam images with exact 2D ground truth.
//
// How an image is made (per camera, per frame):
//  1. The foreground (meshes, marker cards and spheres, boards) is rasterised into an
//     undistorted pinhole image with the camera's fx, fy, supersampled `supersampling` times
//     (a z-buffer resolves occlusion; an object-id buffer records what is seen at each sample).
//     Supersample (i, j) has its centre at pinhole pixel ((i + 0.5) / s - 0.5, (j + 0.5) / s - 0.5).
//     Textures (tags, boards) are box-filtered exactly over each sample's footprint (summed-area
//     tables), sphere silhouettes get analytic coverage, mesh edges are point sampled.
//  2. The supersamples are averaged s x s into the pinhole image (premultiplied colour + alpha).
//     Pinhole cameras: a Gaussian blur is applied to this image, the optical blur less what
//     step 3 adds.
//  3. Each output (distorted) pixel looks up its undistorted ray, computed once per camera with
//     Camera::Unproject, samples the pinhole image and composites it over the background (a
//     room: textured floor y = 0 and walls, ray-cast once per camera). Pinhole cameras (and
//     blur under 0.6 px): quadratic B-spline weights (3 x 3 pixels; exact centroid and the same
//     variance, 1/4 px^2, at every sub-pixel phase, so an edge's blur does not change along it
//     as the distortion moves the phase). Distorted cameras: a Gaussian footprint of the whole
//     optical blur in output pixels, mapped into the pinhole image by the local Jacobian (an
//     output pixel spans up to ~2 pinhole pixels near a barrel image's corners, where a blur
//     fixed in pinhole pixels undersampled it), centroid on the ray.
//  4. Image effects (effects.h), then 8-bit quantisation and optional JPEG.
//
// Ground truth: pixel = Camera::Project(cam_from_world * X), OpenCV convention (pixel centres
// at integer coordinates). AprilTag detections use centres at (0.5, 0.5): subtract 0.5 px from
// apriltag's corners before comparing (verified in renderer_test.cc).
//
// Not thread-safe (a Renderer owns its scratch buffers): use one Renderer per thread.
#ifndef MESHSTEER_SAMPLES_RENDER_RENDERER_H_
#define MESHSTEER_SAMPLES_RENDER_RENDERER_H_

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "core/camera_rig.h"
#include "samples/render/effects.h"
#include "samples/render/image.h"
#include "samples/render/scene.h"

namespace meshsteer::render {

struct RenderOptions {
  int supersampling = 2;   // samples per output pixel along x and y, 1..4
  double near_m = 0.05;    // triangles with a vertex nearer than this to a camera are skipped

  // Lighting: Lambert + ambient, intensity = ambient + diffuse * max(0, n . light).
  Eigen::Vector3d light_direction_in_world{0.35, 1.0, 0.55};  // towards the light (normalised)
  double ambient = 0.4;
  double diffuse = 0.6;

  // Markers.
  double tag_size_m = 0.04;      // side of a tag's black square (AprilTag's "tag size")
  double tag_border_m = 0.006;   // white card around the black square (>= tag_size_m / 8)
  double tag_offset_m = 0.002;   // card lifted off the skin along the normal
  double sphere_radius_m = 0.015;
  double sphere_gap_m = 0.0;     // extra lift of a sphere's surface off the skin

  // Background: a room with a textured floor (y = 0), walls at x = +-room_half_x_m,
  // z = +-room_half_z_m and a ceiling at room_height_m. Cameras should be inside.
  bool draw_background = true;
  double room_half_x_m = 5.0;
  double room_half_z_m = 5.0;
  double room_height_m = 3.2;
  bool clip_below_floor = true;  // mesh parts below y = 0 are hidden by the floor
  std::uint64_t background_seed = 7;  // texture of floor and walls

  // Optical blur (lens point-spread function): a Gaussian of this standard deviation in pixels,
  // applied in the undistorted image (i.e. in output pixels near the principal point), the
  // resampling of step 3 included (it contributes sigma 0.5 px, so blurs under 0.5 px give
  // 0.5 px). A
  // symmetric blur moves no straight edge, corner, saddle or centroid, so the ground truth is
  // unchanged; 0 gives ideal box-filtered pixels, whose hard one-pixel edges bias the
  // sub-pixel estimators of detectors (AprilTag, cornerSubPix) by up to ~0.3 px.
  double optical_blur_sigma_px = 0.6;

  // The undistorted pinhole image covers every output pixel's ray, but at most this many
  // times the output size per axis (very strong barrel distortion); rays beyond are black.
  double max_pinhole_scale = 3.0;

  ImageEffectsOptions effects;  // identity by default (clean renders)

  std::string Check() const;  // empty if valid, else what is wrong
};

// The 2D ground truth of one point.
struct PointTruth {
  std::string target;  // marker or board name
  // Markers: 0 = centre, 1..4 = tag corners in AprilTag's order (apriltag_detection_t::p[0..3]
  // = tag coordinates (-1, 1), (1, 1), (1, -1), (-1, -1), x along the tangent, y along
  // tangent x normal: bottom-left, bottom-right, top-right, top-left of the tag as printed,
  // counter-clockwise in the image). Boards: the corner id of boards.h.
  int point_index = 0;
  Eigen::Vector3d point_in_world_m = Eigen::Vector3d::Zero();
  Eigen::Vector2d pixel = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());  // NaN if behind the camera
  // Markers: all of the marker's points share one flag. A sphere is visible if its centre is in
  // the image and the sphere is what the z-buffer sees along the centre's ray. A tag is visible
  // if its card faces the camera, all four corners are in the image and a 5 x 5 grid of points
  // over its black square (corners included) all see the card. Board corners: in the image,
  // board facing the camera, the board seen at the corner.
  bool visible = false;
};

struct RenderSummary {
  int num_triangles_drawn = 0;
  int num_visible_markers = 0;
  double rasterise_ms = 0.0;
  double composite_ms = 0.0;
  double effects_ms = 0.0;
};

struct RenderedFrame {
  Image8 image;                    // BGR
  std::vector<PointTruth> truth;   // markers (in scene order, centre then corners), then boards
  RenderSummary summary;
};

class Renderer {
 public:
  // Validates the options and cameras (InputError: zero cameras, invalid intrinsics,
  // non-finite poses) and precomputes each camera's undistortion table and background.
  static std::unique_ptr<Renderer> Create(const RenderOptions& options, const CameraRig& rig);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  int num_cameras() const;
  const CameraRig& rig() const;
  const RenderOptions& options() const;

  // One frame of camera `camera_index` (InputError if out of range or the scene holds
  // non-finite data). frame_key selects the noise stream (use the frame index).
  RenderedFrame Render(int camera_index, const Scene& scene, std::uint64_t frame_key);

  // Motion blur: the average of the scene at several times within the exposure. Ground truth
  // comes from time_samples[truth_sample] (-1 = the middle one).
  RenderedFrame RenderBlurred(int camera_index, const std::vector<Scene>& time_samples,
                              std::uint64_t frame_key, int truth_sample = -1);

  // Ground truth only, without drawing (the z-buffer is still rasterised for visibility).
  std::vector<PointTruth> ComputeTruth(int camera_index, const Scene& scene);

  struct Impl;

 private:
  explicit Renderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The tag36h11 pattern of `id` from libapriltag's codes and layout: total_width x total_width
// cells (10 x 10), row-major, 1 = white; row 0 is the top of the tag as printed.
std::vector<std::uint8_t> Tag36h11Cells(int id, int* total_width, int* width_at_border);

}  // namespace meshsteer::render

#endif  // MESHSTEER_SAMPLES_RENDER_RENDERER_H_
