// The part-based model as a held-out evaluation method (heldout.h): trains a Model on each
// fold (synchronized: the fold's markers are its mesh frames' virtual markers) and predicts the
// held-out frames. For `meshsteer eval --heldout` and the back end's measurements.
#ifndef MESHSTEER_TRANSFER_MODEL_HELDOUT_H_
#define MESHSTEER_TRANSFER_MODEL_HELDOUT_H_

#include <optional>

#include "transfer/heldout.h"
#include "transfer/model.h"

namespace meshsteer {

struct ModelHeldOutOptions {
  TrainOptions train;  // `synchronized` is forced on
  // Names, reference and limbs for the markers (its vertices must equal the protocol's marker
  // vertices); unset: markers named m0, m1, ... and the graph derived from the skeleton.
  std::optional<MarkerSpec> spec;
  // Synthesis solver override (unset: the model's defaults).
  std::optional<SynthesisOptions> solver;
  // If non-null, receives the training report of the last fold.
  TrainReport* last_report = nullptr;
};

HeldOutMethod ModelHeldOutMethod(const ModelHeldOutOptions& options);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_MODEL_HELDOUT_H_
