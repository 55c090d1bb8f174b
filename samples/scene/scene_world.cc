#include "samples/scene/scene_world.h"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/error.h"

namespace meshsteer::scene {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

creatures::GaitStyle StyleFromName(const std::string& s) {
  if (s == "walk") return creatures::GaitStyle::kWalk;
  if (s == "trot") return creatures::GaitStyle::kTrot;
  if (s == "gallop") return creatures::GaitStyle::kGallop;
  if (s == "run") return creatures::GaitStyle::kRun;
  if (s == "curved-walk") return creatures::GaitStyle::kCurvedWalk;
  ThrowInputError("", "key 'gait.style'",
                  "expected walk, trot, gallop, run or curved-walk, found '" + s + "'");
}

creatures::CreatureKind KindOf(const SceneOptions& o) {
  return o.creature.kind == "biped" ? creatures::CreatureKind::kBiped
                                    : creatures::CreatureKind::kQuadruped;
}

// The gait's ground path (gait.cc PathAt): straight along +z, or a circle turning towards +x.
Eigen::Vector3d PathPosition(const creatures::GaitOptions& g, double t) {
  const double w = g.turn_rate_rad_per_s;
  const double v = g.speed_mps;
  if (std::abs(w) < 1e-12) return Eigen::Vector3d(0.0, 0.0, v * t);
  return Eigen::Vector3d(v / w * (1.0 - std::cos(w * t)), 0.0, v / w * std::sin(w * t));
}

}  // namespace

std::uint64_t DeriveSeed(std::uint64_t seed, const std::string& stream, std::uint64_t index) {
  std::uint64_t h = SplitMix64(seed);
  for (char c : stream) h = SplitMix64(h ^ static_cast<unsigned char>(c));
  return SplitMix64(h ^ SplitMix64(index + 0x51ed2701ULL));
}

creatures::Creature MakeSceneCreature(const SceneOptions& options,
                                      creatures::CreatureSummary* summary) {
  const CreatureSceneOptions& c = options.creature;
  creatures::CreatureBuildOptions build;
  build.target_vertices = c.target_vertices;
  build.muscle_bulge_scale = c.muscle_bulge_scale;
  build.skin_crease_scale = c.skin_crease_scale;
  build.individual_variation = c.individual_variation;
  build.seed = c.seed;
  if (KindOf(options) == creatures::CreatureKind::kBiped) {
    creatures::BipedOptions b;
    b.height_m = c.size_m;
    b.build = build;
    return creatures::MakeBiped(b, summary);
  }
  creatures::QuadrupedOptions q;
  q.withers_height_m = c.size_m;
  q.build = build;
  return creatures::MakeQuadruped(q, summary);
}

creatures::GaitOptions MakeSceneGait(const SceneOptions& options) {
  const GaitSceneOptions& s = options.gait;
  creatures::GaitOptions g;
  try {
    g = creatures::GaitOptions::ForStyle(StyleFromName(s.style), KindOf(options));
  } catch (const InputError& e) {
    ThrowInputError("", "key 'gait.style'", e.what());
  }
  g.num_frames = options.frames;
  g.rate_hz = options.fps;
  if (s.speed_mps != -1.0) g.speed_mps = s.speed_mps;
  if (s.stride_frequency_hz != -1.0) g.stride_frequency_hz = s.stride_frequency_hz;
  if (s.duty_factor != -1.0) g.duty_factor = s.duty_factor;
  if (s.swing_height_m != -1.0) g.swing_height_m = s.swing_height_m;
  if (s.body_bob_m != -1.0) g.body_bob_m = s.body_bob_m;
  g.amplitude = s.amplitude;
  // curved-walk keeps its own turn rate unless one is given.
  if (s.turn_rate_rad_per_s != 0.0 || g.style != creatures::GaitStyle::kCurvedWalk) {
    g.turn_rate_rad_per_s = s.turn_rate_rad_per_s;
  }
  if (!s.leg_phases.empty()) g.leg_phases = s.leg_phases;
  try {
    g.Check();
  } catch (const InputError& e) {
    ThrowInputError("", "gait", e.what());
  }
  return g;
}

