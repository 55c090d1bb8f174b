// The OpenCV baseline that meshsteer's calibration is measured against (issue 5): what most
// scripts do, cv::calibrateCamera per camera on every view, then cv::stereoCalibrate (intrinsics
// fixed) between cameras c-1 and c, chained from camera 0.
#ifndef MESHSTEER_CALIB_OPENCV_BASELINE_H_
#define MESHSTEER_CALIB_OPENCV_BASELINE_H_

#include <vector>

#include "calib/board.h"
#include "calib/calibrate.h"
#include "core/camera_rig.h"

namespace meshsteer::calib {

struct OpenCvBaselineSummary {
  bool success = false;
  std::string message;
  CameraRig rig;                       // cam_from_world, world = camera 0
  std::vector<double> camera_rms_px;   // calibrateCamera's RMS per camera
  std::vector<double> stereo_rms_px;   // stereoCalibrate's RMS of pair (c-1, c), c >= 1
  double time_s = 0;
};

// calibrateCamera gets at most max_views views per camera, evenly spaced over the frames (its
// dense solver takes minutes for 200 views of 144 corners). Views with fewer than 8 shared
// points are skipped for stereoCalibrate. A pair without
// shared views fails (success = false, message).
OpenCvBaselineSummary OpenCvBaseline(const Board& board, const std::vector<CameraDetections>& cameras,
                                     int max_views = 60);

}  // namespace meshsteer::calib

#endif  // MESHSTEER_CALIB_OPENCV_BASELINE_H_
