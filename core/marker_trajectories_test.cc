#include "core/marker_trajectories.h"

#include <gtest/gtest.h>

#include <cmath>

namespace meshsteer {
namespace {

TEST(MarkerTrajectories, StartsMissingNeverZero) {
  MarkerTrajectories t({"a", "b"}, 3, 100.0);
  EXPECT_EQ(t.num_frames(), 3);
  EXPECT_EQ(t.num_markers(), 2);
  EXPECT_EQ(t.CountValid(), 0);
  EXPECT_FALSE(t.valid(1, 1));
  EXPECT_TRUE(std::isnan(t.position(1, 1)[0]));
  EXPECT_DOUBLE_EQ(t.timestamp_s(2), 0.02);
}

TEST(MarkerTrajectories, SetAndMissing) {
  MarkerTrajectories t({"a", "b"}, 2, 50.0);
  t.Set(0, 1, Eigen::Vector3d(1, 2, 3));
  EXPECT_TRUE(t.valid(0, 1));
  EXPECT_EQ(t.position(0, 1), Eigen::Vector3d(1, 2, 3));
  t.Set(1, 0, Eigen::Vector3d(1, NAN, 3));  // non-finite marks missing
  EXPECT_FALSE(t.valid(1, 0));
  t.SetMissing(0, 1);
  EXPECT_FALSE(t.valid(0, 1));
  EXPECT_EQ(t.CountValid(), 0);
  EXPECT_EQ(*t.FindMarker("b"), 1);
  EXPECT_FALSE(t.FindMarker("c").has_value());
}

TEST(MarkerTrajectories, TimestampsUniformOrNot) {
  MarkerTrajectories t({"a"}, 3, 0.0);
  t.SetTimestamps({0.0, 0.5, 1.0});
  EXPECT_DOUBLE_EQ(t.rate_hz(), 2.0);
  t.SetTimestamps({0.0, 0.5, 1.5});
  EXPECT_DOUBLE_EQ(t.rate_hz(), 0.0);
  EXPECT_DOUBLE_EQ(t.timestamp_s(2), 1.5);
}

TEST(MarkerTrajectories, FrameMatrixAndSubFrames) {
  MarkerTrajectories t({"a", "b"}, 4, 10.0);
  for (int f = 0; f < 4; ++f) t.Set(f, 0, Eigen::Vector3d(f, 0, 0));
  const Eigen::Matrix3Xd frame2 = t.Frame(2);
  EXPECT_EQ(frame2.cols(), 2);
  EXPECT_EQ(frame2(0, 0), 2.0);
  EXPECT_TRUE(std::isnan(frame2(0, 1)));
  const MarkerTrajectories sub = t.SubFrames(1, 3);
  EXPECT_EQ(sub.num_frames(), 2);
  EXPECT_EQ(sub.position(0, 0)[0], 1.0);
  EXPECT_DOUBLE_EQ(sub.timestamp_s(0), 0.1);
  EXPECT_DOUBLE_EQ(sub.rate_hz(), 10.0);
}

TEST(MarkerTrajectories, AppendMarkersKeepsValues) {
  MarkerTrajectories a({"a"}, 2, 10.0), b({"b", "c"}, 2, 10.0);
  a.Set(1, 0, Eigen::Vector3d(1, 1, 1));
  b.Set(0, 1, Eigen::Vector3d(2, 2, 2));
  a.AppendMarkers(b);
  EXPECT_EQ(a.num_markers(), 3);
  EXPECT_EQ(a.position(1, 0), Eigen::Vector3d(1, 1, 1));
  EXPECT_EQ(a.position(0, 2), Eigen::Vector3d(2, 2, 2));
  EXPECT_EQ(a.CountValid(), 2);
}

TEST(MarkerTrajectories, MaxAbsDifferenceSeesMaskAndValues) {
  MarkerTrajectories a({"a"}, 2, 10.0);
  a.Set(0, 0, Eigen::Vector3d(1, 2, 3));
  MarkerTrajectories b = a;
  EXPECT_EQ(MaxAbsDifference(a, b), 0.0);
  b.Set(0, 0, Eigen::Vector3d(1, 2, 3.5));
  EXPECT_DOUBLE_EQ(MaxAbsDifference(a, b), 0.5);
  b.Set(1, 0, Eigen::Vector3d(0, 0, 0));
  EXPECT_TRUE(std::isinf(MaxAbsDifference(a, b)));
}

}  // namespace
}  // namespace meshsteer
