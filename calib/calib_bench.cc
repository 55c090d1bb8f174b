// calib_bench: accuracy of meshsteer's calibration against the OpenCV baseline, as tables
// (docs/calibration.md quotes its output).
//
//   calib_bench synthetic [--frames N] [--radius M] [--cameras N] [--seed S] [--seeds N]
//                         [--noise PX] [--preset NAME | --scene FILE ...]
//       The geometry of the synthetic world's calibration presets (samples/scene: the same
//       cameras and board motion that `meshsteer synth` renders), with corner detections
//       replaced by the exact projections + Gaussian noise (PX per coordinate, default 0.3):
//       clean, 10 % outlier corners, and camera 2 sharing views with camera 1 only. A scene
//       file (YAML or JSON, as `meshsteer synth --scene` reads) gives other cameras or board
//       motion; --frames, --radius and --cameras still override it. --seeds N runs seeds S,
//       S + 3, ..., S + 3 (N - 1) (each seed's three cases use seeds s, s + 1, s + 2) and ends
//       with a table of the means and of how often meshsteer was equal or better than OpenCV,
//       figure by figure.
//   calib_bench real DIR
//       OpenCV's stereo sample (DIR/left01.jpg ... right14.jpg, 9 x 6 corners, 25 mm).
//   calib_bench rendered SCENE_DIR
//       A scene folder written by `meshsteer synth` (board.yaml, cam*.avi, rig.yaml):
//       detection on the rendered videos included, timed.
#include <Eigen/Geometry>
#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "calib/board.h"
#include "calib/board_detect.h"
#include "calib/calibrate.h"
#include "calib/calibrate_videos.h"
#include "calib/opencv_baseline.h"
#include "calib/rig_io.h"
#include "core/error.h"
#include "samples/render/boards.h"
#include "samples/scene/scene_options.h"
#include "samples/scene/scene_world.h"
#include "samples/scene/scene_writer.h"

