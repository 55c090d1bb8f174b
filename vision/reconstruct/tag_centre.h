// The image of a square tag's centre from its four corners.
//
// For a planar square, the projection of its centre is the intersection of the diagonals of
// its projected corners (a projective invariant), but only in undistorted coordinates: with
// lens distortion the mean of the corners, or the diagonals intersected in distorted pixels,
// are off by up to a few tenths of a pixel. TagCentrePx undistorts the corners, intersects the
// diagonals there and distorts the result back to pixels.
#ifndef MESHSTEER_VISION_RECONSTRUCT_TAG_CENTRE_H_
#define MESHSTEER_VISION_RECONSTRUCT_TAG_CENTRE_H_

#include <Eigen/Core>
#include <array>
#include <optional>

#include "core/camera.h"

namespace meshsteer::reconstruct {

// corners_px: the 4 corners in order around the square (libapriltag's p[0..3]: corners 0-2 and
// 1-3 are the diagonals), OpenCV pixels. nullopt if a corner cannot be undistorted or the
// diagonals do not cross inside the quad.
std::optional<Eigen::Vector2d> TagCentrePx(const Camera& camera,
                                           const std::array<Eigen::Vector2d, 4>& corners_px);

}  // namespace meshsteer::reconstruct

#endif  // MESHSTEER_VISION_RECONSTRUCT_TAG_CENTRE_H_
