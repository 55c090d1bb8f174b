#include "samples/creatures/surface_mesher.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <unordered_map>
#include <utility>
#include <vector>

#include "core/error.h"

namespace meshsteer::creatures {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// ---------------------------------------------------------------------------------------------
// Grid sampling and marching tetrahedra.

struct Grid {
  Eigen::Vector3d origin;
  double h = 0.0;
  int nx = 0, ny = 0, nz = 0;
  std::vector<double> values;  // index i + nx * (j + ny * k)

  int64_t Index(int i, int j, int k) const {
    return i + static_cast<int64_t>(nx) * (j + static_cast<int64_t>(ny) * k);
  }
  Eigen::Vector3d Point(int i, int j, int k) const {
    return origin + h * Eigen::Vector3d(i, j, k);
  }
};

Grid SampleGrid(const ImplicitSurface& f, double h, int* num_evaluated) {
  Eigen::AlignedBox3d box = f.Bounds();
  const Eigen::Vector3d pad = Eigen::Vector3d::Constant(2.0 * h);
  box.min() -= pad;
  box.max() += pad;
  Grid grid;
  grid.origin = box.min();
  grid.h = h;
  const Eigen::Vector3d extent = box.sizes();
  grid.nx = static_cast<int>(std::ceil(extent.x() / h)) + 1;
  grid.ny = static_cast<int>(std::ceil(extent.y() / h)) + 1;
  grid.nz = static_cast<int>(std::ceil(extent.z() / h)) + 1;
  const int64_t total = static_cast<int64_t>(grid.nx) * grid.ny * grid.nz;
  if (total > 200'000'000) {
    std::ostringstream msg;
    msg << "grid of " << grid.nx << " x " << grid.ny << " x " << grid.nz
        << " points is too large; increase grid_cell_m (" << h << ")";
    ThrowInputError("surface mesher", "", msg.str());
  }
  grid.values.assign(total, 0.0);

  // Coarse grid (stride s): a coarse cell whose corners are all farther from the surface than
  // its diagonal (with a Lipschitz safety factor) holds no surface; its fine points take the
  // sign only.
  const int s = 4;
  const int cx = (grid.nx - 1) / s + 2, cy = (grid.ny - 1) / s + 2, cz = (grid.nz - 1) / s + 2;
  std::vector<double> coarse(static_cast<size_t>(cx) * cy * cz);
  for (int k = 0; k < cz; ++k) {
    for (int j = 0; j < cy; ++j) {
      for (int i = 0; i < cx; ++i) {
        coarse[i + cx * (j + cy * k)] = f.Value(grid.Point(i * s, j * s, k * s));
      }
    }
  }
  // A corner farther from the surface than the cell diagonal (with a Lipschitz safety factor
  // of 1.25 for the approximate distances) proves the whole cell is on its side.
  const double safe = 1.25 * std::sqrt(3.0) * s * h;
  int evaluated = cx * cy * cz;
  for (int ck = 0; ck + 1 < cz; ++ck) {
    for (int cj = 0; cj + 1 < cy; ++cj) {
      for (int ci = 0; ci + 1 < cx; ++ci) {
        double lo = 1e300, hi = -1e300, max_abs = 0.0;
        for (int c = 0; c < 8; ++c) {
          const double v =
              coarse[(ci + (c & 1)) + cx * ((cj + ((c >> 1) & 1)) + cy * (ck + ((c >> 2) & 1)))];
          lo = std::min(lo, v);
          hi = std::max(hi, v);
          max_abs = std::max(max_abs, std::abs(v));
        }
        const bool empty = (lo > 0.0 || hi < 0.0) && max_abs > safe;
        const int i_end = std::min(grid.nx, (ci + 1) * s + 1);
        const int j_end = std::min(grid.ny, (cj + 1) * s + 1);
        const int k_end = std::min(grid.nz, (ck + 1) * s + 1);
        for (int k = ck * s; k < k_end; ++k) {
          for (int j = cj * s; j < j_end; ++j) {
            for (int i = ci * s; i < i_end; ++i) {
              double& v = grid.values[grid.Index(i, j, k)];
              if (empty) {
                v = lo > 0.0 ? safe : -safe;
              } else if (v == 0.0) {  // not yet evaluated (shared points are visited twice)
                v = f.Value(grid.Point(i, j, k));
                if (v == 0.0) v = 1e-12;  // keep the zero set off the grid points
                ++evaluated;
              }
            }
          }
        }
      }
    }
  }
  *num_evaluated = evaluated;
  // The surface must not reach the boundary layer of the grid.
  for (int k = 0; k < grid.nz; ++k) {
    for (int j = 0; j < grid.ny; ++j) {
      for (int i = 0; i < grid.nx; ++i) {
        const bool boundary = i == 0 || j == 0 || k == 0 || i == grid.nx - 1 ||
                              j == grid.ny - 1 || k == grid.nz - 1;
        if (boundary && grid.values[grid.Index(i, j, k)] <= 0.0) {
          ThrowInputError("surface mesher", "", "the surface reaches the bounds of the grid");
        }
      }
    }
  }
  return grid;
}

void MarchTetrahedra(const Grid& grid, std::vector<Eigen::Vector3d>* vertices,
                     std::vector<std::array<int, 3>>* faces) {
  std::unordered_map<uint64_t, int> edge_vertex;
  edge_vertex.reserve(1 << 18);
  const uint64_t n_total = static_cast<uint64_t>(grid.values.size());
  auto vertex_on_edge = [&](int64_t ga, int64_t gb, const Eigen::Vector3d& pa,
                            const Eigen::Vector3d& pb) {
    const uint64_t lo = std::min(ga, gb), hi = std::max(ga, gb);
    const uint64_t key = lo * n_total + hi;
    auto [it, inserted] = edge_vertex.emplace(key, static_cast<int>(vertices->size()));
    if (inserted) {
      const double va = grid.values[ga], vb = grid.values[gb];
      const double t = va / (va - vb);
      vertices->push_back(pa + t * (pb - pa));
    }
    return it->second;
  };
  // Kuhn triangulation: the 6 monotone paths from corner 0 to corner 7 (bit 0 = x, 1 = y, 2 = z).
  static const int kPerms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2},
                                   {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  int64_t corner_index[8];
  Eigen::Vector3d corner_point[8];
  double corner_value[8];
  for (int k = 0; k + 1 < grid.nz; ++k) {
    for (int j = 0; j + 1 < grid.ny; ++j) {
      for (int i = 0; i + 1 < grid.nx; ++i) {
        bool any_in = false, any_out = false;
        for (int c = 0; c < 8; ++c) {
          corner_index[c] = grid.Index(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          corner_value[c] = grid.values[corner_index[c]];
          (corner_value[c] < 0.0 ? any_in : any_out) = true;
        }
        if (!any_in || !any_out) continue;
        for (int c = 0; c < 8; ++c) {
          corner_point[c] = grid.Point(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
        }
        for (const auto& perm : kPerms) {
          const int t0 = 0, t1 = 1 << perm[0], t2 = t1 | (1 << perm[1]), t3 = 7;
          const int tet[4] = {t0, t1, t2, t3};
          int in[4], out[4], n_in = 0, n_out = 0;
          for (int c : tet) {
            if (corner_value[c] < 0.0) {
              in[n_in++] = c;
            } else {
              out[n_out++] = c;
            }
          }
          if (n_in == 0 || n_out == 0) continue;
          auto edge = [&](int a, int b) {
            return vertex_on_edge(corner_index[a], corner_index[b], corner_point[a],
                                  corner_point[b]);
          };
          Eigen::Vector3d c_in = Eigen::Vector3d::Zero(), c_out = Eigen::Vector3d::Zero();
          for (int q = 0; q < n_in; ++q) c_in += corner_point[in[q]] / n_in;
          for (int q = 0; q < n_out; ++q) c_out += corner_point[out[q]] / n_out;
          const Eigen::Vector3d outward = c_out - c_in;
          auto emit = [&](int a, int b, int c) {
            const Eigen::Vector3d n =
                ((*vertices)[b] - (*vertices)[a]).cross((*vertices)[c] - (*vertices)[a]);
            if (n.dot(outward) < 0.0) std::swap(b, c);
            faces->push_back({a, b, c});
          };
          if (n_in == 1 || n_out == 1) {
            const int lone = n_in == 1 ? in[0] : out[0];
            const int* others = n_in == 1 ? out : in;
            emit(edge(lone, others[0]), edge(lone, others[1]), edge(lone, others[2]));
          } else {
            const int ac = edge(in[0], out[0]), ad = edge(in[0], out[1]);
            const int bd = edge(in[1], out[1]), bc = edge(in[1], out[0]);
            emit(ac, ad, bd);
            emit(ac, bd, bc);
          }
        }
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Isotropic remeshing on an indexed face set with vertex -> face incidence lists.

class Remesher {
 public:
  Remesher(const ImplicitSurface& f, const SurfaceMesherOptions& options,
           std::vector<Eigen::Vector3d> vertices, std::vector<std::array<int, 3>> faces,
           SurfaceMesherSummary* summary)
      : f_(f), options_(options), pos_(std::move(vertices)), faces_(std::move(faces)),
        summary_(summary) {
    const int n = static_cast<int>(pos_.size());
    normal_.resize(n);
    vertex_alive_.assign(n, 1);
    vertex_faces_.resize(n);
    face_alive_.assign(faces_.size(), 1);
    for (int fi = 0; fi < static_cast<int>(faces_.size()); ++fi) {
      for (int v : faces_[fi]) vertex_faces_[v].push_back(fi);
    }
    // Area-weighted normals of the (consistently oriented) marching-tetrahedra faces; every
    // vertex gets the implicit surface's gradient once it is projected.
    for (int v = 0; v < n; ++v) normal_[v].setZero();
    for (const auto& f : faces_) {
      const Eigen::Vector3d nf = (pos_[f[1]] - pos_[f[0]]).cross(pos_[f[2]] - pos_[f[0]]);
      for (int v : f) normal_[v] += nf;
    }
    for (int v = 0; v < n; ++v) {
      const double len = normal_[v].norm();
      normal_[v] = len > 0.0 ? Eigen::Vector3d(normal_[v] / len) : SurfaceNormal(pos_[v]);
    }
  }

  void Run() {
    const double l = options_.target_edge_length_m;
    for (int it = 0; it < options_.remesh_iterations; ++it) {
      SplitLongEdges(4.0 / 3.0 * l);
      CollapseShortEdges(4.0 / 5.0 * l, 4.0 / 3.0 * l);
      FlipEdges(/*delaunay=*/false);
      Relax();
    }
    for (int it = 0; it < options_.delaunay_passes; ++it) {
      FlipEdges(/*delaunay=*/true);
      Relax();
    }
  }

  TriangleMesh Result() const {
    std::vector<int> new_index(pos_.size(), -1);
    int nv = 0;
    for (size_t v = 0; v < pos_.size(); ++v) {
      if (vertex_alive_[v] && !vertex_faces_[v].empty()) new_index[v] = nv++;
    }
    TriangleMesh mesh;
    mesh.vertices_m.resize(3, nv);
    for (size_t v = 0; v < pos_.size(); ++v) {
      if (new_index[v] >= 0) mesh.vertices_m.col(new_index[v]) = pos_[v];
    }
    int nf = 0;
    for (size_t fi = 0; fi < faces_.size(); ++fi) nf += face_alive_[fi];
    mesh.triangles.resize(3, nf);
    int t = 0;
    for (size_t fi = 0; fi < faces_.size(); ++fi) {
      if (!face_alive_[fi]) continue;
      for (int c = 0; c < 3; ++c) mesh.triangles(c, t) = new_index[faces_[fi][c]];
      ++t;
    }
    return mesh;
  }

 private:
  Eigen::Vector3d SurfaceNormal(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d g = NumericGradient(f_, p);
    const double n = g.norm();
    return n > 1e-12 ? Eigen::Vector3d(g / n) : Eigen::Vector3d::Zero();
  }
  Eigen::Vector3d Project(const Eigen::Vector3d& p, Eigen::Vector3d* normal) const {
    return ProjectToSurface(f_, p, options_.projection_iterations, normal);
  }

  // A face is acceptable if it has area and faces the same way as the surface normals at its
  // corners (vertex `moved` taken at position `moved_pos`).
  bool FaceOk(const std::array<int, 3>& face, int moved, const Eigen::Vector3d& moved_pos,
              const Eigen::Vector3d& moved_normal, double min_cos = 0.2) const {
    Eigen::Vector3d p[3], n_ref = Eigen::Vector3d::Zero();
    for (int c = 0; c < 3; ++c) {
      const int v = face[c];
      p[c] = v == moved ? moved_pos : pos_[v];
      n_ref += v == moved ? moved_normal : normal_[v];
    }
    const Eigen::Vector3d n = (p[1] - p[0]).cross(p[2] - p[0]);
    const double area2 = n.norm();
    const double scale = (p[1] - p[0]).squaredNorm() + (p[2] - p[0]).squaredNorm();
    if (area2 <= 1e-6 * scale || n_ref.norm() < 1e-12) return false;
    return n.dot(n_ref) / (area2 * n_ref.norm()) > min_cos;
  }

  // Faces incident to both a and b.
  void EdgeFaces(int a, int b, std::vector<int>* out) const {
    out->clear();
    for (int fi : vertex_faces_[a]) {
      const auto& f = faces_[fi];
      if (f[0] == b || f[1] == b || f[2] == b) out->push_back(fi);
    }
  }
  void Neighbours(int v, std::vector<int>* out) const {
    out->clear();
    for (int fi : vertex_faces_[v]) {
      for (int u : faces_[fi]) {
        if (u != v) out->push_back(u);
      }
    }
    std::sort(out->begin(), out->end());
    out->erase(std::unique(out->begin(), out->end()), out->end());
  }
  static void RemoveFrom(std::vector<int>* list, int value) {
    list->erase(std::remove(list->begin(), list->end(), value), list->end());
  }
  // Rotates face fi so that it reads (a, b, x); returns x, or -1 if a->b is not a directed edge.
  int Opposite(int fi, int a, int b) const {
    const auto& f = faces_[fi];
    for (int c = 0; c < 3; ++c) {
      if (f[c] == a && f[(c + 1) % 3] == b) return f[(c + 2) % 3];
    }
    return -1;
  }

  std::vector<std::pair<int, int>> Edges() const {
    std::vector<std::pair<int, int>> edges;
    for (size_t fi = 0; fi < faces_.size(); ++fi) {
      if (!face_alive_[fi]) continue;
      const auto& f = faces_[fi];
      for (int c = 0; c < 3; ++c) {
        const int a = f[c], b = f[(c + 1) % 3];
        if (a < b) edges.emplace_back(a, b);
      }
    }
    return edges;
  }

  void SplitLongEdges(double max_length) {
    std::vector<int> ef;
    for (const auto& [a, b] : Edges()) {
      if ((pos_[a] - pos_[b]).norm() <= max_length) continue;
      EdgeFaces(a, b, &ef);
      if (ef.size() != 2) continue;
      int f1 = ef[0], f2 = ef[1];
      int c = Opposite(f1, a, b);
      if (c < 0) std::swap(f1, f2), c = Opposite(f1, a, b);
      const int d = Opposite(f2, b, a);
      if (c < 0 || d < 0) continue;
      const Eigen::Vector3d mid = 0.5 * (pos_[a] + pos_[b]);
      Eigen::Vector3d m_normal;
      Eigen::Vector3d m_pos = Project(mid, &m_normal);
      const int m = static_cast<int>(pos_.size());
      auto ok = [&](const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
        return FaceOk({a, m, c}, m, p, n) && FaceOk({m, b, c}, m, p, n) &&
               FaceOk({b, m, d}, m, p, n) && FaceOk({m, a, d}, m, p, n);
      };
      pos_.push_back(m_pos);  // FaceOk reads pos_ only for unmoved vertices
      normal_.push_back(m_normal);
      if (!ok(m_pos, m_normal)) {
        m_pos = mid;
        m_normal = (normal_[a] + normal_[b]).normalized();
        if (!ok(m_pos, m_normal)) {
          pos_.pop_back();
          normal_.pop_back();
          continue;
        }
        pos_[m] = m_pos;
        normal_[m] = m_normal;
      }
      vertex_alive_.push_back(1);
      vertex_faces_.emplace_back();
      const int f3 = static_cast<int>(faces_.size());
      const int f4 = f3 + 1;
      faces_[f1] = {a, m, c};
      faces_[f2] = {b, m, d};
      faces_.push_back({m, b, c});
      faces_.push_back({m, a, d});
      face_alive_.push_back(1);
      face_alive_.push_back(1);
      RemoveFrom(&vertex_faces_[a], f2);
      vertex_faces_[a].push_back(f4);
      RemoveFrom(&vertex_faces_[b], f1);
      vertex_faces_[b].push_back(f3);
      vertex_faces_[c].push_back(f3);
      vertex_faces_[d].push_back(f4);
      vertex_faces_[m] = {f1, f2, f3, f4};
      ++summary_->splits;
    }
  }

  void CollapseShortEdges(double min_length, double max_length) {
    std::vector<std::pair<int, int>> edges = Edges();
    std::vector<double> length(edges.size());
    std::vector<int> order(edges.size());
    for (size_t e = 0; e < edges.size(); ++e) {
      length[e] = (pos_[edges[e].first] - pos_[edges[e].second]).norm();
      order[e] = static_cast<int>(e);
    }
    std::sort(order.begin(), order.end(), [&](int x, int y) { return length[x] < length[y]; });
    std::vector<int> ef, na, nb, common;
    for (int e : order) {
      const auto [a, b] = edges[e];
      if (!vertex_alive_[a] || !vertex_alive_[b]) continue;
      if ((pos_[a] - pos_[b]).norm() >= min_length) continue;
      EdgeFaces(a, b, &ef);
      if (ef.size() != 2) continue;
      Neighbours(a, &na);
      Neighbours(b, &nb);
      common.clear();
      std::set_intersection(na.begin(), na.end(), nb.begin(), nb.end(),
                            std::back_inserter(common));
      if (common.size() != 2) continue;  // link condition
      if (na.size() + nb.size() <= 8) continue;  // keep tiny closed components intact
      // Midpoint, not projected (the next relaxation projects): collapses are the bulk of the
      // work on a dense marching-tetrahedra mesh.
      const Eigen::Vector3d m_pos = 0.5 * (pos_[a] + pos_[b]);
      const Eigen::Vector3d m_sum = normal_[a] + normal_[b];
      if (m_sum.norm() < 1e-9) continue;
      const Eigen::Vector3d m_normal = m_sum.normalized();
      bool ok = true;
      for (int u : na) {
        if (u != b && (pos_[u] - m_pos).norm() > max_length) ok = false;
      }
      for (int u : nb) {
        if (u != a && (pos_[u] - m_pos).norm() > max_length) ok = false;
      }
      if (!ok) continue;
      // Faces that survive: those of a or b not containing both; b stands for the merged vertex.
      for (int v : {a, b}) {
        for (int fi : vertex_faces_[v]) {
          if (fi == ef[0] || fi == ef[1]) continue;
          std::array<int, 3> face = faces_[fi];
          for (int& w : face) {
            if (w == a) w = b;
          }
          if (!FaceOk(face, b, m_pos, m_normal)) ok = false;
        }
        if (!ok) break;
      }
      if (!ok) continue;
      for (int fi : ef) {
        face_alive_[fi] = 0;
        for (int w : faces_[fi]) RemoveFrom(&vertex_faces_[w], fi);
      }
      for (int fi : vertex_faces_[a]) {
        for (int& w : faces_[fi]) {
          if (w == a) w = b;
        }
        vertex_faces_[b].push_back(fi);
      }
      vertex_faces_[a].clear();
      vertex_alive_[a] = 0;
      pos_[b] = m_pos;
      normal_[b] = m_normal;
      ++summary_->collapses;
    }
  }

  static double Angle(const Eigen::Vector3d& apex, const Eigen::Vector3d& p,
                      const Eigen::Vector3d& q) {
    const Eigen::Vector3d u = p - apex, v = q - apex;
    return std::atan2(u.cross(v).norm(), u.dot(v));
  }

  void FlipEdges(bool delaunay) {
    std::vector<int> ef, nc;
    for (const auto& [a, b] : Edges()) {
      EdgeFaces(a, b, &ef);
      if (ef.size() != 2) continue;
      int f1 = ef[0], f2 = ef[1];
      int c = Opposite(f1, a, b);
      if (c < 0) std::swap(f1, f2), c = Opposite(f1, a, b);
      const int d = Opposite(f2, b, a);
      if (c < 0 || d < 0 || c == d) continue;
      const int va = static_cast<int>(vertex_faces_[a].size());
      const int vb = static_cast<int>(vertex_faces_[b].size());
      const int vc = static_cast<int>(vertex_faces_[c].size());
      const int vd = static_cast<int>(vertex_faces_[d].size());
      if (va <= 3 || vb <= 3) continue;
      if (delaunay) {
        const double opposite = Angle(pos_[c], pos_[a], pos_[b]) + Angle(pos_[d], pos_[a], pos_[b]);
        if (opposite <= M_PI + 1e-6) continue;
      } else {
        const int before = std::abs(va - 6) + std::abs(vb - 6) + std::abs(vc - 6) + std::abs(vd - 6);
        const int after = std::abs(va - 7) + std::abs(vb - 7) + std::abs(vc - 5) + std::abs(vd - 5);
        if (after >= before) continue;
      }
      Neighbours(c, &nc);
      if (std::binary_search(nc.begin(), nc.end(), d)) continue;  // c-d exists already
      const std::array<int, 3> g1 = {c, a, d}, g2 = {c, d, b};
      const Eigen::Vector3d unused = Eigen::Vector3d::Zero();
      if (!FaceOk(g1, -1, unused, unused, 0.5) || !FaceOk(g2, -1, unused, unused, 0.5)) continue;
      // Do not fold across a sharp ridge: the two new faces must roughly agree.
      const Eigen::Vector3d n1 = (pos_[a] - pos_[c]).cross(pos_[d] - pos_[c]).normalized();
      const Eigen::Vector3d n2 = (pos_[d] - pos_[c]).cross(pos_[b] - pos_[c]).normalized();
      if (n1.dot(n2) < 0.5) continue;
      faces_[f1] = g1;
      faces_[f2] = g2;
      RemoveFrom(&vertex_faces_[a], f2);
      RemoveFrom(&vertex_faces_[b], f1);
      vertex_faces_[c].push_back(f2);
      vertex_faces_[d].push_back(f1);
      ++summary_->flips;
    }
  }

  void Relax() {
    std::vector<int> nbr;
    for (size_t v = 0; v < pos_.size(); ++v) {
      if (!vertex_alive_[v] || vertex_faces_[v].empty()) continue;
      Neighbours(static_cast<int>(v), &nbr);
      // Area-weighted centroid of the incident faces' centroids.
      Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
      double total = 0.0;
      for (int fi : vertex_faces_[v]) {
        const auto& f = faces_[fi];
        const double area = (pos_[f[1]] - pos_[f[0]]).cross(pos_[f[2]] - pos_[f[0]]).norm();
        centroid += area * (pos_[f[0]] + pos_[f[1]] + pos_[f[2]]) / 3.0;
        total += area;
      }
      if (total <= 0.0) continue;
      centroid /= total;
      const Eigen::Vector3d& n = normal_[v];
      Eigen::Vector3d step = centroid - pos_[v];
      step -= n * n.dot(step);
      Eigen::Vector3d new_normal;
      const Eigen::Vector3d new_pos = Project(pos_[v] + step, &new_normal);
      // Faces that were acceptable must stay so (bad marching-tetrahedra slivers may improve).
      bool ok = true;
      for (int fi : vertex_faces_[v]) {
        const int vi = static_cast<int>(v);
        if (!FaceOk(faces_[fi], vi, new_pos, new_normal) &&
            FaceOk(faces_[fi], vi, pos_[v], normal_[v])) {
          ok = false;
          break;
        }
      }
      if (!ok) continue;
      pos_[v] = new_pos;
      normal_[v] = new_normal;
    }
  }

  const ImplicitSurface& f_;
  const SurfaceMesherOptions& options_;
  std::vector<Eigen::Vector3d> pos_;
  std::vector<Eigen::Vector3d> normal_;
  std::vector<unsigned char> vertex_alive_;
  std::vector<std::vector<int>> vertex_faces_;
  std::vector<std::array<int, 3>> faces_;
  std::vector<unsigned char> face_alive_;
  SurfaceMesherSummary* summary_;
};

}  // namespace

void SurfaceMesherOptions::Check() const {
  auto fail = [](const std::string& what) {
    ThrowInputError("SurfaceMesherOptions", "", what);
  };
  if (!(grid_cell_m > 0.0)) fail("grid_cell_m must be > 0, found " + std::to_string(grid_cell_m));
  if (!(target_edge_length_m > 0.0)) {
    fail("target_edge_length_m must be > 0, found " + std::to_string(target_edge_length_m));
  }
  if (target_vertices < 0) fail("target_vertices must be >= 0");
  if (remesh_iterations < 0) fail("remesh_iterations must be >= 0");
  if (delaunay_passes < 0) fail("delaunay_passes must be >= 0");
  if (projection_iterations < 0) fail("projection_iterations must be >= 0");
}

TriangleMesh MeshImplicitSurface(const ImplicitSurface& f, const SurfaceMesherOptions& options,
                                 SurfaceMesherSummary* summary) {
  options.Check();
  SurfaceMesherSummary local;
  SurfaceMesherSummary* s = summary ? summary : &local;
  *s = SurfaceMesherSummary();
  const Clock::time_point t0 = Clock::now();
  int evaluated = 0;
  const Grid grid = SampleGrid(f, options.grid_cell_m, &evaluated);
  s->grid_size = Eigen::Vector3i(grid.nx, grid.ny, grid.nz);
  s->grid_points_evaluated = evaluated;
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> faces;
  MarchTetrahedra(grid, &vertices, &faces);
  s->marching_vertices = static_cast<int>(vertices.size());
  s->marching_triangles = static_cast<int>(faces.size());
  s->grid_time_s = SecondsSince(t0);
  double area = 0.0;
  for (const auto& face : faces) {
    area += 0.5 * (vertices[face[1]] - vertices[face[0]])
                      .cross(vertices[face[2]] - vertices[face[0]])
                      .norm();
  }
  s->area_m2 = area;
  SurfaceMesherOptions used = options;
  if (options.target_vertices > 0) {
    used.target_edge_length_m = std::sqrt(area / (0.866 * options.target_vertices));
  }
  s->target_edge_length_m = used.target_edge_length_m;
  const Clock::time_point t1 = Clock::now();
  Remesher remesher(f, used, std::move(vertices), std::move(faces), s);
  remesher.Run();
  TriangleMesh mesh = remesher.Result();
  s->remesh_time_s = SecondsSince(t1);
  s->num_vertices = static_cast<int>(mesh.vertices_m.cols());
  s->num_triangles = static_cast<int>(mesh.triangles.cols());
  return mesh;
}

}  // namespace meshsteer::creatures