namespace meshsteer::calib {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Errors {
  double rot_deg = 0, trans_mm = 0, centre_mm = 0, focal_pct = 0;
};

// Camera poses relative to camera 0 (gauge-free) and focal lengths, worst camera.
Errors Compare(const CameraRig& truth, const CameraRig& est) {
  Errors e;
  const Rigid3 t0 = truth.cameras[0].cam_from_world, e0 = est.cameras[0].cam_from_world;
  for (int c = 0; c < truth.num_cameras(); ++c) {
    const Rigid3 tr = truth.cameras[c].cam_from_world * t0.Inverse();
    const Rigid3 er = est.cameras[c].cam_from_world * e0.Inverse();
    e.rot_deg = std::max(e.rot_deg, tr.rotation.angularDistance(er.rotation) * 180 / M_PI);
    e.trans_mm = std::max(e.trans_mm, 1000 * (tr.translation - er.translation).norm());
    // Camera centre in camera 0's frame: free of the rotation error times the baseline that
    // the relative translation carries.
    const Eigen::Vector3d ct = tr.Inverse().translation, ce = er.Inverse().translation;
    e.centre_mm = std::max(e.centre_mm, 1000 * (ct - ce).norm());
    for (int k = 0; k < 2; ++k) {
      const double ft = truth.cameras[c].camera.params()[k], fe = est.cameras[c].camera.params()[k];
      e.focal_pct = std::max(e.focal_pct, 100 * std::abs(fe - ft) / ft);
    }
  }
  return e;
}

Board BoardFromScene(const scene::SceneOptions& o) {
  const scene::BoardSceneOptions& b = o.board;
  std::string spec;
  char buf[256];
  if (b.kind == "aprilgrid") {
    std::snprintf(buf, sizeof buf, "aprilgrid:rows=%d,cols=%d,tag=%.17g,spacing=%.17g,family=tag36h11,first_id=%d",
                  b.rows, b.cols, b.square_m, b.spacing_ratio, b.first_id);
  } else if (b.kind == "charuco") {
    std::snprintf(buf, sizeof buf, "charuco:squares_x=%d,squares_y=%d,square=%.17g,marker=%.17g,dict=DICT_4X4_50",
                  b.cols, b.rows, b.square_m, b.marker_m);
  } else {
    std::snprintf(buf, sizeof buf, "chessboard:cols=%d,rows=%d,square=%.17g", b.cols, b.rows, b.square_m);
  }
  spec = buf;
  return ParseBoardSpec(spec);
}

struct SyntheticCase {
  CameraRig truth;
  Board board;
  std::vector<CameraDetections> detections;
};

// Detections of the preset's board in its cameras: exact projections of the corners visible
// (in front, board facing the camera within 75 deg, inside the image 5 px from the border),
// plus noise; a chessboard counts only when all corners are visible (findChessboardCorners).
struct Geometry {
  int frames = 0;         // > 0 overrides the preset's
  double radius_m = 0;    // > 0 overrides the ring radius
  int num_cameras = 0;    // > 0 overrides the camera count
};

// A preset's or a scene file's options, named as the tables name the case.
struct CaseSource {
  std::string label;
  scene::SceneOptions options;
};

SyntheticCase MakePresetCase(const CaseSource& source, const Geometry& g, double noise_px,
                             double outliers, std::uint32_t seed) {
  scene::SceneOptions o = source.options;
  if (g.frames > 0) o.frames = g.frames;
  if (g.radius_m > 0) o.cameras.ring_radius_m = g.radius_m;
  if (g.num_cameras > 0) o.cameras.count = g.num_cameras;
  SyntheticCase s;
  s.truth = scene::MakeSceneRig(o, scene::EstimateCaptureVolume(o));
  s.board = BoardFromScene(o);
  const render::BoardGeometry geo = render::MakeBoardGeometry(scene::MakeSceneBoardSpec(o));
  const Eigen::Matrix3Xd points = s.board.PointsInBoard();
  for (std::size_t k = 0; k < geo.point_ids.size(); ++k) {
    MESHSTEER_CHECK((geo.points_in_board_m.col(static_cast<Eigen::Index>(k)) - points.col(geo.point_ids[k])).norm() < 1e-9);
  }
  const bool face_plus_z = s.board.kind == BoardKind::kAprilGrid;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, noise_px);
  std::uniform_real_distribution<double> u(-1, 1), u01(0, 1);
  for (const RigCamera& rc : s.truth.cameras) {
    CameraDetections d;
    d.name = rc.name;
    d.image_width_px = rc.camera.width_px();
    d.image_height_px = rc.camera.height_px();
    d.num_frames_searched = o.frames;
    s.detections.push_back(d);
  }
  double x0, x1, y0, y1;
  s.board.Extent(&x0, &x1, &y0, &y1);
  const Eigen::Vector3d centre((x0 + x1) / 2, (y0 + y1) / 2, 0);
  for (int f = 0; f < o.frames; ++f) {
    const Rigid3 world_from_board = scene::SceneBoardPoseAt(o, f / o.fps);
    for (std::size_t c = 0; c < s.truth.cameras.size(); ++c) {
      const RigCamera& rc = s.truth.cameras[c];
      const Rigid3 cam_from_board = rc.cam_from_world * world_from_board;
      const Eigen::Vector3d n = cam_from_board.rotation * Eigen::Vector3d::UnitZ() * (face_plus_z ? 1 : -1);
      const Eigen::Vector3d ray = (cam_from_board * centre).normalized();
      if (n.dot(-ray) < std::cos(75 * M_PI / 180)) continue;
      ViewDetection v;
      v.frame_index = f;
      for (int k = 0; k < points.cols(); ++k) {
        const auto px = rc.camera.Project(cam_from_board * points.col(k));
        if (!px || px->x() < 5 || px->y() < 5 || px->x() > rc.camera.width_px() - 6 ||
            px->y() > rc.camera.height_px() - 6)
          continue;
        Eigen::Vector2d q = *px + Eigen::Vector2d(noise(rng), noise(rng));
        if (u01(rng) < outliers) q += Eigen::Vector2d(u(rng), u(rng)) * 25;
        v.detection.point_ids.push_back(k);
        v.detection.pixels_px.push_back(q);
      }
      const int need = s.board.kind == BoardKind::kChessboard ? static_cast<int>(points.cols()) : 8;
      if (v.detection.size() >= need) s.detections[c].views.push_back(v);
    }
  }
  return s;
}

