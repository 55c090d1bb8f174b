// Test rigs for vision/reconstruct: webcams like the synthetic world's (1280 x 720, fx ~ 900,
// k1 ~ -0.1) on a ring, looking at the capture volume.
#ifndef MESHSTEER_VISION_RECONSTRUCT_TEST_RIGS_H_
#define MESHSTEER_VISION_RECONSTRUCT_TEST_RIGS_H_

#include <cmath>
#include <string>
#include <vector>

#include "core/camera_rig.h"

namespace meshsteer::reconstruct {

// A camera at `position` looking at `target`, world y up, OpenCV camera axes (y down).
inline RigCamera LookAt(const std::string& name, const Eigen::Vector3d& position,
                 const Eigen::Vector3d& target, double fx, double k1) {
  const Eigen::Vector3d z = (target - position).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitY()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x, y, z;
  const Eigen::Matrix3d r = world_from_cam.transpose();
  Camera::Params p;
  p << fx, fx * 1.001, 640.0 + 3.0, 360.0 - 2.0, k1, 0.02, 1e-4, -1e-4, 0.0;
  return RigCamera{name, Camera(1280, 720, p), Rigid3(r, -(r * position))};
}

// Cameras on a circle of radius 2.5 m, 1.5 m high, looking at (0, 1, 0), at these azimuths.
inline CameraRig RingRig(const std::vector<double>& azimuths_deg) {
  CameraRig rig;
  for (std::size_t k = 0; k < azimuths_deg.size(); ++k) {
    const double a = azimuths_deg[k] * M_PI / 180.0;
    rig.cameras.push_back(LookAt("cam" + std::to_string(k),
                                 Eigen::Vector3d(2.5 * std::sin(a), 1.5, 2.5 * std::cos(a)),
                                 Eigen::Vector3d(0, 1, 0), 900.0 + 10.0 * k, -0.1 - 0.005 * k));
  }
  return rig;
}

}  // namespace meshsteer::reconstruct

#endif  // MESHSTEER_VISION_RECONSTRUCT_TEST_RIGS_H_
