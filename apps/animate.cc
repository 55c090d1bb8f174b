// meshsteer animate: one mesh frame per marker frame from a trained model (paper section 5),
// with missing markers filled for synthesis (moved with their nearest markers, else held;
// flagged), a plausibility report (edge error against the rest mesh, seams, jitter) and
// optionally a contact sheet.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <numeric>

#include <opencv2/core.hpp>

#include "apps/command_util.h"
#include "apps/commands.h"
#include "apps/mesh_pictures.h"
#include "apps/progress_bar.h"
#include "core/error.h"
#include "transfer/evaluation.h"
#include "transfer/heldout.h"
#include "transfer/mesh_io.h"
#include "transfer/model.h"

namespace meshsteer {
namespace {

// Median over frames of the reference edge length of the driving markers.
double MedianReferenceLength(const Model& model, const MarkerTrajectories& markers) {
  const std::vector<int> cols = MatchSpecMarkers(model.spec, markers, "markers");
  const int a = cols[model.graph.reference.first], b = cols[model.graph.reference.second];
  std::vector<double> lengths;
  for (int f = 0; f < markers.num_frames(); ++f)
    if (markers.valid(f, a) && markers.valid(f, b))
      lengths.push_back((markers.position(f, a) - markers.position(f, b)).norm());
  if (lengths.empty())
    ThrowInputError("markers", "", "--auto-scale: the reference markers are never seen together");
  std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
  return lengths[lengths.size() / 2];
}

}  // namespace

int RunAnimate(const AnimateOptions& options, std::ostream& out) {
  if (options.model.empty() || options.markers.empty() || options.output.empty())
    ThrowInputError("", "", "animate needs --model MODEL --markers K -o OUT");
  RefuseToOverwrite(options.output, options.force);
  if (!(options.marker_scale > 0) || !std::isfinite(options.marker_scale))
    ThrowInputError("", "--marker-scale", "must be a positive number");
  const Model model = LoadModel(options.model);
  MarkerTrajectories markers = ReadMarkers(options.markers, options.marker_read);
  if (!options.first_last.empty()) {
    const auto range = ParseFrameRange(options.first_last);
    if (!range || range->first < 1 || range->second > markers.num_frames() || range->first > range->second)
      ThrowInputError("", "--frames", "expected A-B within 1-" + std::to_string(markers.num_frames()) +
                                          ", found '" + options.first_last + "'");
    markers = markers.SubFrames(range->first - 1, range->second);
  }
  TransformMarkers(ParseMarkerAxes(options.marker_axes, "--marker-axes"), 1.0, &markers);
  SynthesizeOptions synth;
  synth.use_marker_positions = options.use_marker_positions;
  synth.marker_scale = options.marker_scale;
  synth.marker_noise = options.marker_noise;
  const Eigen::Vector3d ra = model.rest.col(model.spec.vertices[model.graph.reference.first]);
  const Eigen::Vector3d rb = model.rest.col(model.spec.vertices[model.graph.reference.second]);
  if (options.auto_scale) {
    const double driving = MedianReferenceLength(model, markers);
    if (!(driving > 0)) ThrowInputError("markers", "", "--auto-scale: the reference edge has length 0");
    synth.marker_scale = (ra - rb).norm() / driving;
    out << "auto scale: reference edge " << model.spec.names[model.graph.reference.first] << " - "
        << model.spec.names[model.graph.reference.second] << " is " << (ra - rb).norm()
        << " in the mesh and " << driving << " (median) in the markers: scale " << synth.marker_scale << "\n";
  }
  out << "model " << options.model << ": " << model.num_vertices << " vertices, " << model.num_parts()
      << " parts, " << model.spec.num_markers() << " markers ("
      << (model.markers_in_mesh_space ? "trained synchronized" : "trained on another motion") << ")\n"
      << "markers " << options.markers << ": " << markers.num_frames() << " frames at "
      << markers.rate_hz() << " Hz\n" << std::flush;

  SynthesizeReport report;
  MeshSequence result;
  {
    ProgressBar bar("animate");
    result = model.Synthesize(synth, markers, &report,
                              [&bar](double f, const std::string& stage) { bar.Update(f, stage); });
  }
  const std::string format = WriteMeshOutput(options.output, result, options.format, options.force);
  out << std::fixed << std::setprecision(2) << "synthesised " << report.num_frames << " frames in "
      << report.seconds << " s (" << report.ms_per_frame << " ms per frame)\n";
  if (report.filled_values > 0) {
    out << "warning: " << report.filled_values << " missing marker values filled ("
        << report.filled_by_neighbours << " moved with their nearest markers, "
        << report.filled_values - report.filled_by_neighbours << " held at the nearest seen value), in "
        << report.frames_with_filled_markers.size() << " frames:";
    for (size_t i = 0; i < report.frames_with_filled_markers.size() && i < 12; ++i)
      out << " " << report.frames_with_filled_markers[i] + 1;
    out << (report.frames_with_filled_markers.size() > 12 ? " ...\n" : "\n");
  }
  const PlausibilityResult p = MeasurePlausibility(result, model.rest, model.labels, nullptr);
  const double d = BoundingBoxDiagonal(model.rest);
  out << std::setprecision(3) << "plausibility: edge error against the rest mesh max " << p.max_edge_percent
      << " % (frame " << p.max_edge_frame + 1 << "), mean " << p.mean_edge_percent << " %";
  if (p.max_seam_edge_percent) out << "; seams max " << *p.max_seam_edge_percent << " %";
  out << "; jitter " << (d > 0 ? 100.0 * p.jitter_rms / d : 0.0) << " % of d\n";
  if (!options.contact_sheet.empty()) {
    MeshView view;
    view.up = model.up;
    view.width = 320;
    view.height = 240;
    view.radius = 0.5 * (model.rest.rowwise().maxCoeff() - model.rest.rowwise().minCoeff()).norm();
    std::vector<std::vector<cv::Mat>> rows;
    std::vector<std::string> titles;
    if (!options.reference_mesh.empty()) {
      const MeshSequence reference = ReadMeshSequence(options.reference_mesh);
      if (reference.num_vertices() != model.num_vertices)
        ThrowInputError(options.reference_mesh, "", "the reference mesh has another vertex count than the model");
      rows.push_back(RenderFrameRow(view, reference, options.sheet_frames));
      titles.push_back("reference: " + options.reference_mesh);
    }
    rows.push_back(RenderFrameRow(view, result, options.sheet_frames));
    titles.push_back("synthesised from " + options.markers);
    WritePng(options.contact_sheet, ContactSheet(rows, titles));
    out << "wrote " << options.contact_sheet << " (contact sheet)\n";
  }
  out << "wrote " << options.output << " (" << format << ", " << result.num_frames() << " frames)\n";
  return 0;
}

}  // namespace meshsteer
