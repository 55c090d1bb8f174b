// meshsteer run: a take from stored videos to a mesh animation in one command.
//
//   meshsteer run --board B --calib-camera c0.avi --calib-camera c1.avi ...
//                 --camera cam0.avi --camera cam1.avi ... --markers markers.yaml
//                 --model horse.msm -o OUT/
//   (or --rig RIG.yaml instead of --board and --calib-camera)
//
// Stages, each through the command a user would run alone (apps/calibrate.cc, track.cc,
// animate.cc): calibrate the cameras from the board videos (unless a rig is given), track the
// markers in the take, animate the model. Outputs in OUT/: rig.yaml and calibration/ (when
// calibrated), markers.c3d, animation.glb, animation_obj/, contact_sheet.png, report.md.
// With --truth SCENE (a folder of `meshsteer synth`), every stage is scored against the
// synthetic world's ground truth: the rig (camera positions and orientations, after the gauge
// is fixed), the 3D markers (mm) and the mesh (RMS%), beside the same model driven by the exact
// markers (the transfer's own error).
#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <set>
#include <sstream>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "apps/command_util.h"
#include "apps/commands.h"
#include "apps/mesh_pictures.h"
#include "calib/rig_io.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/formats/marker_io.h"
#include "samples/scene/scene_scoring.h"
#include "transfer/evaluation.h"
#include "transfer/mesh_io.h"
#include "transfer/model.h"
#include "vision/capture/frame_source.h"
#include "vision/reconstruct/tracking_spec.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// Runs one stage's command with its output indented under run's; returns its captured output.
template <typename Options, typename Fn>
std::string Stage(std::ostream& out, const std::string& title, const Options& options, Fn fn,
                  double* seconds) {
  out << "\n== " << title << "\n" << std::flush;
  const auto start = std::chrono::steady_clock::now();
  std::ostringstream s;
  const int status = fn(options, s);
  *seconds = Seconds(start);
  std::istringstream lines(s.str());
  for (std::string line; std::getline(lines, line);) out << "   " << line << "\n";
  out << std::flush;
  if (status != 0) ThrowInputError("", title, "the stage failed (status " + std::to_string(status) + ")");
  return s.str();
}

// The take's videos: same number as the rig's cameras (checked by track), same rate and length.
void CheckTakeVideos(const std::vector<std::string>& videos, std::ostream& out) {
  std::vector<std::unique_ptr<capture::FrameSource>> sources;
  std::vector<const capture::FrameSource*> views;
  for (const std::string& v : videos) {
    sources.push_back(capture::OpenFrameSource(v));
    views.push_back(sources.back().get());
  }
  CheckOneTake(videos, views);
  const capture::FrameSource& first = *sources[0];
  out << "take: " << videos.size() << " videos of " << first.width() << "x" << first.height()
      << ", " << first.frame_count() << " frames at " << first.rate_hz() << " Hz\n";
}

// world_b_from_world_a for two rigs of the same cameras: rotation = the mean of the per-camera
// estimates, translation = the mean offset of the camera centres (the scale stays a's).
Rigid3 AlignRigs(const CameraRig& a, const CameraRig& b) {
  Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
  Eigen::Quaterniond first;
  for (int c = 0; c < a.num_cameras(); ++c) {
    const Eigen::Quaterniond q = b.cameras[c].cam_from_world.rotation.inverse() * a.cameras[c].cam_from_world.rotation;
    if (c == 0) first = q;
    q_sum += (q.coeffs().dot(first.coeffs()) < 0 ? -1.0 : 1.0) * q.coeffs();
  }
  Eigen::Quaterniond r;
  r.coeffs() = q_sum.normalized();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (int c = 0; c < a.num_cameras(); ++c) {
    const Eigen::Vector3d ca = a.cameras[c].cam_from_world.Inverse().translation;
    const Eigen::Vector3d cb = b.cameras[c].cam_from_world.Inverse().translation;
    t += cb - r * ca;
  }
  return Rigid3(r, t / a.num_cameras());
}