void PrintHeader() {
  std::printf("| case | method | RMS px | rot deg | trans mm | centre mm | focal %% | rigidity mm | outliers | time s |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
}

// The figures of one table row: RMS px, rot deg, trans mm, centre mm, focal %, rigidity mm.
using Figures = std::array<double, 6>;
struct CaseResult {
  std::optional<Figures> meshsteer, opencv;
};

CaseResult RunCase(const std::string& label, const SyntheticCase& sc, const RigOptions& options) {
  CaseResult result;
  const RigSummary s = CalibrateRig(options, sc.board, sc.detections);
  if (!s.success) {
    std::printf("| %s | meshsteer | failed: %s |\n", label.c_str(), s.message.c_str());
  } else {
    const Errors e = Compare(sc.truth, s.rig);
    std::printf("| %s | meshsteer | %.3f | %.4f | %.2f | %.2f | %.3f | %.3f | %d | %.1f |\n", label.c_str(), s.rms_px,
                e.rot_deg, e.trans_mm, e.centre_mm, e.focal_pct, s.rigidity_rms_mm, s.num_outliers, s.time_s);
    result.meshsteer = Figures{s.rms_px, e.rot_deg, e.trans_mm, e.centre_mm, e.focal_pct, s.rigidity_rms_mm};
    for (std::size_t c = 0; c < s.cameras.size(); ++c) {
      const CameraReport& cr = s.cameras[c];
      std::fprintf(stderr, "  %s: fx 1-sigma %.3f %%, position 1-sigma %.2f mm, %d views in bundle, refined %d, k3 %d\n",
                   cr.name.c_str(), 100 * cr.stddev[0] / s.rig.cameras[c].camera.fx(), 1000 * cr.position_stddev_m.norm(),
                   cr.num_views_in_bundle, cr.intrinsics_refined_in_bundle, cr.intrinsics.k3_estimated);
    }
  }
  const OpenCvBaselineSummary b = OpenCvBaseline(sc.board, sc.detections);
  if (!b.success) {
    std::printf("| %s | OpenCV | failed: %s |\n", label.c_str(), b.message.c_str());
    return result;
  }
  const Errors eb = Compare(sc.truth, b.rig);
  double rig_mm, mx;
  int nf;
  BoardRigidityError(b.rig, sc.board, sc.detections, {}, &rig_mm, &mx, &nf);
  double worst_rms = 0;
  for (double r : b.stereo_rms_px) worst_rms = std::max(worst_rms, r);
  std::printf("| %s | OpenCV | %.3f | %.4f | %.2f | %.2f | %.3f | %.3f | - | %.1f |\n", label.c_str(), worst_rms,
              eb.rot_deg, eb.trans_mm, eb.centre_mm, eb.focal_pct, rig_mm, b.time_s);
  result.opencv = Figures{worst_rms, eb.rot_deg, eb.trans_mm, eb.centre_mm, eb.focal_pct, rig_mm};
  std::fflush(stdout);
  return result;
}

// Over several seeds: per case and figure, the means of meshsteer and OpenCV over the seeds
// where both succeeded, and in how many of those seeds meshsteer was equal or better.
void PrintSeedSummary(const std::vector<std::string>& labels,
                      const std::map<std::string, std::vector<CaseResult>>& results) {
  std::printf("\nOver %zu seeds: mean meshsteer (mean OpenCV), seeds where meshsteer is equal or better / seeds "
              "where both succeeded\n\n", results.empty() ? 0 : results.begin()->second.size());
  std::printf("| case | RMS px | rot deg | trans mm | centre mm | focal %% | rigidity mm | failed: meshsteer / OpenCV |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  const char* formats[6] = {"%.3f (%.3f), %d/%d", "%.4f (%.4f), %d/%d", "%.2f (%.2f), %d/%d",
                            "%.2f (%.2f), %d/%d", "%.3f (%.3f), %d/%d", "%.3f (%.3f), %d/%d"};
  for (const std::string& label : labels) {
    const std::vector<CaseResult>& rs = results.at(label);
    int both = 0, failed_ms = 0, failed_cv = 0;
    Figures sum_ms{}, sum_cv{};
    std::array<int, 6> wins{};
    for (const CaseResult& r : rs) {
      failed_ms += !r.meshsteer;
      failed_cv += !r.opencv;
      if (!r.meshsteer || !r.opencv) continue;
      ++both;
      for (int k = 0; k < 6; ++k) {
        sum_ms[k] += (*r.meshsteer)[k];
        sum_cv[k] += (*r.opencv)[k];
        wins[k] += (*r.meshsteer)[k] <= (*r.opencv)[k];
      }
    }
    std::printf("| %s |", label.c_str());
    for (int k = 0; k < 6; ++k) {
      char cell[96];
      std::snprintf(cell, sizeof cell, formats[k], both ? sum_ms[k] / both : 0.0, both ? sum_cv[k] / both : 0.0,
                    wins[k], both);
      std::printf(" %s |", cell);
    }
    std::printf(" %d / %d |\n", failed_ms, failed_cv);
  }
}

int Synthetic(const std::vector<CaseSource>& sources, const Geometry& g, double noise, std::uint32_t first_seed,
              int num_seeds) {
  std::vector<std::string> labels;
  std::map<std::string, std::vector<CaseResult>> results;
  auto record = [&](const std::string& label, const CaseResult& r) {
    if (!results.count(label)) labels.push_back(label);
    results[label].push_back(r);
  };
  for (int n = 0; n < num_seeds; ++n) {
    // Each seed's three cases draw seeds seed, seed + 1, seed + 2: step by 3.
    const std::uint32_t seed = first_seed + 3 * static_cast<std::uint32_t>(n);
    std::printf("%sSynthetic presets, corner noise %.2f px per coordinate (expected RMS %.3f px), seed %u.\n"
                "RMS: meshsteer = joint adjustment over inliers; OpenCV = worst stereoCalibrate pair.\n\n",
                n ? "\n" : "", noise, noise * std::sqrt(2.0), seed);
    PrintHeader();
    for (const CaseSource& source : sources) {
      const std::string& preset = source.label;
      const SyntheticCase clean = MakePresetCase(source, g, noise, 0.0, seed);
      int views[8] = {0};
      for (std::size_t c = 0; c < clean.detections.size() && c < 8; ++c) views[c] = clean.detections[c].views.size();
      std::fprintf(stderr, "%s: views per camera %d %d %d %d\n", preset.c_str(), views[0], views[1], views[2], views[3]);
      record(preset, RunCase(preset, clean, RigOptions()));
      record(preset + " 10% outliers",
             RunCase(preset + " 10% outliers", MakePresetCase(source, g, noise, 0.10, seed + 1), RigOptions()));
      // Camera 2 keeps only the frames camera 0 did not see: it shares views with camera 1 only.
      SyntheticCase chain = MakePresetCase(source, g, noise, 0.0, seed + 2);
      if (chain.detections.size() >= 3) {
        std::map<std::int64_t, bool> seen0;
        for (const ViewDetection& v : chain.detections[0].views) seen0[v.frame_index] = true;
        std::vector<ViewDetection> keep;
        for (const ViewDetection& v : chain.detections[2].views)
          if (!seen0.count(v.frame_index)) keep.push_back(v);
        chain.detections[2].views = keep;
        record(preset + " cam2-cam1 only", RunCase(preset + " cam2-cam1 only", chain, RigOptions()));
      }
    }
  }
  if (num_seeds > 1) PrintSeedSummary(labels, results);
  return 0;
}

int Real(const std::string& dir) {
  const Board board = ParseBoardSpec("chessboard:cols=9,rows=6,square=0.025");
  auto detector = BoardDetector::Create(board, DetectOptions());
  std::vector<CameraDetections> cams(2);
  const char* names[2] = {"left", "right"};
  for (int c = 0; c < 2; ++c) {
    cams[c].name = names[c];
    cams[c].image_width_px = 640;
    cams[c].image_height_px = 480;
    for (int i = 1; i <= 14; ++i) {
      char file[64];
      std::snprintf(file, sizeof file, "%s%02d.jpg", names[c], i);
      const std::filesystem::path path = std::filesystem::path(dir) / file;
      if (!std::filesystem::exists(path)) continue;
      ++cams[c].num_frames_searched;
      BoardDetection d = DetectBoardInFile(*detector, path.string());
      if (!d.empty()) cams[c].views.push_back({i, d});
    }
  }
  RigOptions o;
  o.intrinsics.outlier_sigmas = 100;  // keep every corner, as OpenCV does, for comparable RMS
  o.outlier_sigmas = 100;
  const RigSummary s = CalibrateRig(o, board, cams);
  if (!s.success) {
    std::printf("failed: %s\n", s.message.c_str());
    return 1;
  }
  const OpenCvBaselineSummary b = OpenCvBaseline(board, cams);
  auto baseline = [](const CameraRig& rig) {
    const Rigid3 rel = rig.cameras[1].cam_from_world * rig.cameras[0].cam_from_world.Inverse();
    return 1000 * rel.translation.norm();
  };
  // Model variants (stderr): which constraints move the baseline.
  for (int variant = 0; variant < 4; ++variant) {
    RigOptions v = o;
    const char* what[] = {"no k3", "fx = fy", "no tangential", "no k3, fx = fy, no tangential"};
    if (variant == 0 || variant == 3) v.intrinsics.estimate_k3 = false;
    if (variant == 1 || variant == 3) v.intrinsics.equal_focal_lengths = true;
    if (variant == 2 || variant == 3) v.intrinsics.estimate_tangential = false;
    const RigSummary sv = CalibrateRig(v, board, cams);
    if (sv.success)
      std::fprintf(stderr, "variant %s: left %.3f right %.3f stereo %.3f px, baseline %.2f mm, rigidity %.3f mm\n",
                   what[variant], sv.cameras[0].intrinsics.rms_px, sv.cameras[1].intrinsics.rms_px, sv.rms_px,
                   baseline(sv.rig), sv.rigidity_rms_mm);
  }
  std::printf("OpenCV stereo sample (%zu + %zu views; OpenCV's published figures 0.408 / 0.458 / 0.447 px, "
              "baseline 83.6 mm)\n\n", cams[0].views.size(), cams[1].views.size());
  std::printf("| method | left RMS px | right RMS px | stereo RMS px | baseline mm | rigidity mm |\n|---|---|---|---|---|---|\n");
  std::printf("| meshsteer | %.3f | %.3f | %.3f | %.2f | %.3f |\n", s.cameras[0].intrinsics.rms_px,
              s.cameras[1].intrinsics.rms_px, s.rms_px, baseline(s.rig), s.rigidity_rms_mm);
  if (b.success) {
    double rig_mm, mx;
    int nf;
    BoardRigidityError(b.rig, board, cams, {}, &rig_mm, &mx, &nf);
    std::printf("| OpenCV | %.3f | %.3f | %.3f | %.2f | %.3f |\n", b.camera_rms_px[0], b.camera_rms_px[1],
                b.stereo_rms_px[0], baseline(b.rig), rig_mm);
  }
  return 0;
}

int Rendered(const std::string& dir) {
  namespace fs = std::filesystem;
  const Board board = LoadBoard((fs::path(dir) / "board.yaml").string());
  const CameraRig truth = ReadRig((fs::path(dir) / "rig.yaml").string());
  std::vector<std::string> inputs;
  for (const RigCamera& rc : truth.cameras) inputs.push_back((fs::path(dir) / (rc.name + ".avi")).string());
  const double t0 = Now();
  DetectInputsOptions dopt;
  const std::vector<CameraDetections> cams = DetectBoardInInputs(dopt, board, inputs);
  const double t1 = Now();
  const RigSummary s = CalibrateRig(RigOptions(), board, cams);
  const double t2 = Now();
  int frames = 0, views = 0;
  for (const CameraDetections& c : cams) frames += c.num_frames_searched, views += c.views.size();
  std::printf("Rendered scene %s: %zu cameras, %d frames searched, board found in %d; detection %.1f s, "
              "solve %.1f s, total %.1f s (2 threads)\n\n", dir.c_str(), cams.size(), frames, views, t1 - t0,
              t2 - t1, t2 - t0);
  PrintHeader();
  if (!s.success) {
    std::printf("| rendered | meshsteer | failed: %s |\n", s.message.c_str());
    return 1;
  }
  const Errors e = Compare(truth, s.rig);
  std::printf("| rendered | meshsteer | %.3f | %.4f | %.2f | %.2f | %.3f | %.3f | %d | %.1f |\n", s.rms_px, e.rot_deg,
              e.trans_mm, e.centre_mm, e.focal_pct, s.rigidity_rms_mm, s.num_outliers, s.time_s);
  const OpenCvBaselineSummary b = OpenCvBaseline(board, cams);
  if (b.success) {
    const Errors eb = Compare(truth, b.rig);
    double rig_mm, mx;
    int nf;
    BoardRigidityError(b.rig, board, cams, {}, &rig_mm, &mx, &nf);
    double worst = 0;
    for (double r : b.stereo_rms_px) worst = std::max(worst, r);
    std::printf("| rendered | OpenCV | %.3f | %.4f | %.2f | %.2f | %.3f | %.3f | - | %.1f |\n", worst, eb.rot_deg,
                eb.trans_mm, eb.centre_mm, eb.focal_pct, rig_mm, b.time_s);
  } else {
    std::printf("| rendered | OpenCV | failed: %s |\n", b.message.c_str());
  }
  return 0;
}

}  // namespace
}  // namespace meshsteer::calib

