#include "samples/builtin/sample_data.h"

#include <cmath>
#include <sstream>

#include "core/error.h"

namespace meshsteer {

std::string SampleTubeOptions::Check() const {
  std::ostringstream why;
  if (rings < 2) why << "rings must be >= 2; ";
  if (segments < 3) why << "segments must be >= 3; ";
  if (!(length_m > 0) || !(radius_m > 0)) why << "length and radius must be positive; ";
  if (num_frames < 1) why << "num_frames must be >= 1; ";
  if (!(rate_hz > 0)) why << "rate_hz must be positive; ";
  if (!std::isfinite(bend_amplitude_rad) || !std::isfinite(bulge) || bulge <= -1)
    why << "bend and bulge must be finite (bulge > -1); ";
  return why.str();
}

namespace {

// The tube's centre line bends in the y-z plane with constant curvature; s in [0, 1] is the
// arc-length fraction. Returns the point and the frame (tangent, normal in y-z, binormal x).
void CentreLine(double s, double length, double bend, Eigen::Vector3d* point,
                Eigen::Vector3d* normal) {
  const double angle = bend * s;  // tangent angle from +y towards +z
  if (std::abs(bend) < 1e-9) {
    *point = Eigen::Vector3d(0, s * length, 0);
  } else {
    const double radius = length / bend;
    *point = Eigen::Vector3d(0, radius * std::sin(angle), radius * (1 - std::cos(angle)));
  }
  *normal = Eigen::Vector3d(0, -std::sin(angle), std::cos(angle));
}

}  // namespace

MeshSequence MakeSampleTube(const SampleTubeOptions& o) {
  const std::string why = o.Check();
  if (!why.empty()) ThrowInputError("sample tube options", "", why);
  const int ring_vertices = o.rings * o.segments;
  const int n = ring_vertices + 2;  // + bottom and top cap centres
  const int bottom = ring_vertices, top = ring_vertices + 1;
  MeshSequence seq;
  seq.rate_hz = o.rate_hz;
  seq.description = "built-in sample: bending tube";
  auto vid = [&](int ring, int seg) { return ring * o.segments + (seg % o.segments); };
  for (int r = 0; r + 1 < o.rings; ++r) {
    for (int k = 0; k < o.segments; ++k) {
      // Counter-clockwise seen from outside (normals point away from the axis).
      seq.topology.AddFace({vid(r, k), vid(r + 1, k + 1), vid(r + 1, k)});
      seq.topology.AddFace({vid(r, k), vid(r, k + 1), vid(r + 1, k + 1)});
    }
  }
  for (int k = 0; k < o.segments; ++k) {
    seq.topology.AddFace({bottom, vid(0, k + 1), vid(0, k)});
    seq.topology.AddFace({top, vid(o.rings - 1, k), vid(o.rings - 1, k + 1)});
  }
  for (int f = 0; f < o.num_frames; ++f) {
    const double phase = 2 * M_PI * f / o.num_frames;
    const double bend = o.bend_amplitude_rad * std::sin(phase);
    Eigen::Matrix3Xd x(3, n);
    for (int r = 0; r < o.rings; ++r) {
      const double s = static_cast<double>(r) / (o.rings - 1);
      Eigen::Vector3d c, nrm;
      CentreLine(s, o.length_m, bend, &c, &nrm);
      const Eigen::Vector3d binormal(1, 0, 0);
      const double bulge = 1 + o.bulge * std::abs(std::sin(phase)) * std::sin(M_PI * s);
      for (int k = 0; k < o.segments; ++k) {
        const double a = 2 * M_PI * k / o.segments;
        x.col(vid(r, k)) =
            c + o.radius_m * bulge * (std::cos(a) * binormal - std::sin(a) * nrm);
      }
    }
    Eigen::Vector3d c, nrm;
    CentreLine(0, o.length_m, bend, &c, &nrm);
    x.col(bottom) = c;
    CentreLine(1, o.length_m, bend, &c, &nrm);
    x.col(top) = c;
    seq.frames.push_back(std::move(x));
  }
  return seq;
}

MarkerTrajectories MarkersAtVertices(const MeshSequence& seq, const std::vector<std::string>& names,
                                     const std::vector<int>& vertices) {
  MESHSTEER_CHECK(names.size() == vertices.size()) << names.size() << " vs " << vertices.size();
  MarkerTrajectories t(names, seq.num_frames(), seq.rate_hz > 0 ? seq.rate_hz : 30.0);
  for (int f = 0; f < seq.num_frames(); ++f) {
    for (std::size_t m = 0; m < vertices.size(); ++m) {
      MESHSTEER_CHECK(vertices[m] >= 0 && vertices[m] < seq.num_vertices()) << vertices[m];
      t.Set(f, static_cast<int>(m), seq.frames[f].col(vertices[m]));
    }
  }
  return t;
}

MarkerTrajectories SampleTubeMarkers(const MeshSequence& tube, const SampleTubeOptions& o) {
  const std::vector<std::string> names = {"base", "low", "middle", "high", "tip"};
  std::vector<int> vertices;
  for (int i = 0; i < 5; ++i) {
    const int ring = (o.rings - 1) * i / 4;
    vertices.push_back(ring * o.segments);  // segment 0: the +x side
  }
  MarkerTrajectories t = MarkersAtVertices(tube, names, vertices);
  t.description = "built-in sample: 5 markers on the bending tube";
  return t;
}

}  // namespace meshsteer
