// meshsteer eval: the metrics of DESIGN.md ("Evaluation") for a predicted mesh sequence
// against the truth, and held-out evaluation of the baselines (and, once trained models exist,
// of the method) on one mesh sequence with virtual markers.
#include <iostream>

#include "apps/commands.h"
#include "core/error.h"
#include "transfer/evaluation.h"
#include "transfer/heldout.h"
#include "transfer/mesh_io.h"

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
    if (vertices.empty()) {
      FarthestPointOptions fps;
      fps.num_samples = options.num_markers;
      vertices = FarthestPointSampling(fps, seq.RestOrFirstFrame());
    }
    std::vector<std::pair<std::string, EvaluationResult>> columns;
    nlohmann::json json = nlohmann::json::object();
    for (const auto& [name, method] :
         std::vector<std::pair<std::string, HeldOutMethod>>{{"nearest frame", NearestFrameMethod()},
                                                            {"global ridge", GlobalRidgeMethod()}}) {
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
  const EvaluationResult r = Evaluate(e, truth, pred);
  if (options.json) {
    out << EvaluationToJson(r).dump(2) << "\n";
  } else {
    out << FormatEvaluationTable(r, options.per_frame);
  }
  return 0;
}

}  // namespace meshsteer
