#include "samples/scene/scene_writer.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <ctime>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

#include "calib/rig_io.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/formats/marker_io.h"
#include "samples/render/effects.h"
#include "samples/render/renderer.h"
#include "samples/render/writers.h"
#include "samples/scene/scene_world.h"
#include "transfer/mesh_io.h"

namespace meshsteer::scene {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;
constexpr const char* kReadmeTitle = "# meshsteer synthetic scene";

// Portable seeded random numbers (same values on every platform).
class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed) {}
  double Uniform() {  // [0, 1)
    state_ += 0x9e3779b97f4a7c15ULL;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) / 9007199254740992.0;
  }
  double Normal() {  // Box-Muller
    const double u1 = 1.0 - Uniform(), u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }

 private:
  std::uint64_t state_;
};

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

double CpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

// cam_from_world of a camera at `eye` looking at `target`, world y up, image y down; then
// rolled by `roll_rad` about the optical axis.
Rigid3 LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll_rad) {
  const Eigen::Vector3d forward = (target - eye).normalized();
  const Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitY()).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << right, down, forward;
  const Eigen::Matrix3d cam_from_world =
      Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
      world_from_cam.transpose();
  Eigen::Quaterniond q(cam_from_world);
  q.normalize();
  return Rigid3(q, -(q * eye));
}

std::string Fmt(const char* format, double v) {
  char b[64];
  std::snprintf(b, sizeof(b), format, v);
  return b;
}

