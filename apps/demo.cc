// meshsteer demo: the built-in job that needs no input.
//  1. Motion transfer on the synthetic horse, through the same code paths as a user's data
//     (meshsteer synth / train / animate / eval): the procedural horse's gallop is the training
//     mesh sequence, markers of a differently timed gallop train the frame fit, and the markers
//     of a trot (whose true mesh is known) steer the model. Writes the trot animation (.glb and
//     OBJ frames), a contact sheet (true trot above, synthesised below), the training report
//     pictures and summary.txt with the errors against the truth beside the baselines.
//  2. From videos to mesh (meshsteer run): board videos and a trot with 16 coloured spheres,
//     rendered for three virtual webcams, are calibrated, tracked and animated with the model
//     of part 1, each stage scored against the synthetic world's ground truth.
//  3. The built-in tube sample through every file format and back (round-trip errors).
// `demo --two-performers` instead runs the paper's Figure 1: two synthetic people walking one
// behind the other steer the horse, the front one's feet its forelegs and the rear one's its
// hind legs (not-synchronised training on one take, driven by another; no ground truth, so the
// summary holds the plausibility figures).
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>

#include "apps/commands.h"
#include "apps/mesh_pictures.h"
#include "core/atomic_file.h"
#include "samples/scene/scene_options.h"
#include "samples/scene/scene_world.h"
#include "samples/scene/scene_writer.h"
#include <sstream>
#include "core/error.h"
#include "samples/builtin/sample_data.h"
#include "transfer/evaluation.h"
#include "transfer/marker_spec.h"
#include "transfer/mesh_io.h"
#include "transfer/model.h"

