// Test fixture for the back end: a procedural articulated "finger" (a closed tube of three
// segments along +y, joints bending about x), animated by linear blend skinning with narrow
// blend zones, so the ground-truth rigid parts, joints and motions are known.
#ifndef MESHSTEER_TRANSFER_BACKEND_TEST_UTIL_H_
#define MESHSTEER_TRANSFER_BACKEND_TEST_UTIL_H_

#include <cmath>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "transfer/marker_spec.h"
#include "transfer/mesh_sequence.h"

namespace meshsteer::testing {

struct Finger {
  MeshSequence sequence;             // frames; rest = straight pose
  std::vector<int> true_labels;      // N: segment 0, 1, 2 (by rest height)
  Eigen::Matrix3Xd joints_rest;      // 3 x 2: the two joints
  MarkerSpec spec;                   // base, mid, tip markers (+ side markers)
};

// Angles of the two joints in frame f; `phase` shifts the motion (a differently timed motion).
inline Eigen::Vector2d FingerAngles(double t, double phase = 0.0, double amplitude = 1.0) {
  return amplitude * Eigen::Vector2d(0.6 * std::sin(t + phase), 0.8 * std::sin(1.3 * t + 0.7 + phase));
}

inline Finger MakeFinger(int num_frames = 24, int rings = 36, int segments = 12,
                         double phase = 0.0, double amplitude = 1.0, double time_scale = 1.0) {
  Finger finger;
  const double length = 1.5, radius = 0.08;
  const int n = rings * segments + 2;
  Eigen::Matrix3Xd rest(3, n);
  std::vector<double> height(n);
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double y = length * r / (rings - 1);
      const double a = 2 * M_PI * s / segments;
      // A slightly elliptic, bumpy cross-section so rotations about the axis are observable.
      rest.col(r * segments + s) = Eigen::Vector3d(radius * std::cos(a) * (1.0 + 0.3 * std::cos(a)), y,
                                                   0.7 * radius * std::sin(a));
    }
  rest.col(n - 2) = Eigen::Vector3d(0, 0, 0);
  rest.col(n - 1) = Eigen::Vector3d(0, length, 0);
  MeshTopology& topo = finger.sequence.topology;
  auto vid = [&](int r, int s) { return r * segments + (s % segments); };
  for (int r = 0; r + 1 < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      topo.AddFace({vid(r, s), vid(r + 1, s + 1), vid(r + 1, s)});
      topo.AddFace({vid(r, s), vid(r, s + 1), vid(r + 1, s + 1)});
    }
  for (int s = 0; s < segments; ++s) {
    topo.AddFace({n - 2, vid(0, s + 1), vid(0, s)});
    topo.AddFace({n - 1, vid(rings - 1, s), vid(rings - 1, s + 1)});
  }
  const double j1 = length / 3, j2 = 2 * length / 3, blend = 0.04;
  finger.joints_rest.resize(3, 2);
  finger.joints_rest.col(0) = Eigen::Vector3d(0, j1, 0);
  finger.joints_rest.col(1) = Eigen::Vector3d(0, j2, 0);
  auto weight = [&](double y, double j) {  // 0 below, 1 above, smooth ramp of width 2 blend
    const double u = std::clamp((y - (j - blend)) / (2 * blend), 0.0, 1.0);
    return u * u * (3 - 2 * u);
  };
  finger.true_labels.resize(n);
  for (int v = 0; v < n; ++v) {
    const double y = rest(1, v);
    finger.true_labels[v] = y < j1 ? 0 : (y < j2 ? 1 : 2);
  }
  finger.sequence.rest = rest;
  finger.sequence.rate_hz = 24;
  for (int f = 0; f < num_frames; ++f) {
    const double t = 2 * M_PI * f * time_scale / num_frames;
    const Eigen::Vector2d ang = FingerAngles(t, phase, amplitude);
    // Segment transforms (world_from_rest): root fixed; segment 1 rotates about joint 1; segment
    // 2 additionally about joint 2 (after the first rotation).
    const Eigen::Matrix3d r1 = Eigen::AngleAxisd(ang(0), Eigen::Vector3d::UnitX()).toRotationMatrix();
    const Eigen::Matrix3d r2 = Eigen::AngleAxisd(ang(1), Eigen::Vector3d::UnitX()).toRotationMatrix();
    const Eigen::Vector3d p1 = finger.joints_rest.col(0), p2 = finger.joints_rest.col(1);
    Eigen::Matrix3Xd x(3, n);
    for (int v = 0; v < n; ++v) {
      const Eigen::Vector3d q = rest.col(v);
      const Eigen::Vector3d y0 = q;
      const Eigen::Vector3d y1 = r1 * (q - p1) + p1;
      const Eigen::Vector3d y2 = r1 * (r2 * (q - p2) + p2 - p1) + p1;
      const double w1 = weight(q.y(), j1), w2 = weight(q.y(), j2);
      x.col(v) = (1 - w1) * y0 + w1 * ((1 - w2) * y1 + w2 * y2);
    }
    finger.sequence.frames.push_back(x);
  }
  // Markers: near the base, on each segment, at the tip.
  auto ring_vertex = [&](int r, int s) { return vid(r, s); };
  finger.spec.names = {"base_a", "base_b", "mid", "mid_side", "tip", "tip_side"};
  finger.spec.vertices = {ring_vertex(1, 0), ring_vertex(8, 6), ring_vertex(rings / 2, 3),
                          ring_vertex(rings / 2 + 2, 9), n - 1, ring_vertex(rings - 3, 0)};
  return finger;
}

// Virtual markers (3 x M per frame) at `vertices`.
inline std::vector<Eigen::Matrix3Xd> VirtualMarkerFrames(const std::vector<Eigen::Matrix3Xd>& frames,
                                                         const std::vector<int>& vertices) {
  std::vector<Eigen::Matrix3Xd> out;
  for (const auto& f : frames) {
    Eigen::Matrix3Xd m(3, vertices.size());
    for (size_t k = 0; k < vertices.size(); ++k) m.col(k) = f.col(vertices[k]);
    out.push_back(m);
  }
  return out;
}

inline double RmsPercent(const Eigen::Matrix3Xd& a, const Eigen::Matrix3Xd& b, double diagonal) {
  return 100.0 * std::sqrt((a - b).squaredNorm() / (3.0 * a.cols())) / diagonal;
}

}  // namespace meshsteer::testing

#endif  // MESHSTEER_TRANSFER_BACKEND_TEST_UTIL_H_
