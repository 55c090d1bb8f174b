#include "transfer/skeleton.h"

#include <gtest/gtest.h>

#include "tests/testing/testing.h"
#include "transfer/backend_test_util.h"
#include "transfer/rigid_fit.h"

namespace meshsteer {
namespace {

TEST(SkeletonTest, ChainTreeAndJointsOfTheFinger) {
  const testing::Finger finger = testing::MakeFinger();
  const auto& seq = finger.sequence;
  const auto nb = VertexNeighbors(seq.topology, seq.num_vertices());
  SegmentationOptions options;
  options.num_parts = 3;
  const Segmentation seg = SegmentNearRigidParts(options, *seq.rest, seq.frames, nb);
  const VirtualSkeleton skel =
      BuildVirtualSkeleton(seg, FitPartMotions(*seq.rest, seq.frames, seg.parts), *seq.rest);
  ASSERT_EQ(skel.num_parts(), 3);
  EXPECT_EQ(skel.parent[skel.root], -1);
  EXPECT_EQ(skel.order.front(), skel.root);
  // A chain: exactly one part with two tree neighbours (the middle one).
  int leaves = 0;
  for (int p = 0; p < 3; ++p) leaves += skel.Hops(p, skel.root) >= 0;
  EXPECT_EQ(leaves, 3);
  int max_hops = 0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) max_hops = std::max(max_hops, skel.Hops(a, b));
  EXPECT_EQ(max_hops, 2);
  // Every non-root joint lies near one of the true joints (within the blend zone width).
  for (int p = 0; p < 3; ++p) {
    if (skel.parent[p] < 0) continue;
    const Eigen::Vector3d j = skel.joints_rest.col(p);
    const double d = std::min((j - finger.joints_rest.col(0)).norm(), (j - finger.joints_rest.col(1)).norm());
    EXPECT_LT(d, 0.06) << "joint of part " << p << " at " << j.transpose();
    EXPECT_LT(skel.joint_rms[p], 0.01);
  }
}

TEST(SkeletonTest, PathGoesThroughTheLowestCommonAncestor) {
  VirtualSkeleton s;
  s.root = 0;
  s.parent = {-1, 0, 1, 0, 3};
  EXPECT_EQ(s.Path(2, 4), (std::vector<int>{2, 1, 0, 3, 4}));
  EXPECT_EQ(s.Path(2, 2), (std::vector<int>{2}));
  EXPECT_EQ(s.Path(1, 2), (std::vector<int>{1, 2}));
  EXPECT_EQ(s.Hops(4, 2), 4);
}

}  // namespace
}  // namespace meshsteer