namespace meshsteer {
namespace {

double MaxMeshDifference(const MeshSequence& a, const MeshSequence& b) {
  if (a.num_frames() != b.num_frames() || a.num_vertices() != b.num_vertices()) return INFINITY;
  double d = 0;
  for (int f = 0; f < a.num_frames(); ++f) {
    d = std::max(d, (a.frames[f] - b.frames[f]).cwiseAbs().maxCoeff());
  }
  return d;
}

// Writes a mesh-only scene of the procedural horse (a gallop preset variant).
void WriteHorseScene(const std::string& dir, const std::string& style, int frames, double fps) {
  scene::SceneOptions o = scene::PresetOptions("horse-gallop-mesh");
  o.gait.style = style;
  o.frames = frames;
  o.fps = fps;
  o.output.overwrite = true;
  scene::WriteScene(o, dir);
}

// Runs one command with its output indented under the demo's.
template <typename Options, typename Run>
void Step(std::ostream& out, const std::string& title, const Options& options, Run run,
          std::string* captured = nullptr) {
  out << "\n== " << title << "\n" << std::flush;
  std::ostringstream s;
  run(options, s);
  std::istringstream lines(s.str());
  for (std::string line; std::getline(lines, line);) out << "   " << line << "\n";
  out << std::flush;
  if (captured) *captured = s.str();
}

void RunTransferDemo(const std::filesystem::path& dir, std::ostream& out) {
  namespace fs = std::filesystem;
  const fs::path scenes = dir / "scenes";
  out << "meshsteer demo, part 1: steer the synthetic horse's gallop with the markers of a trot\n";
  out << "\n== synthetic world (meshsteer synth): gallop mesh (training), a gallop at another "
         "timing (training markers), a trot (driving markers and the true mesh)\n" << std::flush;
  WriteHorseScene((scenes / "gallop").string(), "gallop", 60, 30.0);
  WriteHorseScene((scenes / "gallop-24fps").string(), "gallop", 48, 24.0);
  WriteHorseScene((scenes / "trot").string(), "trot", 90, 30.0);
  out << "   wrote " << (scenes / "gallop").string() << "/, gallop-24fps/, trot/\n";

  TrainCommandOptions train;
  train.mesh = (scenes / "gallop" / "mesh").string();
  train.markers = (scenes / "gallop-24fps" / "markers.csv").string();
  train.spec = (scenes / "gallop" / "marker_spec.yaml").string();
  train.output = (dir / "horse.msm").string();
  train.report_dir = (dir / "train_report").string();
  train.force = true;
  Step(out, "meshsteer train (not synchronized: the markers are another gallop)", train, RunTrain);

  AnimateOptions animate;
  animate.model = train.output;
  animate.markers = (scenes / "trot" / "markers.csv").string();
  animate.output = (dir / "horse_trot.glb").string();
  animate.use_marker_positions = 1;  // the trot's markers are in the mesh's space
  animate.contact_sheet = (dir / "contact_sheet.png").string();
  animate.reference_mesh = (scenes / "trot" / "mesh").string();
  animate.force = true;
  Step(out, "meshsteer animate (the trot's markers steer the model)", animate, RunAnimate);
  {
    const MeshSequence trot = ReadMeshSequence(animate.output);
    MeshWriteOptions w;
    w.overwrite = true;
    WriteMeshSequence((dir / "horse_trot_obj").string(), trot, MeshFormat::kObj, w);
    out << "   wrote " << (dir / "horse_trot_obj").string() << "/ (OBJ frames)\n";
  }

  EvalOptions eval;
  eval.truth = animate.reference_mesh;
  eval.pred = animate.output;
  eval.baselines_from = train.mesh;
  eval.spec = train.spec;
  eval.markers = animate.markers;
  eval.model = train.output;
  std::string table;
  Step(out, "meshsteer eval (against the true trot mesh, beside the baselines)", eval, RunEval, &table);
  AtomicOutputFile summary(dir / "summary.txt");
  summary.stream() << "meshsteer demo: the synthetic horse's gallop steered by a trot's markers\n"
                   << "(RMS%, KG%, max%, edge%: DESIGN.md \"Evaluation\"; prediction = meshsteer)\n\n"
                   << table;
  summary.Commit();
}

// Writes a preset scene with another number of frames, without the 2D truth.
void WritePresetScene(scene::SceneOptions o, const std::string& dir, int frames) {
  o.frames = frames;
  o.output.overwrite = true;
  o.output.truth2d = false;
  scene::WriteScene(o, dir);
}

void RunVideoDemo(const std::filesystem::path& dir, int frames, std::ostream& out) {
  namespace fs = std::filesystem;
  const fs::path scenes = dir / "scenes";
  out << "\nmeshsteer demo, part 2: from videos to mesh (meshsteer run): calibrate, track, animate\n";
  out << "\n== synthetic world (meshsteer synth): an AprilGrid board waved before three webcams "
         "(calib-aprilgrid-3cam with a 5x5 grid of 16 cm tags, 360 frames), and the horse "
         "trotting with 16 coloured spheres (horse-trot-3cam-colour, " << frames
      << " frames) before the same cameras\n" << std::flush;
  const auto start = std::chrono::steady_clock::now();
  // The preset's 6x6 grid of 8.8 cm tags is too small at 5.5 m for two cameras at 120 degrees
  // to see it at once: a larger grid links the cameras, and moving it 2 m from the centre
  // covers more of the images (measured: cameras within 19 mm and 0.3 deg).
  scene::SceneOptions calib = scene::PresetOptions("calib-aprilgrid-3cam");
  calib.board.cols = 5;
  calib.board.rows = 5;
  calib.board.square_m = 0.16;
  calib.board.range_m = Eigen::Vector3d(2.0, 0.5, 2.0);
  WritePresetScene(calib, (scenes / "calib").string(), 360);
  WritePresetScene(scene::PresetOptions("horse-trot-3cam-colour"), (scenes / "trot-colour").string(), frames);
  out << "   wrote " << (scenes / "calib").string() << "/ and " << (scenes / "trot-colour").string()
      << "/ (" << std::fixed << std::setprecision(1)
      << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()
      << " s)\n" << std::defaultfloat;
  RunCommandOptions run;
  run.board = (scenes / "calib" / "board.yaml").string();
  for (int c = 0; c < 3; ++c) {
    const std::string cam = "cam" + std::to_string(c) + ".avi";
    run.calib_cameras.push_back((scenes / "calib" / cam).string());
    run.cameras.push_back((scenes / "trot-colour" / cam).string());
  }
  // The calibration fixes its own world (camera 0); expressing it in the synthetic world's frame
  // (rotation and position from the cameras, the scale stays the board's) lets the tracked
  // markers be compared with the truth and keeps the model's up axis.
  run.world_from = (scenes / "calib" / "rig.yaml").string();
  run.markers = (scenes / "trot-colour" / "markers.yaml").string();
  run.model = (dir / "horse.msm").string();
  run.output_dir = (dir / "run").string();
  run.truth = (scenes / "trot-colour").string();
  run.use_marker_positions = 1;
  run.force = true;
  out << "\n== meshsteer run (the calibration's world expressed in the synthetic world's frame, "
         "--world-from; every stage scored with --truth)\n" << std::flush;
  std::ostringstream s;
  RunRun(run, s);
  std::istringstream lines(s.str());
  for (std::string line; std::getline(lines, line);) out << "   " << line << "\n";
  out << std::flush;
  // summary.txt gets the stage errors of part 2 below those of part 1.
  std::ifstream report_in(fs::path(run.output_dir) / "report.md");
  const std::string report((std::istreambuf_iterator<char>(report_in)), {});
  std::ifstream summary_in(dir / "summary.txt");
  const std::string summary((std::istreambuf_iterator<char>(summary_in)), {});
  const std::size_t truth = report.find("## Against the ground truth");
  AtomicOutputFile file(dir / "summary.txt");
  file.stream() << summary << "\npart 2: from rendered videos (calibrate, track, animate: "
                << run.output_dir << "/report.md)\n"
                << (truth == std::string::npos ? std::string("(no ground-truth section)\n")
                                               : report.substr(truth));
  file.Commit();
}

// One line of the plausibility table: edge error against the rest mesh (mean / max %), seams
// max %, jitter (% of d per frame).
std::string PlausibilityRow(const std::string& what, const PlausibilityResult& p, double d,
                            const std::string& synthesis) {
  std::ostringstream row;
  row << std::fixed << std::setprecision(1) << "| " << what << " | " << p.mean_edge_percent
      << " / " << p.max_edge_percent << " (frame " << p.max_edge_frame + 1 << ") | "
      << (p.max_seam_edge_percent ? *p.max_seam_edge_percent : 0.0) << " | "
      << std::setprecision(2) << (d > 0 ? 100.0 * p.jitter_rms / d : 0.0) << " | " << synthesis
      << " |\n";
  return row.str();
}

// The paper's Figure 1: two performers, one behind the other, steer the horse's gallop model.
void RunTwoPerformersDemo(const std::filesystem::path& dir, std::ostream& out) {
  namespace fs = std::filesystem;
  const auto start = std::chrono::steady_clock::now();
  const fs::path scenes = dir / "scenes";
  out << "meshsteer demo --two-performers: two people walking one behind the other steer the "
         "synthetic horse (front feet -> forelegs, rear feet -> hind legs; the paper's Figure 1)\n";
  out << "\n== synthetic world (meshsteer synth): the horse's gallop (training mesh), and three "
         "takes of two-performers-3cam (exact 3D markers, no videos): take A trains, takes B and "
         "C steer\n" << std::flush;
  WriteHorseScene((scenes / "gallop").string(), "gallop", 60, 30.0);
  scene::SceneOptions take_a = scene::PresetOptions("two-performers-3cam");
  take_a.output.video = scene::VideoFormat::kNone;
  take_a.output.overwrite = true;
  scene::WriteScene(take_a, (scenes / "performers-a").string());
  // Take B: the same two people walking faster (1.4 m/s, was 1.2) with quicker strides, the
  // rear one still 1.2 m behind and half a cycle out of step.
  scene::SceneOptions take_b = take_a;
  take_b.gait.speed_mps = 1.4;
  take_b.gait.stride_frequency_hz = 1.05;
  take_b.description = "two-performers-3cam, take B: 1.4 m/s, 1.05 strides/s";
  scene::WriteScene(take_b, (scenes / "performers-b").string());
  // Take C: take B with the rear performer 1.3 m behind instead of 1.2 m. The spacing is
  // constant within a take, so the variance adaption (stage D) scales its 10 cm change by the
  // ratio of the mesh's to the training take's spread, which is large: the failure case.
  scene::SceneOptions take_c = take_b;
  take_c.performers.follow_distance_m = 1.3;
  take_c.description = take_b.description + ", the rear performer 1.3 m behind";
  scene::WriteScene(take_c, (scenes / "performers-c").string());
  out << "   wrote " << (scenes / "gallop").string() << "/, performers-a/, -b/, -c/ ("
      << std::fixed << std::setprecision(1)
      << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()
      << " s)\n" << std::defaultfloat;

  // The marker spec: performer markers at the horse's marker vertices.
  const MarkerSpec horse_spec = ReadMarkerSpec((scenes / "gallop" / "marker_spec.yaml").string());
  std::map<std::string, int> horse_vertices;
  for (std::size_t k = 0; k < horse_spec.names.size(); ++k) {
    horse_vertices[horse_spec.names[k]] = horse_spec.vertices[k];
  }
  const fs::path spec_path = dir / "two_performers_spec.yaml";
  {
    AtomicOutputFile spec(spec_path);
    spec.stream() << scene::TwoPerformerHorseSpecYaml(
        horse_vertices,
        "# meshsteer demo --two-performers: the front performer's feet steer the forelegs, the\n"
        "# rear performer's the hind legs (samples/specs/two-performers-horse.yaml is the same)\n");
    spec.Commit();
  }
  out << "   wrote " << spec_path.string() << " (7 markers: front head, upper back, feet; rear "
         "lower back, feet)\n";

  TrainCommandOptions train;
  train.mesh = (scenes / "gallop" / "mesh").string();
  train.markers = (scenes / "performers-a" / "markers.csv").string();
  train.spec = spec_path.string();
  train.output = (dir / "horse_two_performers.msm").string();
  train.force = true;
  Step(out, "meshsteer train (not synchronized: the markers are two people walking, not the "
            "horse)", train, RunTrain);

  const Model model = LoadModel(train.output);
  const double d = BoundingBoxDiagonal(model.rest);
  MeshView view;
  view.width = 320;
  view.height = 240;
  view.radius = 0.5 * (model.rest.rowwise().maxCoeff() - model.rest.rowwise().minCoeff()).norm();
  const int sheet_frames = 8;
  std::vector<std::vector<cv::Mat>> rows;
  std::vector<std::string> titles;
  std::ostringstream table;
  table << "| driving take | edge error vs rest, mean / max % | seams max % | jitter (% of d "
           "per frame) | synthesis |\n|---|---|---|---|---|\n";
  struct Take {
    std::string name, label, glb;
  };
  const std::vector<Take> takes = {
      {"performers-b", "take B (A faster: 1.4 m/s)", "horse_two_performers.glb"},
      {"performers-c", "take C (B with 1.3 m between them, A had 1.2)",
       "horse_two_performers_c.glb"}};
  for (const Take& take : takes) {
    AnimateOptions animate;
    animate.model = train.output;
    animate.markers = (scenes / take.name / "markers.csv").string();
    animate.output = (dir / take.glb).string();
    animate.force = true;
    std::string log;
    Step(out, "meshsteer animate (" + take.label + " steers the model)", animate, RunAnimate, &log);
    // "synthesised N frames in X s (Y ms per frame)"
    std::string synthesis = "-";
    const std::size_t at = log.find(" ms per frame)");
    const std::size_t open = at == std::string::npos ? at : log.rfind('(', at);
    if (open != std::string::npos) synthesis = log.substr(open + 1, at - open - 1) + " ms/frame";
    // Plausibility (no ground truth).
    const MeshSequence steered = ReadMeshSequence(animate.output);
    const PlausibilityResult p = MeasurePlausibility(steered, model.rest, model.labels, nullptr);
    table << PlausibilityRow("two performers, " + take.label + ", " +
                                 std::to_string(steered.num_frames()) + " frames at 30 Hz",
                             p, d, synthesis);
    // Contact sheet rows: the performers (their true mesh), then the horse, same frames.
    const MeshSequence performers = ReadMeshSequence((scenes / take.name / "mesh").string());
    rows.push_back(RenderFrameRow(view, performers, sheet_frames));
    titles.push_back(take.label + ": the two performers (their true mesh)");
    rows.push_back(RenderFrameRow(view, steered, sheet_frames));
    titles.push_back(take.label + ": the horse's gallop model steered by their 7 markers");
  }
  // The training gallop itself against the same rest mesh, for scale.
  const MeshSequence gallop = ReadMeshSequence(train.mesh);
  table << PlausibilityRow("(the horse's gallop itself, against the rest mesh)",
                           MeasurePlausibility(gallop, model.rest, model.labels, nullptr), d, "-");
  const fs::path sheet = dir / "contact_sheet.png";
  WritePng(sheet.string(), ContactSheet(rows, titles));
  out << "\n   wrote " << sheet.string()
      << " (contact sheet: performers and horse, takes B and C)\n";
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  AtomicOutputFile summary(dir / "summary.txt");
  summary.stream()
      << "meshsteer demo --two-performers: the synthetic horse's gallop model steered by two\n"
      << "people walking one behind the other (front feet -> forelegs, rear feet -> hind legs).\n"
      << "No ground truth exists for this: plausibility only (transfer/evaluation.h\n"
      << "MeasurePlausibility; d = rest bounding-box diagonal " << std::setprecision(3) << d
      << ").\n\n"
      << table.str() << "\ntrained on " << train.markers << "\ndriven by "
      << (scenes / "performers-b" / "markers.csv").string() << " and "
      << (scenes / "performers-c" / "markers.csv").string() << "\nspec " << spec_path.string()
      << "\n" << std::fixed << std::setprecision(1)
      << "total " << seconds << " s\n";
  summary.Commit();
  out << "\n" << table.str() << "\n  done in " << std::fixed << std::setprecision(1) << seconds
      << " s; outputs in " << dir.string() << "/ (horse_two_performers.glb, contact_sheet.png, "
      << "summary.txt)\n";
}

}  // namespace

int RunDemo(const DemoOptions& options, std::ostream& out) {
  namespace fs = std::filesystem;
  const auto start = std::chrono::steady_clock::now();
  const fs::path dir = options.output_dir;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) ThrowInputError(dir.string(), "", "cannot create output folder: " + ec.message());
  if (options.two_performers) {
    RunTwoPerformersDemo(dir, out);
    return 0;
  }