std::string Shortest(double v) {
  char buf[40];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof(buf), "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

void WriteTextFile(const fs::path& path, const std::string& text) {
  AtomicOutputFile out(path);
  out.stream() << text;
  out.Commit();
}

// What the renderer needs at one instant.
struct Instant {
  Eigen::Matrix3Xd vertices_m;               // creature (empty for board scenes)
  creatures::MarkerSurfaceFrame surface;     // creature markers
  Rigid3 world_from_board;                   // board scenes
};

// The assembled world of a scene.
struct World {
  const SceneOptions* options = nullptr;
  bool creature_scene = true;
  creatures::Creature creature;  // with two performers: both, joined (JoinPerformers)
  std::vector<creatures::Creature> performers;  // two performers: front, rear
  creatures::MarkerSet marker_set;
  std::vector<Eigen::Matrix3Xd> frames;  // mesh frames at f / fps
  std::vector<creatures::MarkerSurfaceFrame> surface;
  MarkerTrajectories markers;  // marker centres (creature) or board corners
  render::BoardSpec board_spec;
  render::BoardGeometry board_geometry;
  std::vector<Rigid3> board_poses;

  Instant At(double t) const {
    Instant in;
    const SceneOptions& o = *options;
    const double fpos = t * o.fps;
    const long f = std::lround(fpos);
    // Nominal frame times (GenerateFrameTimes: i * (1 / fps)) may differ from the gait's
    // f / fps in the last bit; both are frame f.
    const bool nominal =
        f >= 0 && f < o.frames && std::abs(t - static_cast<double>(f) / o.fps) < 1e-9;
    if (creature_scene) {
      if (nominal) {
        in.vertices_m = frames[f];
        in.surface = surface[f];
      } else {
        if (performers.empty()) {
          in.vertices_m = creatures::PoseVertices(creature, ScenePoseAt(creature, o, t));
        } else {
          in.vertices_m = JoinPerformerVertices(
              creatures::PoseVertices(performers[0], ScenePoseAt(performers[0], o, t)),
              creatures::PoseVertices(performers[1], RearPoseAt(performers[1], o, t)));
        }
        std::vector<creatures::MarkerSurfaceFrame> s;
        creatures::MarkersFromVertexFrames(creature, {in.vertices_m}, MakeSceneMarkerOptions(o),
                                           &s);
        in.surface = s.at(0);
      }
    } else {
      in.world_from_board = nominal ? board_poses[f] : SceneBoardPoseAt(o, t);
    }
    return in;
  }

  render::Scene SceneAt(double t) const {
    const SceneOptions& o = *options;
    const Instant in = At(t);
    render::Scene scene;
    if (creature_scene && !performers.empty()) {
      // Two bodies: the rear performer in a blue costume, so that the two are told apart.
      const int nf = performers[0].num_vertices();
      for (int k = 0; k < 2; ++k) {
        render::SceneMesh mesh;
        mesh.name = k == 0 ? "front performer" : "rear performer";
        mesh.vertices_in_world_m = k == 0 ? in.vertices_m.leftCols(nf)
                                          : in.vertices_m.rightCols(in.vertices_m.cols() - nf);
        mesh.triangles = performers[k].triangles;
        mesh.albedo_rgb = k == 0 ? Eigen::Vector3f(0.78f, 0.62f, 0.52f)
                                 : Eigen::Vector3f(0.45f, 0.55f, 0.78f);
        scene.meshes.push_back(std::move(mesh));
      }
    } else if (creature_scene) {
      render::SceneMesh mesh;
      mesh.name = creature.name.empty() ? "creature" : creature.name;
      mesh.vertices_in_world_m = in.vertices_m;
      mesh.triangles = creature.triangles;
      mesh.albedo_rgb = creature.kind == creatures::CreatureKind::kQuadruped
                            ? Eigen::Vector3f(0.55f, 0.38f, 0.26f)
                            : Eigen::Vector3f(0.78f, 0.62f, 0.52f);
      scene.meshes.push_back(std::move(mesh));
    }
    if (creature_scene) {
      // The renderer lifts the centre by `lift` along the normal; the markers' positions are
      // centres (offset MarkerCentreOffset), so hand it the point `lift` below.
      const double lift = o.markers.kind == MarkerKind::kAprilTag ? o.markers.tag_lift_m
                                                                  : o.markers.sphere_radius_m;
      for (int k = 0; k < static_cast<int>(marker_set.names.size()); ++k) {
        render::SceneMarker m;
        m.name = marker_set.names[k];
        m.style = o.markers.kind == MarkerKind::kAprilTag ? render::MarkerStyle::kAprilTag
                                                          : render::MarkerStyle::kSphere;
        m.tag_id = o.markers.first_tag_id + k;
        m.normal_in_world = in.surface.normals.col(k);
        m.position_in_world_m = in.surface.positions_m.col(k) - lift * m.normal_in_world;
        m.tangent_in_world = in.surface.tangents.col(k);
        m.colour_rgb = MarkerColour(k);
        scene.markers.push_back(m);
      }
    } else {
      render::SceneBoard board;
      board.name = "board";
      board.spec = board_spec;
      board.world_from_board = in.world_from_board;
      scene.boards.push_back(board);
    }
    return scene;
  }
};

void BuildWorld(const SceneOptions& o, World* world) {
  World& w = *world;
  w.options = &o;
  w.creature_scene = o.subject == SubjectKind::kCreature;
  if (w.creature_scene) {
    std::vector<creatures::Pose> poses, rear_poses;
    if (o.two_performers()) {
      w.performers.push_back(MakeSceneCreature(o));
      w.performers.push_back(MakeRearPerformer(o));
      w.creature = JoinPerformers(w.performers[0], w.performers[1],
                                  o.performers.follow_distance_m);
      poses = MakeScenePoses(w.performers[0], o);
      rear_poses = MakeRearPoses(w.performers[1], o);
    } else {
      w.creature = MakeSceneCreature(o);
      poses = MakeScenePoses(w.creature, o);
    }
    w.frames.resize(poses.size());
    {
      // Two threads pose the frames (PoseVertices is a pure function).
      const int nt = std::max(1, std::min(o.render.threads, static_cast<int>(poses.size())));
      std::vector<std::thread> threads;
      for (int t = 0; t < nt; ++t) {
        threads.emplace_back([&, t] {
          for (std::size_t f = t; f < poses.size(); f += nt) {
            if (w.performers.empty()) {
              w.frames[f] = creatures::PoseVertices(w.creature, poses[f]);
            } else {
              w.frames[f] = JoinPerformerVertices(
                  creatures::PoseVertices(w.performers[0], poses[f]),
                  creatures::PoseVertices(w.performers[1], rear_poses[f]));
            }
          }
        });
      }
      for (std::thread& t : threads) t.join();
    }
    const creatures::MarkerOptions mo = MakeSceneMarkerOptions(o);
    w.marker_set = creatures::SelectMarkers(w.creature, mo);
    w.markers = creatures::MarkersFromVertexFrames(w.creature, w.frames, mo, &w.surface);
    w.markers.description = "meshsteer synth: true marker centres, preset " + o.name;
  } else {
    w.board_spec = MakeSceneBoardSpec(o);
    w.board_geometry = render::MakeBoardGeometry(w.board_spec);
    const int np = static_cast<int>(w.board_geometry.point_ids.size());
    std::vector<std::string> names;
    for (int id : w.board_geometry.point_ids) names.push_back("board_" + std::to_string(id));
    w.markers = MarkerTrajectories(names, o.frames, o.fps);
    for (int f = 0; f < o.frames; ++f) {
      w.board_poses.push_back(SceneBoardPoseAt(o, f / o.fps));
      for (int k = 0; k < np; ++k) {
        w.markers.Set(f, k, w.board_poses[f] * Eigen::Vector3d(w.board_geometry.points_in_board_m.col(k)));
      }
    }
    w.markers.description = "meshsteer synth: true board corners, preset " + o.name;
  }
}

render::RenderOptions MakeRenderOptions(const SceneOptions& o, const CameraRig& rig, int camera) {
  render::RenderOptions r;
  r.supersampling = o.render.supersampling;
  r.optical_blur_sigma_px = o.render.optical_blur_sigma_px;
  r.ambient = o.render.ambient;
  r.diffuse = o.render.diffuse;
  r.draw_background = o.render.background;
  r.tag_size_m = o.markers.tag_size_m;
  r.tag_border_m = o.markers.tag_border_m;
  r.tag_offset_m = o.markers.tag_lift_m;
  r.sphere_radius_m = o.markers.sphere_radius_m;
  r.sphere_gap_m = 0.0;
  // The room holds every camera.
  double hx = 5.0, hz = 5.0, top = 3.2;
  for (const RigCamera& c : rig.cameras) {
    const Eigen::Vector3d eye = c.cam_from_world.Inverse().translation;
    hx = std::max(hx, std::abs(eye.x()) + 1.0);
    hz = std::max(hz, std::abs(eye.z()) + 1.0);
    top = std::max(top, eye.y() + 0.8);
  }
  r.room_half_x_m = hx;
  r.room_half_z_m = hz;
  r.room_height_m = top;
  r.background_seed = DeriveSeed(o.seed, "room");
  // Per camera: exposure and white balance, noise stream.
  Random rnd(DeriveSeed(o.seed, "exposure", static_cast<std::uint64_t>(camera)));
  const EffectsSceneOptions& e = o.effects;
  r.effects.exposure_gain = 1.0 + e.exposure_variation * (2.0 * rnd.Uniform() - 1.0);
  for (int ch = 0; ch < 3; ++ch) {
    r.effects.white_balance_rgb[ch] = 1.0 + e.white_balance_variation * (2.0 * rnd.Uniform() - 1.0);
  }
  r.effects.read_noise_std_dn = e.read_noise_dn;
  r.effects.shot_noise_dn = e.shot_noise_dn;
  r.effects.jpeg_quality = 0;  // the video writers compress
  r.effects.seed = DeriveSeed(o.seed, "noise", static_cast<std::uint64_t>(camera));
  return r;
}

// Output of one camera: frames arrive in any order and are written in order.
struct CameraSink {
  std::mutex mutex;
  std::unique_ptr<render::MjpegAviWriter> avi;
  std::unique_ptr<render::ImageFolderWriter> folder;
  std::vector<render::FrameTime> times;
  std::vector<int> slots;  // nominal indices of the frames to write, in order
  std::size_t next = 0;    // position in `slots` of the next frame to write
  std::map<std::size_t, render::RenderedFrame> pending;
  std::vector<std::pair<int, double>> stamps;
  std::vector<render::FrameTruth> truth;
  long visible = 0;
};

std::string MarkersYaml(const SceneOptions& o, const World& w) {
  std::ostringstream y;
  y << "# markers.yaml (meshsteer synth): which marker is which.\n"
    << "# `markers:` is the transfer back end's map: name -> mesh vertex (0-based, mesh/*.obj).\n"
    << "# `tracking:` adds what trackers need: tag id or colour, and the offset of the marker\n"
    << "# centre from its vertex along the vertex normal (markers.csv = vertex + offset * normal).\n"
    << "markers:\n";
  for (std::size_t k = 0; k < w.marker_set.names.size(); ++k) {
    y << "  " << w.marker_set.names[k] << ": " << w.marker_set.vertices[k] << "\n";
  }
  const bool tags = o.markers.kind == MarkerKind::kAprilTag;
  y << "tracking:\n"
    << "  kind: " << MarkerKindName(o.markers.kind) << "\n";
  if (tags) {
    y << "  tag_family: tag36h11\n"
      << "  tag_size_m: " << Shortest(o.markers.tag_size_m) << "   # black square side\n"
      << "  tag_border_m: " << Shortest(o.markers.tag_border_m) << "   # white card border\n";
  } else {
    y << "  sphere_radius_m: " << Shortest(o.markers.sphere_radius_m) << "\n";
  }
  y << "  offset_along_normal_m: " << Shortest(MarkerCentreOffset(o)) << "\n"
    << "  mesh_vertices: " << w.creature.num_vertices() << "\n"
    << "  list:\n";
  for (std::size_t k = 0; k < w.marker_set.names.size(); ++k) {
    y << "    - {name: " << w.marker_set.names[k] << ", vertex: " << w.marker_set.vertices[k];
    if (tags) {
      y << ", tag_id: " << o.markers.first_tag_id + static_cast<int>(k);
    } else {
      const Eigen::Vector3f c = MarkerColour(static_cast<int>(k));
      y << ", colour: " << MarkerColourName(static_cast<int>(k)) << ", colour_rgb: ["
        << Shortest(c[0]) << ", " << Shortest(c[1]) << ", " << Shortest(c[2]) << "]";
    }
    y << "}\n";
  }
  return y.str();
}

std::string BoardYaml(const SceneOptions& o) {
  const BoardSceneOptions& b = o.board;
  std::ostringstream y;
  y << "# board.yaml (meshsteer synth): the calibration board of this scene; corner ids and\n"
    << "# the board frame as in samples/render/boards.h (the detecting toolbox's conventions).\n"
    << "kind: " << b.kind << "\n";
  if (b.kind == "aprilgrid") {
    y << "family: tag36h11\ncols: " << b.cols << "\nrows: " << b.rows
      << "\ntag_size_m: " << Shortest(b.square_m) << "\nspacing_ratio: "
      << Shortest(b.spacing_ratio) << "   # Kalibr tagSpacing\nfirst_id: " << b.first_id << "\n";
  } else if (b.kind == "charuco") {
    y << "squares_x: " << b.cols << "\nsquares_y: " << b.rows
      << "\nsquare_m: " << Shortest(b.square_m) << "\nmarker_m: " << Shortest(b.marker_m)
      << "\ndictionary: " << b.dictionary
      << "   # cv::aruco::PREDEFINED_DICTIONARY_NAME (0 = DICT_4X4_50)\n"
      << "layout: opencv-4.6   # CharucoBoard::create + draw of OpenCV 4.6\n";
  } else {
    y << "inner_cols: " << b.cols << "   # OpenCV patternSize.width\ninner_rows: " << b.rows
      << "\nsquare_m: " << Shortest(b.square_m) << "\n";
  }
  y << "margin_m: " << Shortest(b.margin_m) << "\n";
  return y.str();
}

std::string Readme(const SceneOptions& o, const World& w, const CameraRig& rig,
                   const SynthSummary& s) {
  std::ostringstream r;
  r << kReadmeTitle << "\n\n"
    << "Written by `meshsteer synth` (samples/scene). Preset: `" << o.name << "`";
  if (!o.description.empty()) r << " - " << o.description;
  r << ".\nSeed " << o.seed << "; " << o.frames << " frames at " << Shortest(o.fps)
    << " fps. Every option used is in `scene.yaml`; generating from that scene file writes "
       "this folder again, byte for byte.\n\n"
    << "World frame: metres, y up, the floor is y = 0. Cameras: OpenCV conventions (x right, "
       "y down, z forward; pixel centres at integer coordinates).\n\n"
    << "| file | what it is |\n|---|---|\n"
    << "| `scene.yaml` | every scene option (YAML; reproduces this folder) |\n";
  if (o.has_cameras()) {
    r << "| `rig.yaml` | the " << rig.num_cameras()
      << " cameras in meshsteer's calibration format (calib/rig_io.h): intrinsics, k1 k2 p1 p2 "
         "k3, and x_in_cam = R x_in_world + T |\n";
    if (o.output.video == VideoFormat::kAvi) {
      r << "| `cam0.avi`, `cam1.avi`, ... | MJPG videos (quality " << o.output.video_quality
        << "), " << rig.cameras[0].camera.width_px() << "x" << rig.cameras[0].camera.height_px()
        << ", " << Shortest(o.fps) << " fps nominal |\n";
    } else {
      r << "| `cam0/000001." << VideoFormatName(o.output.video)
        << "`, ... | image folders, one per camera; image n = written frame n - 1 |\n";
    }
    r << "| `cam0_timestamps.csv`, ... | `frame_index,timestamp_s`: capture time of each written "
         "frame (seconds; frames are rendered at this time) |\n";
    if (o.output.truth2d) {
      r << "| `truth2d/cam0.csv`, ... | `frame,target,point,u,v,visible`: exact 2D ground truth "
           "per written frame. Markers: point 0 = centre, 1..4 = tag corners in AprilTag's "
           "order (apriltag_detection_t p[0..3]); boards: the corner id (board.yaml). u, v in "
           "OpenCV pixels (apriltag's corners are +0.5 px from these); `visible` = not "
           "occluded, facing the camera and inside the image |\n";
    }
  }
  if (w.creature_scene) {
    if (o.output.mesh) {
      r << "| `mesh/000001.obj`, ... | the true mesh sequence, " << w.creature.num_vertices()
        << " vertices, " << w.creature.num_triangles()
        << " triangles; file n is frame n - 1, at time (n - 1) / fps |\n";
    }
    r << "| `markers.csv` | true 3D marker centres per mesh frame (meshsteer CSV: "
         "`time,NAME.x,NAME.y,NAME.z,...`, metres) = marker vertex + "
      << Shortest(MarkerCentreOffset(o)) << " m x vertex normal |\n"
      << "| `markers.yaml` | `markers:` name -> mesh vertex (the transfer back end's map), and "
         "under `tracking:` each marker's "
      << (o.markers.kind == MarkerKind::kAprilTag ? "tag36h11 id" : "colour")
      << ", vertex and offset |\n"
      << "| `marker_spec.yaml` | only the `markers:` map (what `ReadMarkerSpec` accepts) |\n";
  } else {
    r << "| `board.yaml` | the board: kind, sizes, dictionary / ids |\n"
      << "| `board_points.csv` | `id,x,y,z`: each corner in the board frame (metres; "
         "samples/render/boards.h) |\n"
      << "| `board_poses.csv` | `frame,time_s,qw,qx,qy,qz,tx,ty,tz`: world_from_board per "
         "nominal frame |\n"
      << "| `markers.csv` | the board corners' true 3D positions per nominal frame, named "
         "`board_<id>` (meshsteer CSV) |\n";
  }
  r << "\nWith synchronised cameras, no jitter and no drops (the default), written frame i of "
       "every camera is nominal frame i, and truth2d is the projection of markers.csv frame i "
       "through rig.yaml.";
  if (o.effects.timestamp_jitter_s > 0 || o.effects.drop_probability > 0 ||
      o.effects.max_start_offset_s > 0) {
    r << " **This scene has timestamp jitter, start offsets or dropped frames**: each written "
         "frame was rendered at its camK_timestamps.csv time, so its truth2d is not a markers.csv "
         "frame.";
  }
  if (o.effects.exposure_s > 0) {
    r << " Motion blur: the exposure of " << Shortest(o.effects.exposure_s)
      << " s is centred on the timestamp; truth2d is at the timestamp.";
  }
  r << "\n\nContents: " << s.num_frames << " nominal frames, " << s.num_markers
    << (w.creature_scene ? " markers" : " board corners");
  if (w.creature_scene) r << ", mesh of " << s.num_vertices << " vertices";
  if (!w.performers.empty()) {
    r << " (two performers: vertices 0.." << w.performers[0].num_vertices() - 1
      << " the front one, " << w.performers[0].num_vertices() << ".." << s.num_vertices - 1
      << " the rear one, walking " << Shortest(o.performers.follow_distance_m)
      << " m behind on the same path, " << Shortest(o.performers.phase_offset)
      << " cycles out of step; markers front_* and rear_*)";
  }
  for (const SynthCameraSummary& c : s.cameras) {
    r << "; " << c.name << ": " << c.frames_written << " frames written, " << c.frames_dropped
      << " dropped, " << Fmt("%.1f", c.mean_visible_points) << " visible points per frame";
  }
  r << ".\n";
  return r.str();
}

void WriteCsvLines(const fs::path& path, const std::string& header,
                   const std::vector<std::string>& lines) {
  AtomicOutputFile out(path);
  out.stream() << header << "\n";
  for (const std::string& l : lines) out.stream() << l << "\n";
  out.Commit();
}

}  // namespace

