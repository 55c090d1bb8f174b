// meshsteer eval: the metrics of DESIGN.md ("Evaluation") for a predicted mesh sequence
// against the truth, and held-out evaluation of the part-based model beside the baselines
// (nearest frame, global ridge) on one mesh sequence with virtual markers, on the same frames.
// meshsteer eval-markers: tracked 3D markers against a synthetic scene's ground truth.
#include <iostream>

#include "apps/command_util.h"
#include "apps/commands.h"
#include "core/error.h"
#include "core/formats/marker_io.h"
#include "samples/scene/scene_scoring.h"
#include "transfer/evaluation.h"
#include "transfer/heldout.h"
#include "transfer/mesh_io.h"
#include "transfer/model_heldout.h"

namespace meshsteer {

int RunEval(const EvalOptions& options, std::ostream& out) {
  if (options.heldout) {
    if (options.mesh.empty()) ThrowInputError("", "", "eval --heldout needs --mesh");
    HeldOutOptions h;
    if (!ParseHeldOutProtocol(options.protocol, &h)) {
      ThrowInputError("", "--protocol", "unknown protocol '" + options.protocol + "' (loo, block6, blockK)");
    }
    const auto range = ParseFrameRange(options.frames);
    if (!options.frames.empty() && !range) {
      ThrowInputError("", "--frames", "expected A-B (1-based), found '" + options.frames + "'");
    }
    if (range) {
      h.first_frame = range->first;
      h.last_frame = range->second;
    }
    h.noise_percent = options.noise_percent;
    h.seed = options.seed;
    const std::string why = h.Check();
    if (!why.empty()) ThrowInputError("", "eval options", why);
    const MeshSequence seq = ReadMeshSequence(options.mesh);
    std::vector<int> vertices = options.marker_vertices;
    std::optional<MarkerSpec> spec;
    if (!options.spec.empty()) {
      if (!vertices.empty()) ThrowInputError("", "--spec", "give --spec or --marker-vertices, not both");
      spec = ReadMarkerSpec(options.spec);
      CheckMarkerSpec(*spec, seq.num_vertices(), options.spec);
      vertices = spec->vertices;
    }
    if (vertices.empty()) {
      FarthestPointOptions fps;
      fps.num_samples = options.num_markers;
      vertices = FarthestPointSampling(fps, seq.RestOrFirstFrame());
    }
    std::vector<std::pair<std::string, EvaluationResult>> columns;
    nlohmann::json json = nlohmann::json::object();
    std::vector<std::pair<std::string, HeldOutMethod>> methods;
    if (!options.baselines_only) {
      ModelHeldOutOptions model_options;
      model_options.spec = spec;
      model_options.train.up = ParseAxis(options.up, "--up");
      methods.emplace_back("meshsteer", ModelHeldOutMethod(model_options));
    }
    methods.emplace_back("nearest frame", NearestFrameMethod());
    methods.emplace_back("global ridge", GlobalRidgeMethod());
    for (const auto& [name, method] : methods) {
      if (!options.json) out << "running " << name << " (" << options.protocol << ")...\n" << std::flush;
      const HeldOutResult r = RunHeldOut(h, seq, vertices, method);
      columns.emplace_back(name, r.metrics);
      json[name] = HeldOutToJson(r);
    }
    if (options.json) {
      out << json.dump(2) << "\n";
    } else {
      out << "held-out " << options.protocol << ", frames " << h.first_frame << "-"
          << (h.last_frame ? h.last_frame : seq.num_frames()) << ", " << vertices.size()
          << " markers" << (options.noise_percent > 0 ? ", noise " + std::to_string(options.noise_percent) + " % of d" : "")
          << "\n" << FormatComparisonTable(columns);
    }
    return 0;
  }
  if (options.truth.empty() || options.pred.empty()) {
    ThrowInputError("", "", "eval needs --truth and --pred (or --heldout --mesh M)");
  }
  const MeshSequence truth = ReadMeshSequence(options.truth);
  const MeshSequence pred = ReadMeshSequence(options.pred);
  EvaluationOptions e;
  if (!options.rest.empty()) e.rest = ReadMesh(options.rest).positions;
  e.per_frame = options.per_frame;
  if (!options.model.empty()) {
    const Model model = LoadModel(options.model);
    if (model.num_vertices != truth.num_vertices())
      ThrowInputError(options.model, "", "the model has " + std::to_string(model.num_vertices) +
                                             " vertices, the truth " + std::to_string(truth.num_vertices()));
    e.part_labels = model.labels;
  }
  if (options.baselines_from.empty()) {
    const EvaluationResult r = Evaluate(e, truth, pred);
    if (options.json) {
      out << EvaluationToJson(r).dump(2) << "\n";
    } else {
      out << FormatEvaluationTable(r, options.per_frame);
    }
    return 0;
  }
  // The prediction beside the baselines trained on another mesh sequence (the training motion)
  // and driven by the same markers.
  if (options.spec.empty() || options.markers.empty())
    ThrowInputError("", "--baselines-from", "needs --spec S (marker vertices) and --markers K (the driving markers)");
  const MeshSequence train = ReadMeshSequence(options.baselines_from);
  const MarkerSpec spec = ReadMarkerSpec(options.spec);
  CheckMarkerSpec(spec, train.num_vertices(), options.spec);
  const MarkerTrajectories driving = ReadMarkers(options.markers, options.marker_read);
  const std::vector<int> columns = MatchSpecMarkers(spec, driving, options.markers);
  if (driving.num_frames() != truth.num_frames())
    ThrowInputError(options.markers, "", std::to_string(driving.num_frames()) + " marker frames for " +
                                            std::to_string(truth.num_frames()) + " truth frames");
  if (train.num_vertices() != truth.num_vertices())
    ThrowInputError(options.baselines_from, "", "another vertex count than the truth");
  TrainingSet set;
  set.topology = &train.topology;
  const Eigen::Matrix3Xd rest = train.RestOrFirstFrame();
  set.rest = &rest;
  set.marker_vertices = spec.vertices;
  for (int f = 0; f < train.num_frames(); ++f) {
    set.frames.push_back(f);
    set.meshes.push_back(train.frames[f]);
    Eigen::Matrix3Xd m(3, spec.num_markers());
    for (int k = 0; k < spec.num_markers(); ++k) m.col(k) = train.frames[f].col(spec.vertices[k]);
    set.markers.push_back(m);
  }
  std::vector<Eigen::Matrix3Xd> marker_frames;
  for (int f = 0; f < driving.num_frames(); ++f) {
    Eigen::Matrix3Xd m(3, spec.num_markers());
    for (int k = 0; k < spec.num_markers(); ++k) {
      if (!driving.valid(f, columns[k]))
        ThrowInputError(options.markers, AtFrame(f + 1), "marker '" + spec.names[k] + "' is missing (the baselines need every marker)");
      m.col(k) = driving.position(f, columns[k]);
    }
    marker_frames.push_back(m);
  }
  std::vector<std::pair<std::string, EvaluationResult>> columns_out;
  nlohmann::json json = nlohmann::json::object();
  columns_out.emplace_back("prediction", Evaluate(e, truth, pred));
  json["prediction"] = EvaluationToJson(columns_out.back().second);
  for (const auto& [name, method] : std::vector<std::pair<std::string, HeldOutMethod>>{
           {"nearest frame", NearestFrameMethod()}, {"global ridge", GlobalRidgeMethod()}}) {
    MeshSequence predicted = truth;
    predicted.frames = method(set)(marker_frames);
    columns_out.emplace_back(name, Evaluate(e, truth, predicted));
    json[name] = EvaluationToJson(columns_out.back().second);
  }
  if (options.json) {
    out << json.dump(2) << "\n";
  } else {
    out << "prediction " << options.pred << " beside baselines trained on " << options.baselines_from
        << " (" << train.num_frames() << " frames, " << spec.num_markers() << " virtual markers), driven by "
        << options.markers << "\n" << FormatComparisonTable(columns_out);
  }
  return 0;
}

int RunEvalMarkers(const EvalMarkersOptions& options, std::ostream& out) {
  const MarkerTrajectories pred = ReadMarkers(options.pred, options.marker_read);
  scene::MarkerScoreOptions o;
  o.min_side_px = options.min_side_px;
  o.wrong_mm = options.wrong_mm;
  const scene::MarkerScore s = scene::ScoreTrackedMarkers(options.scene, pred, o);
  if (!options.json) {
    out << options.pred << " against " << options.scene << ": " << scene::FormatMarkerScore(s, o);
    return 0;
  }
  auto row = [](const scene::MarkerScoreRow& r) {
    return nlohmann::json{{"values", r.values},
                          {"rms_mm", r.rms_mm},
                          {"max_mm", r.max_mm},
                          {"wrong", r.wrong},
                          {"visible_2plus", r.visible_2plus},
                          {"tracked_visible_2plus", r.tracked_visible_2plus},
                          {"large_2plus", r.large_2plus},
                          {"tracked_large_2plus", r.tracked_large_2plus},
                          {"tracked_not_visible", r.tracked_not_visible},
                          {"truth_values", r.truth_values}};
  };
  nlohmann::json j = {{"frames", s.num_frames}, {"cameras", s.num_cameras}, {"median_mm", s.median_mm},
                      {"min_side_px", o.min_side_px}, {"wrong_mm", o.wrong_mm}, {"all", row(s.total)},
                      {"warning", s.warning}};
  for (const scene::MarkerScoreRow& r : s.markers) j["markers"][r.name] = row(r);
  out << j.dump(2) << "\n";
  return 0;
}

}  // namespace meshsteer
