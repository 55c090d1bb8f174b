// Synthetic scenes: everything `meshsteer synth` can vary, the named presets, and scene files.
//
// A scene is either a creature performing a gait (mesh sequence + markers, optionally filmed
// by a rig of webcams; for bipeds optionally two, one behind the other: `performers`) or a
// calibration board moved through the same capture volume. World
// frame: metres, y up, floor y = 0; the creature's path (or the board's motion) is centred on
// the world origin in x and z, so cameras placed on a ring around the origin see it.
//
//   SceneOptions options = PresetOptions("horse-trot-3cam");
//   options.frames = 30;                                      // or ReadSceneFile("my.yaml")
//   SynthSummary summary = WriteScene(options, "out/trot", progress);   // scene_writer.h
//
// Scene files (YAML or JSON, the same keys): optionally `preset: NAME` to start from a preset,
// then any of the sections below; every key is optional and defaults to the preset's value (or
// the defaults here). FormatSceneYaml() writes every key, so a scene folder's scene.yaml shows
// (and reproduces) exactly what was generated. See docs/synthetic-world.md for the full list.
#ifndef MESHSTEER_SAMPLES_SCENE_SCENE_OPTIONS_H_
#define MESHSTEER_SAMPLES_SCENE_SCENE_OPTIONS_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace meshsteer::scene {

enum class SubjectKind { kCreature, kBoard };
enum class MarkerKind { kAprilTag, kSphere };
enum class VideoFormat { kNone, kAvi, kPng, kJpg };

// The procedural creature and its motion (samples/creatures).
struct CreatureSceneOptions {
  std::string kind = "quadruped";  // "quadruped" or "biped"
  // About this many mesh vertices (5000..20000 intended).
  int target_vertices = 10000;
  // Withers height (quadruped) or standing height (biped), metres.
  double size_m = 1.5;
  double muscle_bulge_scale = 1.0;
  double skin_crease_scale = 1.0;
  // Individuals: relative std of random bone length / girth factors (0 = the template).
  double individual_variation = 0.0;
  // Seed of the individual. Kept apart from the scene seed so that two scenes (a training
  // gallop and a filmed trot) can share one creature, vertex for vertex.
  std::uint32_t seed = 0;
};

struct GaitSceneOptions {
  // Quadruped: walk, trot, gallop. Biped: walk, run, curved-walk.
  std::string style = "trot";
  // Negative values mean "the style's default" (GaitOptions::ForStyle).
  double speed_mps = -1.0;
  double stride_frequency_hz = -1.0;
  double duty_factor = -1.0;
  double swing_height_m = -1.0;
  double body_bob_m = -1.0;
  double amplitude = 1.0;
  // Yaw rate of the path (radians per second, + turns to the creature's left); 0 = straight.
  // Presets use a circle (a horse trotting on a lunge line) so that a long clip stays inside
  // the capture volume.
  double turn_rate_rad_per_s = 0.0;
  std::vector<double> leg_phases;  // empty = the style's default
};

struct MarkerSceneOptions {
  MarkerKind kind = MarkerKind::kAprilTag;
  // Named marker vertices of the creature; empty = its default markers.
  std::vector<std::string> names;
  // Extra markers spread by farthest-point sampling ("spread_00", ...).
  int num_spread = 0;
  // Extra distance between the skin and the marker (metres, >= 0), on top of the card lift or
  // sphere radius.
  double skin_offset_m = 0.0;
  // AprilTag cards (tag36h11): ids first_tag_id, first_tag_id + 1, ... in marker order.
  int first_tag_id = 0;
  double tag_size_m = 0.07;
  double tag_border_m = 0.01;
  // Card above the skin along the normal (a mount): flat cards on a curved, triangulated skin
  // need ~1-2 cm, or they cut into it and count as occluded.
  double tag_lift_m = 0.015;
  // Spheres: colours cycle through a fixed palette of well separated hues (markers.yaml lists
  // each marker's colour).
  double sphere_radius_m = 0.025;
};