CaptureVolume EstimateCaptureVolume(const SceneOptions& o) {
  CaptureVolume v;
  if (o.subject == SubjectKind::kCreature) {
    const creatures::GaitOptions g = MakeSceneGait(o);
    const Eigen::Vector3d shift = PathCentringShift(o);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    const double w = g.turn_rate_rad_per_s, speed = g.speed_mps;
    // Two performers: the rear one walks the same path, RearTimeLag behind.
    const int walkers = o.two_performers() ? 2 : 1;
    const double lag = o.two_performers() ? RearTimeLag(o) : 0.0;
    for (int f = 0; f < o.frames; ++f) {
      for (int k = 0; k < walkers; ++k) {
        const double t = f / o.fps - k * lag;
        const Eigen::Vector3d p =
            std::abs(w) < 1e-12 ? Eigen::Vector3d(0, 0, speed * t)
                                : Eigen::Vector3d(speed / w * (1 - std::cos(w * t)), 0,
                                                  speed / w * std::sin(w * t));
        lo = lo.cwiseMin(p + shift);
        hi = hi.cwiseMax(p + shift);
      }
    }
    const bool quad = o.creature.kind != "biped";
    const double reach = quad ? 0.85 * o.creature.size_m : 0.4 * o.creature.size_m;
    const double height = quad ? 1.35 * o.creature.size_m : 1.02 * o.creature.size_m;
    v.min_m = Eigen::Vector3d(lo.x() - reach, 0.0, lo.z() - reach);
    v.max_m = Eigen::Vector3d(hi.x() + reach, height, hi.z() + reach);
  } else {
    const render::BoardGeometry geo = render::MakeBoardGeometry(MakeSceneBoardSpec(o));
    const double half = 0.5 * std::hypot(geo.x_max_m - geo.x_min_m, geo.y_max_m - geo.y_min_m);
    v.min_m = o.board.centre_m - o.board.range_m - Eigen::Vector3d::Constant(half);
    v.max_m = o.board.centre_m + o.board.range_m + Eigen::Vector3d::Constant(half);
    v.min_m.y() = std::max(0.0, v.min_m.y());
  }
  return v;
}

