// Stage A (paper 4.5): segmentation of a mesh sequence into nearly rigid, connected parts with
// overlaps between adjacent parts.
//
// Method (METHOD.md, A): rigid clustering in the style of Dem Bones: start with one part; split
// the part with the worst rigid fit (seed at its worst vertex, a geodesic ball around it becomes
// the new part); after every split, rounds of (per-part, per-frame Kabsch fit from the rest
// pose) + (relabel by a watershed flood over mesh adjacency: each vertex goes to the adjacent
// part whose motion reproduces its trajectory best), so every part stays connected. Then each
// part is extended by `overlap_rings` edge rings; adjacent pairs sharing fewer than
// `min_overlap_vertices` get a wider band (up to `max_overlap_rings`).
#ifndef MESHSTEER_TRANSFER_SEGMENTATION_H_
#define MESHSTEER_TRANSFER_SEGMENTATION_H_

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/rigid3.h"
#include "transfer/progress.h"

namespace meshsteer {

struct SegmentationOptions {
  int num_parts = 16;              // K; measured knee on the Sumner horse (docs/transfer.md)
  int rounds_per_split = 3;        // fit + relabel rounds after each split
  int final_rounds = 10;           // rounds after the last split
  int overlap_rings = 2;           // edge rings each part grows into its neighbours
  int min_overlap_vertices = 30;   // per adjacent pair (a well-conditioned rigid fit)
  int max_overlap_rings = 8;
  // Parts smaller than this are dissolved and re-split elsewhere; 0 = max(8, N / (40 K)).
  int min_part_vertices = 0;

  std::string Check() const;  // empty if valid
};

struct Segmentation {
  std::vector<int> labels;               // N: the disjoint part of each vertex
  std::vector<std::vector<int>> core;    // K: sorted vertices with that label
  std::vector<std::vector<int>> parts;   // K: sorted vertices of the part with its overlaps
  // Adjacent pairs (a < b: some mesh edge joins core a and core b) and their shared vertices
  // (parts[a] intersected with parts[b], sorted), one entry per pair.
  std::vector<std::pair<int, int>> adjacent_pairs;
  std::vector<std::vector<int>> overlaps;

  int num_parts() const { return static_cast<int>(core.size()); }
};

struct SegmentationSummary {
  int num_parts = 0;
  // Rigid residual of the disjoint parts (each vertex moved by its part's per-frame Kabsch fit
  // from the rest pose), over all vertices and frames, as % of the rest bounding-box diagonal:
  // per coordinate (like RMS%) and per vertex (RMS of the distance = sqrt(3) x per coordinate).
  double rigid_rms_percent = 0.0;
  double rigid_vertex_rms_percent = 0.0;
  std::vector<int> core_sizes;
  std::vector<int> part_sizes;
  std::vector<int> overlap_sizes;  // per adjacent pair
  int splits = 0;
  double time_s = 0.0;
};

// Per-part, per-frame rigid fits from rest to frame: result[p][f] = frame_from_rest of part p
// fitted on `vertex_sets[p]`.
std::vector<std::vector<Rigid3>> FitPartMotions(const Eigen::Matrix3Xd& rest,
                                                const std::vector<Eigen::Matrix3Xd>& frames,
                                                const std::vector<std::vector<int>>& vertex_sets);

// Segments the motion frames (each 3 x N, same N as `rest`) of a mesh with vertex adjacency
// `neighbors` (size N, VertexNeighbors). Throws InputError if the options are invalid, there
// are fewer than 2 frames, fewer vertices than 4 K, or the sequence does not move.
Segmentation SegmentNearRigidParts(const SegmentationOptions& options,
                                   const Eigen::Matrix3Xd& rest,
                                   const std::vector<Eigen::Matrix3Xd>& frames,
                                   const std::vector<std::vector<int>>& neighbors,
                                   SegmentationSummary* summary = nullptr,
                                   const ProgressCallback& progress = {});

// Builds core/parts/adjacency/overlaps from disjoint labels (values 0..K-1, every label used).
Segmentation SegmentationFromLabels(const std::vector<int>& labels,
                                    const std::vector<std::vector<int>>& neighbors,
                                    int overlap_rings, int min_overlap_vertices,
                                    int max_overlap_rings);

// Rigid residual of disjoint labels as in SegmentationSummary: {per coordinate, per vertex} %.
std::pair<double, double> RigidResidualPercent(const Eigen::Matrix3Xd& rest,
                                               const std::vector<Eigen::Matrix3Xd>& frames,
                                               const std::vector<std::vector<int>>& core);

}  // namespace meshsteer

#endif  // MESHSTEER_TRANSFER_SEGMENTATION_H_
