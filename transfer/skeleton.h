// Stage B (paper 4.1): the virtual skeleton H = (parts, adjacency) with virtual joints.
//
// Tree: maximum spanning tree of the part-adjacency graph weighted by overlap size, rooted at
// the largest part. Joint of a tree edge (a, b): least-squares pivot of the two parts' motions,
// argmin_p sum_f |T_a,f p - T_b,f p|^2 + eps |p - c_ab|^2 (c_ab = barycentre of the overlap,
// the paper's choice, as regulariser; p in rest coordinates).
#ifndef MESHSTEER_TRANSFER_SKELETON_H_
#define MESHSTEER_TRANSFER_SKELETON_H_

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/rigid3.h"
#include "transfer/segmentation.h"

namespace meshsteer {

struct VirtualSkeleton {
  int root = 0;
  std::vector<int> parent;        // K: parent part, -1 for the root
  std::vector<int> order;         // K: parts, parents before children (BFS from the root)
  std::vector<int> parent_pair;   // K: index into Segmentation::adjacent_pairs of the edge to
                                  //    the parent, -1 for the root
  Eigen::Matrix3Xd joints_rest;   // 3 x K: joint to the parent, rest coordinates (root: its
                                  //    overlap-free centroid)
  std::vector<double> joint_rms;  // K: RMS over frames of |T_a p - T_b p| (mesh units)

  int num_parts() const { return static_cast<int>(parent.size()); }
  // Parts on the tree path from a to b, both included.
  std::vector<int> Path(int a, int b) const;
  // Number of tree edges between a and b.
  int Hops(int a, int b) const { return static_cast<int>(Path(a, b).size()) - 1; }
};

// motions[p][f] = frame_from_rest of part p (FitPartMotions); rest 3 x N.
VirtualSkeleton BuildVirtualSkeleton(const Segmentation& segmentation,
                                     const std::vector<std::vector<Rigid3>>& motions,
                                     const Eigen::Matrix3Xd& rest, double regulariser = 0.05);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_SKELETON_H_