CameraRig MakeSceneRig(const SceneOptions& o, const CaptureVolume& volume) {
  const CameraSceneOptions& c = o.cameras;
  const int n = c.list.empty() ? c.count : static_cast<int>(c.list.size());
  Random rnd(DeriveSeed(o.seed, "rig"));
  CameraRig rig;
  for (int k = 0; k < n; ++k) {
    RigCamera cam;
    Eigen::Vector3d eye, target;
    double roll = 0.0;
    // Draw every random number for every camera, so a list and a ring consume the same stream.
    const double n_eye[3] = {rnd.Normal(), rnd.Normal(), rnd.Normal()};
    const double n_target[3] = {rnd.Normal(), rnd.Normal(), rnd.Normal()};
    const double n_roll = rnd.Normal();
    if (c.list.empty()) {
      cam.name = "cam" + std::to_string(k);
      const double span = c.azimuth_span_deg;
      const double step = span >= 360.0 ? span / n : (n > 1 ? span / (n - 1) : 0.0);
      const double az = (c.azimuth_start_deg + step * k) * kPi / 180.0;
      eye = Eigen::Vector3d(c.ring_radius_m * std::sin(az), c.height_m,
                            c.ring_radius_m * std::cos(az));
      target = Eigen::Vector3d(0.0, c.target_height_m, 0.0);
      for (int i = 0; i < 3; ++i) {
        eye[i] += c.position_std_m * (i == 1 ? 0.5 : 1.0) * n_eye[i];
        target[i] += 0.5 * c.position_std_m * n_target[i];
      }
      roll = c.roll_std_deg * kPi / 180.0 * n_roll;
    } else {
      const CameraSpec& s = c.list[k];
      cam.name = s.name.empty() ? "cam" + std::to_string(k) : s.name;
      eye = s.position_m;
      target = s.look_at_m;
    }
    Camera::Params p;
    const double fx = c.fx_px * (1.0 + c.fx_variation * rnd.Normal());
    const double fy = fx * c.aspect * (1.0 + 0.1 * c.fx_variation * rnd.Normal());
    const double cx = (c.width_px - 1) / 2.0 + c.principal_point_std_px * rnd.Normal();
    const double cy = (c.height_px - 1) / 2.0 + c.principal_point_std_px * rnd.Normal();
    const double k1 = c.k1 + c.k1_std * rnd.Normal();
    const double k2 = c.k2 + c.k2_std * rnd.Normal();
    const double p1 = c.p1 + c.tangential_std * rnd.Normal();
    const double p2 = c.p2 + c.tangential_std * rnd.Normal();
    p << fx, fy, cx, cy, k1, k2, p1, p2, c.k3;
    cam.camera = Camera(c.width_px, c.height_px, p);
    cam.cam_from_world = LookAt(eye, target, roll);
    for (const RigCamera& other : rig.cameras) {
      if (other.name == cam.name) {
        ThrowInputError("", "key 'cameras.list[" + std::to_string(k) + "].name'",
                        "repeats the camera name '" + cam.name + "'");
      }
    }
    // Does it see any of the capture volume?
    int seen = 0;
    for (int i = 0; i < 5 && seen == 0; ++i) {
      for (int j = 0; j < 5 && seen == 0; ++j) {
        for (int l = 0; l < 5 && seen == 0; ++l) {
          const Eigen::Vector3d a(i / 4.0, j / 4.0, l / 4.0);
          const Eigen::Vector3d x =
              volume.min_m + a.cwiseProduct(volume.max_m - volume.min_m);
          const Eigen::Vector3d xc = cam.cam_from_world * x;
          if (xc.z() < 0.1) continue;
          const std::optional<Eigen::Vector2d> uv = cam.camera.Project(xc);
          if (uv && uv->x() >= 0 && uv->y() >= 0 && uv->x() <= c.width_px - 1 &&
              uv->y() <= c.height_px - 1) {
            ++seen;
          }
        }
      }
    }
    if (seen == 0) {
      std::ostringstream m;
      m << "camera '" << cam.name << "' at (" << eye.transpose() << ") looking at ("
        << target.transpose() << ") sees nothing of the capture volume (x "
        << volume.min_m.x() << ".." << volume.max_m.x() << ", y " << volume.min_m.y() << ".."
        << volume.max_m.y() << ", z " << volume.min_m.z() << ".." << volume.max_m.z()
        << " m): aim it at the volume";
      ThrowInputError("", c.list.empty() ? "key 'cameras'" : "key 'cameras.list[" +
                                                                  std::to_string(k) + "]'",
                      m.str());
    }
    rig.cameras.push_back(cam);
  }
  return rig;
}

