// Assembles and writes a synthetic scene folder: creature + gait + markers (or a calibration
// board), a rig of webcams, rendered videos and exact ground truth.
//
// Scene folder (fixed names; README.md in the folder says the same):
//   README.md               what each file is, the preset, the seed, the command line
//   scene.yaml              every option used (ReadSceneFile reproduces the scene)
//   rig.yaml                the cameras (calib/rig_io.h), x_in_cam = R x_in_world + T
//   cam0.avi, cam1.avi ...  MJPG videos (or cam0/000001.png ... with output.video png/jpg)
//   cam0_timestamps.csv ... frame_index,timestamp_s per written frame (capture times)
//   truth2d/cam0.csv ...    frame,target,point,u,v,visible per written frame (renderer's
//                           ground truth: point 0 = marker centre, 1..4 = tag corners in
//                           AprilTag's order, board corner ids; OpenCV pixels, centres at
//                           integer coordinates)
//   creature scenes:
//     mesh/000001.obj ...   the true mesh sequence (frame f at time (f - 1) / fps); two
//                           performers: both bodies in one mesh, the front one's vertices first
//     markers.csv           true 3D marker centres per mesh frame (meshsteer CSV, metres)
//     markers.yaml          name -> vertex (the transfer back end's `markers:` map) and, under
//                           `tracking:`, name -> tag id or colour, vertex, offset
//     marker_spec.yaml      only the `markers:` map (what ReadMarkerSpec accepts as is)
//   board scenes:
//     board.yaml            the board's definition (kind, sizes, dictionary, ids)
//     board_points.csv      id,x,y,z of every corner in the board frame (boards.h)
//     board_poses.csv       frame,time_s,qw,qx,qy,qz,tx,ty,tz (world_from_board per frame)
//     markers.csv           true 3D board corners per frame, named board_<id>
//
// Ground truth relations (tested in scene_writer_test.cc): markers.csv frame f = marker
// vertices of mesh frame f + (skin offset + card lift or sphere radius) x vertex normal; with
// synchronised cameras and no jitter, truth2d u,v = Camera::Project(R X + T) of markers.csv.
// With jitter, start offsets or drops, truth2d is at each frame's capture time
// (camK_timestamps.csv), which is then not a mesh frame time.
#ifndef MESHSTEER_SAMPLES_SCENE_SCENE_WRITER_H_
#define MESHSTEER_SAMPLES_SCENE_SCENE_WRITER_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/camera_rig.h"
#include "samples/render/image.h"
#include "samples/scene/scene_options.h"
#include "transfer/progress.h"

namespace meshsteer::scene {

// Axis-aligned box the subject stays in (world frame, metres).
struct CaptureVolume {
  Eigen::Vector3d min_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d centre() const { return 0.5 * (min_m + max_m); }
};

// The capture volume from the options alone (no creature is built): the gait path (straight or
// a circle, centred on the origin in x and z) widened by the creature's size, or the board's
// motion range widened by its size.
CaptureVolume EstimateCaptureVolume(const SceneOptions& options);

// The scene's rig (ring or explicit list, seeded). Throws InputError naming the camera if a
// camera sees no part of `volume` (none of a 5 x 5 x 5 grid of its points projects into the
// image in front of the camera), or if two cameras share a name.
CameraRig MakeSceneRig(const SceneOptions& options, const CaptureVolume& volume);

struct SynthCameraSummary {
  std::string name;
  int frames_written = 0;
  int frames_dropped = 0;
  // Mean over written frames of the markers (or board corners) the renderer marks visible.
  double mean_visible_points = 0.0;
};

struct SynthSummary {
  std::string out_dir;
  std::string preset;
  int num_frames = 0;     // nominal frames (mesh frames)
  int num_markers = 0;    // creature markers or board corners
  int num_vertices = 0;   // creature mesh (0 for board scenes)
  int num_triangles = 0;
  std::vector<SynthCameraSummary> cameras;
  std::vector<std::string> files;  // written, relative to out_dir (folders end in '/')
  double build_time_s = 0.0;   // creature mesh + gait + markers / board motion
  double render_time_s = 0.0;  // wall time of rendering + video encoding
  double write_time_s = 0.0;   // mesh, markers, rig and the rest
  double total_time_s = 0.0;
  double cpu_time_s = 0.0;     // process CPU time over the call (all threads)
  int render_threads = 0;
  double render_ms_per_image = 0.0;  // wall ms per camera frame (render + encode), all threads
  std::string message;  // one line, e.g. "3 cameras x 300 frames, 16 markers, ... in 95 s"
};

// Writes the scene folder `out_dir` (created; must not exist or be empty, unless
// options.output.overwrite and it holds a previous scene). Atomic: everything is written into
// a temporary sibling and renamed into place at the end. Throws InputError on invalid options
// (Check, cameras that see nothing) or unwritable output. `progress` (may be empty) is called
// from the calling thread with the fraction done and a stage label.
SynthSummary WriteScene(const SceneOptions& options, const std::string& out_dir,
                        const ProgressCallback& progress = {});

// Motion blur: the times (seconds from the frame's timestamp) of the `samples` scenes averaged
// into one image, spread evenly over the exposure and centred on the timestamp (-e/2 .. +e/2),
// so that a blurred blob's centroid is the marker's position at the timestamp, as truth2d.
std::vector<double> MotionBlurTimes(double exposure_s, int samples);

// Pictures of one nominal frame without writing a scene: each camera's image exactly as
// WriteScene renders it, and (creature scenes) a view of the mesh alone, from the creature's
// left side, 1280 x 720. For previews and docs/synthetic-world.md.
struct ScenePreview {
  std::vector<render::Image8> camera_images;  // BGR, one per camera (none without cameras)
  render::Image8 mesh_image;                  // BGR; empty for board scenes
};
ScenePreview RenderScenePreview(const SceneOptions& options, int frame);

}  // namespace meshsteer::scene

#endif  // MESHSTEER_SAMPLES_SCENE_SCENE_WRITER_H_
