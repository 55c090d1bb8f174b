// Test support for transfer/: small procedural mesh sequences with known content.
#ifndef MESHSTEER_TRANSFER_MESH_TEST_UTIL_H_
#define MESHSTEER_TRANSFER_MESH_TEST_UTIL_H_

#include <cmath>
#include <string>

#include "transfer/mesh_sequence.h"

namespace meshsteer::testing {

// A (nx+1) x (ny+1) vertex grid in the xy plane (spacing 0.1 m) with a travelling wave in z
// (amplitude 0.05 m). Faces: quads, except the last row of cells, split into two triangles
// each, so that polygon handling (quads kept, mixed sizes) is exercised. Frame f at time
// f / 25 s; rate 25 Hz. Coordinates are not round numbers (they exercise full precision).
inline MeshSequence MakeWavyGrid(int nx = 4, int ny = 3, int num_frames = 5) {
  MeshSequence sequence;
  const int n = (nx + 1) * (ny + 1);
  auto id = [&](int i, int j) { return j * (nx + 1) + i; };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if (j + 1 < ny) {
        sequence.topology.AddFace({a, b, c, d});
      } else {
        sequence.topology.AddFace({a, b, c});
        sequence.topology.AddFace({a, c, d});
      }
    }
  }
  for (int f = 0; f < num_frames; ++f) {
    Eigen::Matrix3Xd frame(3, n);
    const double t = f / 25.0;
    for (int j = 0; j <= ny; ++j) {
      for (int i = 0; i <= nx; ++i) {
        const double x = 0.1 * i + 0.001 / 3.0;
        const double y = 0.1 * j - 0.2 / 7.0;
        frame.col(id(i, j)) << x, y, 0.05 * std::sin(9.0 * x + 4.0 * y - 6.0 * t) + 1e-3 * f;
      }
    }
    sequence.frames.push_back(frame);
  }
  sequence.rate_hz = 25.0;
  return sequence;
}

}  // namespace meshsteer::testing

#endif  // MESHSTEER_TRANSFER_MESH_TEST_UTIL_H_