std::vector<double> MotionBlurTimes(double exposure_s, int samples) {
  std::vector<double> times;
  for (int k = 0; k < samples; ++k)
    times.push_back(samples == 1 ? 0.0 : exposure_s * (static_cast<double>(k) / (samples - 1) - 0.5));
  return times;
}

SynthSummary WriteScene(const SceneOptions& o, const std::string& out_dir,
                        const ProgressCallback& progress) {
  const auto t_start = std::chrono::steady_clock::now();
  const double cpu_start = CpuSeconds();
  o.Check();
  SynthSummary s;
  s.out_dir = out_dir;
  s.preset = o.name;
  s.num_frames = o.frames;
  ReportProgress(progress, 0.0, "checking");

  CameraRig rig;
  if (o.has_cameras()) rig = MakeSceneRig(o, EstimateCaptureVolume(o));

  // The output folder: a new one, an empty one, or (overwrite) a previous scene.
  bool replace = false;
  std::error_code ec;
  if (fs::exists(out_dir, ec) && fs::is_directory(out_dir, ec) && !fs::is_empty(out_dir, ec)) {
    std::ifstream readme(fs::path(out_dir) / "README.md");
    std::string first;
    std::getline(readme, first);
    if (first != kReadmeTitle) {
      ThrowInputError(out_dir, "", "folder exists, is not empty and is not a meshsteer scene "
                                   "(no README.md from meshsteer synth): not replacing it");
    }
    if (!o.output.overwrite) {
      ThrowInputError(out_dir, "", "a scene folder already exists here (set output.overwrite "
                                   "to replace it)");
    }
    replace = true;
  }
  AtomicOutputDir dir(out_dir, replace);
  const fs::path tmp = dir.temp_path();

  // ---- Build the world.
  ReportProgress(progress, 0.01, "building the creature");
  World w;
  BuildWorld(o, &w);
  s.num_vertices = w.creature_scene ? w.creature.num_vertices() : 0;
  s.num_triangles = w.creature_scene ? w.creature.num_triangles() : 0;
  s.num_markers = w.markers.num_markers();
  s.build_time_s = Seconds(t_start);

  // ---- Render.
  const auto t_render = std::chrono::steady_clock::now();
  const int nc = rig.num_cameras();
  if (nc > 0) {
    ReportProgress(progress, 0.08, "rendering");
    std::vector<std::unique_ptr<CameraSink>> sinks;
    struct Item {
      int camera;
      std::size_t position;
    };
    std::vector<Item> items;
    std::size_t max_slots = 0;
    for (int c = 0; c < nc; ++c) {
      auto sink = std::make_unique<CameraSink>();
      render::FrameTimingOptions timing;
      timing.fps = o.fps;
      Random rnd(DeriveSeed(o.seed, "start", static_cast<std::uint64_t>(c)));
      timing.start_time_s = o.effects.max_start_offset_s * rnd.Uniform();
      timing.jitter_std_s = o.effects.timestamp_jitter_s;
      timing.drop_probability = o.effects.drop_probability;
      timing.seed = DeriveSeed(o.seed, "timing", static_cast<std::uint64_t>(c));
      sink->times = render::GenerateFrameTimes(timing, o.frames);
      for (const render::FrameTime& ft : sink->times) {
        if (!ft.dropped) sink->slots.push_back(ft.nominal_index);
      }
      const std::string name = "cam" + std::to_string(c);
      const int width = rig.cameras[c].camera.width_px(), height = rig.cameras[c].camera.height_px();
      if (o.output.video == VideoFormat::kAvi) {
        sink->avi = std::make_unique<render::MjpegAviWriter>(tmp / (name + ".avi"), width, height,
                                                             o.fps, o.output.video_quality);
      } else {
        sink->folder = std::make_unique<render::ImageFolderWriter>(
            tmp / name, VideoFormatName(o.output.video), o.output.video_quality);
      }
      max_slots = std::max(max_slots, sink->slots.size());
      sinks.push_back(std::move(sink));
    }
    for (std::size_t i = 0; i < max_slots; ++i) {
      for (int c = 0; c < nc; ++c) {
        if (i < sinks[c]->slots.size()) items.push_back({c, i});
      }
    }
    std::atomic<std::size_t> next_item{0};
    std::atomic<std::size_t> done{0};
    std::atomic<bool> failed{false};
    std::exception_ptr error;
    std::mutex error_mutex, done_mutex;
    std::condition_variable done_cv;
    const int nt = std::max(1, std::min<int>(o.render.threads, static_cast<int>(items.size())));
    s.render_threads = nt;
    auto worker = [&] {
      try {
        std::vector<std::unique_ptr<render::Renderer>> renderers(nc);
        for (;;) {
          if (failed) return;
          const std::size_t it = next_item.fetch_add(1);
          if (it >= items.size()) return;
          const Item item = items[it];
          CameraSink& sink = *sinks[item.camera];
          if (!renderers[item.camera]) {
            CameraRig one;
            one.cameras = {rig.cameras[item.camera]};
            renderers[item.camera] =
                render::Renderer::Create(MakeRenderOptions(o, rig, item.camera), one);
          }
          const int slot = sink.slots[item.position];
          const render::FrameTime& ft = sink.times[slot];
          render::RenderedFrame frame;
          if (o.effects.exposure_s > 0.0) {
            // The truth at the timestamp itself: the middle sample if n is odd, else computed
            // apart.
            const int n = o.effects.blur_samples;
            std::vector<render::Scene> samples;
            for (const double dt : MotionBlurTimes(o.effects.exposure_s, n))
              samples.push_back(w.SceneAt(ft.timestamp_s + dt));
            frame = renderers[item.camera]->RenderBlurred(0, samples, slot, n / 2);
            if (n % 2 == 0) frame.truth = renderers[item.camera]->ComputeTruth(0, w.SceneAt(ft.timestamp_s));
          } else {
            frame = renderers[item.camera]->Render(0, w.SceneAt(ft.timestamp_s), slot);
          }
          {
            std::lock_guard<std::mutex> lock(sink.mutex);
            sink.pending.emplace(item.position, std::move(frame));
            // Write every frame that is next in order.
            for (auto p = sink.pending.find(sink.next); p != sink.pending.end();
                 p = sink.pending.find(sink.next)) {
              if (sink.avi) sink.avi->Write(p->second.image);
              if (sink.folder) sink.folder->Write(p->second.image);
              const int written = static_cast<int>(sink.next);
              sink.stamps.emplace_back(written, sink.times[sink.slots[sink.next]].timestamp_s);
              render::FrameTruth truth;
              truth.frame_index = written;
              truth.points = std::move(p->second.truth);
              for (const render::PointTruth& pt : truth.points) {
                if (pt.visible && (w.creature_scene ? pt.point_index == 0 : true)) ++sink.visible;
              }
              if (o.output.truth2d) sink.truth.push_back(std::move(truth));
              sink.pending.erase(p);
              ++sink.next;
            }
          }
          done.fetch_add(1);
          done_cv.notify_one();
        }
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        failed = true;
        done_cv.notify_one();
      }
    };
    std::vector<std::thread> threads;
    for (int t = 0; t < nt; ++t) threads.emplace_back(worker);
    // The calling thread reports progress.
    {
      std::unique_lock<std::mutex> lock(done_mutex);
      std::size_t reported = 0;
      while (!failed && done.load() < items.size()) {
        done_cv.wait_for(lock, std::chrono::milliseconds(200));
        const std::size_t d = done.load();
        if (d != reported) {
          reported = d;
          ReportProgress(progress, 0.08 + 0.82 * static_cast<double>(d) / items.size(),
                         "rendering " + std::to_string(d) + "/" + std::to_string(items.size()) +
                             " images");
        }
      }
    }
    for (std::thread& t : threads) t.join();
    if (error) std::rethrow_exception(error);

    if (o.output.truth2d) fs::create_directories(tmp / "truth2d");
    for (int c = 0; c < nc; ++c) {
      CameraSink& sink = *sinks[c];
      const std::string name = "cam" + std::to_string(c);
      if (sink.avi) sink.avi->Commit();
      if (sink.folder) sink.folder->Commit();
      render::WriteTimestampsCsv(tmp / (name + "_timestamps.csv"), sink.stamps);
      if (o.output.truth2d) render::WriteTruthCsv(tmp / "truth2d" / (name + ".csv"), sink.truth);
      SynthCameraSummary cs;
      cs.name = rig.cameras[c].name;
      cs.frames_written = static_cast<int>(sink.slots.size());
      cs.frames_dropped = o.frames - cs.frames_written;
      cs.mean_visible_points =
          cs.frames_written ? static_cast<double>(sink.visible) / cs.frames_written : 0.0;
      s.cameras.push_back(cs);
      s.files.push_back(o.output.video == VideoFormat::kAvi ? name + ".avi" : name + "/");
      s.files.push_back(name + "_timestamps.csv");
    }
    if (o.output.truth2d) s.files.push_back("truth2d/");
    WriteRig((tmp / "rig.yaml").string(), rig);
    s.files.push_back("rig.yaml");
    s.render_time_s = Seconds(t_render);
    if (!items.empty()) s.render_ms_per_image = 1000.0 * s.render_time_s / items.size();
  }

  // ---- Everything else.
  const auto t_write = std::chrono::steady_clock::now();
  ReportProgress(progress, 0.9, "writing ground truth");
  WriteMarkers((tmp / "markers.csv").string(), w.markers);
  s.files.push_back("markers.csv");
  if (w.creature_scene) {
    WriteTextFile(tmp / "markers.yaml", MarkersYaml(o, w));
    std::ostringstream spec;
    spec << "# marker_spec.yaml (meshsteer synth): marker name -> mesh vertex (0-based)\n"
         << "markers:\n";
    for (std::size_t k = 0; k < w.marker_set.names.size(); ++k) {
      spec << "  " << w.marker_set.names[k] << ": " << w.marker_set.vertices[k] << "\n";
    }
    WriteTextFile(tmp / "marker_spec.yaml", spec.str());
    s.files.push_back("markers.yaml");
    s.files.push_back("marker_spec.yaml");
    if (o.output.mesh) {
      ReportProgress(progress, 0.92, "writing the mesh sequence");
      MeshSequence seq;
      seq.topology = MeshTopology::FromTriangles(w.creature.triangles);
      seq.frames = w.frames;
      seq.rate_hz = o.fps;
      WriteMeshSequence((tmp / "mesh").string(), seq, MeshFormat::kObj);
      s.files.push_back("mesh/");
    }
  } else {
    WriteTextFile(tmp / "board.yaml", BoardYaml(o));
    std::vector<std::string> lines;
    const render::BoardGeometry& g = w.board_geometry;
    for (std::size_t k = 0; k < g.point_ids.size(); ++k) {
      const auto p = g.points_in_board_m.col(static_cast<Eigen::Index>(k));
      lines.push_back(std::to_string(g.point_ids[k]) + "," + Shortest(p.x()) + "," +
                      Shortest(p.y()) + "," + Shortest(p.z()));
    }
    WriteCsvLines(tmp / "board_points.csv", "id,x,y,z", lines);
    lines.clear();
    for (int f = 0; f < o.frames; ++f) {
      const Rigid3& p = w.board_poses[f];
      const Eigen::Quaterniond& q = p.rotation;
      lines.push_back(std::to_string(f) + "," + Shortest(f / o.fps) + "," + Shortest(q.w()) +
                      "," + Shortest(q.x()) + "," + Shortest(q.y()) + "," + Shortest(q.z()) +
                      "," + Shortest(p.translation.x()) + "," + Shortest(p.translation.y()) +
                      "," + Shortest(p.translation.z()));
    }
    WriteCsvLines(tmp / "board_poses.csv", "frame,time_s,qw,qx,qy,qz,tx,ty,tz", lines);
    s.files.push_back("board.yaml");
    s.files.push_back("board_points.csv");
    s.files.push_back("board_poses.csv");
  }
  WriteTextFile(tmp / "scene.yaml", FormatSceneYaml(o));
  s.files.push_back("scene.yaml");
  s.files.push_back("README.md");
  std::sort(s.files.begin(), s.files.end());
  s.write_time_s = Seconds(t_write);

  std::ostringstream msg;
  if (nc > 0) {
    msg << nc << " cameras x " << o.frames << " frames";
  } else {
    msg << o.frames << " frames, no cameras";
  }
  msg << ", " << s.num_markers << (w.creature_scene ? " markers" : " board corners");
  if (w.creature_scene) msg << ", mesh " << s.num_vertices << " vertices";
  s.total_time_s = Seconds(t_start);
  msg << "; built in " << Fmt("%.1f", s.build_time_s) << " s";
  if (nc > 0) {
    msg << ", rendered in " << Fmt("%.1f", s.render_time_s) << " s ("
        << Fmt("%.0f", s.render_ms_per_image) << " ms per image, " << s.render_threads
        << " threads)";
  }
  msg << ", other files " << Fmt("%.1f", s.write_time_s) << " s";
  s.message = msg.str();
  WriteTextFile(tmp / "README.md", Readme(o, w, rig, s));
  dir.Commit();
  s.total_time_s = Seconds(t_start);
  s.cpu_time_s = CpuSeconds() - cpu_start;
  ReportProgress(progress, 1.0, "done");
  return s;
}