// The same rig with its world moved by world_b_from_world_a.
CameraRig MoveWorld(CameraRig rig, const Rigid3& world_b_from_world_a) {
  for (RigCamera& c : rig.cameras) c.cam_from_world = c.cam_from_world * world_b_from_world_a.Inverse();
  return rig;
}

std::string CompareRigs(const CameraRig& got, const CameraRig& truth) {
  std::ostringstream s;
  s << std::fixed;
  double max_mm = 0, max_deg = 0, max_focal = 0;
  for (int c = 0; c < got.num_cameras(); ++c) {
    const CameraPoseDifference d = PoseDifference(got.cameras[c].cam_from_world, truth.cameras[c].cam_from_world);
    const double mm = 1000.0 * d.centre_m;
    const double deg = d.angle_rad * 180.0 / M_PI;
    const double focal = 100.0 * std::fabs(got.cameras[c].camera.params()[0] / truth.cameras[c].camera.params()[0] - 1.0);
    s << "  " << got.cameras[c].name << ": position " << std::setprecision(1) << mm << " mm, rotation "
      << std::setprecision(3) << deg << " deg, focal length " << focal << " %\n";
    max_mm = std::max(max_mm, mm);
    max_deg = std::max(max_deg, deg);
    max_focal = std::max(max_focal, focal);
  }
  s << "  max: " << std::setprecision(1) << max_mm << " mm, " << std::setprecision(3) << max_deg
    << " deg, focal " << max_focal << " %\n";
  return s.str();
}

