// meshsteer: one program, git-style subcommands. This file only parses the command line and
// turns errors into one clear line on stderr with a non-zero exit status.
#include <CLI/CLI.hpp>
#include <iostream>
#include <map>
#include <string>

#include "apps/commands.h"
#include "core/error.h"

namespace {

// --rate/--names/--scale, shared by every command that reads marker files.
void AddMarkerReadOptions(CLI::App* cmd, meshsteer::MarkerReadOptions* o) {
  cmd->add_option("--rate", o->rate_hz,
                  "frame rate in Hz for marker files that do not store one (CSV without a time "
                  "column, VHDC horse files)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--names", o->names,
                  "marker names for headerless files (default for VHDC: head withers sacrum "
                  "hoof_fl hoof_fr hoof_hl hoof_hr)")
      ->delimiter(',');
  cmd->add_option("--scale", o->skeleton_scale_m,
                  "BVH/AMC: metres per file unit (default: guessed from the skeleton's size)")
      ->check(CLI::PositiveNumber);
  cmd->add_option_function<std::string>(
      "--marker-format",
      [o](const std::string& name) {
        o->format = meshsteer::MarkerFormatFromName(name);
        if (!o->format) throw CLI::ValidationError("--marker-format", "unknown format " + name);
      },
      "force the marker format: c3d, trc, csv, vhdc, bvh, amc");
}

}  // namespace


