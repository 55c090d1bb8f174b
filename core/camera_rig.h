// A set of calibrated cameras: intrinsics plus the pose cam_from_world of each camera.
#ifndef MESHSTEER_CORE_CAMERA_RIG_H_
#define MESHSTEER_CORE_CAMERA_RIG_H_

#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/ids.h"
#include "core/rigid3.h"

namespace meshsteer {

struct RigCamera {
  std::string name;      // e.g. "cam0" or the device path
  Camera camera;         // intrinsics
  Rigid3 cam_from_world;  // x_in_cam = cam_from_world * x_in_world (metres)
};

struct CameraRig {
  std::vector<RigCamera> cameras;  // CameraId(i) is cameras[i]

  int num_cameras() const { return static_cast<int>(cameras.size()); }
  const RigCamera& camera(CameraId id) const { return cameras.at(static_cast<std::size_t>(id.value)); }
  std::optional<CameraId> FindCamera(const std::string& name) const {
    for (std::size_t i = 0; i < cameras.size(); ++i) {
      if (cameras[i].name == name) return CameraId(static_cast<int>(i));
    }
    return std::nullopt;
  }
  // Projects a world point into camera `id` (nullopt if behind the camera).
  std::optional<Eigen::Vector2d> Project(CameraId id, const Eigen::Vector3d& x_in_world) const {
    const RigCamera& c = camera(id);
    return c.camera.Project(c.cam_from_world * x_in_world);
  }
};

// How far apart two poses of one camera are: the distance between the camera centres (metres)
// and the angle of the rotation from one orientation to the other (radians).
struct CameraPoseDifference {
  double centre_m = 0.0;
  double angle_rad = 0.0;
};
inline CameraPoseDifference PoseDifference(const Rigid3& cam_from_world_a, const Rigid3& cam_from_world_b) {
  const Rigid3 a = cam_from_world_a.Inverse(), b = cam_from_world_b.Inverse();
  return {(a.translation - b.translation).norm(), a.rotation.angularDistance(b.rotation)};
}

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_CAMERA_RIG_H_