// The preview: camera 0's frame with the tracked markers projected into it, beside the
// synthesised mesh, as an MP4 (mp4v; MJPG AVI if this OpenCV cannot write MP4). Returns the
// file written, or "" (with a warning) if no video could be written.
std::string WriteSideBySide(const fs::path& dir, const std::string& video, const RigCamera& camera,
                            const MarkerTrajectories& markers, const MeshSequence& mesh,
                            const Eigen::Vector3d& up, double rate_hz, std::ostream& out) {
  std::unique_ptr<capture::FrameSource> source = capture::OpenFrameSource(video);
  MeshView view;
  view.up = up;
  view.width = 480;
  view.height = 360;
  Eigen::Matrix3Xd all(3, static_cast<Eigen::Index>(mesh.num_vertices()) * mesh.num_frames());
  for (int f = 0; f < mesh.num_frames(); ++f)
    all.middleCols(static_cast<Eigen::Index>(f) * mesh.num_vertices(), mesh.num_vertices()) = mesh.frames[f];
  const RigCamera mesh_camera = FrameMeshCamera(view, all);
  const double scale = 360.0 / source->height();
  const int left_width = static_cast<int>(std::lround(source->width() * scale));
  const cv::Size size(left_width + view.width, 360);
  fs::path path = dir / "preview.mp4";
  cv::VideoWriter writer(path.string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), rate_hz, size);
  if (!writer.isOpened()) {
    path = dir / "preview.avi";
    writer.open(path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), rate_hz, size);
  }
  if (!writer.isOpened()) {
    out << "warning: no preview video: OpenCV can write neither MP4 nor MJPG AVI here\n";
    return "";
  }
  capture::Frame frame;
  for (int f = 0; f < mesh.num_frames() && source->Next(&frame); ++f) {
    cv::Mat image(frame.height, frame.width, CV_8UC3, frame.pixels.data());
    cv::Mat left;
    cv::resize(image, left, cv::Size(left_width, 360), 0, 0, cv::INTER_AREA);
    if (f < markers.num_frames()) {
      for (int m = 0; m < markers.num_markers(); ++m) {
        if (!markers.valid(f, m)) continue;
        const auto px = camera.camera.Project(camera.cam_from_world * markers.position(f, m));
        if (!px) continue;
        const cv::Point2d p(px->x() * scale, px->y() * scale);
        cv::circle(left, p, 6, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
        cv::putText(left, markers.name(m), p + cv::Point2d(7, -4), cv::FONT_HERSHEY_PLAIN, 0.8,
                    cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
      }
    }
    cv::putText(left, camera.name + " frame " + std::to_string(f + 1) + ": tracked markers",
                cv::Point(8, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    cv::Mat right = RenderMeshPicture(view, mesh_camera, mesh.topology, mesh.frames[f]);
    cv::putText(right, "meshsteer", cv::Point(8, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5,
                cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
    cv::Mat both;
    cv::hconcat(left, right, both);
    writer.write(both);
  }
  writer.release();
  return path.filename().string();
}

}  // namespace

int RunRun(const RunCommandOptions& options, std::ostream& out) {
  const auto start = std::chrono::steady_clock::now();
  const bool calibrate = options.rig.empty();
  if (options.output_dir.empty()) ThrowInputError("", "", "run needs -o OUT_FOLDER");
  if (options.model.empty()) ThrowInputError("", "", "run needs --model MODEL.msm (meshsteer train)");
  if (options.markers.empty()) ThrowInputError("", "", "run needs --markers SPEC.yaml (the tracking spec)");
  if (options.cameras.size() < 2)
    ThrowInputError("", "--camera", "run needs the take's videos, at least 2 (--camera A.avi --camera B.avi ...)");
  if (calibrate && (options.board.empty() || options.calib_cameras.empty()))
    ThrowInputError("", "", "run needs --rig RIG.yaml, or --board BOARD with one --calib-camera video per camera");
  if (!calibrate && (!options.board.empty() || !options.calib_cameras.empty()))
    ThrowInputError("", "--rig", "give either --rig or --board with --calib-camera, not both");
  if (calibrate && options.calib_cameras.size() != options.cameras.size())
    ThrowInputError("", "--calib-camera",
                    std::to_string(options.calib_cameras.size()) + " board videos for " +
                        std::to_string(options.cameras.size()) +
                        " take videos: give one of each per camera, in the same order");
  const fs::path dir = options.output_dir;
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_empty(dir, ec) && !options.force)
    ThrowInputError(dir.string(), "", "the output folder exists and is not empty (use --force to replace its files)");
  fs::create_directories(dir, ec);
  if (ec) ThrowInputError(dir.string(), "", "cannot create the output folder: " + ec.message());

  // Check everything cheap before the long stages.
  const Model model = LoadModel(options.model);
  const reconstruct::TrackingSpec spec = reconstruct::ReadTrackingSpec(options.markers);
  CheckModelAgainstSpec(model, options.model, spec, options.markers);
  CheckTakeVideos(options.cameras, out);
  std::optional<CameraRig> truth_rig;
  std::optional<MarkerTrajectories> truth_markers;
  if (!options.truth.empty()) {
    const fs::path t = options.truth;
    for (const char* f : {"rig.yaml", "markers.csv", "mesh"})
      if (!fs::exists(t / f))
        ThrowInputError(options.truth, "", std::string("--truth expects a scene folder of meshsteer synth (no ") + f + ")");
    truth_rig = ReadRig((t / "rig.yaml").string());
    truth_markers = ReadMarkers((t / "markers.csv").string());
  }

  std::ostringstream report;
  report << "# meshsteer run\n\n| stage | seconds | output |\n|---|---|---|\n";
  std::string rig_path = options.rig;
  std::string calibration_errors;
  double seconds = 0;
  if (calibrate) {
    CalibrateOptions c;
    c.board = options.board;
    c.cameras = options.calib_cameras;
    for (const std::string& v : options.cameras) c.names.push_back(fs::path(v).stem().string());
    c.output = (dir / "rig.yaml").string();
    c.report_dir = (dir / "calibration").string();
    c.share_intrinsics = options.share_intrinsics;
    c.threads = options.threads;
    if (fs::exists(c.output)) fs::remove(c.output);
    Stage(out, "meshsteer calibrate (" + std::to_string(c.cameras.size()) + " board videos)", c, RunCalibrate, &seconds);
    report << "| calibrate | " << std::fixed << std::setprecision(1) << seconds << " | rig.yaml, calibration/report.md |\n";
    rig_path = c.output;
    CameraRig rig = ReadRig(rig_path);
    if (!options.world_from.empty()) {
      const CameraRig reference = ReadRig(options.world_from);
      if (reference.num_cameras() != rig.num_cameras())
        ThrowInputError(options.world_from, "", "--world-from: the rig has another number of cameras");
      rig = MoveWorld(rig, AlignRigs(rig, reference));
      fs::remove(rig_path);
      WriteRig(rig_path, rig);
      out << "   world frame: that of " << options.world_from << " (rotation and position; the scale is the board's)\n";
    }
    if (truth_rig) {
      // Gauge: compare in the truth's world frame, moved there by the cameras themselves.
      calibration_errors = CompareRigs(MoveWorld(rig, AlignRigs(rig, *truth_rig)), *truth_rig);
      out << "   against the true rig (" << options.truth << "/rig.yaml):\n" << calibration_errors;
    }
  }

  TrackCommandOptions track;
  track.rig = rig_path;
  track.markers = options.markers;
  track.cameras = options.cameras;
  track.output = (dir / "markers.c3d").string();
  track.reference = options.model;
  track.max_frames = options.max_frames;
  track.threads = options.threads;
  track.force = true;
  const std::string track_text = Stage(out, "meshsteer track", track, RunTrack, &seconds);
  report << "| track | " << std::fixed << std::setprecision(1) << seconds << " | markers.c3d |\n";
  const CameraRig rig = ReadRig(rig_path);
  const MarkerTrajectories tracked = ReadMarkers(track.output);
  std::string marker_errors;
  if (truth_markers) {
    const scene::MarkerScore e = scene::ScoreTrackedMarkers(options.truth, tracked);
    std::ostringstream s;
    s << std::fixed << std::setprecision(3) << "  3D markers: RMS " << e.total.rms_mm << " mm, median "
      << e.median_mm << " mm, max " << e.total.max_mm << " mm over " << e.total.values << " tracked values of "
      << e.total.truth_values << " (" << std::setprecision(1)
      << (e.total.truth_values ? 100.0 * e.total.values / e.total.truth_values : 0.0)
      << " % of all marker-frames, hidden ones included";
    if (e.num_cameras > 0)
      s << "; " << e.total.tracked_visible_2plus << " of the " << e.total.visible_2plus << " seen by 2+ cameras, "
        << (e.total.visible_2plus ? 100.0 * e.total.tracked_visible_2plus / e.total.visible_2plus : 0.0) << " %";
    s << ")\n";
    if (!e.warning.empty()) s << "  warning: " << e.warning << "\n";
    marker_errors = s.str();
    out << "   against the true markers:\n" << marker_errors;
  }

  AnimateOptions animate;
  animate.model = options.model;
  animate.markers = track.output;
  animate.output = (dir / "animation.glb").string();
  animate.marker_axes = options.marker_axes;
  animate.marker_scale = options.marker_scale;
  animate.use_marker_positions = options.use_marker_positions;
  animate.contact_sheet = (dir / "contact_sheet.png").string();
  if (!options.truth.empty()) animate.reference_mesh = (fs::path(options.truth) / "mesh").string();
  animate.sheet_frames = options.sheet_frames;
  animate.force = true;
  Stage(out, "meshsteer animate", animate, RunAnimate, &seconds);
  const MeshSequence animation = ReadMeshSequence(animate.output);
  {
    MeshWriteOptions w;
    w.overwrite = true;
    WriteMeshSequence((dir / "animation_obj").string(), animation, MeshFormat::kObj, w);
  }
  report << "| animate | " << std::fixed << std::setprecision(1) << seconds
         << " | animation.glb, animation_obj/, contact_sheet.png |\n";
  {
    const auto preview_start = std::chrono::steady_clock::now();
    const std::string preview =
        WriteSideBySide(dir, options.cameras[0], rig.cameras[0], tracked, animation, model.up,
                        tracked.rate_hz() > 0 ? tracked.rate_hz() : 30.0, out);
    if (!preview.empty()) {
      out << "   wrote " << (dir / preview).string() << " (camera " << rig.cameras[0].name
          << " with the tracked markers, beside the mesh)\n";
      report << "| preview | " << std::fixed << std::setprecision(1) << Seconds(preview_start)
             << " | " << preview << " |\n";
    }
  }

  std::string mesh_table;
  if (!options.truth.empty()) {
    out << "\n== against the true mesh (" << options.truth << "/mesh)\n";
    const MeshSequence truth = ReadMeshSequence((fs::path(options.truth) / "mesh").string());
    // The transfer alone: the same model driven by the exact marker centres of the same frames.
    MarkerTrajectories exact = truth_markers->SubFrames(0, std::min(truth_markers->num_frames(), animation.num_frames()));
    TransformMarkers(ParseMarkerAxes(options.marker_axes, "--marker-axes"), 1.0, &exact);
    SynthesizeOptions synth;
    synth.use_marker_positions = options.use_marker_positions;
    synth.marker_scale = options.marker_scale;
    const MeshSequence from_exact = model.Synthesize(synth, exact, nullptr, {});
    const int frames = std::min({truth.num_frames(), animation.num_frames(), from_exact.num_frames()});
    MeshSequence truth_cut = truth, tracked_cut = animation, exact_cut = from_exact;
    truth_cut.frames.resize(frames);
    tracked_cut.frames.resize(frames);
    exact_cut.frames.resize(frames);
    EvaluationOptions eo;
    eo.rest = model.rest;
    eo.part_labels = model.labels;
    eo.per_frame = false;
    const EvaluationResult tracked = Evaluate(eo, truth_cut, tracked_cut);
    const EvaluationResult exact_result = Evaluate(eo, truth_cut, exact_cut);
    mesh_table = FormatComparisonTable({{"tracked markers", tracked}, {"exact markers", exact_result}});
    std::ostringstream s;
    s << std::fixed << std::setprecision(3) << "end to end: mesh RMS " << tracked.rms_percent
      << " % from the tracked markers, " << exact_result.rms_percent
      << " % from the exact markers (ratio " << std::setprecision(2)
      << (exact_result.rms_percent > 0 ? tracked.rms_percent / exact_result.rms_percent : 0.0) << ")\n";
    mesh_table += s.str();
    out << mesh_table;
  }

  const double total = Seconds(start);
  report << "\nTotal " << std::fixed << std::setprecision(1) << total << " s.\n\n"
         << "Inputs: model " << options.model << ", markers " << options.markers << ", take";
  for (const std::string& c : options.cameras) report << " " << c;
  report << (calibrate ? ", board " + options.board : ", rig " + options.rig) << ".\n\n"
         << "## Tracking\n\n```\n" << track_text << "```\n\n![contact sheet](contact_sheet.png)\n";
  if (!options.truth.empty()) {
    report << "\n## Against the ground truth (" << options.truth << ")\n\n```\n";
    if (!calibration_errors.empty()) report << "calibration (gauge fixed by the cameras):\n" << calibration_errors;
    report << marker_errors << "\n" << mesh_table << "```\n";
  }
  AtomicOutputFile file(dir / "report.md");
  file.stream() << report.str();
  file.Commit();
  out << "\ndone in " << std::fixed << std::setprecision(1) << total << " s; wrote " << dir.string()
      << "/: " << (calibrate ? "rig.yaml, calibration/, " : "")
      << "markers.c3d, animation.glb, animation_obj/, contact_sheet.png, preview video, report.md\n";
  return 0;
}

}  // namespace meshsteer
