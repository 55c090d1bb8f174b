// The meshsteer subcommands as plain functions with options structs (no CLI library here), so
// that main.cc only parses and tests can call them directly. Each returns the exit status and
// throws meshsteer::InputError on bad input.
#ifndef MESHSTEER_APPS_COMMANDS_H_
#define MESHSTEER_APPS_COMMANDS_H_

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "core/formats/marker_io.h"

namespace meshsteer {

// What kind of data a path holds, judged by its extension (a folder is a mesh sequence).
enum class FileKind { kMarkers, kMesh, kRig, kUnknown };
FileKind ClassifyPath(const std::string& path);

struct InfoOptions {
  std::vector<std::string> files;
  MarkerReadOptions markers;  // --rate, --names, --scale for formats that need them
  std::string base_mesh;      // topology for point caches (.pc2)
};
int RunInfo(const InfoOptions& options, std::ostream& out);

struct ConvertOptions {
  std::string input;
  std::string output;
  MarkerReadOptions markers;
  std::string base_mesh;
  std::string format;  // mesh output: obj | ply | glb | pc2 (default: from the output path)
  double mesh_rate_hz = 0;  // frame rate to store in mesh outputs when the input has none
  bool force = false;  // replace an existing output
};
int RunConvert(const ConvertOptions& options, std::ostream& out);

struct EvalOptions {
  std::string truth, pred;  // compare two sequences
  std::string rest;         // rest mesh giving d (default: truth's rest, else frame 1)
  bool per_frame = false;
  bool json = false;
  // Held-out evaluation on one sequence with virtual markers.
  bool heldout = false;
  std::string mesh;
  std::string protocol = "loo";
  std::string frames;              // "A-B", 1-based; empty = all
  int num_markers = 16;            // farthest-point sampled when marker_vertices is empty
  std::vector<int> marker_vertices;
  double noise_percent = 0.0;      // sigma per coordinate, % of the bounding-box diagonal
  unsigned seed = 1;
};
int RunEval(const EvalOptions& options, std::ostream& out);

struct SynthOptions {
  bool list = false;
  std::string preset;
  std::string scene_file;  // YAML or JSON scene file (may start with `preset: NAME`)
  std::string output_dir;
  std::optional<std::uint64_t> seed;  // overrides the preset's / file's seed
  int frames = 0;                     // > 0 overrides the number of frames
  bool force = false;                 // replace a previous scene folder
};
int RunSynth(const SynthOptions& options, std::ostream& out);

struct DemoOptions {
  std::string output_dir = "demo_out";
};
int RunDemo(const DemoOptions& options, std::ostream& out);

}  // namespace meshsteer

#endif  // MESHSTEER_APPS_COMMANDS_H_
