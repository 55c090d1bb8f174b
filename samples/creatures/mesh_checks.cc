#include "samples/creatures/mesh_checks.h"

#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <sstream>
#include <tuple>
#include <unordered_map>

#include "core/error.h"

namespace meshsteer::creatures {
namespace {

class UnionFind {
 public:
  explicit UnionFind(int n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int Find(int x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  void Union(int a, int b) { parent_[Find(a)] = Find(b); }

 private:
  std::vector<int> parent_;
};

// Segment [p, q] against triangle (a, b, c), Moller-Trumbore; touching within a tiny relative
// tolerance does not count.
bool SegmentHitsTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                         const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                         const Eigen::Vector3d& c) {
  const Eigen::Vector3d dir = q - p;
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d h = dir.cross(e2);
  const double det = e1.dot(h);
  const double scale = e1.norm() * e2.norm() * dir.norm();
  if (std::abs(det) <= 1e-12 * scale) return false;  // parallel or coplanar: ignored
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = p - a;
  const double u = inv * s.dot(h);
  const double eps = 1e-9;
  if (u < eps || u > 1.0 - eps) return false;
  const Eigen::Vector3d qv = s.cross(e1);
  const double v = inv * dir.dot(qv);
  if (v < eps || u + v > 1.0 - eps) return false;
  const double t = inv * e2.dot(qv);
  return t > eps && t < 1.0 - eps;
}

}  // namespace

bool MeshTopologyReport::IsClosedManifold() const {
  return num_triangles > 0 && boundary_edges == 0 && non_manifold_edges == 0 &&
         misoriented_edges == 0 && non_manifold_vertices == 0 && unused_vertices == 0 &&
         degenerate_triangles == 0 && num_components == 1;
}

std::string MeshTopologyReport::ToString() const {
  std::ostringstream s;
  s << "V=" << num_vertices << " E=" << num_edges << " F=" << num_triangles
    << " chi=" << euler_characteristic << " components=" << num_components
    << " boundary_edges=" << boundary_edges << " non_manifold_edges=" << non_manifold_edges
    << " misoriented_edges=" << misoriented_edges
    << " non_manifold_vertices=" << non_manifold_vertices << " unused_vertices=" << unused_vertices
    << " degenerate_triangles=" << degenerate_triangles;
  return s.str();
}

MeshTopologyReport CheckTopology(int num_vertices, const Eigen::Matrix3Xi& triangles) {
  MeshTopologyReport r;
  const int nt = static_cast<int>(triangles.cols());
  r.num_vertices = num_vertices;
  r.num_triangles = nt;
  // (lo, hi, face, forward) for every directed edge.
  std::vector<std::tuple<int, int, int, bool>> half_edges;
  half_edges.reserve(3 * nt);
  std::vector<unsigned char> used(num_vertices, 0);
  for (int t = 0; t < nt; ++t) {
    const int a = triangles(0, t), b = triangles(1, t), c = triangles(2, t);
    MESHSTEER_CHECK(std::min({a, b, c}) >= 0 && std::max({a, b, c}) < num_vertices)
        << "triangle " << t << " has a vertex index out of range";
    if (a == b || b == c || a == c) {
      ++r.degenerate_triangles;
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const int u = triangles(k, t), v = triangles((k + 1) % 3, t);
      half_edges.emplace_back(std::min(u, v), std::max(u, v), t, u < v);
      used[u] = 1;
    }
  }
  std::sort(half_edges.begin(), half_edges.end());
  UnionFind faces(nt);
  UnionFind corners(3 * nt);
  auto corner = [&](int t, int v) {
    for (int k = 0; k < 3; ++k) {
      if (triangles(k, t) == v) return 3 * t + k;
    }
    return -1;
  };
  for (size_t i = 0; i < half_edges.size();) {
    size_t j = i;
    while (j < half_edges.size() && std::get<0>(half_edges[j]) == std::get<0>(half_edges[i]) &&
           std::get<1>(half_edges[j]) == std::get<1>(half_edges[i])) {
      ++j;
    }
    ++r.num_edges;
    const size_t count = j - i;
    if (count == 1) {
      ++r.boundary_edges;
    } else if (count > 2) {
      ++r.non_manifold_edges;
    } else {
      const auto& [lo, hi, f1, fw1] = half_edges[i];
      const auto& [lo2, hi2, f2, fw2] = half_edges[i + 1];
      if (fw1 == fw2) ++r.misoriented_edges;
      faces.Union(f1, f2);
      corners.Union(corner(f1, lo), corner(f2, lo));
      corners.Union(corner(f1, hi), corner(f2, hi));
    }
    for (size_t k = i + 1; k < j; ++k) faces.Union(std::get<2>(half_edges[i]), std::get<2>(half_edges[k]));
    i = j;
  }
  int used_count = 0;
  for (int v = 0; v < num_vertices; ++v) used_count += used[v];
  r.unused_vertices = num_vertices - used_count;
  std::vector<unsigned char> face_root(nt, 0);
  for (int t = 0; t < nt; ++t) face_root[faces.Find(t)] = 1;
  r.num_components = 0;
  for (int t = 0; t < nt; ++t) {
    const int a = triangles(0, t), b = triangles(1, t), c = triangles(2, t);
    if (face_root[t] && !(a == b || b == c || a == c)) ++r.num_components;
  }
  // Fans per vertex = distinct corner roots.
  std::vector<std::vector<int>> roots(num_vertices);
  for (int t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) roots[triangles(k, t)].push_back(corners.Find(3 * t + k));
  }
  for (auto& list : roots) {
    std::sort(list.begin(), list.end());
    if (std::unique(list.begin(), list.end()) - list.begin() > 1) ++r.non_manifold_vertices;
  }
  r.euler_characteristic = used_count - r.num_edges + (nt - r.degenerate_triangles);
  return r;
}

std::string TriangleQualityReport::ToString() const {
  std::ostringstream s;
  s << "min angle " << min_angle_deg << " deg, mean min angle " << mean_min_angle_deg
    << " deg, below 10/20/30 deg: " << 100.0 * fraction_below_10_deg << " / "
    << 100.0 * fraction_below_20_deg << " / " << 100.0 * fraction_below_30_deg
    << " %, edges min/mean/max " << min_edge_m << " / " << mean_edge_m << " / " << max_edge_m
    << " m";
  return s.str();
}

TriangleQualityReport MeasureTriangleQuality(const Eigen::Matrix3Xd& vertices_m,
                                             const Eigen::Matrix3Xi& triangles) {
  TriangleQualityReport r;
  const int nt = static_cast<int>(triangles.cols());
  if (nt == 0) return r;
  r.min_angle_deg = 180.0;
  r.min_edge_m = 1e300;
  double sum_min = 0.0, sum_edge = 0.0;
  int below10 = 0, below20 = 0, below30 = 0;
  for (int t = 0; t < nt; ++t) {
    double min_angle = M_PI;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d p = vertices_m.col(triangles(k, t));
      const Eigen::Vector3d u = vertices_m.col(triangles((k + 1) % 3, t)) - p;
      const Eigen::Vector3d v = vertices_m.col(triangles((k + 2) % 3, t)) - p;
      min_angle = std::min(min_angle, std::atan2(u.cross(v).norm(), u.dot(v)));
      const double len = u.norm();
      r.min_edge_m = std::min(r.min_edge_m, len);
      r.max_edge_m = std::max(r.max_edge_m, len);
      sum_edge += len;
    }
    const double deg = min_angle * 180.0 / M_PI;
    r.min_angle_deg = std::min(r.min_angle_deg, deg);
    sum_min += deg;
    below10 += deg < 10.0;
    below20 += deg < 20.0;
    below30 += deg < 30.0;
  }
  r.mean_min_angle_deg = sum_min / nt;
  r.mean_edge_m = sum_edge / (3.0 * nt);
  r.fraction_below_10_deg = static_cast<double>(below10) / nt;
  r.fraction_below_20_deg = static_cast<double>(below20) / nt;
  r.fraction_below_30_deg = static_cast<double>(below30) / nt;
  return r;
}