// A second performer (biped scenes): two people walking one behind the other, like the two
// halves of a pantomime horse (the paper's Figure 1: the front performer's feet steer a horse's
// forelegs, the rear performer's its hind legs). The rear performer walks the same path
// follow_distance_m behind (path length between the two roots: it is where the front one was
// follow_distance_m / speed seconds earlier), with its legs phase_offset cycles behind the
// front's legs at the same instant (0.5: the rear's right foot steps with the front's left, a
// trot). With count 2 the mesh holds both bodies (the front's vertices first), the markers are
// named front_NAME and rear_NAME (NAME a biped marker, e.g. front_foot_l, rear_pelvis), and
// markers.names lists such names (empty = every default biped marker of both).
struct PerformersSceneOptions {
  int count = 1;                   // 1 or 2 (2: biped only)
  double follow_distance_m = 1.2;  // 0.5..10 m
  double phase_offset = 0.5;       // cycles, [0, 1)
  // The rear performer's individual (as creature.seed; with creature.individual_variation > 0
  // the two bodies differ).
  std::uint32_t rear_seed = 1;
};

// A calibration board moved through the capture volume (smooth, seeded motion).
struct BoardSceneOptions {
  std::string kind = "aprilgrid";  // "aprilgrid", "charuco" or "chessboard"
  // AprilGrid: tags per row / column; chessboard: inner corners; ChArUco: squares.
  int cols = 6;
  int rows = 6;
  double square_m = 0.088;  // AprilGrid tag size, chessboard / ChArUco square side
  double marker_m = 0.066;  // ChArUco ArUco marker side
  double spacing_ratio = 0.3;  // AprilGrid
  int dictionary = 0;          // ChArUco: OpenCV predefined dictionary id (0 = DICT_4X4_50)
  int first_id = 0;            // AprilGrid first tag id
  double margin_m = 0.03;
  // Motion: the board centre wanders inside centre +- range (smooth sums of sinusoids), its
  // face turns about the vertical once per yaw_period_s (so it faces each camera in turn) and
  // tilts up to tilt_deg about its horizontal axes.
  Eigen::Vector3d centre_m{0.0, 1.1, 0.0};
  Eigen::Vector3d range_m{0.8, 0.35, 0.8};
  double yaw_period_s = 12.0;
  double tilt_deg = 30.0;
};

// A ring of webcams around the capture volume, with seeded per-camera variations; or an
// explicit list.
struct CameraSpec {
  std::string name;  // empty = "camK"
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d look_at_m = Eigen::Vector3d::Zero();
};

struct CameraSceneOptions {
  int count = 3;  // 2..8
  int width_px = 1280;
  int height_px = 720;
  double fx_px = 900.0;
  double aspect = 1.0;   // fy / fx
  double k1 = -0.1;
  double k2 = 0.02;
  double p1 = 0.0;
  double p2 = 0.0;
  double k3 = 0.0;
  // Seeded per-camera variation: relative std of fx (and fy), std of the principal point (px),
  // of k1 and k2, and of p1 / p2.
  double fx_variation = 0.02;
  double principal_point_std_px = 6.0;
  double k1_std = 0.01;
  double k2_std = 0.005;
  double tangential_std = 3e-4;
  // Ring: cameras at azimuths start + span * k / count (span 360: evenly all round; otherwise
  // span * k / (count - 1)), at ring_radius_m from the volume centre and height_m above the
  // floor, looking at (0, target_height_m, 0); positions jittered by position_std_m, roll by
  // roll_std_deg.
  double ring_radius_m = 5.5;
  double height_m = 2.2;
  double target_height_m = 0.9;
  double azimuth_start_deg = 20.0;
  double azimuth_span_deg = 360.0;
  double position_std_m = 0.15;
  double roll_std_deg = 1.0;
  // Explicit cameras (replace the ring when not empty; count is then their number).
  std::vector<CameraSpec> list;
};

