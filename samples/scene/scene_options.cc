#include "samples/scene/scene_options.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "core/error.h"
#include "samples/scene/scene_writer.h"

namespace meshsteer::scene {
namespace {

// ---------------------------------------------------------------------------------------------
// Presets.

SceneOptions HorseBase() {
  SceneOptions o;
  o.subject = SubjectKind::kCreature;
  o.creature.kind = "quadruped";
  o.creature.size_m = 1.5;
  o.creature.target_vertices = 10000;
  o.creature.seed = 0;
  // 7 named markers (head, withers, sacrum, four hooves) + 9 spread: 16, as in DESIGN.md.
  o.markers.num_spread = 9;
  return o;
}

// The rig shared by the horse and calibration presets (same seed -> the same cameras).
void ThreeCameraRing(SceneOptions* o) {
  o->cameras.count = 3;
  o->cameras.ring_radius_m = 5.5;
  o->cameras.height_m = 2.0;
  o->cameras.target_height_m = 0.8;
  o->cameras.azimuth_start_deg = 20.0;
  o->cameras.azimuth_span_deg = 360.0;
}

// A slow trot on a lunge circle of radius 2 m (12 rad in 10 s: about two laps).
void HorseTrot(SceneOptions* o) {
  o->gait.style = "trot";
  o->gait.speed_mps = 2.4;
  o->gait.stride_frequency_hz = 1.25;
  o->gait.turn_rate_rad_per_s = 1.2;
  o->frames = 300;
  o->fps = 30.0;
  o->markers.tag_size_m = 0.08;
  o->markers.tag_border_m = 0.012;
  // Flat 10 cm cards on a curved, coarsely meshed body: with a 2 mm lift most cards cut into
  // the skin somewhere and count as occluded (0.6 of 16 visible per camera and frame); on a
  // 2 cm mount 5 of 16 are (measured on this preset, 30 frames).
  o->markers.tag_lift_m = 0.02;
  o->markers.sphere_radius_m = 0.03;
}

void Board(SceneOptions* o, const std::string& kind) {
  o->subject = SubjectKind::kBoard;
  o->output.mesh = false;
  o->frames = 450;
  o->fps = 30.0;
  o->board.kind = kind;
  o->board.yaw_period_s = 15.0;
  if (kind == "aprilgrid") {  // Kalibr's A0 grid: 6 x 6 tags of 8.8 cm
    o->board.cols = 6;
    o->board.rows = 6;
    o->board.square_m = 0.088;
    o->board.spacing_ratio = 0.3;
    o->board.margin_m = 0.03;
  } else if (kind == "charuco") {  // 6 x 8 squares of 9 cm, 4x4 markers of 7 cm
    o->board.cols = 6;
    o->board.rows = 8;
    o->board.square_m = 0.09;
    o->board.marker_m = 0.07;
    o->board.dictionary = 0;
    o->board.margin_m = 0.03;
  } else {  // chessboard: 9 x 6 inner corners of 8 cm
    o->board.cols = 9;
    o->board.rows = 6;
    o->board.square_m = 0.08;
    o->board.margin_m = 0.04;
  }
}

struct Preset {
  std::string name;
  std::string description;
  std::function<SceneOptions()> make;
};

const std::vector<Preset>& Presets() {
  static const std::vector<Preset> presets = {
      {"horse-gallop-mesh",
       "training mesh sequence: the horse galloping (2 s, 60 frames at 30 fps, ~10k vertices) "
       "with 16 markers; no cameras",
       [] {
         SceneOptions o = HorseBase();
         o.gait.style = "gallop";
         o.frames = 60;
         o.fps = 30.0;
         o.output.video = VideoFormat::kNone;
         return o;
       }},
      {"horse-trot-3cam",
       "the same horse trotting on a 2 m circle for 10 s at 30 fps, 16 AprilTag markers, "
       "3 webcams (1280x720 MJPG), true mesh",
       [] {
         SceneOptions o = HorseBase();
         HorseTrot(&o);
         ThreeCameraRing(&o);
         return o;
       }},
      {"horse-trot-3cam-colour",
       "horse-trot-3cam with 16 coloured spheres (6 cm) instead of tags",
       [] {
         SceneOptions o = HorseBase();
         HorseTrot(&o);
         ThreeCameraRing(&o);
         o.markers.kind = MarkerKind::kSphere;
         return o;
       }},
      {"horse-trot-3cam-webcam",
       "horse-trot-3cam with webcam defects: sensor noise, exposure / white balance "
       "differences, 8 ms motion blur, unsynchronised cameras, timestamp jitter, 1 % drops",
       [] {
         SceneOptions o = HorseBase();
         HorseTrot(&o);
         ThreeCameraRing(&o);
         o.effects.read_noise_dn = 2.0;
         o.effects.shot_noise_dn = 0.3;
         o.effects.exposure_variation = 0.15;
         o.effects.white_balance_variation = 0.08;
         o.effects.exposure_s = 0.008;
         o.effects.blur_samples = 3;
         o.effects.timestamp_jitter_s = 0.002;
         o.effects.drop_probability = 0.01;
         o.effects.max_start_offset_s = 1.0 / 30.0;
         o.output.video_quality = 80;
         return o;
       }},
      {"biped-walk-4cam",
       "a biped walking on a 1.2 m circle for 8 s at 30 fps, 16 AprilTag markers, "
       "4 webcams, true mesh",
       [] {
         SceneOptions o;
         o.creature.kind = "biped";
         o.creature.size_m = 1.75;
         o.creature.target_vertices = 10000;
         o.gait.style = "walk";
         o.gait.turn_rate_rad_per_s = 1.0;  // a 1.2 m circle at 1.2 m/s
         o.frames = 240;
         o.fps = 30.0;
         o.markers.num_spread = 3;  // 13 named + 3 = 16
         o.markers.tag_size_m = 0.06;
         o.markers.tag_border_m = 0.008;
         o.markers.tag_lift_m = 0.015;
         o.cameras.count = 4;
         o.cameras.ring_radius_m = 4.5;
         o.cameras.height_m = 1.8;
         o.cameras.target_height_m = 0.9;
         o.cameras.azimuth_start_deg = 45.0;
         return o;
       }},
      {"two-performers-3cam",
       "two bipeds walking one behind the other (the rear 1.2 m behind, half a cycle out of "
       "step, a pantomime horse) along a straight 4.8 m path for 4 s at 30 fps; 9 coloured "
       "spheres on the front one's head and on both people's upper backs, lower backs and feet "
       "(front_*, rear_*); 3 webcams, true mesh",
       [] {
         SceneOptions o;
         o.creature.kind = "biped";
         o.creature.size_m = 1.75;
         o.creature.target_vertices = 6000;
         o.creature.individual_variation = 0.04;  // two different people
         o.creature.seed = 0;
         o.performers.count = 2;
         o.performers.follow_distance_m = 1.2;
         o.performers.phase_offset = 0.5;
         o.performers.rear_seed = 1;
         o.gait.style = "walk";
         o.frames = 120;
         o.fps = 30.0;
         o.markers.names = {"front_head",    "front_upper_back", "front_pelvis",
                            "front_foot_l",  "front_foot_r",     "rear_upper_back",
                            "rear_pelvis",   "rear_foot_l",      "rear_foot_r"};
         // Coloured spheres (5 cm): cards on the tops of the feet and on the backs face the
         // ring's cameras edge-on (measured: 0.3-2.4 of the 9 cards visible per camera and
         // frame, against 4.6-8.4 of 9 spheres).
         o.markers.kind = MarkerKind::kSphere;
         o.markers.sphere_radius_m = 0.025;
         // The path runs along z through the centre: cameras at 90, 210 and 330 degrees keep
         // at least 3.5 m from it (the horse ring's camera at 20 degrees would be 1.9 m away).
         ThreeCameraRing(&o);
         o.cameras.ring_radius_m = 6.0;
         o.cameras.azimuth_start_deg = 90.0;
         o.cameras.target_height_m = 0.9;
         return o;
       }},
      {"calib-aprilgrid-3cam",
       "a 6x6 AprilGrid (tag36h11, 8.8 cm tags) moved through the volume for 15 s, seen by "
       "the horse-trot-3cam rig",
       [] {
         SceneOptions o;
         ThreeCameraRing(&o);
         Board(&o, "aprilgrid");
         return o;
       }},
      {"calib-charuco-3cam",
       "a 6x8 ChArUco board (9 cm squares, DICT_4X4_50) moved through the volume for 15 s, "
       "seen by the horse-trot-3cam rig",
       [] {
         SceneOptions o;
         ThreeCameraRing(&o);
         Board(&o, "charuco");
         return o;
       }},
      {"calib-chessboard-3cam",
       "a 9x6 chessboard (8 cm squares) moved through the volume for 15 s, seen by the "
       "horse-trot-3cam rig",
       [] {
         SceneOptions o;
         ThreeCameraRing(&o);
         Board(&o, "chessboard");
         return o;
       }},
      {"smoke-tiny",
       "a quick check: a small horse mesh (5k vertices) trotting, 2 cameras of 320x180, "
       "8 frames",
       [] {
         SceneOptions o = HorseBase();
         HorseTrot(&o);
         o.creature.target_vertices = 5000;
         o.frames = 8;
         o.cameras.count = 2;
         o.cameras.width_px = 320;
         o.cameras.height_px = 180;
         o.cameras.fx_px = 225.0;
         o.cameras.principal_point_std_px = 1.5;
         o.cameras.ring_radius_m = 5.0;
         o.markers.tag_size_m = 0.2;  // visible at this resolution
         o.markers.tag_border_m = 0.03;
         o.markers.tag_lift_m = 0.03;
         return o;
       }},
  };
  return presets;
}

const Preset& FindPreset(const std::string& name) {
  for (const Preset& p : Presets()) {
    if (p.name == name) return p;
  }
  std::string list;
  for (const Preset& p : Presets()) list += (list.empty() ? "" : ", ") + p.name;
  ThrowInputError("", "", "unknown preset '" + name + "' (presets: " + list + ")");
}

// ---------------------------------------------------------------------------------------------
// Enums as text.

template <typename E>
struct EnumNames {
  std::vector<std::pair<E, std::string>> names;
  std::string Name(E e) const {
    for (const auto& [v, n] : names) {
      if (v == e) return n;
    }
    return "?";
  }
  std::string List() const {
    std::string s;
    for (const auto& [v, n] : names) s += (s.empty() ? "" : ", ") + n;
    return s;
  }
};

const EnumNames<SubjectKind> kSubjectNames{{{SubjectKind::kCreature, "creature"},
                                            {SubjectKind::kBoard, "board"}}};
const EnumNames<MarkerKind> kMarkerNames{{{MarkerKind::kAprilTag, "apriltag"},
                                          {MarkerKind::kSphere, "sphere"}}};
const EnumNames<VideoFormat> kVideoNames{{{VideoFormat::kNone, "none"},
                                          {VideoFormat::kAvi, "avi"},
                                          {VideoFormat::kPng, "png"},
                                          {VideoFormat::kJpg, "jpg"}}};

// ---------------------------------------------------------------------------------------------
// Reading: a map section whose keys must all be known.

std::string Where(const YAML::Node& node) {
  const YAML::Mark m = node.Mark();
  if (m.line < 0) return "";
  return " (line " + std::to_string(m.line + 1) + ")";
}

class Section {
 public:
  Section(const YAML::Node& node, std::string path, const std::string& source)
      : node_(node), path_(std::move(path)), source_(source) {
    if (node_ && !node_.IsNull() && !node_.IsMap()) {
      Fail(path_.empty() ? "the scene" : path_, "expected a map of keys" + Where(node_));
    }
  }

