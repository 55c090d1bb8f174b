// aniposelib's calibration TOML (also read by Pose2Sim, caliscope and FreeMoCap):
//
//   [cam_0]
//   name = "cam0"
//   size = [ 1280, 720,]
//   matrix = [ [ 900.0, 0.0, 639.5,], [ 0.0, 900.0, 359.5,], [ 0.0, 0.0, 1.0,],]
//   distortions = [ k1, k2, p1, p2, k3,]
//   rotation = [ rx, ry, rz,]          # Rodrigues vector of cam_from_world
//   translation = [ tx, ty, tz,]       # cam_from_world, in the file's length unit
//   fisheye = false
//
//   [metadata]
//   adjusted = false
//   error = 0.0
//
// aniposelib keeps the unit of the board it calibrated with (often millimetres); Pose2Sim
// writes metres. `units_per_metre` says which: 1 = metres, 1000 = millimetres.
// Only the TOML subset these files use is read: [tables], key = value, strings, numbers,
// booleans and (nested) arrays. Fisheye cameras are rejected (a different distortion model).
#ifndef MESHSTEER_CALIB_ANIPOSE_IO_H_
#define MESHSTEER_CALIB_ANIPOSE_IO_H_

#include <string>

#include "core/camera_rig.h"

namespace meshsteer::calib {

// Throws InputError naming the file, the line or camera table and the field.
CameraRig ReadAniposeToml(const std::string& path, double units_per_metre = 1.0);
// Atomic. `error_px` goes to [metadata] error.
void WriteAniposeToml(const std::string& path, const CameraRig& rig, double units_per_metre = 1.0,
                      double error_px = 0.0);

}  // namespace meshsteer::calib

#endif  // MESHSTEER_CALIB_ANIPOSE_IO_H_
