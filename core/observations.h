// 2D marker observations of one camera frame (the arrow vision/detect -> vision/reconstruct),
// and 3D markers of one time step (vision/reconstruct -> transfer).
#ifndef MESHSTEER_CORE_OBSERVATIONS_H_
#define MESHSTEER_CORE_OBSERVATIONS_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "core/ids.h"

namespace meshsteer {

// One marker seen in one image.
struct Observation2D {
  MarkerId marker;                                      // which marker (tag id or spec index)
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();  // OpenCV convention: (0,0) = pixel centre
  double quality = 1.0;                                 // detector confidence, higher is better
  double size_px = 0.0;  // blobs: the radius of a disc of the blob's area (0: not a blob, unknown)
};

// Everything one detector found in one frame of one camera.
struct FrameObservations {
  CameraId camera;
  std::int64_t frame_index = -1;  // index of the frame in its source
  double timestamp_s = 0.0;       // capture time on the common clock
  std::vector<Observation2D> observations;
};

// 3D markers at one time step. Column m of positions_m is marker m (metres, world frame).
struct MarkerFrame {
  double timestamp_s = 0.0;
  Eigen::Matrix3Xd positions_m;  // 3 x M
  std::vector<bool> valid;       // M; false = missing (position undefined)
  std::vector<double> quality;   // M; e.g. RMS reprojection error in px, or empty
};

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_OBSERVATIONS_H_