ScenePreview RenderScenePreview(const SceneOptions& o, int frame) {
  o.Check();
  if (frame < 0 || frame >= o.frames) {
    ThrowInputError("", "preview", "frame " + std::to_string(frame) + " is outside 0.." +
                                       std::to_string(o.frames - 1));
  }
  ScenePreview p;
  World w;
  BuildWorld(o, &w);
  const double t = frame / o.fps;
  if (o.has_cameras()) {
    const CameraRig rig = MakeSceneRig(o, EstimateCaptureVolume(o));
    const render::Scene scene = w.SceneAt(t);
    for (int c = 0; c < rig.num_cameras(); ++c) {
      CameraRig one;
      one.cameras = {rig.cameras[c]};
      auto renderer = render::Renderer::Create(MakeRenderOptions(o, rig, c), one);
      p.camera_images.push_back(renderer->Render(0, scene, static_cast<std::uint64_t>(frame)).image);
    }
  }
  if (w.creature_scene) {
    render::Scene scene = w.SceneAt(t);
    scene.markers.clear();
    const Eigen::Matrix3Xd& v = w.frames[frame];
    const Eigen::Vector3d lo = v.rowwise().minCoeff(), hi = v.rowwise().maxCoeff();
    const Eigen::Vector3d centre = 0.5 * (lo + hi);
    // The creature's left: the root's +x axis, levelled.
    const creatures::Pose pose =
        ScenePoseAt(w.performers.empty() ? w.creature : w.performers[0], o, t);
    Eigen::Vector3d side = pose.world_from_root.rotation * Eigen::Vector3d::UnitX();
    side.y() = 0.0;
    side = side.norm() > 1e-6 ? side.normalized() : Eigen::Vector3d::UnitX();
    const double extent = (hi - lo).norm();
    const Eigen::Vector3d eye = centre + side * (1.05 * extent) + Eigen::Vector3d(0, 0.25 * extent, 0);
    RigCamera cam;
    cam.name = "mesh_view";
    Camera::Params params;
    params << 900, 900, 639.5, 359.5, 0, 0, 0, 0, 0;
    cam.camera = Camera(1280, 720, params);
    cam.cam_from_world = LookAt(eye, centre, 0.0);
    CameraRig one;
    one.cameras = {cam};
    SceneOptions mo = o;
    render::RenderOptions ro = MakeRenderOptions(mo, one, 0);
    ro.effects = render::ImageEffectsOptions();
    auto renderer = render::Renderer::Create(ro, one);
    p.mesh_image = renderer->Render(0, scene, 0).image;
  }
  return p;
}

}  // namespace meshsteer::scene
