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
  eval_cmd->callback([&] { status = meshsteer::RunEval(eval, std::cout); });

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
  demo_cmd->callback([&] { status = meshsteer::RunDemo(demo, std::cout); });

  // Names reserved for the commands that later stages bring.
  const std::map<std::string, std::string> planned = {
      {"calibrate", "calibrate cameras from board videos"},
      {"board", "describe or print a calibration board"},
      {"cameras", "list V4L2 cameras, formats and controls"},
      {"record", "record synchronised webcam videos"},
      {"track", "track markers in videos and triangulate them"},
      {"train", "learn the part-based model from a mesh sequence and markers"},
      {"animate", "synthesise a mesh animation from markers"},
      {"markers-from-mesh", "virtual markers at mesh vertices"},
      {"run", "videos to mesh animation in one command"},
      {"live", "steer a mesh live from cameras"},
  };
  for (const auto& [name, what] : planned) {
    CLI::App* cmd = app.add_subcommand(name, what + " (not available yet)");
    cmd->allow_extras();
    cmd->callback([&status, name = name] {
      std::cerr << "meshsteer " << name << ": not available in this version yet\n";
      status = 3;
    });
  }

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
