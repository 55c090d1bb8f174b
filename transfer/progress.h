// Progress reporting for the long-running back-end calls (training, batch synthesis).
#ifndef MESHSTEER_TRANSFER_PROGRESS_H_
#define MESHSTEER_TRANSFER_PROGRESS_H_

#include <functional>
#include <string>

namespace meshsteer {

// Called with the overall fraction done in [0, 1] and a short stage label ("segmentation",
// "shape models", ...). May be empty. Called from the calling thread only.
using ProgressCallback = std::function<void(double fraction, const std::string& stage)>;

inline void ReportProgress(const ProgressCallback& callback, double fraction,
                           const std::string& stage) {
  if (callback) callback(fraction, stage);
}

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_PROGRESS_H_
