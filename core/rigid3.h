// Rigid transform target_from_source: x_in_target = rotation * x_in_source + translation.
// Compose left to right: world_from_cam = world_from_rig * rig_from_cam.
#ifndef MESHSTEER_CORE_RIGID3_H_
#define MESHSTEER_CORE_RIGID3_H_

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace meshsteer {

struct Rigid3 {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // unit quaternion
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();         // metres

  Rigid3() = default;
  Rigid3(const Eigen::Quaterniond& r, const Eigen::Vector3d& t) : rotation(r), translation(t) {}
  // From a 3x3 rotation matrix (must be orthonormal with det +1) and a translation.
  Rigid3(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) : rotation(r), translation(t) {}

  static Rigid3 Identity() { return Rigid3(); }

  Eigen::Vector3d operator*(const Eigen::Vector3d& x_in_source) const {
    return rotation * x_in_source + translation;
  }
  // (a_from_b * b_from_c) = a_from_c.
  Rigid3 operator*(const Rigid3& b_from_c) const {
    return Rigid3(rotation * b_from_c.rotation, rotation * b_from_c.translation + translation);
  }
  Rigid3 Inverse() const {
    const Eigen::Quaterniond inv = rotation.conjugate();
    return Rigid3(inv, -(inv * translation));
  }
  // 3 x 4 matrix [R | t].
  Eigen::Matrix<double, 3, 4> ToMatrix() const {
    Eigen::Matrix<double, 3, 4> m;
    m.leftCols<3>() = rotation.toRotationMatrix();
    m.col(3) = translation;
    return m;
  }
};

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_RIGID3_H_
