#include "samples/builtin/sample_data.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <map>
#include <utility>

#include "core/error.h"

namespace meshsteer {
namespace {

TEST(SampleTube, IsAClosedManifoldWithConsistentOrientation) {
  const MeshSequence tube = MakeSampleTube();
  ValidateMeshSequence(tube, "tube");
  // Every directed edge appears once and its reverse once: closed and consistently oriented.
  std::map<std::pair<int, int>, int> directed;
  const Eigen::Matrix3Xi tri = tube.topology.Triangles();
  for (int t = 0; t < tri.cols(); ++t) {
    for (int k = 0; k < 3; ++k) ++directed[{tri(k, t), tri((k + 1) % 3, t)}];
  }
  for (const auto& [edge, count] : directed) {
    EXPECT_EQ(count, 1);
    EXPECT_EQ(directed.count({edge.second, edge.first}), 1u);
  }
  // Positive signed volume: outward normals.
  const Eigen::Matrix3Xd& x = tube.frames[0];
  double volume = 0;
  for (int t = 0; t < tri.cols(); ++t) {
    volume += x.col(tri(0, t)).dot(x.col(tri(1, t)).cross(x.col(tri(2, t)))) / 6;
  }
  // A 24-sided prism holds 1.1 % less than the cylinder.
  EXPECT_NEAR(volume, M_PI * 0.06 * 0.06 * 1.0, 0.02 * M_PI * 0.06 * 0.06);
}

TEST(SampleTube, BendsAndKeepsLength) {
  const SampleTubeOptions o;
  const MeshSequence tube = MakeSampleTube(o);
  EXPECT_EQ(tube.num_frames(), o.num_frames);
  const MarkerTrajectories m = SampleTubeMarkers(tube);
  // Frame 0 is straight: the tip straight above the base.
  EXPECT_NEAR((m.position(0, 4) - m.position(0, 0)).y(), o.length_m, 1e-9);
  // A quarter cycle later it bends towards +z; the centre line keeps its arc length, so the
  // chord is shorter than the length.
  const int q = o.num_frames / 4;
  EXPECT_GT((m.position(q, 4) - m.position(q, 0)).z(), 0.3);
  EXPECT_LT((m.position(q, 4) - m.position(q, 0)).norm(), o.length_m);
}

TEST(SampleTube, RejectsBadOptions) {
  SampleTubeOptions o;
  o.segments = 2;
  EXPECT_THROW(MakeSampleTube(o), InputError);
}

}  // namespace
}  // namespace meshsteer
