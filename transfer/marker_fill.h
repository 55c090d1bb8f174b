// Values for the markers a frame lacks, for synthesis only (the marker files keep them missing):
// a marker hidden in frame f is predicted from the rigid motion of its nearest markers (nearest
// in a layout, e.g. the rest mesh at the spec's vertices) between the nearest frame where it was
// seen and f, applied to its position there. With fewer than 3 of those neighbours seen in both
// frames (and in the other direction too), it is held at that position.
#ifndef MESHSTEER_TRANSFER_MARKER_FILL_H_
#define MESHSTEER_TRANSFER_MARKER_FILL_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/marker_trajectories.h"

namespace meshsteer {

struct MarkerFillOptions {
  int neighbours = 4;  // nearest markers whose rigid motion moves a hidden one (>= 3)
};

struct MarkerFillReport {
  long moved = 0;                  // values predicted from the neighbours' motion
  long held = 0;                   // values held at the nearest seen position
  std::vector<int> frames;         // 0-based frames with any filled value, sorted
};

// columns[k]: the column of marker k in `markers`; layout: 3 x K positions giving the
// neighbours. Returns one 3 x K matrix per frame (all finite). InputError (naming the marker)
// when a marker has no value in any frame; MESHSTEER_CHECK on wrong sizes.
std::vector<Eigen::Matrix3Xd> FillMissingMarkers(const MarkerTrajectories& markers,
                                                 const std::vector<int>& columns,
                                                 const std::vector<std::string>& names,
                                                 const Eigen::Matrix3Xd& layout,
                                                 const MarkerFillOptions& options,
                                                 MarkerFillReport* report);

// Frame `frame` of FillMissingMarkers (the same values and checks), for a caller that needs one
// frame of a window (live: the newest) without filling the others.
Eigen::Matrix3Xd FillMissingMarkersInFrame(const MarkerTrajectories& markers,
                                           const std::vector<int>& columns,
                                           const std::vector<std::string>& names,
                                           const Eigen::Matrix3Xd& layout,
                                           const MarkerFillOptions& options, int frame,
                                           MarkerFillReport* report);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_MARKER_FILL_H_
