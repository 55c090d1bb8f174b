// Shared helpers of the render tests and benchmark: cameras, simple meshes, scenes.
#ifndef MESHSTEER_SAMPLES_RENDER_TEST_SCENES_H_
#define MESHSTEER_SAMPLES_RENDER_TEST_SCENES_H_

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "core/camera_rig.h"
#include "samples/render/scene.h"

namespace meshsteer::render::testing {

// cam_from_world of a camera at `eye` looking at `target`, world y up (image y down).
inline Rigid3 LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                     const Eigen::Vector3d& up = Eigen::Vector3d::UnitY()) {
  const Eigen::Vector3d forward = (target - eye).normalized();
  const Eigen::Vector3d right = forward.cross(up).normalized();
  const Eigen::Vector3d down = forward.cross(right);
  Eigen::Matrix3d world_from_cam;
  world_from_cam << right, down, forward;
  const Eigen::Matrix3d r = world_from_cam.transpose();
  return Rigid3(Eigen::Quaterniond(r).normalized(), -r * eye);
}

inline Camera MakeCamera(int w, int h, double f, double k1 = 0, double k2 = 0, double p1 = 0,
                         double p2 = 0, double k3 = 0, double cx_offset = 0, double cy_offset = 0) {
  Camera::Params p;
  p << f, f * 1.002, (w - 1) / 2.0 + cx_offset, (h - 1) / 2.0 + cy_offset, k1, k2, p1, p2, k3;
  return Camera(w, h, p);
}

inline RigCamera MakeRigCamera(const std::string& name, const Camera& camera,
                               const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  return RigCamera{name, camera, LookAt(eye, target)};
}

// A UV sphere (closed, outward winding), about 2 (stacks - 1) slices triangles.
inline SceneMesh MakeUvSphere(const Eigen::Vector3d& centre, double radius, int stacks,
                              int slices, const std::string& name = "body") {
  SceneMesh m;
  m.name = name;
  const int nv = 2 + (stacks - 1) * slices;
  m.vertices_in_world_m.resize(3, nv);
  m.vertices_in_world_m.col(0) = centre + Eigen::Vector3d(0, radius, 0);
  m.vertices_in_world_m.col(nv - 1) = centre - Eigen::Vector3d(0, radius, 0);
  for (int i = 1; i < stacks; ++i) {
    const double th = M_PI * i / stacks;
    for (int j = 0; j < slices; ++j) {
      const double ph = 2 * M_PI * j / slices;
      m.vertices_in_world_m.col(1 + (i - 1) * slices + j) =
          centre + radius * Eigen::Vector3d(std::sin(th) * std::cos(ph), std::cos(th),
                                            std::sin(th) * std::sin(ph));
    }
  }
  std::vector<Eigen::Vector3i> tris;
  auto v = [&](int i, int j) { return 1 + (i - 1) * slices + ((j % slices) + slices) % slices; };
  for (int j = 0; j < slices; ++j) tris.emplace_back(0, v(1, j + 1), v(1, j));
  for (int i = 1; i < stacks - 1; ++i) {
    for (int j = 0; j < slices; ++j) {
      tris.emplace_back(v(i, j), v(i, j + 1), v(i + 1, j));
      tris.emplace_back(v(i, j + 1), v(i + 1, j + 1), v(i + 1, j));
    }
  }
  for (int j = 0; j < slices; ++j) tris.emplace_back(nv - 1, v(stacks - 1, j), v(stacks - 1, j + 1));
  m.triangles.resize(3, static_cast<Eigen::Index>(tris.size()));
  for (std::size_t t = 0; t < tris.size(); ++t) m.triangles.col(static_cast<Eigen::Index>(t)) = tris[t];
  return m;
}