  if (!options.formats_only) RunTransferDemo(dir, out);
  if (!options.formats_only && !options.skip_videos) RunVideoDemo(dir, options.video_frames, out);
  out << "\nmeshsteer demo, part 3: built-in sample (bending tube) -> every file format -> back\n";
  const SampleTubeOptions tube_options;
  const MeshSequence tube = MakeSampleTube(tube_options);
  const MarkerTrajectories markers = SampleTubeMarkers(tube, tube_options);
  out << "  sample: " << tube.num_frames() << " frames, " << tube.num_vertices() << " vertices, "
      << tube.topology.num_faces() << " triangles, " << markers.num_markers()
      << " markers at " << markers.rate_hz() << " Hz\n\n";

  out << "  " << std::left << std::setw(30) << "file" << std::setw(12) << "bytes"
      << "max round-trip error (m)\n";
  auto report = [&](const fs::path& path, double error) {
    std::uintmax_t bytes = 0;
    if (fs::is_directory(path)) {
      for (const auto& e : fs::directory_iterator(path)) bytes += fs::file_size(e.path());
    } else {
      bytes = fs::file_size(path);
    }
    out << "  " << std::left << std::setw(30) << (path.filename().string() + (fs::is_directory(path) ? "/" : ""))
        << std::setw(12) << bytes << std::scientific << std::setprecision(2) << error
        << std::defaultfloat << "\n";
  };

