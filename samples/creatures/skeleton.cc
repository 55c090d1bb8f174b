#include "samples/creatures/skeleton.h"

#include <cmath>
#include <set>
#include <sstream>

#include "core/error.h"

namespace meshsteer::creatures {

std::optional<int> Skeleton::FindJoint(const std::string& name) const {
  for (int j = 0; j < num_joints(); ++j) {
    if (names[j] == name) return j;
  }
  return std::nullopt;
}

int Skeleton::JointIndex(const std::string& name) const {
  const std::optional<int> j = FindJoint(name);
  if (!j) ThrowInputError("skeleton", "joint '" + name + "'", "no joint of that name");
  return *j;
}

std::vector<int> Skeleton::Children(int joint) const {
  std::vector<int> children;
  for (int j = 0; j < num_joints(); ++j) {
    if (parents[j] == joint) children.push_back(j);
  }
  return children;
}

void Skeleton::Check() const {
  const int n = num_joints();
  auto fail = [](const std::string& what) { ThrowInputError("skeleton", "", what); };
  if (n == 0) fail("no joints");
  if (static_cast<int>(parents.size()) != n || rest_positions_m.cols() != n ||
      bone_ends_m.cols() != n || flexion_axes.cols() != n) {
    std::ostringstream msg;
    msg << "expected " << n << " parents, rest positions, bone ends and axes, found "
        << parents.size() << ", " << rest_positions_m.cols() << ", " << bone_ends_m.cols()
        << ", " << flexion_axes.cols();
    fail(msg.str());
  }
  std::set<std::string> seen;
  for (int j = 0; j < n; ++j) {
    if (!seen.insert(names[j]).second) fail("joint name '" + names[j] + "' repeats");
    if (j == 0 && parents[j] != -1) fail("joint 0 must be the root (parent -1)");
    if (j > 0 && (parents[j] < 0 || parents[j] >= j)) {
      fail("joint '" + names[j] + "': parent must be an earlier joint, found " +
           std::to_string(parents[j]));
    }
    if (std::abs(flexion_axes.col(j).norm() - 1.0) > 1e-9) {
      fail("joint '" + names[j] + "': flexion axis is not unit length");
    }
  }
}

Pose RestPose(const Skeleton& skeleton) {
  Pose pose;
  pose.local_rotations.assign(skeleton.num_joints(), Eigen::Quaterniond::Identity());
  return pose;
}

std::vector<Rigid3> WorldFromJoints(const Skeleton& skeleton, const Pose& pose) {
  const int n = skeleton.num_joints();
  MESHSTEER_CHECK(static_cast<int>(pose.local_rotations.size()) == n)
      << "pose has " << pose.local_rotations.size() << " rotations, skeleton " << n << " joints";
  std::vector<Rigid3> world_from_joint(n);
  for (int j = 0; j < n; ++j) {
    const int p = skeleton.parents[j];
    if (p < 0) {
      world_from_joint[j] = pose.world_from_root *
                            Rigid3(pose.local_rotations[j], skeleton.rest_positions_m.col(j));
    } else {
      world_from_joint[j] =
          world_from_joint[p] *
          Rigid3(pose.local_rotations[j],
                 Eigen::Vector3d(skeleton.rest_positions_m.col(j) - skeleton.rest_positions_m.col(p)));
    }
  }
  return world_from_joint;
}

std::vector<Rigid3> SkinningTransforms(const Skeleton& skeleton, const Pose& pose) {
  std::vector<Rigid3> transforms = WorldFromJoints(skeleton, pose);
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    transforms[j] = transforms[j] *
                    Rigid3(Eigen::Quaterniond::Identity(),
                           Eigen::Vector3d(-skeleton.rest_positions_m.col(j)));
  }
  return transforms;
}

double TwistAngle(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& axis) {
  const double along = rotation.vec().dot(axis);
  double angle = 2.0 * std::atan2(along, rotation.w());
  if (angle > M_PI) angle -= 2.0 * M_PI;
  if (angle <= -M_PI) angle += 2.0 * M_PI;
  return angle;
}

}  // namespace meshsteer::creatures