Eigen::Vector3d PathCentringShift(const SceneOptions& options) {
  const creatures::GaitOptions g = MakeSceneGait(options);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  const double lag = options.two_performers() ? RearTimeLag(options) : 0.0;
  for (int f = 0; f < options.frames; ++f) {
    const Eigen::Vector3d p = PathPosition(g, g.start_time_s + f / g.rate_hz);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
    if (options.two_performers()) {
      const Eigen::Vector3d r = PathPosition(g, g.start_time_s + f / g.rate_hz - lag);
      lo = lo.cwiseMin(r);
      hi = hi.cwiseMax(r);
    }
  }
  Eigen::Vector3d shift = -0.5 * (lo + hi);
  shift.y() = 0.0;
  return shift;
}

double MarkerCentreOffset(const SceneOptions& options) {
  const MarkerSceneOptions& m = options.markers;
  return m.skin_offset_m + (m.kind == MarkerKind::kAprilTag ? m.tag_lift_m : m.sphere_radius_m);
}

creatures::MarkerOptions MakeSceneMarkerOptions(const SceneOptions& options) {
  creatures::MarkerOptions m;
  m.names = options.markers.names;
  m.num_spread_markers = options.markers.num_spread;
  m.offset_along_normal_m = MarkerCentreOffset(options);
  m.rate_hz = options.fps;
  return m;
}

std::vector<creatures::Pose> MakeScenePoses(const creatures::Creature& creature,
                                            const SceneOptions& options) {
  std::vector<creatures::Pose> poses = creatures::GenerateGait(creature, MakeSceneGait(options));
  const Rigid3 shift(Eigen::Quaterniond::Identity(), PathCentringShift(options));
  for (creatures::Pose& p : poses) p.world_from_root = shift * p.world_from_root;
  return poses;
}

creatures::Pose ScenePoseAt(const creatures::Creature& creature, const SceneOptions& options,
                            double time_s) {
  creatures::GaitOptions g = MakeSceneGait(options);
  g.start_time_s = time_s;
  g.num_frames = 1;
  creatures::Pose p = creatures::GenerateGait(creature, g).at(0);
  p.world_from_root =
      Rigid3(Eigen::Quaterniond::Identity(), PathCentringShift(options)) * p.world_from_root;
  return p;
}

double RearTimeLag(const SceneOptions& options) {
  return options.performers.follow_distance_m / MakeSceneGait(options).speed_mps;
}

creatures::Creature MakeRearPerformer(const SceneOptions& options) {
  SceneOptions rear = options;
  rear.creature.seed = options.performers.rear_seed;
  return MakeSceneCreature(rear);
}

creatures::GaitOptions MakeRearGait(const SceneOptions& options) {
  creatures::GaitOptions g = MakeSceneGait(options);
  const double lag = RearTimeLag(options);
  // Leg i's cycle is f t - phase_i: started lag earlier, phase_i + offset - f lag keeps it
  // offset cycles behind the front's leg i at the same instant.
  for (double& p : g.leg_phases) {
    double q = p + options.performers.phase_offset - g.stride_frequency_hz * lag;
    q -= std::floor(q);
    p = q >= 1.0 ? 0.0 : q;
  }
  g.start_time_s -= lag;
  return g;
}

std::vector<creatures::Pose> MakeRearPoses(const creatures::Creature& rear,
                                           const SceneOptions& options) {
  std::vector<creatures::Pose> poses = creatures::GenerateGait(rear, MakeRearGait(options));
  const Rigid3 shift(Eigen::Quaterniond::Identity(), PathCentringShift(options));
  for (creatures::Pose& p : poses) p.world_from_root = shift * p.world_from_root;
  return poses;
}

creatures::Pose RearPoseAt(const creatures::Creature& rear, const SceneOptions& options,
                           double time_s) {
  creatures::GaitOptions g = MakeRearGait(options);
  g.start_time_s += time_s;
  g.num_frames = 1;
  creatures::Pose p = creatures::GenerateGait(rear, g).at(0);
  p.world_from_root =
      Rigid3(Eigen::Quaterniond::Identity(), PathCentringShift(options)) * p.world_from_root;
  return p;
}

