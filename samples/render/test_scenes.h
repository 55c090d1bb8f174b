// Shared helpers of the render tests and benchmark: cameras, simple meshes, scenes.
#ifndef MESHSTEER_SAMPLES_RENDER_TEST_SCENES_H_
#define MESHSTEER_SAMPLES_RENDER_TEST_SCENES_H_

#include <Eigen/Geometry>
#include <cmath>
#include <string>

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

}  // namespace meshsteer::render::testing

#endif  // MESHSTEER_SAMPLES_RENDER_TEST_SCENES_H_
