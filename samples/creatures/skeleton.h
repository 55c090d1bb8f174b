// Skeleton and pose of a procedural creature, and forward kinematics.
//
// Conventions (all creatures): metres, y up, the creature faces +z in its rest pose, +x is the
// creature's left. The rest pose is the bind pose of the mesh: every joint frame is axis-aligned
// with the model frame ("model" = the coordinates of Creature::rest_vertices_m).
//
// A pose gives one local rotation per joint (about the joint's rest position, expressed in the
// parent joint's frame) and world_from_root, the placement of the whole model frame in the world.
// The rest pose is world_from_root = identity and all local rotations identity; posed vertices
// are then exactly the rest vertices.
#ifndef MESHSTEER_SAMPLES_CREATURES_SKELETON_H_
#define MESHSTEER_SAMPLES_CREATURES_SKELETON_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "core/rigid3.h"

namespace meshsteer::creatures {

struct Skeleton {
  // Joint j: unique name, parent index (< j, -1 only for joint 0, the root), rest position in
  // the model frame (metres).
  std::vector<std::string> names;
  std::vector<int> parents;
  Eigen::Matrix3Xd rest_positions_m;  // 3 x J, column j = joint j
  // End of the bone that starts at joint j: the rest position of its first child, or for a
  // leaf joint an end site (tip of head, toe, finger tip). 3 x J, metres.
  Eigen::Matrix3Xd bone_ends_m;
  // Preferred flexion (hinge) axis of joint j in the model frame (unit 3-vector); the pose
  // dependent shape changes (muscle bulge, skin crease) use the rotation component about it.
  Eigen::Matrix3Xd flexion_axes;

  int num_joints() const { return static_cast<int>(names.size()); }
  // Index of the joint with this name, or nullopt.
  std::optional<int> FindJoint(const std::string& name) const;
  // Index of the joint with this name; throws InputError naming the joint otherwise.
  int JointIndex(const std::string& name) const;
  // Children of joint j in index order.
  std::vector<int> Children(int joint) const;
  // Throws InputError if the arrays disagree in size, names repeat, parents are not earlier
  // joints, or axes are not unit length.
  void Check() const;
};

struct Pose {
  // Model frame in the world; identity = rest placement.
  Rigid3 world_from_root;
  // One unit quaternion per joint: rotation of joint j about its rest position, in the frame of
  // its parent (for the root: in the model frame).
  std::vector<Eigen::Quaterniond> local_rotations;
};

// The rest pose of a skeleton (identity everywhere).
Pose RestPose(const Skeleton& skeleton);

// world_from_joint for every joint (frames are axis-aligned with the model frame at rest and
// sit at the joint's position).
std::vector<Rigid3> WorldFromJoints(const Skeleton& skeleton, const Pose& pose);

// Skinning transforms: world_from_rest_j maps a rest (model-frame) point rigidly attached to
// joint j to the world. Identity for every joint in the rest pose.
std::vector<Rigid3> SkinningTransforms(const Skeleton& skeleton, const Pose& pose);

// Signed rotation angle (radians, in (-pi, pi]) of `rotation` about the unit `axis`
// (swing-twist decomposition: the twist about axis).
double TwistAngle(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& axis);

}  // namespace meshsteer::creatures

#endif  // MESHSTEER_SAMPLES_CREATURES_SKELETON_H_
