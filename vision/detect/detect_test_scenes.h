// Test and benchmark helpers: rendered ground-truth scenes of tags and spheres (samples/render)
// and error statistics. Test-only: the detect library never links the renderer.
#ifndef MESHSTEER_VISION_DETECT_DETECT_TEST_SCENES_H_
#define MESHSTEER_VISION_DETECT_DETECT_TEST_SCENES_H_

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "samples/render/renderer.h"
#include "samples/render/test_scenes.h"
#include "tests/testing/testing.h"
#include "core/image_view.h"

namespace meshsteer::detect::testing {

inline ImageView View(const render::Image8& img) {
  return ImageView{img.width, img.height, img.channels,
                   static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.channels),
                   img.data.data()};
}

inline render::SceneMarker TagMarker(int id, const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                                     const Eigen::Vector3d& t) {
  render::SceneMarker m;
  m.name = "tag" + std::to_string(id);
  m.style = render::MarkerStyle::kAprilTag;
  m.tag_id = id;
  m.position_in_world_m = p;
  m.normal_in_world = n;
  m.tangent_in_world = t;
  return m;
}

inline Eigen::Vector3d EyeOf(const RigCamera& cam) {
  const Eigen::Matrix3d world_from_cam = cam.cam_from_world.rotation.toRotationMatrix().transpose();
  return -(world_from_cam * cam.cam_from_world.translation);
}

// Tags in a grid over the image at random depths in [dmin, dmax] and tilts up to max_tilt_rad
// from facing the camera; ids first_id, first_id + 3, ...
inline render::Scene RandomTagScene(const RigCamera& cam, std::mt19937* rng, int grid_x, int grid_y,
                                    double dmin, double dmax, double max_tilt_rad, int first_id = 0) {
  render::Scene scene;
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Matrix3d world_from_cam = cam.cam_from_world.rotation.toRotationMatrix().transpose();
  const Eigen::Vector3d eye = EyeOf(cam);
  const Camera& c = cam.camera;
  int id = first_id;
  for (int gy = 0; gy < grid_y; ++gy) {
    for (int gx = 0; gx < grid_x; ++gx) {
      const double px = (gx + 0.2 + 0.6 * u(*rng)) / grid_x * c.width_px();
      const double py = (gy + 0.2 + 0.6 * u(*rng)) / grid_y * c.height_px();
      const auto ray = c.Unproject(Eigen::Vector2d(px, py));
      if (!ray) continue;
      const double depth = dmin + (dmax - dmin) * u(*rng);
      const Eigen::Vector3d p = eye + world_from_cam * (*ray * depth);
      const Eigen::Vector3d to_cam = (eye - p).normalized();
      const Eigen::Vector3d axis = to_cam.unitOrthogonal();
      const double tilt = max_tilt_rad * u(*rng);
      const Eigen::Vector3d n =
          Eigen::AngleAxisd(tilt, Eigen::AngleAxisd(2 * M_PI * u(*rng), to_cam) * axis) * to_cam;
      const Eigen::Vector3d t = Eigen::AngleAxisd(2 * M_PI * u(*rng), n) * n.unitOrthogonal();
      scene.markers.push_back(TagMarker(id, p, n, t));
      id += 3;
    }
  }
  return scene;
}

// The cameras of the renderer's own tests: an ideal pinhole, strong barrel and mild pincushion
// distortion, 1280 x 720.
inline std::vector<RigCamera> TestCameras() {
  using render::testing::MakeCamera;
  using render::testing::MakeRigCamera;
  const Eigen::Vector3d eye(0.0, 1.2, 2.0), target(0.0, 1.0, 0.0);
  return {
      MakeRigCamera("pinhole", MakeCamera(1280, 720, 900), eye, target),
      MakeRigCamera("barrel", MakeCamera(1280, 720, 850, -0.28, 0.09, 0.0008, -0.0006, -0.01, 7, -5),
                    eye, target),
      MakeRigCamera("pincushion", MakeCamera(1280, 720, 1000, 0.12, -0.03, -0.0005, 0.0004), eye,
                    target),
  };
}

// Ground truth of every tag: id -> (visible, corners 0..3 in AprilTag order, OpenCV pixels).
struct TagTruth {
  bool visible = false;
  Eigen::Vector2d corners[4];
};
inline std::map<int, TagTruth> TagTruths(const std::vector<render::PointTruth>& truth) {
  std::map<int, TagTruth> out;
  for (const render::PointTruth& p : truth) {
    if (p.target.rfind("tag", 0) != 0) continue;
    TagTruth& t = out[std::stoi(p.target.substr(3))];
    t.visible = p.visible;
    if (p.point_index >= 1 && p.point_index <= 4) t.corners[p.point_index - 1] = p.pixel;
  }
  return out;
}

}  // namespace meshsteer::detect::testing

#endif  // MESHSTEER_VISION_DETECT_DETECT_TEST_SCENES_H_
