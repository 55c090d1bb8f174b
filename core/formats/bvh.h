// BVH (Biovision hierarchy) skeleton animation, read only: the world position of every joint in
// every frame becomes a marker trajectory.
//
// Conventions (those of the common BVH readers):
//   - Markers are the ROOT and JOINT names plus one per End Site, named "<parent>_end", in file
//     order (a duplicate name gets "#2", "#3", ...). A ROOT/JOINT name is the rest of its line,
//     so names with spaces ("Bip01 L Thigh") work.
//   - Local transform of a joint: translation OFFSET + (Xposition, Yposition, Zposition) channel
//     values, then the rotation channels applied in the order listed, each about the joint's
//     current (intrinsic) axis, angles in degrees: "Zrotation Yrotation Xrotation" gives
//     R = Rz(z) * Ry(y) * Rx(x). world_from_joint = world_from_parent * local.
//   - Coordinates stay in the file's axes (BVH is normally y-up); multiplied by the scale.
//   - Frame rate = 1 / Frame Time, snapped to an integer when within 1e-4 (".0083333" -> 120 Hz).
//   - Units: BVH has none. MarkerReadOptions-style `scale_m` gives metres per file unit;
//     0 = guess: the largest extent of the skeleton in its rest pose (all channels zero) is
//     compared with a 1.7 m human, and the file unit is taken as the one of
//     {m, cm, mm, inch, CMU unit = inch / 0.45 = 0.0564444 m} that makes it closest in ratio.
//     The guess and the rest size are written into MarkerTrajectories::description.
//   - Limits: nesting depth <= 1000, at most 6 channels per joint, the MOTION section must hold
//     exactly `Frames:` lines of exactly the channel count of numbers each.
#ifndef MESHSTEER_CORE_FORMATS_BVH_H_
#define MESHSTEER_CORE_FORMATS_BVH_H_

#include <string>
#include <string_view>

#include "core/marker_trajectories.h"

namespace meshsteer {

struct BvhReadOptions {
  // Metres per file unit; 0 = guess from the skeleton's size (see above).
  double scale_m = 0.0;
};

// What a BVH file held (for `meshsteer info` and tests).
struct BvhInfo {
  int num_joints = 0;     // ROOT + JOINT entries
  int num_end_sites = 0;  // End Site entries (one marker each)
  int num_channels = 0;   // numbers per frame
  int max_depth = 0;      // deepest nesting (ROOT = 1)
  double frame_time_s = 0.0;
  double scale_m = 0.0;          // metres per file unit used
  bool scale_guessed = false;    // true if scale_m came from the size guess
  double rest_size_units = 0.0;  // largest rest-pose bounding-box extent, file units
};

// Metres per unit for a skeleton whose rest pose spans `rest_size_units` (the rule above);
// `unit_name` (optional) receives a short name of the chosen unit.
double GuessBvhScale(double rest_size_units, std::string* unit_name = nullptr);

// Reads a BVH file. Throws InputError naming the file and line on anything malformed.
MarkerTrajectories ReadBvh(const std::string& path, const BvhReadOptions& options = {},
                           BvhInfo* info = nullptr);
// The same from memory; `name` is used in error messages.
MarkerTrajectories ParseBvh(std::string_view contents, const std::string& name,
                            const BvhReadOptions& options = {}, BvhInfo* info = nullptr);

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_FORMATS_BVH_H_