  [[noreturn]] void Fail(const std::string& key, const std::string& message) const {
    ThrowInputError(source_, "key '" + key + "'", message);
  }
  std::string Key(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  // Returns the child node (undefined if absent) and records the key as known.
  YAML::Node Take(const std::string& key) {
    known_.push_back(key);
    if (!node_ || node_.IsNull()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& map = node_;
    return map[key];
  }

  void Get(const std::string& key, double* value) {
    const YAML::Node n = Take(key);
    if (!n) return;
    *value = Number(n, key);
  }
  void Get(const std::string& key, int* value) {
    const YAML::Node n = Take(key);
    if (!n) return;
    *value = Integer(n, key, std::numeric_limits<int>::min(), std::numeric_limits<int>::max());
  }
  void Get(const std::string& key, std::uint32_t* value) {
    const YAML::Node n = Take(key);
    if (!n) return;
    *value = static_cast<std::uint32_t>(Integer(n, key, 0, 4294967295.0));
  }
  void Get(const std::string& key, std::uint64_t* value) {
    const YAML::Node n = Take(key);
    if (!n) return;
    if (!n.IsScalar()) Fail(Key(key), "expected a non-negative integer" + Where(n));
    const std::string s = n.Scalar();
    std::size_t used = 0;
    unsigned long long v = 0;
    try {
      if (s.empty() || s[0] == '-') throw std::invalid_argument("negative");
      v = std::stoull(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != s.size()) {
      Fail(Key(key), "expected a non-negative integer, found '" + s + "'" + Where(n));
    }
    *value = v;
  }
  void Get(const std::string& key, bool* value) {
    const YAML::Node n = Take(key);
    if (!n) return;
    try {
      if (!n.IsScalar()) throw YAML::Exception(YAML::Mark(), "");
      *value = n.as<bool>();
    } catch (const YAML::Exception&) {
      Fail(Key(key), "expected true or false, found '" + Text(n) + "'" + Where(n));
    }
  }
  void Get(const std::string& key, std::string* value) {
    const YAML::Node n = Take(key);
    if (!n) return;
    if (!n.IsScalar()) Fail(Key(key), "expected text" + Where(n));
    *value = n.Scalar();
  }
  void Get(const std::string& key, Eigen::Vector3d* value) {
    const YAML::Node n = Take(key);
    if (!n) return;
    if (!n.IsSequence() || n.size() != 3) {
      Fail(Key(key), "expected [x, y, z] (3 numbers, metres)" + Where(n));
    }
    for (int i = 0; i < 3; ++i) (*value)[i] = Number(n[i], key);
  }
  void Get(const std::string& key, std::vector<double>* value) {
    const YAML::Node n = Take(key);
    if (!n) return;
    if (!n.IsSequence()) Fail(Key(key), "expected a list of numbers" + Where(n));
    value->clear();
    for (std::size_t i = 0; i < n.size(); ++i) value->push_back(Number(n[i], key));
  }
  void Get(const std::string& key, std::vector<std::string>* value) {
    const YAML::Node n = Take(key);
    if (!n) return;
    if (!n.IsSequence()) Fail(Key(key), "expected a list of names" + Where(n));
    value->clear();
    for (std::size_t i = 0; i < n.size(); ++i) {
      if (!n[i].IsScalar()) Fail(Key(key), "expected a list of names" + Where(n[i]));
      value->push_back(n[i].Scalar());
    }
  }
  template <typename E>
  void GetEnum(const std::string& key, const EnumNames<E>& names, E* value) {
    const YAML::Node n = Take(key);
    if (!n) return;
    const std::string s = n.IsScalar() ? n.Scalar() : Text(n);
    for (const auto& [v, name] : names.names) {
      if (name == s) {
        *value = v;
        return;
      }
    }
    Fail(Key(key), "expected one of " + names.List() + ", found '" + s + "'" + Where(n));
  }

  // Throws for keys not taken.
  void Finish() const {
    if (!node_ || node_.IsNull()) return;
    for (const auto& kv : node_) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : Text(kv.first);
      if (std::find(known_.begin(), known_.end(), key) == known_.end()) {
        std::string list;
        for (const std::string& k : known_) list += (list.empty() ? "" : ", ") + k;
        ThrowInputError(source_, "key '" + Key(key) + "'",
                        "unknown key" + Where(kv.first) + " (expected one of: " + list + ")");
      }
    }
  }

 private:
  static std::string Text(const YAML::Node& n) {
    YAML::Emitter e;
    e << YAML::Flow << n;
    return e.c_str();
  }
  double Number(const YAML::Node& n, const std::string& key) const {
    if (n.IsScalar()) {
      const std::string& s = n.Scalar();
      char* end = nullptr;
      const double v = std::strtod(s.c_str(), &end);
      if (!s.empty() && end == s.c_str() + s.size()) {
        if (!std::isfinite(v)) Fail(Key(key), "must be finite, found '" + s + "'" + Where(n));
        return v;
      }
    }
    Fail(Key(key), "expected a number, found '" + (n.IsScalar() ? n.Scalar() : Text(n)) + "'" +
                       Where(n));
  }
  double Integer(const YAML::Node& n, const std::string& key, double lo, double hi) const {
    const double v = Number(n, key);
    if (v != std::floor(v) || v < lo || v > hi) {
      Fail(Key(key), "expected an integer, found '" + n.Scalar() + "'" + Where(n));
    }
    return v;
  }

  YAML::Node node_;
  std::string path_;
  const std::string& source_;
  std::vector<std::string> known_;
};

void ReadCamera(const YAML::Node& node, const std::string& path, const std::string& source,
                CameraSpec* spec) {
  Section s(node, path, source);
  s.Get("name", &spec->name);
  s.Get("position_m", &spec->position_m);
  s.Get("look_at_m", &spec->look_at_m);
  s.Finish();
  if (!node["position_m"] || !node["look_at_m"]) {
    s.Fail(path, "a camera needs position_m and look_at_m");
  }
}

void ReadOptions(const YAML::Node& root, const std::string& source, SceneOptions* o) {
  Section top(root, "", source);
  std::string preset;
  top.Get("preset", &preset);
  if (!preset.empty()) {
    try {
      *o = PresetOptions(preset);
    } catch (const InputError& e) {
      top.Fail("preset", e.what());
    }
  }
  top.Get("name", &o->name);
  top.Get("description", &o->description);
  top.Get("seed", &o->seed);
  top.GetEnum("subject", kSubjectNames, &o->subject);
  top.Get("frames", &o->frames);
  top.Get("fps", &o->fps);
  {
    Section s(top.Take("creature"), "creature", source);
    CreatureSceneOptions& c = o->creature;
    s.Get("kind", &c.kind);
    s.Get("target_vertices", &c.target_vertices);
    s.Get("size_m", &c.size_m);
    s.Get("muscle_bulge_scale", &c.muscle_bulge_scale);
    s.Get("skin_crease_scale", &c.skin_crease_scale);
    s.Get("individual_variation", &c.individual_variation);
    s.Get("seed", &c.seed);
    s.Finish();
  }
  {
    Section s(top.Take("gait"), "gait", source);
    GaitSceneOptions& g = o->gait;
    s.Get("style", &g.style);
    s.Get("speed_mps", &g.speed_mps);
    s.Get("stride_frequency_hz", &g.stride_frequency_hz);
    s.Get("duty_factor", &g.duty_factor);
    s.Get("swing_height_m", &g.swing_height_m);
    s.Get("body_bob_m", &g.body_bob_m);
    s.Get("amplitude", &g.amplitude);
    s.Get("turn_rate_rad_per_s", &g.turn_rate_rad_per_s);
    s.Get("leg_phases", &g.leg_phases);
    s.Finish();
  }
  {
    Section s(top.Take("markers"), "markers", source);
    MarkerSceneOptions& m = o->markers;
    s.GetEnum("kind", kMarkerNames, &m.kind);
    s.Get("names", &m.names);
    s.Get("num_spread", &m.num_spread);
    s.Get("skin_offset_m", &m.skin_offset_m);
    s.Get("first_tag_id", &m.first_tag_id);
    s.Get("tag_size_m", &m.tag_size_m);
    s.Get("tag_border_m", &m.tag_border_m);
    s.Get("tag_lift_m", &m.tag_lift_m);
    s.Get("sphere_radius_m", &m.sphere_radius_m);
    s.Finish();
  }
  {
    Section s(top.Take("performers"), "performers", source);
    PerformersSceneOptions& p = o->performers;
    s.Get("count", &p.count);
    s.Get("follow_distance_m", &p.follow_distance_m);
    s.Get("phase_offset", &p.phase_offset);
    s.Get("rear_seed", &p.rear_seed);
    s.Finish();
  }
  {
    Section s(top.Take("board"), "board", source);
    BoardSceneOptions& b = o->board;
    s.Get("kind", &b.kind);
    s.Get("cols", &b.cols);
    s.Get("rows", &b.rows);
    s.Get("square_m", &b.square_m);
    s.Get("marker_m", &b.marker_m);
    s.Get("spacing_ratio", &b.spacing_ratio);
    s.Get("dictionary", &b.dictionary);
    s.Get("first_id", &b.first_id);
    s.Get("margin_m", &b.margin_m);
    s.Get("centre_m", &b.centre_m);
    s.Get("range_m", &b.range_m);
    s.Get("yaw_period_s", &b.yaw_period_s);
    s.Get("tilt_deg", &b.tilt_deg);
    s.Finish();
  }
  {
    const YAML::Node node = top.Take("cameras");
    Section s(node, "cameras", source);
    CameraSceneOptions& c = o->cameras;
    s.Get("count", &c.count);
    s.Get("width_px", &c.width_px);
    s.Get("height_px", &c.height_px);
    s.Get("fx_px", &c.fx_px);
    s.Get("aspect", &c.aspect);
    s.Get("k1", &c.k1);
    s.Get("k2", &c.k2);
    s.Get("p1", &c.p1);
    s.Get("p2", &c.p2);
    s.Get("k3", &c.k3);
    s.Get("fx_variation", &c.fx_variation);
    s.Get("principal_point_std_px", &c.principal_point_std_px);
    s.Get("k1_std", &c.k1_std);
    s.Get("k2_std", &c.k2_std);
    s.Get("tangential_std", &c.tangential_std);
    s.Get("ring_radius_m", &c.ring_radius_m);
    s.Get("height_m", &c.height_m);
    s.Get("target_height_m", &c.target_height_m);
    s.Get("azimuth_start_deg", &c.azimuth_start_deg);
    s.Get("azimuth_span_deg", &c.azimuth_span_deg);
    s.Get("position_std_m", &c.position_std_m);
    s.Get("roll_std_deg", &c.roll_std_deg);
    const YAML::Node list = s.Take("list");
    if (list) {
      if (!list.IsSequence()) s.Fail("cameras.list", "expected a list of cameras" + Where(list));
      c.list.clear();
      for (std::size_t i = 0; i < list.size(); ++i) {
        CameraSpec spec;
        ReadCamera(list[i], "cameras.list[" + std::to_string(i) + "]", source, &spec);
        c.list.push_back(spec);
      }
      if (!node["count"]) c.count = static_cast<int>(c.list.size());
    }
    s.Finish();
  }
  {
    Section s(top.Take("render"), "render", source);
    RenderSceneOptions& r = o->render;
    s.Get("supersampling", &r.supersampling);
    s.Get("optical_blur_sigma_px", &r.optical_blur_sigma_px);
    s.Get("ambient", &r.ambient);
    s.Get("diffuse", &r.diffuse);
    s.Get("background", &r.background);
    s.Get("threads", &r.threads);
    s.Finish();
  }
  {
    Section s(top.Take("effects"), "effects", source);
    EffectsSceneOptions& e = o->effects;
    s.Get("read_noise_dn", &e.read_noise_dn);
    s.Get("shot_noise_dn", &e.shot_noise_dn);
    s.Get("exposure_variation", &e.exposure_variation);
    s.Get("white_balance_variation", &e.white_balance_variation);
    s.Get("exposure_s", &e.exposure_s);
    s.Get("blur_samples", &e.blur_samples);
    s.Get("timestamp_jitter_s", &e.timestamp_jitter_s);
    s.Get("drop_probability", &e.drop_probability);
    s.Get("max_start_offset_s", &e.max_start_offset_s);
    s.Finish();
  }
  {
    Section s(top.Take("output"), "output", source);
    OutputSceneOptions& out = o->output;
    s.GetEnum("video", kVideoNames, &out.video);
    s.Get("video_quality", &out.video_quality);
    s.Get("mesh", &out.mesh);
    s.Get("truth2d", &out.truth2d);
    s.Get("overwrite", &out.overwrite);
    s.Finish();
  }
  top.Finish();
}

YAML::Node JsonToYaml(const nlohmann::json& j) {
  YAML::Node n;
  if (j.is_object()) {
    n = YAML::Node(YAML::NodeType::Map);
    for (auto it = j.begin(); it != j.end(); ++it) n[it.key()] = JsonToYaml(it.value());
  } else if (j.is_array()) {
    n = YAML::Node(YAML::NodeType::Sequence);
    for (const auto& v : j) n.push_back(JsonToYaml(v));
  } else if (j.is_null()) {
    n = YAML::Node(YAML::NodeType::Null);
  } else if (j.is_string()) {
    n = j.get<std::string>();
  } else if (j.is_boolean()) {
    n = j.get<bool>() ? "true" : "false";
  } else if (j.is_number_integer() || j.is_number_unsigned()) {
    n = j.dump();
  } else {
    // Shortest round-trip text of the double.
    n = j.dump();
  }
  return n;
}

// ---------------------------------------------------------------------------------------------
// Writing.

std::string Num(double v) {
  // Shortest text that reads back exactly.
  char buf[40];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof(buf), "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

std::string Vec(const Eigen::Vector3d& v) {
  return "[" + Num(v.x()) + ", " + Num(v.y()) + ", " + Num(v.z()) + "]";
}

std::string Quote(const std::string& s) {
  YAML::Emitter e;
  e << YAML::DoubleQuoted << s;
  return e.c_str();
}

void CheckRange(const std::string& source, const std::string& key, double value, double lo,
                double hi, const std::string& expected) {
  if (!(value >= lo && value <= hi)) {
    std::ostringstream m;
    m << "must be " << expected << ", found " << value;
    ThrowInputError(source, "key '" + key + "'", m.str());
  }
}

}  // namespace

std::string MarkerKindName(MarkerKind kind) { return kMarkerNames.Name(kind); }
std::string VideoFormatName(VideoFormat format) { return kVideoNames.Name(format); }

std::vector<std::string> ListPresets() {
  std::vector<std::string> names;
  for (const Preset& p : Presets()) names.push_back(p.name);
  return names;
}

std::string PresetDescription(const std::string& name) { return FindPreset(name).description; }

SceneOptions PresetOptions(const std::string& name) {
  const Preset& p = FindPreset(name);
  SceneOptions o = p.make();
  o.name = p.name;
  o.description = p.description;
  return o;
}

void SceneOptions::Check(const std::string& source) const {
  const double inf = std::numeric_limits<double>::infinity();
  auto range = [&](const std::string& key, double v, double lo, double hi,
                   const std::string& expected) { CheckRange(source, key, v, lo, hi, expected); };
  auto fail = [&](const std::string& key, const std::string& message) {
    ThrowInputError(source, "key '" + key + "'", message);
  };
  range("frames", frames, 1, 100000, "1..100000");
  range("fps", fps, 1e-3, 1000, "> 0 (and <= 1000)");
  if (subject == SubjectKind::kCreature) {
    if (creature.kind != "quadruped" && creature.kind != "biped") {
      fail("creature.kind", "expected quadruped or biped, found '" + creature.kind + "'");
    }
    range("creature.target_vertices", creature.target_vertices, 500, 100000, "500..100000");
    range("creature.size_m", creature.size_m, 0.1, 10, "0.1..10 metres");
    range("creature.muscle_bulge_scale", creature.muscle_bulge_scale, 0, 10, "0..10");
    range("creature.skin_crease_scale", creature.skin_crease_scale, 0, 10, "0..10");
    range("creature.individual_variation", creature.individual_variation, 0, 0.3, "0..0.3");
    const bool quad = creature.kind == "quadruped";
    const std::set<std::string> styles =
        quad ? std::set<std::string>{"walk", "trot", "gallop"}
             : std::set<std::string>{"walk", "run", "curved-walk"};
    if (!styles.count(gait.style)) {
      fail("gait.style", "expected " + std::string(quad ? "walk, trot or gallop" :
                                                          "walk, run or curved-walk") +
                             " for a " + creature.kind + ", found '" + gait.style + "'");
    }
    auto optional_positive = [&](const std::string& key, double v) {
      if (v != -1.0 && !(v > 0 && std::isfinite(v))) {
        fail(key, "must be > 0 (or -1 for the style's default), found " + Num(v));
      }
    };
    optional_positive("gait.speed_mps", gait.speed_mps);
    optional_positive("gait.stride_frequency_hz", gait.stride_frequency_hz);
    optional_positive("gait.swing_height_m", gait.swing_height_m);
    if (gait.duty_factor != -1.0) range("gait.duty_factor", gait.duty_factor, 0.05, 0.95, "0.05..0.95");
    if (gait.body_bob_m != -1.0) range("gait.body_bob_m", gait.body_bob_m, 0, 0.2, "0..0.2 m");
    range("gait.amplitude", gait.amplitude, 0, 5, "0..5");
    range("gait.turn_rate_rad_per_s", gait.turn_rate_rad_per_s, -10, 10, "-10..10");
    if (!gait.leg_phases.empty()) {
      if (static_cast<int>(gait.leg_phases.size()) != (quad ? 4 : 2)) {
        fail("gait.leg_phases", std::string("expected ") + (quad ? "4" : "2") +
                                    " phases (one per leg), found " +
                                    std::to_string(gait.leg_phases.size()));
      }
      for (double p : gait.leg_phases) range("gait.leg_phases", p, 0, 0.999999, "in [0, 1)");
    }
    range("markers.num_spread", markers.num_spread, 0, 500, "0..500");
    range("markers.skin_offset_m", markers.skin_offset_m, 0, 0.5, "0..0.5 m");
    if (markers.kind == MarkerKind::kAprilTag) {
      range("markers.first_tag_id", markers.first_tag_id, 0, 586, "0..586 (tag36h11)");
      range("markers.tag_size_m", markers.tag_size_m, 1e-3, 1, "0.001..1 m");
      range("markers.tag_border_m", markers.tag_border_m, markers.tag_size_m / 8, 1,
            ">= tag_size_m / 8");
      range("markers.tag_lift_m", markers.tag_lift_m, 0, 0.5, "0..0.5 m");
    } else {
      range("markers.sphere_radius_m", markers.sphere_radius_m, 1e-3, 0.5, "0.001..0.5 m");
    }
    range("performers.count", performers.count, 1, 2, "1 or 2");
    if (performers.count == 2) {
      if (quad) fail("performers.count", "two performers need creature.kind biped, found quadruped");
      range("performers.follow_distance_m", performers.follow_distance_m, 0.5, 10, "0.5..10 m");
      range("performers.phase_offset", performers.phase_offset, 0, 0.999999, "in [0, 1) cycles");
    }
    std::set<std::string> seen;
    for (const std::string& n : markers.names) {
      if (!seen.insert(n).second) fail("markers.names", "repeats '" + n + "'");
    }
  } else {
    if (board.kind != "aprilgrid" && board.kind != "charuco" && board.kind != "chessboard") {
      fail("board.kind", "expected aprilgrid, charuco or chessboard, found '" + board.kind + "'");
    }
    range("board.cols", board.cols, 2, 100, "2..100");
    range("board.rows", board.rows, 2, 100, "2..100");
    range("board.square_m", board.square_m, 1e-3, 2, "0.001..2 m");
    range("board.margin_m", board.margin_m, 0, 1, "0..1 m");
    if (board.kind == "charuco") {
      range("board.marker_m", board.marker_m, 1e-3, board.square_m * 0.999, "< board.square_m");
      range("board.dictionary", board.dictionary, 0, 20, "an OpenCV dictionary id 0..20");
    }
    if (board.kind == "aprilgrid") {
      range("board.spacing_ratio", board.spacing_ratio, 0.25, 5, ">= 0.25 (one white cell)");
      range("board.first_id", board.first_id, 0, 586, "0..586");
      if (board.first_id + board.cols * board.rows > 587) {
        fail("board.first_id", "first_id + cols * rows must be <= 587 (tag36h11 has 587 tags)");
      }
    }
    for (int i = 0; i < 3; ++i) {
      range("board.range_m", board.range_m[i], 0, 20, "0..20 m per axis");
    }
    range("board.yaw_period_s", board.yaw_period_s, 0.1, inf, "> 0.1 s");
    range("board.tilt_deg", board.tilt_deg, 0, 80, "0..80 degrees");
  }
  if (has_cameras()) {
    const int n = cameras.list.empty() ? cameras.count : static_cast<int>(cameras.list.size());
    if (n < 2 || n > 8) {
      fail(cameras.list.empty() ? "cameras.count" : "cameras.list",
           "a rig needs 2..8 cameras, found " + std::to_string(n) +
               " (output.video: none writes a scene without cameras)");
    }
    if (!cameras.list.empty() && cameras.count != n) {
      fail("cameras.count", "is " + std::to_string(cameras.count) + " but cameras.list holds " +
                                std::to_string(n) + " cameras");
    }
    range("cameras.width_px", cameras.width_px, 16, 8192, "16..8192");
    range("cameras.height_px", cameras.height_px, 16, 8192, "16..8192");
    range("cameras.fx_px", cameras.fx_px, 1, 1e5, "> 0");
    range("cameras.aspect", cameras.aspect, 0.5, 2, "0.5..2");
    range("cameras.k1", cameras.k1, -1, 1, "-1..1");
    range("cameras.k2", cameras.k2, -1, 1, "-1..1");
    range("cameras.p1", cameras.p1, -0.05, 0.05, "-0.05..0.05");
    range("cameras.p2", cameras.p2, -0.05, 0.05, "-0.05..0.05");
    range("cameras.k3", cameras.k3, -1, 1, "-1..1");
    range("cameras.fx_variation", cameras.fx_variation, 0, 0.2, "0..0.2");
    range("cameras.principal_point_std_px", cameras.principal_point_std_px, 0, 100, "0..100");
    range("cameras.k1_std", cameras.k1_std, 0, 0.2, "0..0.2");
    range("cameras.k2_std", cameras.k2_std, 0, 0.2, "0..0.2");
    range("cameras.tangential_std", cameras.tangential_std, 0, 0.01, "0..0.01");
    range("cameras.ring_radius_m", cameras.ring_radius_m, 0.1, 100, "0.1..100 m");
    range("cameras.height_m", cameras.height_m, -10, 100, "-10..100 m");
    range("cameras.azimuth_span_deg", cameras.azimuth_span_deg, 0, 360, "0..360");
    range("cameras.position_std_m", cameras.position_std_m, 0, 1, "0..1 m");
    range("cameras.roll_std_deg", cameras.roll_std_deg, 0, 30, "0..30");
    for (std::size_t i = 0; i < cameras.list.size(); ++i) {
      const CameraSpec& c = cameras.list[i];
      const std::string key = "cameras.list[" + std::to_string(i) + "]";
      if (!c.position_m.allFinite() || !c.look_at_m.allFinite()) fail(key, "non-finite position");
      if ((c.look_at_m - c.position_m).norm() < 1e-3) {
        fail(key + ".look_at_m", "must differ from position_m");
      }
      const Eigen::Vector3d d = (c.look_at_m - c.position_m).normalized();
      if (std::abs(d.y()) > 0.999) {
        fail(key + ".look_at_m", "looks straight up or down (the image up direction is undefined)");
      }
    }
    range("render.supersampling", render.supersampling, 1, 4, "1..4");
    range("render.optical_blur_sigma_px", render.optical_blur_sigma_px, 0, 5, "0..5 px");
    range("render.ambient", render.ambient, 0, 2, "0..2");
    range("render.diffuse", render.diffuse, 0, 2, "0..2");
    range("render.threads", render.threads, 1, 64, "1..64");
    range("effects.read_noise_dn", effects.read_noise_dn, 0, 100, "0..100 DN");
    range("effects.shot_noise_dn", effects.shot_noise_dn, 0, 10, "0..10 DN");
    range("effects.exposure_variation", effects.exposure_variation, 0, 0.9, "0..0.9");
    range("effects.white_balance_variation", effects.white_balance_variation, 0, 0.9, "0..0.9");
    range("effects.exposure_s", effects.exposure_s, 0, 1.0 / fps, "0 .. 1 / fps seconds");
    range("effects.blur_samples", effects.blur_samples, 2, 32, "2..32");
    range("effects.timestamp_jitter_s", effects.timestamp_jitter_s, 0, 0.2499 / fps,
          "0 .. 0.25 / fps seconds");
    range("effects.drop_probability", effects.drop_probability, 0, 0.5, "0..0.5");
    range("effects.max_start_offset_s", effects.max_start_offset_s, 0, 10, "0..10 s");
    range("output.video_quality", output.video_quality, 1, 100, "1..100");
  } else if (subject == SubjectKind::kBoard) {
    fail("output.video", "a board scene needs cameras (video avi, png or jpg), found none");
  }
}

SceneOptions ParseSceneText(const std::string& text, const std::string& source, bool json) {
  YAML::Node root;
  if (json) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error& e) {
      ThrowInputError(source, AtByte(e.byte), std::string("JSON syntax error: ") + e.what());
    }
    if (!j.is_object()) ThrowInputError(source, "", "expected a JSON object of scene keys");
    root = JsonToYaml(j);
  } else {
    try {
      root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      ThrowInputError(source, AtLine(static_cast<std::uint64_t>(e.mark.line + 1)),
                      "YAML syntax error: " + e.msg);
    }
    if (root.IsNull() || !root) ThrowInputError(source, "", "the scene file is empty");
    if (!root.IsMap()) ThrowInputError(source, "", "expected a map of scene keys");
  }
  SceneOptions o;
  ReadOptions(root, source, &o);
  o.Check(source);
  // Cameras that see nothing of the capture volume.
  if (o.has_cameras()) {
    try {
      MakeSceneRig(o, EstimateCaptureVolume(o));
    } catch (const InputError& e) {
      ThrowInputError(source, "", e.what());
    }
  }
  return o;
}

SceneOptions ReadSceneFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInputError(path, "", "cannot open the scene file");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  std::string ext = path.size() >= 5 ? path.substr(path.size() - 5) : "";
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  bool json = ext == ".json";
  if (!json && !(ext == ".yaml" || (path.size() >= 4 && path.substr(path.size() - 4) == ".yml"))) {
    const std::size_t first = text.find_first_not_of(" \t\r\n");
    json = first != std::string::npos && text[first] == '{';
  }
  return ParseSceneText(text, path, json);
}

std::string FormatSceneYaml(const SceneOptions& o) {
  std::ostringstream y;
  y << "# meshsteer synthetic scene (every key; ReadSceneFile reads this file back)\n";
  y << "name: " << Quote(o.name) << "\n";
  y << "description: " << Quote(o.description) << "\n";
  y << "seed: " << o.seed << "\n";
  y << "subject: " << kSubjectNames.Name(o.subject) << "\n";
  y << "frames: " << o.frames << "\n";
  y << "fps: " << Num(o.fps) << "\n";
  const CreatureSceneOptions& c = o.creature;
  y << "creature:\n"
    << "  kind: " << c.kind << "\n"
    << "  target_vertices: " << c.target_vertices << "\n"
    << "  size_m: " << Num(c.size_m) << "\n"
    << "  muscle_bulge_scale: " << Num(c.muscle_bulge_scale) << "\n"
    << "  skin_crease_scale: " << Num(c.skin_crease_scale) << "\n"
    << "  individual_variation: " << Num(c.individual_variation) << "\n"
    << "  seed: " << c.seed << "\n";
  const GaitSceneOptions& g = o.gait;
  y << "gait:\n"
    << "  style: " << g.style << "\n"
    << "  speed_mps: " << Num(g.speed_mps) << "\n"
    << "  stride_frequency_hz: " << Num(g.stride_frequency_hz) << "\n"
    << "  duty_factor: " << Num(g.duty_factor) << "\n"
    << "  swing_height_m: " << Num(g.swing_height_m) << "\n"
    << "  body_bob_m: " << Num(g.body_bob_m) << "\n"
    << "  amplitude: " << Num(g.amplitude) << "\n"
    << "  turn_rate_rad_per_s: " << Num(g.turn_rate_rad_per_s) << "\n"
    << "  leg_phases: [";
  for (std::size_t i = 0; i < g.leg_phases.size(); ++i) {
    y << (i ? ", " : "") << Num(g.leg_phases[i]);
  }
  y << "]\n";
  const MarkerSceneOptions& m = o.markers;
  y << "markers:\n"
    << "  kind: " << kMarkerNames.Name(m.kind) << "\n"
    << "  names: [";
  for (std::size_t i = 0; i < m.names.size(); ++i) y << (i ? ", " : "") << Quote(m.names[i]);
  y << "]\n"
    << "  num_spread: " << m.num_spread << "\n"
    << "  skin_offset_m: " << Num(m.skin_offset_m) << "\n"
    << "  first_tag_id: " << m.first_tag_id << "\n"
    << "  tag_size_m: " << Num(m.tag_size_m) << "\n"
    << "  tag_border_m: " << Num(m.tag_border_m) << "\n"
    << "  tag_lift_m: " << Num(m.tag_lift_m) << "\n"
    << "  sphere_radius_m: " << Num(m.sphere_radius_m) << "\n";
  // Written only for two performers, so that one-performer scenes keep their scene.yaml.
  if (o.performers.count != 1) {
    const PerformersSceneOptions& p = o.performers;
    y << "performers:\n"
      << "  count: " << p.count << "\n"
      << "  follow_distance_m: " << Num(p.follow_distance_m) << "\n"
      << "  phase_offset: " << Num(p.phase_offset) << "\n"
      << "  rear_seed: " << p.rear_seed << "\n";
  }
  const BoardSceneOptions& b = o.board;
  y << "board:\n"
    << "  kind: " << b.kind << "\n"
    << "  cols: " << b.cols << "\n"
    << "  rows: " << b.rows << "\n"
    << "  square_m: " << Num(b.square_m) << "\n"
    << "  marker_m: " << Num(b.marker_m) << "\n"
    << "  spacing_ratio: " << Num(b.spacing_ratio) << "\n"
    << "  dictionary: " << b.dictionary << "\n"
    << "  first_id: " << b.first_id << "\n"
    << "  margin_m: " << Num(b.margin_m) << "\n"
    << "  centre_m: " << Vec(b.centre_m) << "\n"
    << "  range_m: " << Vec(b.range_m) << "\n"
    << "  yaw_period_s: " << Num(b.yaw_period_s) << "\n"
    << "  tilt_deg: " << Num(b.tilt_deg) << "\n";
  const CameraSceneOptions& k = o.cameras;
  y << "cameras:\n"
    << "  count: " << k.count << "\n"
    << "  width_px: " << k.width_px << "\n"
    << "  height_px: " << k.height_px << "\n"
    << "  fx_px: " << Num(k.fx_px) << "\n"
    << "  aspect: " << Num(k.aspect) << "\n"
    << "  k1: " << Num(k.k1) << "\n"
    << "  k2: " << Num(k.k2) << "\n"
    << "  p1: " << Num(k.p1) << "\n"
    << "  p2: " << Num(k.p2) << "\n"
    << "  k3: " << Num(k.k3) << "\n"
    << "  fx_variation: " << Num(k.fx_variation) << "\n"
    << "  principal_point_std_px: " << Num(k.principal_point_std_px) << "\n"
    << "  k1_std: " << Num(k.k1_std) << "\n"
    << "  k2_std: " << Num(k.k2_std) << "\n"
    << "  tangential_std: " << Num(k.tangential_std) << "\n"
    << "  ring_radius_m: " << Num(k.ring_radius_m) << "\n"
    << "  height_m: " << Num(k.height_m) << "\n"
    << "  target_height_m: " << Num(k.target_height_m) << "\n"
    << "  azimuth_start_deg: " << Num(k.azimuth_start_deg) << "\n"
    << "  azimuth_span_deg: " << Num(k.azimuth_span_deg) << "\n"
    << "  position_std_m: " << Num(k.position_std_m) << "\n"
    << "  roll_std_deg: " << Num(k.roll_std_deg) << "\n";
  if (k.list.empty()) {
    y << "  list: []\n";
  } else {
    y << "  list:\n";
    for (const CameraSpec& s : k.list) {
      y << "    - {name: " << Quote(s.name) << ", position_m: " << Vec(s.position_m)
        << ", look_at_m: " << Vec(s.look_at_m) << "}\n";
    }
  }
  const RenderSceneOptions& r = o.render;
  y << "render:\n"
    << "  supersampling: " << r.supersampling << "\n"
    << "  optical_blur_sigma_px: " << Num(r.optical_blur_sigma_px) << "\n"
    << "  ambient: " << Num(r.ambient) << "\n"
    << "  diffuse: " << Num(r.diffuse) << "\n"
    << "  background: " << (r.background ? "true" : "false") << "\n"
    << "  threads: " << r.threads << "\n";
  const EffectsSceneOptions& e = o.effects;
  y << "effects:\n"
    << "  read_noise_dn: " << Num(e.read_noise_dn) << "\n"
    << "  shot_noise_dn: " << Num(e.shot_noise_dn) << "\n"
    << "  exposure_variation: " << Num(e.exposure_variation) << "\n"
    << "  white_balance_variation: " << Num(e.white_balance_variation) << "\n"
    << "  exposure_s: " << Num(e.exposure_s) << "\n"
    << "  blur_samples: " << e.blur_samples << "\n"
    << "  timestamp_jitter_s: " << Num(e.timestamp_jitter_s) << "\n"
    << "  drop_probability: " << Num(e.drop_probability) << "\n"
    << "  max_start_offset_s: " << Num(e.max_start_offset_s) << "\n";
  const OutputSceneOptions& out = o.output;
  y << "output:\n"
    << "  video: " << kVideoNames.Name(out.video) << "\n"
    << "  video_quality: " << out.video_quality << "\n"
    << "  mesh: " << (out.mesh ? "true" : "false") << "\n"
    << "  truth2d: " << (out.truth2d ? "true" : "false") << "\n"
    << "  overwrite: " << (out.overwrite ? "true" : "false") << "\n";
  return y.str();
}

}  // namespace meshsteer::scene
