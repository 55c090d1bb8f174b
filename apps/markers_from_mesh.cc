// meshsteer markers-from-mesh: virtual markers at mesh vertices (the spec's, or spread by
// farthest-point sampling), optionally with Gaussian noise and dropout, for tests and for users
// who want to try meshsteer on mesh data alone.
#include <cmath>
#include <random>

#include "apps/command_util.h"
#include "apps/commands.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "samples/builtin/sample_data.h"
#include "transfer/heldout.h"
#include "transfer/marker_spec.h"
#include "transfer/mesh_io.h"

namespace meshsteer {

int RunMarkersFromMesh(const MarkersFromMeshOptions& options, std::ostream& out) {
  if (options.mesh.empty() || options.output.empty())
    ThrowInputError("", "", "markers-from-mesh needs --mesh M and -o MARKERS");
  if (options.spec.empty() == (options.num_markers <= 0))
    ThrowInputError("", "", "markers-from-mesh needs exactly one of --spec S or --num-markers N");
  if (!options.write_spec.empty() && options.num_markers <= 0)
    ThrowInputError("", "--write-spec", "only with --num-markers (the spec is generated)");
  if (!MarkerFormatFromPath(options.output))
    ThrowInputError(options.output, "", "output must be a marker file (.c3d, .trc or .csv)");
  if (options.noise_percent < 0 || options.noise_m < 0 || !std::isfinite(options.noise_percent) ||
      !std::isfinite(options.noise_m))
    ThrowInputError("", "--noise", "must be a non-negative number");
  if (options.noise_percent > 0 && options.noise_m > 0)
    ThrowInputError("", "--noise", "give --noise (% of d) or --noise-abs (mesh units), not both");
  if (!(options.dropout >= 0 && options.dropout < 1))
    ThrowInputError("", "--dropout", "must be in [0, 1)");
  RefuseToOverwrite(options.output, options.force);
  if (!options.write_spec.empty()) RefuseToOverwrite(options.write_spec, options.force);

  MeshReadOptions read;
  read.base_mesh = options.base_mesh;
  MeshSequence mesh = ReadMeshSequence(options.mesh, read);
  ValidateMeshSequence(mesh, options.mesh);
  MarkerSpec spec;
  if (!options.spec.empty()) {
    spec = ReadMarkerSpec(options.spec);
    CheckMarkerSpec(spec, mesh.num_vertices(), options.spec);
  } else {
    FarthestPointOptions fps;
    fps.num_samples = options.num_markers;
    if (options.num_markers > mesh.num_vertices())
      ThrowInputError("", "--num-markers", "the mesh has only " + std::to_string(mesh.num_vertices()) + " vertices");
    spec.vertices = FarthestPointSampling(fps, mesh.RestOrFirstFrame());
    for (size_t k = 0; k < spec.vertices.size(); ++k) spec.names.push_back("m" + std::to_string(k));
  }
  if (mesh.rate_hz <= 0) mesh.rate_hz = options.rate_hz > 0 ? options.rate_hz : 30.0;
  MarkerTrajectories markers = MarkersAtVertices(mesh, spec.names, spec.vertices);
  const double d = BoundingBoxDiagonal(mesh.RestOrFirstFrame());
  const double sigma = options.noise_m > 0 ? options.noise_m : options.noise_percent / 100.0 * d;
  std::mt19937 rng(options.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  int dropped = 0;
  for (int f = 0; f < markers.num_frames(); ++f) {
    for (int k = 0; k < markers.num_markers(); ++k) {
      if (sigma > 0)
        markers.Set(f, k, markers.position(f, k) + sigma * Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)));
      if (options.dropout > 0 && uniform(rng) < options.dropout) {
        markers.SetMissing(f, k);
        ++dropped;
      }
    }
  }
  WriteMarkers(options.output, markers);
  if (!options.write_spec.empty()) {
    AtomicOutputFile file(options.write_spec);
    file.stream() << "# meshsteer markers-from-mesh: " << spec.num_markers()
                  << " farthest-point markers on " << options.mesh << "\n"
                  << FormatMarkerSpec(spec);
    file.Commit();
    out << "wrote " << options.write_spec << " (marker spec; reference and limbs are derived by train)\n";
  }
  out << "wrote " << options.output << ": " << markers.num_frames() << " frames, " << markers.num_markers()
      << " markers at " << markers.rate_hz() << " Hz";
  if (sigma > 0) out << ", noise sigma " << sigma << " per coordinate (" << 100.0 * sigma / d << " % of d)";
  if (dropped > 0) out << ", " << dropped << " values dropped";
  out << "\n";
  return 0;
}

}  // namespace meshsteer