int CountSelfIntersections(const Eigen::Matrix3Xd& vertices_m, const Eigen::Matrix3Xi& triangles,
                           std::vector<std::pair<int, int>>* pairs, int max_reported) {
  const int nt = static_cast<int>(triangles.cols());
  if (pairs) pairs->clear();
  if (nt < 2) return 0;
  // Cell size: twice the mean edge length.
  double sum_edge = 0.0;
  Eigen::AlignedBox3d box;
  for (int t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      sum_edge += (vertices_m.col(triangles(k, t)) - vertices_m.col(triangles((k + 1) % 3, t))).norm();
      box.extend(Eigen::Vector3d(vertices_m.col(triangles(k, t))));
    }
  }
  const double cell = std::max(2.0 * sum_edge / (3.0 * nt), 1e-9);
  std::vector<std::array<int, 6>> ranges(nt);  // cell index box per triangle
  std::unordered_map<int64_t, std::vector<int>> cells;
  auto key = [](int64_t i, int64_t j, int64_t k) { return (i * 73856093) ^ (j * 19349663) ^ (k * 83492791); };
  auto cell_of = [&](double x, double lo) { return static_cast<int>(std::floor((x - lo) / cell)); };
  for (int t = 0; t < nt; ++t) {
    Eigen::AlignedBox3d tb;
    for (int k = 0; k < 3; ++k) tb.extend(Eigen::Vector3d(vertices_m.col(triangles(k, t))));
    auto& r = ranges[t];
    for (int c = 0; c < 3; ++c) {
      r[c] = cell_of(tb.min()[c], box.min()[c]);
      r[3 + c] = cell_of(tb.max()[c], box.min()[c]);
    }
    for (int i = r[0]; i <= r[3]; ++i) {
      for (int j = r[1]; j <= r[4]; ++j) {
        for (int k = r[2]; k <= r[5]; ++k) cells[key(i, j, k)].push_back(t);
      }
    }
  }
  int count = 0;
  auto tri = [&](int t, int k) -> Eigen::Vector3d { return vertices_m.col(triangles(k % 3, t)); };
  auto test_pair = [&](int s, int t) {
    int shared = 0, s_shared = -1, t_shared = -1;
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) {
        if (triangles(a, s) == triangles(b, t)) {
          ++shared;
          s_shared = a;
          t_shared = b;
        }
      }
    }
    if (shared >= 2) return false;
    if (shared == 1) {
      // Edge opposite the shared vertex against the other triangle, both ways.
      return SegmentHitsTriangle(tri(s, s_shared + 1), tri(s, s_shared + 2), tri(t, 0), tri(t, 1),
                                 tri(t, 2)) ||
             SegmentHitsTriangle(tri(t, t_shared + 1), tri(t, t_shared + 2), tri(s, 0), tri(s, 1),
                                 tri(s, 2));
    }
    for (int e = 0; e < 3; ++e) {
      if (SegmentHitsTriangle(tri(s, e), tri(s, e + 1), tri(t, 0), tri(t, 1), tri(t, 2)) ||
          SegmentHitsTriangle(tri(t, e), tri(t, e + 1), tri(s, 0), tri(s, 1), tri(s, 2))) {
        return true;
      }
    }
    return false;
  };
  for (int t = 0; t < nt; ++t) {
    const auto& r = ranges[t];
    for (int i = r[0]; i <= r[3]; ++i) {
      for (int j = r[1]; j <= r[4]; ++j) {
        for (int k = r[2]; k <= r[5]; ++k) {
          for (int s : cells[key(i, j, k)]) {
            if (s <= t) continue;
            // Test each pair once: in the lowest cell both ranges share.
            const auto& q = ranges[s];
            if (i != std::max(r[0], q[0]) || j != std::max(r[1], q[1]) ||
                k != std::max(r[2], q[2])) {
              continue;
            }
            if (test_pair(t, s)) {
              if (pairs && static_cast<int>(pairs->size()) < max_reported) pairs->emplace_back(t, s);
              ++count;
            }
          }
        }
      }
    }
  }
  return count;
}