  MeshWriteOptions write;
  write.overwrite = true;
  for (MeshFormat format : {MeshFormat::kObj, MeshFormat::kPly, MeshFormat::kGltf}) {
    const fs::path path =
        dir / (format == MeshFormat::kGltf ? "tube.glb" : "tube_" + MeshFormatName(format));
    WriteMeshSequence(path.string(), tube, format, write);
    report(path, MaxMeshDifference(tube, ReadMeshSequence(path.string())));
  }
  // A point cache holds no faces: it travels with a base mesh.
  WriteMesh((dir / "tube_base.obj").string(), PolygonMesh{tube.topology, tube.frames[0]},
            std::nullopt, write);
  WriteMeshSequence((dir / "tube.pc2").string(), tube, MeshFormat::kPc2, write);
  MeshReadOptions pc2_read;
  pc2_read.base_mesh = (dir / "tube_base.obj").string();
  report(dir / "tube.pc2", MaxMeshDifference(tube, ReadMeshSequence((dir / "tube.pc2").string(), pc2_read)));

  for (const char* name : {"markers.c3d", "markers.trc", "markers.csv"}) {
    const fs::path path = dir / name;
    if (fs::exists(path)) fs::remove(path);
    WriteMarkers(path.string(), markers);
    report(path, MaxAbsDifference(markers, ReadMarkers(path.string())));
  }

  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  out << "\n  done in " << std::fixed << std::setprecision(2) << seconds << " s; outputs in "
      << dir.string() << "/\n"
      << "  pictures: " << (dir / "contact_sheet.png").string() << ", "
      << (dir / "run" / "contact_sheet.png").string() << ", "
      << (dir / "train_report").string() << "/*.png; summary: " << (dir / "summary.txt").string() << "\n"
      << "  try: meshsteer info " << (dir / "horse_trot.glb").string() << " "
      << (dir / "markers.c3d").string() << "\n";
  return 0;
}

}  // namespace meshsteer