// An axis-aligned box.
inline SceneMesh MakeBox(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                         const std::string& name = "box") {
  SceneMesh m;
  m.name = name;
  m.vertices_in_world_m.resize(3, 8);
  for (int k = 0; k < 8; ++k) {
    m.vertices_in_world_m.col(k) << (k & 1 ? hi.x() : lo.x()), (k & 2 ? hi.y() : lo.y()),
        (k & 4 ? hi.z() : lo.z());
  }
  // Faces as quads (a, b, c, d), outward counter-clockwise.
  const int faces[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  m.triangles.resize(3, 12);
  for (int f = 0; f < 6; ++f) {
    m.triangles.col(2 * f) << faces[f][0], faces[f][1], faces[f][2];
    m.triangles.col(2 * f + 1) << faces[f][0], faces[f][2], faces[f][3];
  }
  return m;
}

// The world position of a camera's centre.
inline Eigen::Vector3d EyeOf(const RigCamera& cam) {
  const Eigen::Matrix3d world_from_cam = cam.cam_from_world.rotation.toRotationMatrix().transpose();
  return -(world_from_cam * cam.cam_from_world.translation);
}

// The cameras of the render and detect tests: an ideal pinhole, strong barrel and mild
// pincushion distortion, 1280 x 720, all at the same pose.
inline std::vector<RigCamera> TestCameras() {
  const Eigen::Vector3d eye(0.0, 1.2, 2.0), target(0.0, 1.0, 0.0);
  return {
      MakeRigCamera("pinhole", MakeCamera(1280, 720, 900), eye, target),
      MakeRigCamera("barrel", MakeCamera(1280, 720, 850, -0.28, 0.09, 0.0008, -0.0006, -0.01, 7, -5),
                    eye, target),
      MakeRigCamera("pincushion", MakeCamera(1280, 720, 1000, 0.12, -0.03, -0.0005, 0.0004), eye,
                    target),
  };
}

// An AprilTag marker named "tag<id>" at p (world, metres), normal n, tangent t (unit vectors).
inline SceneMarker TagMarker(int id, const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                             const Eigen::Vector3d& t) {
  SceneMarker m;
  m.name = "tag" + std::to_string(id);
  m.style = MarkerStyle::kAprilTag;
  m.tag_id = id;
  m.position_in_world_m = p;
  m.normal_in_world = n;
  m.tangent_in_world = t;
  return m;
}

// Tags floating in front of the camera, one per cell of a grid_x x grid_y grid over the image
// (at a random point of the cell's middle 60 %), at random depths in [dmin_m, dmax_m] along the
// pixel's ray, tilted by up to max_tilt_rad from facing the camera, randomly rotated in plane;
// ids first_id, first_id + 3, ...
inline Scene RandomTagScene(const RigCamera& cam, std::mt19937* rng, int grid_x, int grid_y,
                            double dmin_m, double dmax_m, double max_tilt_rad, int first_id = 0) {
  Scene scene;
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
      const double depth = dmin_m + (dmax_m - dmin_m) * u(*rng);
      const Eigen::Vector3d p = eye + world_from_cam * (*ray * depth);
      // Normal towards the camera, tilted about a random axis.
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

// The sphere colours of the tests (RGB in [0, 1]) and their hues in degrees.
inline const std::array<Eigen::Vector3f, 6>& SphereColours() {
  static const std::array<Eigen::Vector3f, 6> colours = {
      Eigen::Vector3f(1, 0.05f, 0.05f), Eigen::Vector3f(0.05f, 0.9f, 0.1f),
      Eigen::Vector3f(0.1f, 0.2f, 1.0f), Eigen::Vector3f(1, 0.85f, 0.0f),
      Eigen::Vector3f(0.95f, 0.1f, 0.9f), Eigen::Vector3f(0.0f, 0.85f, 0.9f)};
  return colours;
}
inline const std::array<double, 6>& SphereHuesDeg() {
  static const std::array<double, 6> hues = {0, 124, 233, 51, 304, 183};
  return hues;
}

// 12 spheres "s0".."s11" (colour k % 6 of SphereColours) over a 4 x 3 grid of the image (at a
// random point of the cell's middle `spread` fraction), centres at 1-2.5 m along the pixel's
// ray; each sphere sits on its marker point (centre = position + radius_m * up).
inline Scene RandomSphereScene(const RigCamera& cam, std::mt19937* rng, double radius_m,
                               double spread = 0.7) {
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Matrix3d world_from_cam = cam.cam_from_world.rotation.toRotationMatrix().transpose();
  const Eigen::Vector3d eye = EyeOf(cam);
  const double lo = 0.5 * (1.0 - spread);
  Scene scene;
  for (int k = 0; k < 12; ++k) {
    const double px = (k % 4 + lo + spread * u(*rng)) / 4 * cam.camera.width_px();
    const double py = (k / 4 + lo + spread * u(*rng)) / 3 * cam.camera.height_px();
    const Eigen::Vector3d ray = *cam.camera.Unproject(Eigen::Vector2d(px, py));
    const Eigen::Vector3d centre = eye + world_from_cam * (ray * (1.0 + 1.5 * u(*rng)));
    SceneMarker m;
    m.name = "s" + std::to_string(k);
    m.style = MarkerStyle::kSphere;
    m.colour_rgb = SphereColours()[static_cast<std::size_t>(k % 6)];
    m.normal_in_world = Eigen::Vector3d::UnitY();
    m.position_in_world_m = centre - Eigen::Vector3d::UnitY() * radius_m;
    scene.markers.push_back(m);
  }
  return scene;
}

}  // namespace meshsteer::render::testing

#endif  // MESHSTEER_SAMPLES_RENDER_TEST_SCENES_H_