double SignedVolume(const Eigen::Matrix3Xd& vertices_m, const Eigen::Matrix3Xi& triangles) {
  double volume = 0.0;
  for (int t = 0; t < triangles.cols(); ++t) {
    const Eigen::Vector3d a = vertices_m.col(triangles(0, t));
    const Eigen::Vector3d b = vertices_m.col(triangles(1, t));
    const Eigen::Vector3d c = vertices_m.col(triangles(2, t));
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume;
}

Eigen::Matrix3Xd VertexNormals(const Eigen::Matrix3Xd& vertices_m,
                               const Eigen::Matrix3Xi& triangles) {
  Eigen::Matrix3Xd normals = Eigen::Matrix3Xd::Zero(3, vertices_m.cols());
  for (int t = 0; t < triangles.cols(); ++t) {
    const Eigen::Vector3d a = vertices_m.col(triangles(0, t));
    const Eigen::Vector3d n =
        (vertices_m.col(triangles(1, t)) - a).cross(vertices_m.col(triangles(2, t)) - a);
    for (int k = 0; k < 3; ++k) normals.col(triangles(k, t)) += n;
  }
  for (int v = 0; v < normals.cols(); ++v) {
    const double len = normals.col(v).norm();
    if (len > 0.0) normals.col(v) /= len;
  }
  return normals;
}

std::vector<std::vector<int>> VertexNeighbours(int num_vertices,
                                               const Eigen::Matrix3Xi& triangles) {
  std::vector<std::vector<int>> nbr(num_vertices);
  for (int t = 0; t < triangles.cols(); ++t) {
    for (int k = 0; k < 3; ++k) {
      nbr[triangles(k, t)].push_back(triangles((k + 1) % 3, t));
      nbr[triangles(k, t)].push_back(triangles((k + 2) % 3, t));
    }
  }
  for (auto& list : nbr) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
  }
  return nbr;
}

RigidFitResult FitRigid(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target) {
  MESHSTEER_CHECK(source.cols() == target.cols() && source.cols() >= 3)
      << "FitRigid needs >= 3 corresponding points, found " << source.cols() << " and "
      << target.cols();
  const Eigen::Vector3d cs = source.rowwise().mean();
  const Eigen::Vector3d ct = target.rowwise().mean();
  const Eigen::Matrix3d h = (source.colwise() - cs) * (target.colwise() - ct).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  const Eigen::Matrix3d r = svd.matrixV() * d * svd.matrixU().transpose();
  RigidFitResult result;
  result.target_from_source = Rigid3(r, ct - r * cs);
  const Eigen::Matrix3Xd residual = (r * source).colwise() + (ct - r * cs) - target;
  result.rms_m = std::sqrt(residual.colwise().squaredNorm().mean());
  return result;
}

}  // namespace meshsteer::creatures