struct RenderSceneOptions {
  int supersampling = 2;  // 1..4
  double optical_blur_sigma_px = 0.6;
  double ambient = 0.4;
  double diffuse = 0.6;
  bool background = true;
  int threads = 2;  // rendering threads (>= 1)
};

// Webcam imperfections (samples/render/effects.h). Defaults are clean except for the MJPG
// compression of the videos themselves.
struct EffectsSceneOptions {
  double read_noise_dn = 0.0;
  double shot_noise_dn = 0.0;
  // Per camera: exposure gain 1 + U(-x, x), white balance gains 1 + U(-x, x) per channel.
  double exposure_variation = 0.0;
  double white_balance_variation = 0.0;
  // Motion blur: exposure time (s) sampled at blur_samples instants (0 s = none).
  double exposure_s = 0.0;
  int blur_samples = 5;
  // Capture timing per camera: jitter std (s), frame drop probability, and a random start
  // offset in [0, max_start_offset_s) (unsynchronised cameras).
  double timestamp_jitter_s = 0.0;
  double drop_probability = 0.0;
  double max_start_offset_s = 0.0;
};

struct OutputSceneOptions {
  VideoFormat video = VideoFormat::kAvi;  // none, avi (MJPG), png or jpg image folders
  int video_quality = 92;                 // MJPG / JPEG quality 1..100
  bool mesh = true;                       // write mesh/ (creature scenes)
  bool truth2d = true;
  // Replace an existing scene folder (one with this generator's README.md); never any other.
  bool overwrite = false;
};

struct SceneOptions {
  std::string name = "custom";  // preset name or "custom"
  std::string description;
  std::uint64_t seed = 1;  // cameras, board motion, effects
  SubjectKind subject = SubjectKind::kCreature;
  int frames = 300;
  double fps = 30.0;
  CreatureSceneOptions creature;
  GaitSceneOptions gait;
  MarkerSceneOptions markers;
  PerformersSceneOptions performers;
  BoardSceneOptions board;
  CameraSceneOptions cameras;
  RenderSceneOptions render;
  EffectsSceneOptions effects;
  OutputSceneOptions output;

  // Throws InputError naming the offending key ("cameras.count must be 2..8, found 0").
  // `source` (a file name) prefixes the message if given. Cameras that see nothing are found
  // by WriteScene / MakeSceneRig, which know the capture volume.
  void Check(const std::string& source = "") const;
  bool has_cameras() const { return output.video != VideoFormat::kNone; }
  bool two_performers() const {
    return subject == SubjectKind::kCreature && performers.count == 2;
  }
};

// Names of the built-in presets, in display order.
std::vector<std::string> ListPresets();
// One line describing a preset; InputError for an unknown name.
std::string PresetDescription(const std::string& name);
// The preset's options; InputError listing the presets for an unknown name.
SceneOptions PresetOptions(const std::string& name);

// Reads a scene file: YAML (.yaml, .yml) or JSON (.json; other extensions: sniffed, '{' =
// JSON). Throws InputError naming the file and the key for unknown keys, wrong types and
// impossible values (then Check()).
SceneOptions ReadSceneFile(const std::string& path);
// The same from text; `source` names it in messages; json selects the JSON parser.
SceneOptions ParseSceneText(const std::string& text, const std::string& source, bool json);
// Every key of `options` as YAML that ParseSceneText reads back to equal options.
std::string FormatSceneYaml(const SceneOptions& options);

std::string MarkerKindName(MarkerKind kind);    // "apriltag", "sphere"
std::string VideoFormatName(VideoFormat format);  // "none", "avi", "png", "jpg"

}  // namespace meshsteer::scene

#endif  // MESHSTEER_SAMPLES_SCENE_SCENE_OPTIONS_H_
