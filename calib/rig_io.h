// meshsteer's calibration file: a YAML file that OpenCV's cv::FileStorage reads.
//
//   %YAML:1.0
//   cameras:
//     - name: cam0
//       image_width: 1280
//       image_height: 720
//       camera_matrix: !!opencv-matrix {rows: 3, cols: 3, dt: d, data: [...]}
//       distortion_coefficients: !!opencv-matrix {rows: 1, cols: 5, dt: d, data: [k1,k2,p1,p2,k3]}
//       R: !!opencv-matrix {rows: 3, cols: 3, ...}   # cam_from_world rotation
//       T: !!opencv-matrix {rows: 3, cols: 1, ...}   # cam_from_world translation, metres
//
// x_in_cam = R * x_in_world + T.
#ifndef MESHSTEER_CALIB_RIG_IO_H_
#define MESHSTEER_CALIB_RIG_IO_H_

#include <string>

#include "core/camera_rig.h"

namespace meshsteer {

// Throws InputError naming the file, the camera and the field on anything missing or invalid
// (wrong matrix sizes, non-finite values, R not a rotation within 1e-6, bad intrinsics).
CameraRig ReadRig(const std::string& path);
// Atomic: no partial file on failure.
void WriteRig(const std::string& path, const CameraRig& rig);

}  // namespace meshsteer

#endif  // MESHSTEER_CALIB_RIG_IO_H_