creatures::Creature JoinPerformers(const creatures::Creature& front,
                                   const creatures::Creature& rear, double follow_distance_m) {
  creatures::Creature c;
  c.kind = front.kind;
  c.name = "two performers";
  const int nf = front.num_vertices(), nr = rear.num_vertices();
  Eigen::Matrix3Xd rear_rest = rear.rest_vertices_m;
  rear_rest.row(2).array() -= follow_distance_m;
  c.rest_vertices_m = JoinPerformerVertices(front.rest_vertices_m, rear_rest);
  c.rest_normals = JoinPerformerVertices(front.rest_normals, rear.rest_normals);
  c.triangles.resize(3, front.num_triangles() + rear.num_triangles());
  c.triangles << front.triangles, (rear.triangles.array() + nf).matrix();
  c.part_labels = front.part_labels;
  const int nj = front.skeleton.num_joints();
  for (int label : rear.part_labels) c.part_labels.push_back(label + nj);
  for (const auto& [name, v] : front.marker_vertices) c.marker_vertices["front_" + name] = v;
  for (const auto& [name, v] : rear.marker_vertices) c.marker_vertices["rear_" + name] = v + nf;
  for (const std::string& n : front.default_marker_names) {
    c.default_marker_names.push_back("front_" + n);
  }
  for (const std::string& n : rear.default_marker_names) {
    c.default_marker_names.push_back("rear_" + n);
  }
  MESHSTEER_CHECK(c.num_vertices() == nf + nr);
  return c;
}

Eigen::Matrix3Xd JoinPerformerVertices(const Eigen::Matrix3Xd& front_vertices_m,
                                       const Eigen::Matrix3Xd& rear_vertices_m) {
  Eigen::Matrix3Xd v(3, front_vertices_m.cols() + rear_vertices_m.cols());
  v << front_vertices_m, rear_vertices_m;
  return v;
}

std::vector<PerformerHorseMarker> TwoPerformerHorseMapping() {
  return {{"front_head", "head"},        {"front_upper_back", "withers"},
          {"rear_pelvis", "sacrum"},     {"front_foot_l", "hoof_fl"},
          {"front_foot_r", "hoof_fr"},   {"rear_foot_l", "hoof_hl"},
          {"rear_foot_r", "hoof_hr"}};
}

std::string TwoPerformerHorseSpecYaml(const std::map<std::string, int>& horse_marker_vertices,
                                      const std::string& header) {
  std::ostringstream y;
  y << header;
  y << "markers:   # performer marker (two-performer scene) -> horse vertex (0-based)\n";
  for (const PerformerHorseMarker& m : TwoPerformerHorseMapping()) {
    const auto it = horse_marker_vertices.find(m.horse_marker);
    if (it == horse_marker_vertices.end()) {
      ThrowInputError("horse markers", "marker '" + m.horse_marker + "'",
                      "the horse has no marker of that name (the two-performer spec maps " +
                          m.performer_marker + " onto it)");
    }
    y << "  " << m.performer_marker << ": " << it->second << "   # the horse's "
      << m.horse_marker << "\n";
  }
  y << "reference: [rear_pelvis, front_upper_back]   # sacrum - withers, nearly rigid\n"
    << "limbs:\n"
    << "  - [front_upper_back, front_foot_l]\n"
    << "  - [front_upper_back, front_foot_r]\n"
    << "  - [rear_pelvis, rear_foot_l]\n"
    << "  - [rear_pelvis, rear_foot_r]\n"
    << "  - [front_upper_back, front_head]\n";
  return y.str();
}

Eigen::Vector3f MarkerColour(int k) {
  static const Eigen::Vector3f kPalette[] = {
      {0.95f, 0.10f, 0.10f},  // red
      {0.10f, 0.85f, 0.15f},  // green
      {0.15f, 0.25f, 0.95f},  // blue
      {0.95f, 0.90f, 0.10f},  // yellow
      {0.90f, 0.10f, 0.90f},  // magenta
      {0.10f, 0.90f, 0.90f},  // cyan
      {0.55f, 0.95f, 0.10f},  // lime (orange was lost in the horse's brown skin)
      {0.55f, 0.20f, 0.95f},  // violet
  };
  return kPalette[k % 8];
}

