// The meshsteer subcommands as plain functions with options structs (no CLI library here), so
// that main.cc only parses and tests can call them directly. Each returns the exit status and
// throws meshsteer::InputError on bad input.
#ifndef MESHSTEER_APPS_COMMANDS_H_
#define MESHSTEER_APPS_COMMANDS_H_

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

struct DemoOptions {
  std::string output_dir = "demo_out";
};
int RunDemo(const DemoOptions& options, std::ostream& out);

}  // namespace meshsteer

#endif  // MESHSTEER_APPS_COMMANDS_H_