int main(int argc, char** argv) {
  using namespace meshsteer::calib;  // NOLINT
  try {
    const std::string mode = argc > 1 ? argv[1] : "synthetic";
    if (mode == "real" && argc > 2) return Real(argv[2]);
    if (mode == "rendered" && argc > 2) return Rendered(argv[2]);
    if (mode == "synthetic") {
      std::vector<CaseSource> sources;
      Geometry g;
      double noise = 0.3;
      std::uint32_t seed = 42;
      int num_seeds = 1;
      for (int i = 2; i + 1 < argc; i += 2) {
        const std::string k = argv[i], v = argv[i + 1];
        if (k == "--frames") g.frames = std::stoi(v);
        else if (k == "--radius") g.radius_m = std::stod(v);
        else if (k == "--cameras") g.num_cameras = std::stoi(v);
        else if (k == "--seed") seed = static_cast<std::uint32_t>(std::stoul(v));
        else if (k == "--seeds") num_seeds = std::stoi(v);
        else if (k == "--noise") noise = std::stod(v);
        else if (k == "--preset") sources.push_back({v, meshsteer::scene::PresetOptions(v)});
        else if (k == "--scene") sources.push_back({std::filesystem::path(v).stem().string(), meshsteer::scene::ReadSceneFile(v)});
        else throw std::invalid_argument("unknown option " + k);
      }
      if (sources.empty())
        for (const char* name : {"calib-aprilgrid-3cam", "calib-charuco-3cam", "calib-chessboard-3cam"})
          sources.push_back({name, meshsteer::scene::PresetOptions(name)});
      std::printf("Geometry: %s%s%s\n", g.frames ? ("frames " + std::to_string(g.frames) + " ").c_str() : "preset frames ",
                  g.radius_m > 0 ? ("ring radius " + std::to_string(g.radius_m) + " m ").c_str() : "preset radius ",
                  g.num_cameras ? ("cameras " + std::to_string(g.num_cameras)).c_str() : "preset cameras");
      if (num_seeds < 1) throw std::invalid_argument("--seeds must be >= 1");
      return Synthetic(sources, g, noise, seed, num_seeds);
    }
    std::fprintf(stderr, "usage: calib_bench synthetic [--frames N] [--radius M] [--cameras N] [--seed S] [--seeds N] [--noise PX] [--preset NAME | --scene FILE]...\n"
                         "       calib_bench real DIR | rendered SCENE_DIR\n");
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calib_bench: %s\n", e.what());
    return 1;
  }
}
