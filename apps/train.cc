// meshsteer train: learns the part-based model (paper sections 4-5, stages A-F of METHOD.md)
// from a mesh sequence, training markers and a marker spec, writes the model file, prints the
// training report and, with --report DIR, pictures of the segmentation, skeleton and frame fit.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "apps/command_util.h"
#include "apps/commands.h"
#include "apps/mesh_pictures.h"
#include "apps/progress_bar.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "transfer/mesh_io.h"
#include "transfer/model.h"

namespace meshsteer {
namespace {

TrainOptions ToTrainOptions(const TrainCommandOptions& o) {
  TrainOptions t;
  t.synchronized = o.synchronized;
  t.up = ParseAxis(o.up, "--up");
  if (o.parts > 0) t.segmentation.num_parts = o.parts;
  if (o.overlap_rings >= 0) t.segmentation.overlap_rings = o.overlap_rings;
  if (o.shape_modes >= 0) t.shape.max_modes = o.shape_modes;
  if (o.beta >= 0) t.synthesis.beta = o.beta;
  if (o.iterations >= 0) t.synthesis.iterations = o.iterations;
  if (o.marker_weight >= 0) t.synthesis.marker_weight = o.marker_weight;
  if (o.marker_noise > 0) t.marker_noise = o.marker_noise;
  if (o.marker_prior >= 0) t.marker_prior.neighbours = o.marker_prior;
  if (o.marker_prior_floor >= 0) t.marker_prior.floor = o.marker_prior_floor;
  const std::string why = t.Check();
  if (!why.empty()) ThrowInputError("", "train options", why);
  return t;
}

// Segmentation from two sides, with the virtual skeleton drawn over the side view.
void WriteReportPictures(const std::filesystem::path& dir, const Model& model,
                         const TrainReport& report, const MeshSequence& mesh) {
  MeshView side;
  side.up = model.up;
  side.width = 640;
  side.height = 480;
  MeshView front = side;
  front.azimuth_deg = 20.0;
  const RigCamera side_cam = FrameMeshCamera(side, model.rest);
  const RigCamera front_cam = FrameMeshCamera(front, model.rest);
  const cv::Mat seg_side = RenderMeshPicture(side, side_cam, model.topology, model.rest, &model.labels);
  const cv::Mat seg_front = RenderMeshPicture(front, front_cam, model.topology, model.rest, &model.labels);
  WritePng((dir / "segmentation.png").string(),
           ContactSheet({{seg_side, seg_front}},
                        {"segmentation: " + std::to_string(model.num_parts()) + " near-rigid parts"}));

  // Skeleton: joints (to the parent part) and bones between them, over the segmentation
  // picture in which the mesh spreads wider.
  auto spread = [&](const RigCamera& cam) {
    Eigen::AlignedBox2d box;
    for (int v = 0; v < model.rest.cols(); v += 7) {
      const Eigen::Vector2d q = ProjectToPicture(cam, model.rest.col(v));
      if (q.allFinite()) box.extend(q);
    }
    return box.isEmpty() ? 0.0 : box.volume();
  };
  const bool use_side = spread(side_cam) >= spread(front_cam);
  const RigCamera& skel_cam = use_side ? side_cam : front_cam;
  cv::Mat skel = (use_side ? seg_side : seg_front).clone();
  cv::Mat shade;
  cv::addWeighted(skel, 0.55, cv::Mat(skel.size(), skel.type(), cv::Scalar(255, 255, 255)), 0.45, 0, shade);
  skel = shade;
  const auto& s = model.skeleton;
  auto joint_px = [&](int p) {
    const Eigen::Vector2d q = ProjectToPicture(skel_cam, s.joints_rest.col(p));
    return cv::Point(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
  };
  for (int p = 0; p < s.num_parts(); ++p) {
    if (s.parent[p] < 0) continue;
    cv::line(skel, joint_px(p), joint_px(s.parent[p]), cv::Scalar(20, 20, 20), 2, cv::LINE_AA);
  }
  for (int p = 0; p < s.num_parts(); ++p) {
    cv::circle(skel, joint_px(p), p == s.root ? 7 : 5, LabelColourBgr(p), cv::FILLED, cv::LINE_AA);
    cv::circle(skel, joint_px(p), p == s.root ? 7 : 5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(skel, std::to_string(p), joint_px(p) + cv::Point(6, -6), cv::FONT_HERSHEY_SIMPLEX,
                0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  // Markers of the spec.
  for (int k = 0; k < model.spec.num_markers(); ++k) {
    const Eigen::Vector2d q = ProjectToPicture(skel_cam, model.rest.col(model.spec.vertices[k]));
    const cv::Point c(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
    cv::drawMarker(skel, c, cv::Scalar(0, 0, 220), cv::MARKER_CROSS, 10, 2);
    cv::putText(skel, model.spec.names[k], c + cv::Point(5, 12), cv::FONT_HERSHEY_SIMPLEX, 0.35,
                cv::Scalar(0, 0, 160), 1, cv::LINE_AA);
  }
  WritePng((dir / "skeleton.png").string(),
           ContactSheet({{skel}}, {"virtual skeleton (root " + std::to_string(s.root) +
                                   ", dots: joints, crosses: markers)"}));

  // Frame fit: the best training mesh frame for every marker frame (unsynchronised training).
  const auto& mapping = report.adaption.mapping;
  if (report.adaption.performed && !mapping.empty()) {
    std::vector<double> x, y;
    for (size_t j = 0; j < mapping.size(); ++j) {
      x.push_back(static_cast<double>(j + 1));
      y.push_back(mapping[j] + 1.0);
    }
    WritePng((dir / "frame_fit.png").string(),
             LinePlot(x, {y}, {"best mesh frame"}, "marker frame", "mesh frame"));
  }

  // The training mesh itself, a row of frames (shared camera), for orientation.
  MeshView row_view = side;
  row_view.width = 320;
  row_view.height = 240;
  Eigen::Matrix3Xd all(3, static_cast<Eigen::Index>(mesh.num_frames()) * mesh.num_vertices());
  for (int f = 0; f < mesh.num_frames(); ++f)
    all.middleCols(static_cast<Eigen::Index>(f) * mesh.num_vertices(), mesh.num_vertices()) = mesh.frames[f];
  const RigCamera row_cam = FrameMeshCamera(row_view, all);
  std::vector<cv::Mat> row;
  const int shown = std::min(6, mesh.num_frames());
  for (int i = 0; i < shown; ++i) {
    const int f = shown > 1 ? i * (mesh.num_frames() - 1) / (shown - 1) : 0;
    row.push_back(RenderMeshPicture(row_view, row_cam, model.topology, mesh.frames[f], &model.labels));
  }
  WritePng((dir / "training_frames.png").string(),
           ContactSheet({row}, {"training mesh sequence, coloured by part"}));
}

}  // namespace

int RunTrain(const TrainCommandOptions& options, std::ostream& out) {
  if (options.mesh.empty() || options.markers.empty() || options.spec.empty() || options.output.empty())
    ThrowInputError("", "", "train needs --mesh M --markers K --spec S -o MODEL");
  RefuseToOverwrite(options.output, options.force);
  const TrainOptions train = ToTrainOptions(options);
  namespace fs = std::filesystem;
  if (!options.report_dir.empty()) {
    std::error_code ec;
    fs::create_directories(options.report_dir, ec);
    if (ec) ThrowInputError(options.report_dir, "", "cannot create the report folder: " + ec.message());
  }

  MeshReadOptions mesh_read;
  mesh_read.base_mesh = options.base_mesh;
  const MeshSequence mesh = ReadMeshSequence(options.mesh, mesh_read);
  MarkerTrajectories markers = ReadMarkers(options.markers, options.marker_read);
  if (!(options.marker_scale > 0) || !std::isfinite(options.marker_scale))
    ThrowInputError("", "--marker-scale", "must be a positive number");
  TransformMarkers(ParseMarkerAxes(options.marker_axes, "--marker-axes"), options.marker_scale, &markers);
  const MarkerSpec spec = ReadMarkerSpec(options.spec);
  out << "mesh " << options.mesh << ": " << mesh.num_frames() << " frames, " << mesh.num_vertices()
      << " vertices\nmarkers " << options.markers << ": " << markers.num_frames() << " frames, "
      << markers.num_markers() << " markers" << (options.synchronized ? " (synchronized)" : "")
      << "\nspec " << options.spec << ": " << spec.num_markers() << " markers\n"
      << std::flush;

  TrainReport report;
  Model model;
  {
    ProgressBar bar("train");
    model = TrainModel(train, mesh, markers, spec, &report,
                       [&bar](double f, const std::string& stage) { bar.Update(f, stage); });
  }
  SaveModel(options.output, model);
  std::ostringstream text;
  text << report.Format();
  if (options.synchronized) {
    text << "frame fit: none (synchronized: marker frame i is mesh frame i)\n";
  }
  out << text.str();
  std::error_code ec;
  out << "wrote " << options.output << " (" << std::fixed << std::setprecision(2)
      << fs::file_size(options.output, ec) / 1e6 << " MB) in " << report.time_s << " s\n";
  if (!options.report_dir.empty()) {
    const fs::path dir = options.report_dir;
    {
      AtomicOutputFile file(dir / "report.txt");
      file.stream() << "meshsteer train --mesh " << options.mesh << " --markers " << options.markers
                    << " --spec " << options.spec << "\n\n" << text.str();
      file.Commit();
    }
    WriteReportPictures(dir, model, report, mesh);
    out << "report: " << (dir / "report.txt").string() << ", segmentation.png, skeleton.png, "
        << (report.adaption.performed ? "frame_fit.png, " : "") << "training_frames.png\n";
  }
  return 0;
}

}  // namespace meshsteer
