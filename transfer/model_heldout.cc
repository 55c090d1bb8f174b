#include "transfer/model_heldout.h"

#include <memory>

#include "core/error.h"

namespace meshsteer {

HeldOutMethod ModelHeldOutMethod(const ModelHeldOutOptions& options) {
  return [options](const TrainingSet& training) -> Predictor {
    MarkerSpec spec;
    if (options.spec) {
      spec = *options.spec;
      if (spec.vertices != training.marker_vertices)
        ThrowInputError("marker spec", "", "the spec's vertices differ from the protocol's markers");
    } else {
      spec.vertices = training.marker_vertices;
      for (size_t k = 0; k < spec.vertices.size(); ++k) spec.names.push_back("m" + std::to_string(k));
    }
    TrainOptions train = options.train;
    train.synchronized = true;
    auto model = std::make_shared<Model>(TrainModelFromFrames(
        train, *training.topology, *training.rest, training.meshes, training.markers, spec,
        options.last_report));
    const SynthesisOptions solver = options.solver ? *options.solver : model->synthesis;
    return [model, solver](const std::vector<Eigen::Matrix3Xd>& markers) {
      std::vector<Eigen::Matrix3Xd> out;
      for (size_t j = 0; j < markers.size(); ++j) {
        const Eigen::Matrix3Xd* next = j + 1 < markers.size() ? &markers[j + 1] : nullptr;
        out.push_back(model->SynthesizeFrame(solver, true, markers[j], next));
      }
      return out;
    };
  };
}

}  // namespace meshsteer
