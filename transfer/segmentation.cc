#include "transfer/segmentation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <queue>
#include <sstream>
#include <tuple>

#include "core/error.h"
#include "transfer/mesh_sequence.h"
#include "transfer/rigid_fit.h"

namespace meshsteer {

std::string SegmentationOptions::Check() const {
  std::ostringstream why;
  if (num_parts < 1) why << "num_parts must be >= 1; ";
  if (rounds_per_split < 0 || final_rounds < 0) why << "rounds must be >= 0; ";
  if (overlap_rings < 1) why << "overlap_rings must be >= 1; ";
  if (min_overlap_vertices < 0) why << "min_overlap_vertices must be >= 0; ";
  if (max_overlap_rings < overlap_rings) why << "max_overlap_rings must be >= overlap_rings; ";
  if (min_part_vertices < 0) why << "min_part_vertices must be >= 0; ";
  return why.str();
}

namespace {

struct Motion {  // per frame rotation + translation of one part (frame_from_rest)
  std::vector<Eigen::Matrix3d> r;
  std::vector<Eigen::Vector3d> t;
};

Motion FitMotion(const Eigen::Matrix3Xd& rest, const std::vector<Eigen::Matrix3Xd>& frames,
                 const std::vector<int>& vertices) {
  Motion m;
  m.r.resize(frames.size());
  m.t.resize(frames.size());
  // Centre the rest points once, then per frame accumulate the cross-covariance.
  Eigen::Vector3d cs = Eigen::Vector3d::Zero();
  for (int v : vertices) cs += rest.col(v);
  cs /= std::max<size_t>(1, vertices.size());
  for (size_t f = 0; f < frames.size(); ++f) {
    Eigen::Vector3d ct = Eigen::Vector3d::Zero();
    for (int v : vertices) ct += frames[f].col(v);
    ct /= std::max<size_t>(1, vertices.size());
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (int v : vertices) cov += (frames[f].col(v) - ct) * (rest.col(v) - cs).transpose();
    const Eigen::Matrix3d r =
        cov.squaredNorm() > 0 ? NearestRotation(cov) : Eigen::Matrix3d::Identity();
    m.r[f] = r;
    m.t[f] = ct - r * cs;
  }
  return m;
}

double Residual(const Motion& m, const Eigen::Matrix3Xd& rest,
                const std::vector<Eigen::Matrix3Xd>& frames, int v) {
  double sum = 0.0;
  const Eigen::Vector3d x = rest.col(v);
  for (size_t f = 0; f < frames.size(); ++f)
    sum += (m.r[f] * x + m.t[f] - frames[f].col(v)).squaredNorm();
  return sum;
}

// Relabel: every vertex goes to the part whose motion reproduces its trajectory best; then
// each part keeps only its largest connected piece, and the vertices of the other pieces are
// flooded (watershed by residual) from the surrounding kept parts, so every part is connected.
std::vector<int> Flood(const std::vector<Motion>& motions, const std::vector<bool>& alive,
                       const std::vector<int>& labels, const Eigen::Matrix3Xd& rest,
                       const std::vector<Eigen::Matrix3Xd>& frames,
                       const std::vector<std::vector<int>>& neighbors) {
  const int n = static_cast<int>(labels.size());
  const int k = static_cast<int>(motions.size());
  std::vector<int> out(n, -1);
  for (int v = 0; v < n; ++v) {
    double best = std::numeric_limits<double>::infinity();
    for (int p = 0; p < k; ++p) {
      if (!alive[p]) continue;
      const double c = Residual(motions[p], rest, frames, v);
      if (c < best) {
        best = c;
        out[v] = p;
      }
    }
  }
  // Connected pieces per label; keep the largest piece of each part.
  std::vector<int> piece(n, -1);
  std::vector<int> piece_size, piece_label;
  for (int v = 0; v < n; ++v) {
    if (piece[v] >= 0) continue;
    const int id = static_cast<int>(piece_size.size());
    piece_size.push_back(0);
    piece_label.push_back(out[v]);
    std::deque<int> queue{v};
    piece[v] = id;
    while (!queue.empty()) {
      const int a = queue.front();
      queue.pop_front();
      ++piece_size[id];
      for (int b : neighbors[a])
        if (piece[b] < 0 && out[b] == out[v]) {
          piece[b] = id;
          queue.push_back(b);
        }
    }
  }
  std::vector<int> largest(k, -1);
  for (int id = 0; id < static_cast<int>(piece_size.size()); ++id) {
    const int p = piece_label[id];
    if (largest[p] < 0 || piece_size[id] > piece_size[largest[p]]) largest[p] = id;
  }
  using Item = std::tuple<double, int, int>;  // cost, vertex, part
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (int v = 0; v < n; ++v)
    if (largest[out[v]] != piece[v]) out[v] = -1;
  for (int v = 0; v < n; ++v) {
    if (out[v] < 0) continue;
    for (int u : neighbors[v])
      if (out[u] < 0) queue.emplace(Residual(motions[out[v]], rest, frames, u), u, out[v]);
  }
  while (!queue.empty()) {
    const auto [cost, v, p] = queue.top();
    queue.pop();
    if (out[v] >= 0) continue;
    out[v] = p;
    for (int u : neighbors[v])
      if (out[u] < 0) queue.emplace(Residual(motions[p], rest, frames, u), u, p);
  }
  // Pieces the flood could not reach (isolated components): best part overall.
  for (int v = 0; v < n; ++v) {
    if (out[v] >= 0) continue;
    double best = std::numeric_limits<double>::infinity();
    for (int p = 0; p < k; ++p) {
      if (!alive[p]) continue;
      const double c = Residual(motions[p], rest, frames, v);
      if (c < best) {
        best = c;
        out[v] = p;
      }
    }
  }
  return out;
}

std::vector<std::vector<int>> Members(const std::vector<int>& labels, int k) {
  std::vector<std::vector<int>> members(k);
  for (int v = 0; v < static_cast<int>(labels.size()); ++v)
    if (labels[v] >= 0) members[labels[v]].push_back(v);
  return members;
}

// Vertices within `depth` hops of `sources` (including them), with their hop distance.
std::vector<std::pair<int, int>> Ball(const std::vector<int>& sources, int depth,
                                      const std::vector<std::vector<int>>& neighbors,
                                      std::vector<int>& scratch_dist) {
  std::vector<std::pair<int, int>> out;
  std::deque<int> queue;
  for (int s : sources) {
    if (scratch_dist[s] >= 0) continue;
    scratch_dist[s] = 0;
    queue.push_back(s);
  }
  while (!queue.empty()) {
    const int v = queue.front();
    queue.pop_front();
    out.emplace_back(v, scratch_dist[v]);
    if (scratch_dist[v] >= depth) continue;
    for (int u : neighbors[v]) {
      if (scratch_dist[u] >= 0) continue;
      scratch_dist[u] = scratch_dist[v] + 1;
      queue.push_back(u);
    }
  }
  for (const auto& [v, d] : out) scratch_dist[v] = -1;
  return out;
}

}  // namespace

std::vector<std::vector<Rigid3>> FitPartMotions(const Eigen::Matrix3Xd& rest,
                                                const std::vector<Eigen::Matrix3Xd>& frames,
                                                const std::vector<std::vector<int>>& sets) {
  std::vector<std::vector<Rigid3>> out(sets.size());
  for (size_t p = 0; p < sets.size(); ++p) {
    const Motion m = FitMotion(rest, frames, sets[p]);
    for (size_t f = 0; f < frames.size(); ++f)
      out[p].push_back(Rigid3(Eigen::Quaterniond(m.r[f]).normalized(), m.t[f]));
  }
  return out;
}

std::pair<double, double> RigidResidualPercent(const Eigen::Matrix3Xd& rest,
                                               const std::vector<Eigen::Matrix3Xd>& frames,
                                               const std::vector<std::vector<int>>& core) {
  double sse = 0.0;
  long long count = 0;
  for (const auto& set : core) {
    if (set.empty()) continue;
    const Motion m = FitMotion(rest, frames, set);
    for (int v : set) sse += Residual(m, rest, frames, v);
    count += static_cast<long long>(set.size());
  }
  const double d = BoundingBoxDiagonal(rest);
  if (count == 0 || frames.empty() || !(d > 0)) return {0.0, 0.0};
  const double per_vertex = std::sqrt(sse / (static_cast<double>(count) * frames.size()));
  return {100.0 * per_vertex / std::sqrt(3.0) / d, 100.0 * per_vertex / d};
}

Segmentation SegmentationFromLabels(const std::vector<int>& labels,
                                    const std::vector<std::vector<int>>& neighbors,
                                    int overlap_rings, int min_overlap_vertices,
                                    int max_overlap_rings) {
  const int n = static_cast<int>(labels.size());
  int k = 0;
  for (int l : labels) k = std::max(k, l + 1);
  Segmentation seg;
  seg.labels = labels;
  seg.core = Members(labels, k);
  std::vector<int> dist(n, -1);
  std::vector<std::vector<char>> in_part(k, std::vector<char>(n, 0));
  for (int p = 0; p < k; ++p)
    for (const auto& [v, d] : Ball(seg.core[p], overlap_rings, neighbors, dist)) in_part[p][v] = 1;
  std::map<std::pair<int, int>, int> pairs;
  for (int v = 0; v < n; ++v)
    for (int u : neighbors[v])
      if (labels[u] != labels[v]) pairs[{std::min(labels[u], labels[v]), std::max(labels[u], labels[v])}] = 0;
  for (const auto& [pair, unused] : pairs) {
    const auto [a, b] = pair;
    auto shared = [&]() {
      int count = 0;
      for (int v = 0; v < n; ++v) count += in_part[a][v] && in_part[b][v];
      return count;
    };
    int rings = overlap_rings;
    while (shared() < min_overlap_vertices && rings < max_overlap_rings) {
      ++rings;
      // Widen the band of this pair only: the rings-deep balls of both cores, intersected.
      std::vector<char> ball_a(n, 0), ball_b(n, 0);
      for (const auto& [v, d] : Ball(seg.core[a], rings, neighbors, dist)) ball_a[v] = 1;
      for (const auto& [v, d] : Ball(seg.core[b], rings, neighbors, dist)) ball_b[v] = 1;
      for (int v = 0; v < n; ++v)
        if (ball_a[v] && ball_b[v]) in_part[a][v] = in_part[b][v] = 1;
    }
  }
  seg.parts.resize(k);
  for (int p = 0; p < k; ++p)
    for (int v = 0; v < n; ++v)
      if (in_part[p][v]) seg.parts[p].push_back(v);
  for (const auto& [pair, unused] : pairs) {
    const auto [a, b] = pair;
    std::vector<int> shared;
    std::set_intersection(seg.parts[a].begin(), seg.parts[a].end(), seg.parts[b].begin(),
                          seg.parts[b].end(), std::back_inserter(shared));
    seg.adjacent_pairs.push_back(pair);
    seg.overlaps.push_back(std::move(shared));
  }
  return seg;
}

Segmentation SegmentNearRigidParts(const SegmentationOptions& options,
                                   const Eigen::Matrix3Xd& rest,
                                   const std::vector<Eigen::Matrix3Xd>& frames,
                                   const std::vector<std::vector<int>>& neighbors,
                                   SegmentationSummary* summary,
                                   const ProgressCallback& progress) {
  const auto start = std::chrono::steady_clock::now();
  const std::string why = options.Check();
  if (!why.empty()) ThrowInputError("segmentation options", "", why);
  const int n = static_cast<int>(rest.cols());
  const int k_target = options.num_parts;
  if (frames.size() < 2)
    ThrowInputError("mesh sequence", "", "segmentation needs at least 2 frames, found " +
                                             std::to_string(frames.size()));
  if (n < 4 * k_target)
    ThrowInputError("mesh sequence", "",
                    "too few vertices (" + std::to_string(n) + ") for " +
                        std::to_string(k_target) + " parts (need >= 4 per part)");
  if (static_cast<int>(neighbors.size()) != n)
    ThrowInputError("mesh sequence", "", "adjacency does not match the vertex count");
  for (const auto& frame : frames)
    if (frame.cols() != n) ThrowInputError("mesh sequence", "", "frames differ in vertex count");
  const double d = BoundingBoxDiagonal(rest);
  if (!(d > 0)) ThrowInputError("mesh sequence", "", "the rest mesh is degenerate (zero extent)");
  double motion = 0.0;
  for (const auto& frame : frames) motion = std::max(motion, (frame - frames[0]).cwiseAbs().maxCoeff());
  if (k_target > 1 && motion < 1e-9 * d)
    ThrowInputError("mesh sequence", "", "the mesh does not move: all frames are identical");
  const int min_size =
      options.min_part_vertices > 0 ? options.min_part_vertices : std::max(8, n / (40 * k_target));

  std::vector<int> labels(n, 0);
  std::vector<Motion> motions{FitMotion(rest, frames, Members(labels, 1)[0])};
  std::vector<bool> alive{true};
  std::vector<int> dist(n, -1);
  int splits = 0;
  auto refine = [&](int rounds) {
    for (int round = 0; round < rounds; ++round) {
      labels = Flood(motions, alive, labels, rest, frames, neighbors);
      auto members = Members(labels, static_cast<int>(motions.size()));
      for (size_t p = 0; p < motions.size(); ++p) {
        if (!alive[p]) continue;
        if (static_cast<int>(members[p].size()) < min_size) {
          alive[p] = false;  // dissolved: its vertices go to its neighbours in the next flood
          continue;
        }
        motions[p] = FitMotion(rest, frames, members[p]);
      }
    }
  };
  auto num_alive = [&]() { return static_cast<int>(std::count(alive.begin(), alive.end(), true)); };
  int guard = 0;
  while (num_alive() < k_target && guard++ < 4 * k_target) {
    // Part with the worst rigid fit, and its worst vertex.
    auto members = Members(labels, static_cast<int>(motions.size()));
    int worst = -1, worst_vertex = -1;
    double worst_total = -1.0;
    for (size_t p = 0; p < motions.size(); ++p) {
      if (!alive[p] || static_cast<int>(members[p].size()) < 2 * min_size) continue;
      double total = 0.0, vmax = -1.0;
      int vbest = -1;
      for (int v : members[p]) {
        const double r = Residual(motions[p], rest, frames, v);
        total += r;
        if (r > vmax) {
          vmax = r;
          vbest = v;
        }
      }
      if (total > worst_total) {
        worst_total = total;
        worst = static_cast<int>(p);
        worst_vertex = vbest;
      }
    }
    if (worst < 0) break;  // nothing left to split
    // Geodesic ball around the worst vertex inside the part: a third of the part.
    std::vector<char> in_worst(n, 0);
    for (int v : members[worst]) in_worst[v] = 1;
    std::vector<int> ball;
    {
      std::deque<int> queue{worst_vertex};
      std::vector<char> seen(n, 0);
      seen[worst_vertex] = 1;
      const size_t target = std::max<size_t>(min_size, members[worst].size() / 3);
      while (!queue.empty() && ball.size() < target) {
        const int v = queue.front();
        queue.pop_front();
        ball.push_back(v);
        for (int u : neighbors[v])
          if (in_worst[u] && !seen[u]) {
            seen[u] = 1;
            queue.push_back(u);
          }
      }
    }
    const int new_part = static_cast<int>(motions.size());
    for (int v : ball) labels[v] = new_part;
    motions.push_back(FitMotion(rest, frames, ball));
    alive.push_back(true);
    std::vector<int> rest_of_worst;
    for (int v : members[worst])
      if (labels[v] == worst) rest_of_worst.push_back(v);
    if (!rest_of_worst.empty()) motions[worst] = FitMotion(rest, frames, rest_of_worst);
    ++splits;
    refine(options.rounds_per_split);
    ReportProgress(progress, 0.9 * num_alive() / k_target, "segmentation");
  }
  refine(options.final_rounds);
  // Compact labels of the surviving parts (ordered by first vertex for determinism).
  std::vector<int> remap(motions.size(), -1);
  int next = 0;
  for (int v = 0; v < n; ++v)
    if (remap[labels[v]] < 0) remap[labels[v]] = next++;
  for (int& l : labels) l = remap[l];
  Segmentation seg = SegmentationFromLabels(labels, neighbors, options.overlap_rings,
                                            options.min_overlap_vertices,
                                            options.max_overlap_rings);
  if (summary) {
    *summary = SegmentationSummary();
    summary->num_parts = seg.num_parts();
    const auto [per_coord, per_vertex] = RigidResidualPercent(rest, frames, seg.core);
    summary->rigid_rms_percent = per_coord;
    summary->rigid_vertex_rms_percent = per_vertex;
    for (const auto& c : seg.core) summary->core_sizes.push_back(static_cast<int>(c.size()));
    for (const auto& p : seg.parts) summary->part_sizes.push_back(static_cast<int>(p.size()));
    for (const auto& o : seg.overlaps) summary->overlap_sizes.push_back(static_cast<int>(o.size()));
    summary->splits = splits;
    summary->time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  ReportProgress(progress, 1.0, "segmentation");
  return seg;
}

}  // namespace meshsteer
