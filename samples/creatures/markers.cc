#include "samples/creatures/markers.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "samples/creatures/mesh_checks.h"

namespace meshsteer::creatures {

void MarkerOptions::Check() const {
  auto fail = [](const std::string& what) { ThrowInputError("MarkerOptions", "", what); };
  if (num_spread_markers < 0 || num_spread_markers > 1000) {
    fail("num_spread_markers must be in [0, 1000], found " + std::to_string(num_spread_markers));
  }
  if (!(offset_along_normal_m >= 0.0 && offset_along_normal_m <= 0.5)) {
    std::ostringstream m;
    m << "offset_along_normal_m must be in [0, 0.5] metres, found " << offset_along_normal_m;
    fail(m.str());
  }
  if (!(rate_hz > 0.0 && std::isfinite(rate_hz))) fail("rate_hz must be > 0");
}

MarkerSet SelectMarkers(const Creature& creature, const MarkerOptions& options) {
  options.Check();
  MarkerSet set;
  set.names = options.names.empty() ? creature.default_marker_names : options.names;
  for (const std::string& name : set.names) set.vertices.push_back(creature.MarkerVertex(name));
  if (options.num_spread_markers > creature.num_vertices() - static_cast<int>(set.names.size())) {
    ThrowInputError("MarkerOptions", "", "more spread markers than free vertices");
  }
  // Farthest-point sampling, seeded by the named markers (or vertex 0).
  const int nv = creature.num_vertices();
  std::vector<double> dist(nv, std::numeric_limits<double>::infinity());
  auto update = [&](int seed) {
    for (int v = 0; v < nv; ++v) {
      dist[v] = std::min(dist[v], (creature.rest_vertices_m.col(v) -
                                   creature.rest_vertices_m.col(seed)).squaredNorm());
    }
  };
  if (options.num_spread_markers > 0) {
    if (set.vertices.empty()) {
      update(0);
    } else {
      for (int v : set.vertices) update(v);
    }
  }
  for (int k = 0; k < options.num_spread_markers; ++k) {
    const int next = static_cast<int>(std::max_element(dist.begin(), dist.end()) - dist.begin());
    char name[32];
    std::snprintf(name, sizeof(name), "spread_%02d", k);
    set.names.push_back(name);
    set.vertices.push_back(next);
    update(next);
  }
  return set;
}

MarkerTrajectories MarkersFromVertexFrames(const Creature& creature,
                                           const std::vector<Eigen::Matrix3Xd>& vertex_frames,
                                           const MarkerOptions& options,
                                           std::vector<MarkerSurfaceFrame>* surface) {
  const MarkerSet set = SelectMarkers(creature, options);
  const int m = static_cast<int>(set.vertices.size());
  const int num_frames = static_cast<int>(vertex_frames.size());
  // Incident triangles and a reference neighbour per marker vertex.
  std::vector<std::vector<int>> faces(m);
  std::vector<int> neighbour(m, -1);
  for (int t = 0; t < creature.num_triangles(); ++t) {
    for (int k = 0; k < 3; ++k) {
      for (int i = 0; i < m; ++i) {
        if (creature.triangles(k, t) == set.vertices[i]) {
          faces[i].push_back(t);
          if (neighbour[i] < 0) neighbour[i] = creature.triangles((k + 1) % 3, t);
        }
      }
    }
  }
  MarkerTrajectories out(set.names, num_frames, options.rate_hz);
  out.description = "synthetic markers on the " + creature.name + " mesh";
  if (surface) surface->assign(num_frames, MarkerSurfaceFrame());
  for (int f = 0; f < num_frames; ++f) {
    const Eigen::Matrix3Xd& x = vertex_frames[f];
    if (x.cols() != creature.num_vertices()) {
      ThrowInputError("vertex frames", AtFrame(f + 1),
                      "expected " + std::to_string(creature.num_vertices()) + " vertices, found " +
                          std::to_string(x.cols()));
    }
    MarkerSurfaceFrame frame;
    frame.positions_m.resize(3, m);
    frame.normals.resize(3, m);
    frame.tangents.resize(3, m);
    for (int i = 0; i < m; ++i) {
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      for (int t : faces[i]) {
        const Eigen::Vector3d a = x.col(creature.triangles(0, t));
        n += (x.col(creature.triangles(1, t)) - a).cross(x.col(creature.triangles(2, t)) - a);
      }
      n.normalize();
      const Eigen::Vector3d p = x.col(set.vertices[i]);
      Eigen::Vector3d tangent = x.col(neighbour[i]) - p;
      tangent = (tangent - n * n.dot(tangent)).normalized();
      frame.positions_m.col(i) = p + options.offset_along_normal_m * n;
      frame.normals.col(i) = n;
      frame.tangents.col(i) = tangent;
      out.Set(f, i, frame.positions_m.col(i));
    }
    if (surface) (*surface)[f] = std::move(frame);
  }
  return out;
}

MarkerTrajectories SampleMarkers(const Creature& creature, const std::vector<Pose>& poses,
                                 const MarkerOptions& options,
                                 std::vector<MarkerSurfaceFrame>* surface) {
  std::vector<Eigen::Matrix3Xd> frames;
  frames.reserve(poses.size());
  for (const Pose& pose : poses) frames.push_back(PoseVertices(creature, pose));
  return MarkersFromVertexFrames(creature, frames, options, surface);
}

}  // namespace meshsteer::creatures
