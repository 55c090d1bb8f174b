#include "transfer/skeleton.h"

#include <algorithm>
#include <deque>
#include <numeric>

#include "core/error.h"

namespace meshsteer {

std::vector<int> VirtualSkeleton::Path(int a, int b) const {
  std::vector<int> up_a, up_b;
  for (int p = a; p >= 0; p = parent[p]) up_a.push_back(p);
  for (int p = b; p >= 0; p = parent[p]) up_b.push_back(p);
  // Strip the common ancestors except the lowest one.
  while (up_a.size() > 1 && up_b.size() > 1 && up_a[up_a.size() - 2] == up_b[up_b.size() - 2]) {
    up_a.pop_back();
    up_b.pop_back();
  }
  std::vector<int> path = up_a;  // a ... lca
  for (int i = static_cast<int>(up_b.size()) - 2; i >= 0; --i) path.push_back(up_b[i]);
  return path;
}

VirtualSkeleton BuildVirtualSkeleton(const Segmentation& seg,
                                     const std::vector<std::vector<Rigid3>>& motions,
                                     const Eigen::Matrix3Xd& rest, double regulariser) {
  const int k = seg.num_parts();
  MESHSTEER_CHECK(static_cast<int>(motions.size()) == k);
  VirtualSkeleton skel;
  skel.parent.assign(k, -1);
  skel.parent_pair.assign(k, -1);
  skel.joints_rest.setZero(3, k);
  skel.joint_rms.assign(k, 0.0);
  skel.root = 0;
  for (int p = 1; p < k; ++p)
    if (seg.core[p].size() > seg.core[skel.root].size()) skel.root = p;
  // Prim's maximum spanning tree over overlap sizes; components not reached hang off the root.
  std::vector<bool> in_tree(k, false);
  in_tree[skel.root] = true;
  skel.order = {skel.root};
  for (int added = 1; added < k; ++added) {
    int best_pair = -1;
    size_t best_size = 0;
    for (size_t e = 0; e < seg.adjacent_pairs.size(); ++e) {
      const auto [a, b] = seg.adjacent_pairs[e];
      if (in_tree[a] == in_tree[b]) continue;
      if (best_pair < 0 || seg.overlaps[e].size() > best_size) {
        best_pair = static_cast<int>(e);
        best_size = seg.overlaps[e].size();
      }
    }
    if (best_pair < 0) {
      for (int p = 0; p < k; ++p)
        if (!in_tree[p]) {
          in_tree[p] = true;
          skel.parent[p] = skel.root;
          skel.order.push_back(p);
          break;
        }
      continue;
    }
    const auto [a, b] = seg.adjacent_pairs[best_pair];
    const int child = in_tree[a] ? b : a;
    skel.parent[child] = in_tree[a] ? a : b;
    skel.parent_pair[child] = best_pair;
    in_tree[child] = true;
    skel.order.push_back(child);
  }
  // BFS order (parents first) for a stable traversal.
  {
    std::vector<int> bfs{skel.root};
    for (size_t i = 0; i < bfs.size(); ++i)
      for (int p : skel.order)
        if (skel.parent[p] == bfs[i]) bfs.push_back(p);
    skel.order = bfs;
  }
  // Joints.
  for (int p = 0; p < k; ++p) {
    const int q = skel.parent[p];
    std::vector<int> verts = q >= 0 && skel.parent_pair[p] >= 0 ? seg.overlaps[skel.parent_pair[p]]
                                                                 : seg.core[p];
    if (verts.empty()) verts = seg.core[p];
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int v : verts) c += rest.col(v);
    c /= std::max<size_t>(1, verts.size());
    if (q < 0) {
      skel.joints_rest.col(p) = c;
      continue;
    }
    const size_t f_count = motions[p].size();
    Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (size_t f = 0; f < f_count; ++f) {
      const Eigen::Matrix3d dr = motions[p][f].rotation.toRotationMatrix() -
                                 motions[q][f].rotation.toRotationMatrix();
      const Eigen::Vector3d dt = motions[p][f].translation - motions[q][f].translation;
      a += dr.transpose() * dr;
      rhs -= dr.transpose() * dt;
    }
    const double eps = regulariser * std::max(a.trace() / 3.0, 1e-12);
    const Eigen::Vector3d joint = (a + eps * Eigen::Matrix3d::Identity()).ldlt().solve(rhs + eps * c);
    skel.joints_rest.col(p) = joint;
    double sse = 0.0;
    for (size_t f = 0; f < f_count; ++f)
      sse += (motions[p][f] * joint - motions[q][f] * joint).squaredNorm();
    skel.joint_rms[p] = std::sqrt(sse / std::max<size_t>(1, f_count));
  }
  return skel;
}

}  // namespace meshsteer
