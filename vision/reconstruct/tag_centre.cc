#include "vision/reconstruct/tag_centre.h"

#include <Eigen/Geometry>
#include <cmath>

namespace meshsteer::reconstruct {

std::optional<Eigen::Vector2d> TagCentrePx(const Camera& camera,
                                           const std::array<Eigen::Vector2d, 4>& corners_px) {
  std::array<Eigen::Vector3d, 4> h;  // homogeneous normalised points (x, y, 1)
  for (int k = 0; k < 4; ++k) {
    const std::optional<Eigen::Vector3d> ray = camera.Unproject(corners_px[k]);
    if (!ray) return std::nullopt;
    h[k] = *ray;
  }
  // Lines through the diagonals and their intersection, all homogeneous.
  const Eigen::Vector3d d02 = h[0].cross(h[2]);
  const Eigen::Vector3d d13 = h[1].cross(h[3]);
  const Eigen::Vector3d c = d02.cross(d13);
  if (!(std::abs(c[2]) > 1e-15)) return std::nullopt;
  const Eigen::Vector3d centre(c[0] / c[2], c[1] / c[2], 1.0);
  // Inside the quad: the centre splits each diagonal at a parameter in (0, 1).
  for (const auto& [a, b] : {std::pair<int, int>{0, 2}, std::pair<int, int>{1, 3}}) {
    const Eigen::Vector2d ab = (h[b] - h[a]).head<2>();
    const double s = (centre - h[a]).head<2>().dot(ab) / ab.squaredNorm();
    if (!(s > 0.0 && s < 1.0)) return std::nullopt;
  }
  return camera.Project(centre);
}

}  // namespace meshsteer::reconstruct
