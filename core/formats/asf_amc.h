// Acclaim ASF skeleton + AMC motion (CMU and HDM05 mocap databases), read only: the world
// position of the root and of the far end of every bone in every frame become markers.
//
// Conventions (those of the CMU/HDM05 viewers and the common amc parsers):
//   - Markers: "root" (the AMC root translation) then one per bone, named by the bone, at the
//     bone's end (e.g. "lfemur" = the left knee), in ASF :bonedata order.
//   - Bone b with parent p: world_from_b = world_from_p * C * M * C^-1 and
//     end_b = end_p + length_b * world_from_b * direction_b, where direction (unit vector, rest
//     pose, world axes) and length come from the ASF, C from its "axis ax ay az ORDER" and M from
//     the AMC values of the bone's dof. A rotation sequence is applied in the listed order about
//     fixed axes: "axis ... XYZ" and "dof rx ry rz" give Rz * Ry * Rx. The root uses :root
//     "orientation"/"axis" for C, and the AMC root values in :root "order" (TX TY TZ RX RY RZ).
//   - Angles in degrees unless the ASF says "angle rad" (ASF values) / the AMC says :RADIANS.
//   - Units: metres per file unit = 0.0254 / L for ASF ":units length L" (CMU's definition:
//     lengths are inches / L; L = 0.45 gives 0.0564444 m), or the caller's scale. Axes as in
//     the file (y-up for CMU and HDM05).
//   - The AMC holds no frame rate: the caller gives it (CMU and HDM05 record at 120 Hz; HDM05
//     names end in "_120").
//   - Supported dof: rx, ry, rz (translation and length dof are rejected).
#ifndef MESHSTEER_CORE_FORMATS_ASF_AMC_H_
#define MESHSTEER_CORE_FORMATS_ASF_AMC_H_

#include <string>
#include <string_view>

#include "core/marker_trajectories.h"

namespace meshsteer {

struct AmcReadOptions {
  double rate_hz = 0.0;  // required (> 0): the AMC does not store it
  double scale_m = 0.0;  // metres per file unit; 0 = 0.0254 / (ASF :units length)
};

// Reads `amc_path` with the skeleton `asf_path` (empty = FindAsfForAmc(amc_path)). Throws
// InputError naming the file and line on anything malformed.
MarkerTrajectories ReadAmc(const std::string& amc_path, const std::string& asf_path,
                           const AmcReadOptions& options);
// The same from memory; the names are used in error messages.
MarkerTrajectories ParseAsfAmc(std::string_view asf, const std::string& asf_name,
                               std::string_view amc, const std::string& amc_name,
                               const AmcReadOptions& options);

// The .asf beside `amc_path` whose name (without extension) is the longest prefix of the AMC's
// name ("HDM_dg.asf" for "HDM_dg_06-03_03_120.amc", "01.asf" for "01_02.amc"). Throws
// InputError if there is none.
std::string FindAsfForAmc(const std::string& amc_path);

}  // namespace meshsteer

#endif  // MESHSTEER_CORE_FORMATS_ASF_AMC_H_
