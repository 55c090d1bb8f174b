// meshsteer convert IN OUT: markers between C3D/TRC/CSV (from also VHDC, BVH); mesh sequences
// between OBJ/PLY/OFF folders, glTF (.glb) and PC2 point caches.
#include <filesystem>

#include "apps/commands.h"
#include "core/error.h"
#include "transfer/mesh_io.h"

namespace meshsteer {
namespace {

void RefuseToOverwrite(const ConvertOptions& options) {
  std::error_code ec;
  if (!options.force && std::filesystem::exists(options.output, ec)) {
    ThrowInputError(options.output, "", "output exists (use --force to replace it)");
  }
}

}  // namespace

int RunConvert(const ConvertOptions& options, std::ostream& out) {
  const FileKind in_kind = ClassifyPath(options.input);
  if (in_kind == FileKind::kMarkers) {
    if (!MarkerFormatFromPath(options.output)) {
      ThrowInputError(options.output, "", "output must be a marker file (.c3d, .trc or .csv)");
    }
    RefuseToOverwrite(options);
    const MarkerTrajectories markers = ReadMarkers(options.input, options.markers);
    WriteMarkers(options.output, markers);
    out << "wrote " << options.output << ": " << markers.num_frames() << " frames, "
        << markers.num_markers() << " markers\n";
    return 0;
  }
  if (in_kind == FileKind::kMesh) {
    MeshReadOptions read_options;
    read_options.base_mesh = options.base_mesh;
    MeshSequence seq = ReadMeshSequence(options.input, read_options);
    if (seq.rate_hz <= 0 && options.mesh_rate_hz > 0) seq.rate_hz = options.mesh_rate_hz;
    std::optional<MeshFormat> format = options.format.empty()
                                           ? MeshFormatFromPath(options.output)
                                           : MeshFormatFromName(options.format);
    if (!options.format.empty() && !format) {
      ThrowInputError("", "", "unknown mesh format '" + options.format + "' (obj, ply, off, glb, pc2)");
    }
    // A name without a mesh extension is a folder of OBJ frames.
    if (!format) format = MeshFormat::kObj;
    RefuseToOverwrite(options);
    MeshWriteOptions write_options;
    write_options.overwrite = options.force;
    const bool single_file_name = options.format.empty() && *format != MeshFormat::kGltf &&
                                  *format != MeshFormat::kPc2 &&
                                  MeshFormatFromPath(options.output).has_value();
    if (single_file_name) {
      // "x.obj" names one file: only a one-frame sequence fits in it.
      if (seq.num_frames() != 1) {
        ThrowInputError(options.output, "",
                        "a sequence of " + std::to_string(seq.num_frames()) +
                            " frames goes to a folder: give a folder name (and --format obj|ply|off)");
      }
      WriteMesh(options.output, PolygonMesh{seq.topology, seq.frames.front()}, format,
                write_options);
    } else {
      WriteMeshSequence(options.output, seq, *format, write_options);
    }
    out << "wrote " << options.output << ": " << seq.num_frames() << " frames, "
        << seq.num_vertices() << " vertices\n";
    return 0;
  }
  if (in_kind == FileKind::kRig) {
    ThrowInputError(options.input, "", "rig conversion arrives with calibration (meshsteer calibrate)");
  }
  ThrowInputError(options.input, "", "unknown input type (see meshsteer info --help)");
}

}  // namespace meshsteer
