// meshsteer demo: the built-in job that needs no input. For now it makes the built-in sample
// (a bending tube animation with five markers), writes it in every writable format, reads each
// file back and reports the round-trip error. Later stages extend it to the whole pipeline
// (synthetic horse, cameras, calibration, tracking, transfer).
#include <chrono>
#include <filesystem>
#include <iomanip>

#include "apps/commands.h"
#include "core/error.h"
#include "samples/builtin/sample_data.h"
#include "transfer/mesh_io.h"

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

}  // namespace

int RunDemo(const DemoOptions& options, std::ostream& out) {
  namespace fs = std::filesystem;
  const auto start = std::chrono::steady_clock::now();
  const fs::path dir = options.output_dir;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) ThrowInputError(dir.string(), "", "cannot create output folder: " + ec.message());

  out << "meshsteer demo: built-in sample (bending tube) -> every file format -> back\n";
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
      << "  try: meshsteer info " << (dir / "markers.c3d").string() << " "
      << (dir / "tube.glb").string() << "\n";
  return 0;
}

}  // namespace meshsteer