int main(int argc, char** argv) {
  CLI::App app{
      "meshsteer: steer a detailed mesh animation with a few markers seen by webcams\n"
      "(Voegele, Hermann, Krueger, Klein: Interactive Steering of Mesh Animations, SCA 2012)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "meshsteer 0.1.0");
  int status = 0;

  meshsteer::InfoOptions info;
  CLI::App* info_cmd = app.add_subcommand(
      "info", "show what marker, mesh or calibration files hold (counts, rate, labels, ranges, "
              "missing data)");
  info_cmd->add_option("files", info.files, "files or mesh frame folders")->required();
  AddMarkerReadOptions(info_cmd, &info.markers);
  info_cmd->add_option("--base-mesh", info.base_mesh, "topology for .pc2 point caches");
  info_cmd->callback([&] { status = meshsteer::RunInfo(info, std::cout); });

  meshsteer::ConvertOptions convert;
  CLI::App* convert_cmd = app.add_subcommand(
      "convert",
      "convert markers (C3D, TRC, CSV; also from VHDC, BVH) or mesh sequences (OBJ/PLY/OFF "
      "folders, .glb, .pc2)");
  convert_cmd->add_option("input", convert.input, "input file or folder")->required();
  convert_cmd->add_option("output", convert.output,
                          "output file (.c3d .trc .csv .glb .pc2) or folder (OBJ/PLY frames)")
      ->required();
  AddMarkerReadOptions(convert_cmd, &convert.markers);
  convert_cmd->add_option("--base-mesh", convert.base_mesh, "topology for .pc2 inputs");
  convert_cmd->add_option("--format", convert.format,
                          "mesh output format: obj, ply, glb, pc2 (default: from the output name)");
  convert_cmd->add_option("--mesh-rate", convert.mesh_rate_hz,
                          "frame rate (Hz) stored in mesh outputs when the input has none");
  convert_cmd->add_flag("--force", convert.force, "replace an existing output");
  convert_cmd->callback([&] { status = meshsteer::RunConvert(convert, std::cout); });

  meshsteer::EvalOptions eval;
  CLI::App* eval_cmd = app.add_subcommand(
      "eval", "compare a predicted mesh sequence with the truth (RMS%, KG%, max%, edge%, "
              "jitter), or run a held-out evaluation of the baselines");
  eval_cmd->add_option("--truth", eval.truth, "ground-truth mesh sequence");
  eval_cmd->add_option("--pred", eval.pred, "predicted mesh sequence");
  eval_cmd->add_option("--rest", eval.rest, "rest mesh giving the normaliser d");
  eval_cmd->add_flag("--per-frame", eval.per_frame, "also print a per-frame table");
  eval_cmd->add_flag("--json", eval.json, "print JSON instead of a table");
  eval_cmd->add_flag("--heldout", eval.heldout, "held-out evaluation on --mesh");
  eval_cmd->add_option("--mesh", eval.mesh, "mesh sequence for --heldout");
  eval_cmd->add_option("--protocol", eval.protocol, "loo or blockK (e.g. block6)")
      ->capture_default_str();
  eval_cmd->add_option("--frames", eval.frames, "frame range A-B, 1-based (e.g. 1-24)");
  eval_cmd->add_option("--num-markers", eval.num_markers,
                       "markers by farthest-point sampling of the rest mesh")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  eval_cmd->add_option("--marker-vertices", eval.marker_vertices, "explicit marker vertices (0-based)")
      ->delimiter(',');
  eval_cmd->add_option("--noise", eval.noise_percent,
                       "marker noise sigma per coordinate, % of the bounding-box diagonal")
      ->check(CLI::NonNegativeNumber);
  eval_cmd->add_option("--seed", eval.seed, "noise seed")->capture_default_str();
  eval_cmd->add_option("--spec", eval.spec,
                       "--heldout: marker spec (its vertices are the markers; names and graph used)");
  eval_cmd->add_option("--up", eval.up, "--heldout: the mesh's up axis (x, y, z, -x, -y, -z)")
      ->capture_default_str();
  eval_cmd->add_option("--baselines-from", eval.baselines_from,
                       "with --truth/--pred: also run the baselines trained on this mesh sequence "
                       "(virtual markers at --spec) and driven by --markers");
  eval_cmd->add_option("--markers", eval.markers, "driving markers for --baselines-from");
  AddMarkerReadOptions(eval_cmd, &eval.marker_read);
  eval_cmd->add_option("--model", eval.model, "seam edge% over this model's part seams");
  eval_cmd->add_flag("--baselines-only", eval.baselines_only,
                     "--heldout: only the nearest-frame and global-ridge baselines");
  eval_cmd->callback([&] { status = meshsteer::RunEval(eval, std::cout); });

  meshsteer::EvalMarkersOptions eval_markers;
  CLI::App* eval_markers_cmd = app.add_subcommand(
      "eval-markers", "score tracked 3D markers against a synthetic scene's truth (error, wrong "
                      "values, recall of the markers two or more cameras see)");
  eval_markers_cmd->add_option("--scene", eval_markers.scene, "scene folder of meshsteer synth")->required();
  eval_markers_cmd->add_option("--pred", eval_markers.pred, "tracked markers (meshsteer track's output)")
      ->required();
  AddMarkerReadOptions(eval_markers_cmd, &eval_markers.marker_read);
  eval_markers_cmd->add_option("--min-side", eval_markers.min_side_px,
                               "tag views count as large from this shortest side (px)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  eval_markers_cmd->add_option("--wrong", eval_markers.wrong_mm, "values farther off count as wrong (mm)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  eval_markers_cmd->add_flag("--json", eval_markers.json, "print JSON instead of a table");
  eval_markers_cmd->callback([&] { status = meshsteer::RunEvalMarkers(eval_markers, std::cout); });

  meshsteer::TrainCommandOptions train;
  CLI::App* train_cmd = app.add_subcommand(
      "train", "learn the part-based model from a mesh sequence and markers (segmentation, "
               "skeleton, shape models, pose regression)");
  train_cmd->add_option("--mesh", train.mesh, "training mesh sequence (folder, .glb, .pc2)")->required();
  train_cmd->add_option("--base-mesh", train.base_mesh, "topology for a .pc2 mesh sequence");
  train_cmd->add_option("--markers", train.markers,
                        "training markers (C3D, TRC, CSV, BVH, ...): a motion of the same kind")
      ->required();
  AddMarkerReadOptions(train_cmd, &train.marker_read);
  train_cmd->add_option("--spec", train.spec, "marker spec YAML (name -> vertex, optional graph)")->required();
  train_cmd->add_option("-o,--output", train.output, "model file to write")->required();
  train_cmd->add_option("--report", train.report_dir,
                        "folder for report.txt and pictures (segmentation, skeleton, frame fit)");
  train_cmd->add_flag("--synchronized", train.synchronized,
                      "marker frame i was taken from mesh frame i (skips the frame fit)");
  train_cmd->add_option("--up", train.up, "the mesh's up axis: x, y, z, -x, -y, -z")->capture_default_str();
  train_cmd->add_option("--marker-axes", train.marker_axes,
                        "the mesh's x,y,z as marker axes, e.g. y,z,x for z-up x-forward markers");
  train_cmd->add_option("--marker-scale", train.marker_scale, "marker units to mesh units")
      ->check(CLI::PositiveNumber);
  train_cmd->add_option("--parts", train.parts, "number of near-rigid parts (default 16)")
      ->check(CLI::Range(2, 256));
  train_cmd->add_option("--overlap", train.overlap_rings, "overlap width in edge rings (default 2)")
      ->check(CLI::Range(1, 16));
  train_cmd->add_option("--modes", train.shape_modes, "max shape modes per part (default 5)")
      ->check(CLI::Range(0, 64));
  train_cmd->add_option("--beta", train.beta, "shape prior weight (paper eq. 7; default 0.01)")
      ->check(CLI::NonNegativeNumber);
  train_cmd->add_option("--iterations", train.iterations, "Gauss-Newton iterations of synthesis (default 4)")
      ->check(CLI::Range(0, 100));
  train_cmd->add_option("--marker-weight", train.marker_weight,
                        "weight of marker positions in synthesis (default 1000)")
      ->check(CLI::NonNegativeNumber);
  train_cmd->add_option("--marker-noise", train.marker_noise,
                        "marker noise sigma per coordinate (mesh units); default: exact, or "
                        "estimated with --synchronized")
      ->check(CLI::NonNegativeNumber);
  train_cmd->add_option("--marker-prior", train.marker_prior,
                        "noisy markers: training frames in the local prior that denoises the "
                        "driving markers' features (default 8; 0 = off)")
      ->check(CLI::Range(0, 1000));
  train_cmd->add_option("--marker-prior-floor", train.marker_prior_floor,
                        "variance the prior leaves to poses unlike the training motion, in units "
                        "of the marker noise variance (default 0)")
      ->check(CLI::NonNegativeNumber);
  train_cmd->add_flag("--force", train.force, "replace an existing model file");
  train_cmd->callback([&] { status = meshsteer::RunTrain(train, std::cout); });

  meshsteer::AnimateOptions animate;
  CLI::App* animate_cmd = app.add_subcommand(
      "animate", "synthesise one mesh frame per marker frame with a trained model");
  animate_cmd->add_option("--model", animate.model, "model file from meshsteer train")->required();
  animate_cmd->add_option("--markers", animate.markers, "driving markers (C3D, TRC, CSV, BVH, ...)")
      ->required();
  AddMarkerReadOptions(animate_cmd, &animate.marker_read);
  animate_cmd->add_option("-o,--output", animate.output,
                          "output: folder of frames, .glb or .pc2")->required();
  animate_cmd->add_option("--format", animate.format, "obj, ply, off, glb, pc2 (default: from -o)");
  animate_cmd->add_option("--marker-scale", animate.marker_scale,
                          "multiply marker coordinates by this to get mesh units")
      ->check(CLI::PositiveNumber);
  animate_cmd->add_option("--marker-axes", animate.marker_axes,
                          "the mesh's x,y,z as marker axes, e.g. y,z,x for z-up x-forward markers");
  animate_cmd->add_flag("--auto-scale", animate.auto_scale,
                        "scale the markers so the reference edge matches the training mesh's");
  animate_cmd->add_option("--frames", animate.first_last, "marker frames A-B (1-based)");
  animate_cmd->add_option_function<std::string>(
      "--marker-positions",
      [&animate](const std::string& v) {
        if (v == "auto") animate.use_marker_positions = -1;
        else if (v == "on") animate.use_marker_positions = 1;
        else if (v == "off") animate.use_marker_positions = 0;
        else throw CLI::ValidationError("--marker-positions", "expected auto, on or off");
      },
      "pull the mesh onto the markers: auto (if trained synchronized), on, off");
  animate_cmd->add_option("--contact-sheet", animate.contact_sheet, "also write a PNG of frames");
  animate_cmd->add_option("--reference-mesh", animate.reference_mesh,
                          "contact sheet: a row of this mesh sequence above (e.g. the training one)");
  animate_cmd->add_option("--sheet-frames", animate.sheet_frames, "frames per contact-sheet row")
      ->capture_default_str()
      ->check(CLI::Range(1, 32));
  animate_cmd->add_option("--marker-noise", animate.marker_noise,
                          "marker noise sigma per coordinate (mesh units) for the marker weight "
                          "and the marker prior (default: as trained)")
      ->check(CLI::NonNegativeNumber);
  animate_cmd->add_flag("--force", animate.force, "replace an existing output");
  animate_cmd->callback([&] { status = meshsteer::RunAnimate(animate, std::cout); });

  meshsteer::MarkersFromMeshOptions mfm;
  CLI::App* mfm_cmd = app.add_subcommand(
      "markers-from-mesh", "virtual markers at mesh vertices (optional noise and dropout)");
  mfm_cmd->add_option("--mesh", mfm.mesh, "mesh sequence")->required();
  mfm_cmd->add_option("--base-mesh", mfm.base_mesh, "topology for a .pc2 mesh sequence");
  mfm_cmd->add_option("--spec", mfm.spec, "marker spec YAML (its vertices)");
  mfm_cmd->add_option("--num-markers", mfm.num_markers,
                      "instead of --spec: N markers by farthest-point sampling of the rest mesh")
      ->check(CLI::PositiveNumber);
  mfm_cmd->add_option("--write-spec", mfm.write_spec, "with --num-markers: write the spec here");
  mfm_cmd->add_option("-o,--output", mfm.output, "marker file (.c3d .trc .csv)")->required();
  mfm_cmd->add_option("--noise", mfm.noise_percent,
                      "Gaussian noise sigma per coordinate, % of the bounding-box diagonal")
      ->check(CLI::NonNegativeNumber);
  mfm_cmd->add_option("--noise-abs", mfm.noise_m, "the same in mesh units")->check(CLI::NonNegativeNumber);
  mfm_cmd->add_option("--dropout", mfm.dropout, "probability that a marker value is missing")
      ->check(CLI::Range(0.0, 0.99));
  mfm_cmd->add_option("--rate", mfm.rate_hz, "frame rate if the mesh has none (default 30 Hz)")
      ->check(CLI::PositiveNumber);
  mfm_cmd->add_option("--seed", mfm.seed, "random seed")->capture_default_str();
  mfm_cmd->add_flag("--force", mfm.force, "replace existing outputs");
  mfm_cmd->callback([&] { status = meshsteer::RunMarkersFromMesh(mfm, std::cout); });

  meshsteer::DetectCommandOptions detect;
  CLI::App* detect_cmd = app.add_subcommand(
      "detect", "detect AprilTags (or colour markers) in images, videos and image folders; "
                "writes CSV (source,frame,id,quality,x0,y0,...,x3,y3; frame 0-based)");
  detect_cmd->add_option("inputs", detect.inputs, "images, videos or image folders")->required();
  detect_cmd->add_option("-o,--output", detect.output, "detections CSV")->required();
  detect_cmd->add_option("--family", detect.family, "tag family (tag36h11, tag25h9, tag16h5, ...)")
      ->capture_default_str();
  detect_cmd->add_option("--colour", detect.colours,
                         "colour markers instead of tags: NAME:HUE[:TOLERANCE] (degrees), repeatable");
  detect_cmd->add_option("--decimate", detect.decimate, "libapriltag quad decimation (1 = full resolution)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 8.0));
  detect_cmd->add_option("--max-hamming", detect.max_hamming, "bit errors corrected (0-3)")
      ->capture_default_str()
      ->check(CLI::Range(0, 3));
  detect_cmd->add_flag("--force", detect.force, "replace an existing output");
  detect_cmd->callback([&] { status = meshsteer::RunDetect(detect, std::cout); });

  // --- track (issue 6) ---
  meshsteer::TrackCommandOptions track;
  CLI::App* track_cmd = app.add_subcommand(
      "track", "track AprilTag or colour markers in synchronised videos and triangulate them "
               "into 3D marker trajectories (C3D, TRC, CSV)");
  track_cmd->add_option("--rig", track.rig, "calibrated rig (YAML, meshsteer calibrate)")->required();
  track_cmd->add_option("--markers", track.markers,
                        "marker spec with tag ids or colours (the markers.yaml of meshsteer synth)")
      ->required();
  track_cmd->add_option("--reference", track.reference,
                        "colour markers sharing a colour: their layout, from a mesh whose vertices "
                        "the spec names or from a trained model (.msm)");
  track_cmd->add_option("--camera", track.cameras,
                        "one video (or image folder) per rig camera, in the rig's order")
      ->required();
  track_cmd->add_option("-o,--output", track.output, "trajectories: .c3d, .trc or .csv")->required();
  track_cmd->add_option("--family", track.family, "tag family (default: the spec's, else tag36h11)");
  track_cmd->add_option("--decimate", track.decimate, "libapriltag quad decimation (1 = full resolution)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 8.0));
  track_cmd->add_option("--max-hamming", track.max_hamming, "bit errors corrected (0-3)")
      ->capture_default_str()
      ->check(CLI::Range(0, 3));
  track_cmd->add_option("--max-reprojection-error", track.max_reprojection_error_px,
                        "views farther than this from the triangulated point are outliers (px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  track_cmd->add_option("--fill-gaps", track.fill_gap_frames,
                        "interpolate gaps of at most this many frames (0 = none); longer gaps stay missing")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
  track_cmd->add_option("--max-frames", track.max_frames, "stop after this many frames (0 = all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track_cmd->add_option("--max-unlabelled-frames", track.max_unlabelled_frames,
                        "colour markers: frames kept for tracking backwards while the markers are "
                        "not yet labelled (a later labelling leaves the frames before it as tracked)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track_cmd->add_option("--threads", track.threads, "detection threads")
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  track_cmd->add_option("--smooth", track.smooth_hz,
                        "smooth the tracked segments, zero phase, with this cutoff in Hz (robust "
                        "to outliers; 0 = off)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track_cmd->add_option("--overlay", track.overlay_dir,
                        "also write per-camera overlay videos (DIR/<camera>_overlay.avi): "
                        "detections, ids and the reprojected 3D markers");
  track_cmd->add_option("--refine-rig", track.refine_rig,
                        "tag markers: refine the rig's camera orientations and time offsets "
                        "from the take (sequence bundle adjustment), write the refined rig (YAML) "
                        "here and triangulate with it");
  track_cmd->add_flag("--refine-positions", track.refine_positions,
                      "with --refine-rig: the camera positions too (needs markers seen by 3 "
                      "cameras at once: a camera sharing markers with one other camera only "
                      "can slide along that baseline)");
  track_cmd->add_flag("--force", track.force, "replace an existing output");
  track_cmd->callback([&] { status = meshsteer::RunTrack(track, std::cout); });
  // --- end track ---

  meshsteer::SynthOptions synth;
  CLI::App* synth_cmd = app.add_subcommand(
      "synth", "generate a synthetic scene with exact ground truth: creature mesh animation, "
               "markers, camera rig, rendered marker or board videos");
  synth_cmd->add_flag("--list", synth.list, "list the presets");
  synth_cmd->add_option("--preset", synth.preset, "preset name (see --list)");
  synth_cmd->add_option("--scene", synth.scene_file, "scene file (YAML or JSON)");
  synth_cmd->add_option("-o,--output", synth.output_dir, "output scene folder");
  synth_cmd->add_option_function<std::uint64_t>(
      "--seed", [&synth](const std::uint64_t& s) { synth.seed = s; }, "random seed");
  synth_cmd->add_option("--frames", synth.frames, "number of frames")->check(CLI::PositiveNumber);
  synth_cmd->add_flag("--force", synth.force, "replace a previous scene folder");
  synth_cmd->callback([&] { status = meshsteer::RunSynth(synth, std::cout); });

  meshsteer::DemoOptions demo;
  CLI::App* demo_cmd =
      app.add_subcommand("demo", "run meshsteer end to end on built-in data (no input needed)");
  demo_cmd->add_option("-o,--output", demo.output_dir, "output folder")->capture_default_str();
  demo_cmd->add_flag("--formats-only", demo.formats_only,
                     "only the file-format round trip of the built-in tube (a few seconds)");
  demo_cmd->add_flag("--skip-videos", demo.skip_videos,
                     "leave out part 2 (rendered videos -> calibrate, track, animate)");
  demo_cmd->add_option("--video-frames", demo.video_frames, "frames of the rendered trot (part 2)")
      ->capture_default_str()
      ->check(CLI::Range(10, 300));
  demo_cmd->add_flag("--two-performers", demo.two_performers,
                     "instead: two people walking one behind the other steer the horse (front "
                     "feet -> forelegs, rear feet -> hind legs; the paper's Figure 1)");
  demo_cmd->callback([&] { status = meshsteer::RunDemo(demo, std::cout); });

  // --- calibration (issue 5) ---
  meshsteer::CalibrateOptions calibrate;
  CLI::App* calibrate_cmd = app.add_subcommand(
      "calibrate", "calibrate cameras from board videos or image folders: intrinsics, rig, "
                   "report with the board rigidity error in mm");
  calibrate_cmd->add_option("--board", calibrate.board,
                            "board file or inline spec, e.g. chessboard:cols=9,rows=6,square=0.025")
      ->required();
  calibrate_cmd->add_option("--camera", calibrate.cameras,
                            "video file or image folder of one camera (repeat, in rig order)")
      ->required();
  calibrate_cmd->add_option("--names", calibrate.names, "camera names (default: the input stems)")
      ->delimiter(',');
  calibrate_cmd->add_option("-o,--output", calibrate.output, "rig file to write (YAML)")->required();
  calibrate_cmd->add_option("--report", calibrate.report_dir,
                            "folder for report.txt, report.md and coverage pictures");
  calibrate_cmd->add_option("--anipose", calibrate.anipose, "also write an aniposelib TOML (metres)");
  calibrate_cmd->add_option("--intrinsics", calibrate.intrinsics,
                            "known intrinsics (rig YAML or aniposelib TOML), matched by camera name");
  calibrate_cmd->add_flag("--fix-intrinsics", calibrate.fix_intrinsics,
                          "keep the --intrinsics fixed (only the rig is solved)");
  calibrate_cmd->add_flag("--share-intrinsics", calibrate.share_intrinsics,
                          "identical cameras: one set of intrinsics");
  calibrate_cmd->add_flag("--floor", calibrate.board_on_floor,
                          "world frame = the board lying on the floor (z up), else camera 0");
  calibrate_cmd->add_option("--max-frames", calibrate.max_frames,
                            "frames searched per input (longer videos are strided; 0 = all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  calibrate_cmd->add_option("--threads", calibrate.threads, "threads")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  calibrate_cmd->callback([&] { status = meshsteer::RunCalibrate(calibrate, std::cout); });

  meshsteer::BoardCommandOptions board;
  CLI::App* board_cmd = app.add_subcommand(
      "board", "describe a calibration board, or write a printable PNG/PDF of it (--print)");
  board_cmd->add_option("board", board.board, "board file or inline spec")->required();
  board_cmd->add_flag("--print", board.print, "write a printable picture (-o board.png or board.pdf)");
  board_cmd->add_option("-o,--output", board.output, "picture to write: .png or .pdf");
  board_cmd->add_option("--dpi", board.dots_per_inch, "resolution of the picture")
      ->capture_default_str()
      ->check(CLI::Range(10.0, 2400.0));
  board_cmd->add_option("--margin", board.margin_m, "white margin around the pattern, metres")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 0.99));
  board_cmd->callback([&] { status = meshsteer::RunBoard(board, std::cout); });
  // --- end calibration ---

  // --- run (issue 7) ---
  meshsteer::RunCommandOptions run;
  CLI::App* run_cmd = app.add_subcommand(
      "run", "a take from stored videos to a mesh animation: calibrate (unless --rig), track, "
             "animate; report.md with every stage");
  run_cmd->add_option("--board", run.board, "calibration board (file or inline spec)");
  run_cmd->add_option("--calib-camera", run.calib_cameras,
                      "board video (or image folder) per camera, in the take's order");
  run_cmd->add_option("--rig", run.rig, "an already calibrated rig instead of --board");
  run_cmd->add_option("--world-from", run.world_from,
                      "express the new calibration in this rig's world frame (rotation and "
                      "position from the cameras; the scale stays the board's)");
  run_cmd->add_flag("--share-intrinsics", run.share_intrinsics, "identical cameras: one set of intrinsics");
  run_cmd->add_option("--camera", run.cameras, "the take: one video per camera, in the rig's order")
      ->required();
  run_cmd->add_option("--markers", run.markers, "tracking spec (markers.yaml)")->required();
  run_cmd->add_option("--model", run.model, "trained model (meshsteer train)")->required();
  run_cmd->add_option("-o,--output", run.output_dir, "output folder")->required();
  run_cmd->add_option("--marker-axes", run.marker_axes,
                      "tracked marker axes -> mesh axes, e.g. x,z,-y (default: the same)");
  run_cmd->add_option("--marker-scale", run.marker_scale, "tracked marker units -> mesh units")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  run_cmd->add_option("--use-marker-positions", run.use_marker_positions,
                      "pull the mesh onto the markers: 1 yes, 0 no, -1 as trained")
      ->capture_default_str()
      ->check(CLI::Range(-1, 1));
  run_cmd->add_option("--truth", run.truth,
                      "a scene folder of meshsteer synth: score every stage against its ground truth");
  run_cmd->add_option("--max-frames", run.max_frames, "stop after this many frames (0 = all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  run_cmd->add_option("--sheet-frames", run.sheet_frames, "frames in the contact sheet")
      ->capture_default_str()
      ->check(CLI::Range(1, 32));
  run_cmd->add_option("--threads", run.threads, "threads")->capture_default_str()->check(CLI::Range(1, 64));
  run_cmd->add_flag("--force", run.force, "replace the files of an existing output folder");
  run_cmd->callback([&] { status = meshsteer::RunRun(run, std::cout); });
  // --- end run ---

  // --- live (issue 7) ---
  meshsteer::LiveOptions live;
  CLI::App* live_cmd = app.add_subcommand(
      "live", "cameras -> markers -> mesh in real time, shown on a local web page (three.js); "
              "also from video files played at their frame rate (--realtime)");
  live_cmd->add_option("--rig", live.rig, "calibrated rig (YAML, meshsteer calibrate)")->required();
  live_cmd->add_option("--markers", live.markers, "tracking spec (markers.yaml)")->required();
  live_cmd->add_option("--model", live.model, "trained model (meshsteer train)")->required();
  live_cmd->add_option("--camera", live.cameras,
                       "/dev/videoN, a video file or an image folder, once per rig camera, in the "
                       "rig's order")
      ->required();
  live_cmd->add_option("--reference", live.reference,
                       "colour markers sharing a colour: their layout (default: the model's rest mesh)");
  live_cmd->add_flag("--realtime", live.realtime, "video files: release frames at their frame rate");
  live_cmd->add_flag("--loop", live.loop, "video files: start again at the end");
  live_cmd->add_option("--marker-axes", live.marker_axes,
                       "tracked marker axes -> mesh axes, e.g. x,z,-y (default: the same)");
  live_cmd->add_option("--marker-scale", live.marker_scale, "tracked marker units -> mesh units")
      ->capture_default_str();
  live_cmd->add_option("--marker-positions", live.use_marker_positions,
                       "markers as positional constraints: -1 as trained, 0 no, 1 yes")
      ->capture_default_str()
      ->check(CLI::Range(-1, 1));
  live_cmd->add_option("--host", live.host, "address of the view")->capture_default_str();
  live_cmd->add_option("--port", live.port, "port of the view (0: any free port)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65535));
  live_cmd->add_flag("--no-view", live.no_view, "no web view: the figures only");
  live_cmd->add_option("--three", live.three_dir,
                       "three.js build folder (default: $MESHSTEER_THREE_DIR, else where .ci/setup "
                       "installed it)");
  live_cmd->add_option("--seconds", live.seconds, "stop after this long (0: when the sources end)")
      ->capture_default_str();
  live_cmd->add_option("--linger", live.linger_seconds,
                       "keep serving the last mesh this many seconds after the end")
      ->capture_default_str();
  live_cmd->add_option("--max-frames", live.max_frames, "stop after this many frames (0 = all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  live_cmd->add_flag("--tracking-windows,!--no-tracking-windows", live.tracking_mode,
                     "AprilTags: search windows around last frame's tags between full searches "
                     "(default; faster, but a tag turning into view waits for the next full search)");
  live_cmd->add_option("--full-search-interval", live.full_search_interval,
                       "with --tracking-windows: search the whole frame every N frames")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  live_cmd->add_flag("--full-search-on-loss", live.full_search_on_loss,
                     "with --tracking-windows: search the whole frame at once when a tracked tag "
                     "is lost or none is tracked (more tags, about twice the median latency)");
  live_cmd->add_flag("--stagger-full-searches", live.stagger_full_searches,
                     "with --tracking-windows: the cameras take their full searches in turn, one "
                     "camera a frame (a steadier latency, a higher median, fewer tags)");
  live_cmd->add_option("--exposure-ms", live.exposure_ms,
                       "V4L2 cameras: exposure time to set in manual mode, ms (0: leave it; a "
                       "short time keeps moving markers sharp)")
      ->check(CLI::Range(0.0, 10000.0));
  live_cmd->add_flag("--background-full-searches,!--blocking-full-searches",
                     live.background_full_searches,
                     "with --tracking-windows: full searches run on a worker thread per camera "
                     "and their new tags join the windows when done, so no frame waits for one "
                     "(p95 latency a third of the blocking default's on an idle machine, about 10 % "
                     "fewer values; on a loaded machine about half the values)");
  live_cmd->add_option("--full-search-slices", live.full_search_slices,
                       "with --tracking-windows and blocking full searches: spread each full "
                       "search over N frames, one horizontal band of the frame each, so that a "
                       "frame waits for a band, not a whole frame (0: 3; 1: whole frames)")
      ->capture_default_str()
      ->check(CLI::Range(0, 16));
  live_cmd->add_option("--decimate", live.decimate, "libapriltag quad decimation for full searches")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 8.0));
  live_cmd->add_option("--markers-out", live.markers_out,
                       "also write the tracked markers (.c3d, .trc or .csv)");
  live_cmd->add_option("--stats-out", live.stats_out, "write the figures as JSON");
  live_cmd->add_flag("--force", live.force, "replace existing outputs");
  live_cmd->callback([&] { status = meshsteer::RunLive(live, std::cout); });
  // --- end live ---

  // --- capture (issue 6) ---
  meshsteer::CamerasOptions cameras;
  bool cameras_no_controls = false;
  CLI::App* cameras_cmd = app.add_subcommand("cameras", "list V4L2 cameras: capabilities, formats, sizes, rates, controls");
  cameras_cmd->add_option("devices", cameras.devices, "device nodes (default: every /dev/video*)");
  cameras_cmd->add_flag("--no-controls", cameras_no_controls, "leave out the controls");
  cameras_cmd->callback([&] {
    cameras.controls = !cameras_no_controls;
    status = meshsteer::RunCameras(cameras, std::cout);
  });

  meshsteer::RecordOptions record;
  bool record_no_lock = false, record_quiet = false;
  CLI::App* record_cmd = app.add_subcommand(
      "record", "record webcams into a take folder: camK.avi (MJPEG passed through) + camK.csv timestamps");
  record_cmd->add_option("--camera", record.cameras, "a V4L2 device, once per camera (/dev/video0)")->required();
  record_cmd->add_option("-o,--output", record.output, "take folder to write")->required();
  record_cmd->add_option("--size", record.size, "WIDTHxHEIGHT, e.g. 1280x720 (default: the camera's current)");
  record_cmd->add_option("--rate", record.rate_hz, "frames per second (default: the camera's current)")
      ->check(CLI::Range(0.0, 1000.0));
  record_cmd->add_option("--format", record.format, "mjpg or yuyv (default: mjpg if offered)");
  record_cmd->add_option("--frames", record.frames, "stop after this many frames per camera")
      ->check(CLI::NonNegativeNumber);
  record_cmd->add_option("--seconds", record.seconds, "stop after this many seconds")->check(CLI::NonNegativeNumber);
  record_cmd->add_option("--buffers", record.buffers, "mmap buffers per camera")->capture_default_str();
  record_cmd->add_option("--timeout", record.timeout_ms, "ms without a frame before a camera counts as stalled")
      ->capture_default_str();
  record_cmd->add_flag("--no-lock", record_no_lock, "keep automatic exposure, focus and white balance");
  record_cmd->add_option("--exposure-ms", record.exposure_ms,
                         "exposure time to set in manual mode, ms (0: leave it; a short time "
                         "keeps moving markers sharp)")
      ->check(CLI::Range(0.0, 10000.0));
  record_cmd->add_flag("--quiet", record_quiet, "no progress bar");
  record_cmd->add_flag("--force", record.force, "replace an existing take");
  record_cmd->callback([&] {
    record.lock_controls = !record_no_lock;
    record.progress = !record_quiet;
    status = meshsteer::RunRecord(record, std::cout);
  });
  // --- end capture ---

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const meshsteer::InputError& e) {
    std::cerr << "meshsteer: error: " << e.what() << std::endl;
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "meshsteer: internal error: " << e.what() << std::endl;
    return 70;
  }
  return status;
}
