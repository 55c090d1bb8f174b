#include "transfer/segmentation.h"

#include <deque>
#include <map>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/testing/testing.h"
#include "transfer/backend_test_util.h"
#include "transfer/rigid_fit.h"

namespace meshsteer {
namespace {

bool Connected(const std::vector<int>& verts, const std::vector<std::vector<int>>& nb) {
  if (verts.empty()) return false;
  std::vector<char> in(nb.size(), 0), seen(nb.size(), 0);
  for (int v : verts) in[v] = 1;
  std::deque<int> q{verts[0]};
  seen[verts[0]] = 1;
  size_t count = 0;
  while (!q.empty()) {
    const int v = q.front();
    q.pop_front();
    ++count;
    for (int u : nb[v])
      if (in[u] && !seen[u]) {
        seen[u] = 1;
        q.push_back(u);
      }
  }
  return count == verts.size();
}

TEST(SegmentationTest, FindsTheRigidSegmentsOfTheFinger) {
  const testing::Finger finger = testing::MakeFinger();
  const auto& seq = finger.sequence;
  const auto nb = VertexNeighbors(seq.topology, seq.num_vertices());
  SegmentationOptions options;
  options.num_parts = 3;
  SegmentationSummary summary;
  const Segmentation seg = SegmentNearRigidParts(options, *seq.rest, seq.frames, nb, &summary);
  ASSERT_EQ(seg.num_parts(), 3);
  // Agreement with the true segments up to a permutation of labels.
  std::map<std::pair<int, int>, int> counts;
  for (int v = 0; v < seq.num_vertices(); ++v) ++counts[{seg.labels[v], finger.true_labels[v]}];
  int agree = 0;
  for (int p = 0; p < 3; ++p) {
    int best = 0;
    for (int t = 0; t < 3; ++t) best = std::max(best, counts[{p, t}]);
    agree += best;
  }
  EXPECT_GT(agree, 0.95 * seq.num_vertices());
  // Connected parts, overlaps of at least the minimum size, a small rigid residual (the blend
  // zones are the only non-rigid vertices).
  for (int p = 0; p < 3; ++p) EXPECT_TRUE(Connected(seg.core[p], nb)) << "part " << p;
  ASSERT_EQ(seg.adjacent_pairs.size(), 2u);
  for (const auto& o : seg.overlaps) EXPECT_GE(static_cast<int>(o.size()), options.min_overlap_vertices);
  EXPECT_LT(summary.rigid_rms_percent, 0.3);
  for (int v = 0; v < seq.num_vertices(); ++v)
    EXPECT_TRUE(std::binary_search(seg.parts[seg.labels[v]].begin(), seg.parts[seg.labels[v]].end(), v));
}

TEST(SegmentationTest, MorePartsLowerTheResidual) {
  const testing::Finger finger = testing::MakeFinger();
  const auto& seq = finger.sequence;
  const auto nb = VertexNeighbors(seq.topology, seq.num_vertices());
  double previous = 1e9;
  for (int k : {1, 2, 3}) {
    SegmentationOptions options;
    options.num_parts = k;
    SegmentationSummary summary;
    SegmentNearRigidParts(options, *seq.rest, seq.frames, nb, &summary);
    EXPECT_LT(summary.rigid_rms_percent, previous) << "K = " << k;
    previous = summary.rigid_rms_percent;
  }
}

TEST(SegmentationTest, BadInputIsAnInputError) {
  testing::Finger finger = testing::MakeFinger(6);
  auto& seq = finger.sequence;
  const auto nb = VertexNeighbors(seq.topology, seq.num_vertices());
  SegmentationOptions options;
  options.num_parts = 3;
  std::vector<Eigen::Matrix3Xd> still(4, *seq.rest);
  EXPECT_THROW(SegmentNearRigidParts(options, *seq.rest, still, nb), InputError);
  EXPECT_THROW(SegmentNearRigidParts(options, *seq.rest, {seq.frames[0]}, nb), InputError);
  options.num_parts = 0;
  EXPECT_THROW(SegmentNearRigidParts(options, *seq.rest, seq.frames, nb), InputError);
  options.num_parts = seq.num_vertices();
  EXPECT_THROW(SegmentNearRigidParts(options, *seq.rest, seq.frames, nb), InputError);
}

}  // namespace
}  // namespace meshsteer