std::string MarkerColourName(int k) {
  static const char* kNames[] = {"red",     "green", "blue",   "yellow",
                                 "magenta", "cyan",  "lime",   "violet"};
  return kNames[k % 8];
}

render::BoardSpec MakeSceneBoardSpec(const SceneOptions& options) {
  const BoardSceneOptions& b = options.board;
  if (b.kind == "aprilgrid") {
    render::AprilGridSpec s;
    s.cols = b.cols;
    s.rows = b.rows;
    s.tag_size_m = b.square_m;
    s.spacing_ratio = b.spacing_ratio;
    s.first_id = b.first_id;
    s.margin_m = b.margin_m;
    return s;
  }
  if (b.kind == "charuco") {
    render::CharucoSpec s;
    s.squares_x = b.cols;
    s.squares_y = b.rows;
    s.square_m = b.square_m;
    s.marker_m = b.marker_m;
    s.dictionary = b.dictionary;
    s.margin_m = b.margin_m;
    return s;
  }
  render::ChessboardSpec s;
  s.inner_cols = b.cols;
  s.inner_rows = b.rows;
  s.square_m = b.square_m;
  s.margin_m = b.margin_m;
  return s;
}

Rigid3 SceneBoardPoseAt(const SceneOptions& options, double t) {
  const BoardSceneOptions& b = options.board;
  // Seeded phases and incommensurate periods: smooth, non-repeating wander in [-1, 1].
  auto phase = [&](int k) {
    return 2.0 * kPi * static_cast<double>(DeriveSeed(options.seed, "board", k) >> 11) /
           9007199254740992.0;
  };
  auto wander = [&](int axis) {
    const double p1 = 7.3 + 2.1 * axis, p2 = 3.1 + 0.7 * axis;
    return 0.65 * std::sin(2 * kPi * t / p1 + phase(axis)) +
           0.35 * std::sin(2 * kPi * t / p2 + phase(axis + 3));
  };
  const Eigen::Vector3d centre =
      b.centre_m + Eigen::Vector3d(b.range_m.x() * wander(0), b.range_m.y() * wander(1),
                                   b.range_m.z() * wander(2));
  const double yaw = phase(6) + 2 * kPi * t / b.yaw_period_s;
  const double tilt = b.tilt_deg * kPi / 180.0;
  const double pitch = tilt * std::sin(2 * kPi * t / 4.3 + phase(7));
  const double roll = 0.6 * tilt * std::sin(2 * kPi * t / 5.9 + phase(8));
  const Eigen::Vector3d n0(std::sin(yaw), 0.0, std::cos(yaw));  // face normal, towards viewers
  const Eigen::Vector3d u0 = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d r0 = u0.cross(n0);  // right, as seen from the front
  const Eigen::Matrix3d tilt_r = (Eigen::AngleAxisd(pitch, r0) * Eigen::AngleAxisd(roll, n0))
                                     .toRotationMatrix();
  const Eigen::Vector3d n = tilt_r * n0, u = tilt_r * u0, r = tilt_r * r0;
  const render::BoardSpec spec = MakeSceneBoardSpec(options);
  const render::BoardGeometry geo = render::MakeBoardGeometry(spec);
  const double cx = 0.5 * (geo.x_min_m + geo.x_max_m), cy = 0.5 * (geo.y_min_m + geo.y_max_m);
  Eigen::Matrix3d world_from_board;
  Eigen::Vector3d centre_in_board;
  if (b.kind == "aprilgrid") {  // x right, y up, z out of the face
    world_from_board << r, u, n;
    centre_in_board = Eigen::Vector3d(cx, -cy, 0.0);
  } else {  // chessboard / ChArUco: x right, y down, z into the board
    world_from_board << r, -u, -n;
    centre_in_board = Eigen::Vector3d(cx, cy, 0.0);
  }
  return Rigid3(world_from_board, centre - world_from_board * centre_in_board);
}

}  // namespace meshsteer::scene
