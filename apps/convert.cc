// meshsteer convert IN OUT: markers between C3D/TRC/CSV (from also VHDC, BVH); mesh sequences
// between OBJ/PLY/OFF folders, glTF (.glb) and PC2 point caches.
#include <filesystem>

#include "apps/command_util.h"
#include "apps/commands.h"
#include "core/error.h"
#include "transfer/mesh_io.h"

namespace meshsteer {

int RunConvert(const ConvertOptions& options, std::ostream& out) {
  const FileKind in_kind = ClassifyPath(options.input);
  if (in_kind == FileKind::kMarkers) {
    if (!MarkerFormatFromPath(options.output)) {
      ThrowInputError(options.output, "", "output must be a marker file (.c3d, .trc or .csv)");
    }
    RefuseToOverwrite(options.output, options.force);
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
    RefuseToOverwrite(options.output, options.force);
    WriteMeshOutput(options.output, seq, options.format, options.force);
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
