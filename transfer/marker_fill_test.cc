// Filling hidden markers for synthesis, on ground truth: markers on a rigid body that turns and
// moves, and a second body moving otherwise; hidden values must come back exactly where the
// body carried them, and be held where too few neighbours are seen.
#include "transfer/marker_fill.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <random>

#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

// Markers 0-4 on a body turning about y and moving along x; markers 5-7 on a second body 3 m
// away that only moves up. The layout is frame 0.
struct Scene {
  MarkerTrajectories truth{{"a", "b", "c", "d", "e", "p", "q", "r"}, 40, 30.0};
  Eigen::Matrix3Xd layout;
  Scene() {
    const Eigen::Matrix3Xd body = (Eigen::Matrix3Xd(3, 5) << 0, 0.3, 0.1, -0.2, 0.25,  //
                                   1, 1.2, 0.8, 1.1, 0.9,                           //
                                   0, 0.1, 0.3, -0.1, -0.25)
                                      .finished();
    for (int f = 0; f < truth.num_frames(); ++f) {
      const double t = f / 30.0;
      const Eigen::Matrix3d r = Eigen::AngleAxisd(1.5 * t, Eigen::Vector3d::UnitY()).toRotationMatrix();
      for (int k = 0; k < 5; ++k) truth.Set(f, k, r * body.col(k) + Eigen::Vector3d(2.0 * t, 0, 0));
      for (int k = 5; k < 8; ++k) truth.Set(f, k, Eigen::Vector3d(3.0 + 0.2 * k, 1.0 + t, 0.1 * k));
    }
    layout.resize(3, 8);
    for (int k = 0; k < 8; ++k) layout.col(k) = truth.position(0, k);
  }
};

const std::vector<int> kColumns = {0, 1, 2, 3, 4, 5, 6, 7};
const std::vector<std::string> kNames = {"a", "b", "c", "d", "e", "p", "q", "r"};

TEST(MarkerFill, HiddenMarkerMovesWithItsRigidNeighbours) {
  Scene s;
  MarkerTrajectories seen = s.truth;
  for (int f = 5; f < 30; ++f) seen.SetMissing(f, 2);  // c hidden for 25 frames
  for (int f = 0; f < 4; ++f) seen.SetMissing(f, 4);   // e hidden at the start
  MarkerFillReport report;
  const std::vector<Eigen::Matrix3Xd> filled =
      FillMissingMarkers(seen, kColumns, kNames, s.layout, MarkerFillOptions(), &report);
  double worst = 0, held_worst = 0;
  for (int f = 0; f < 40; ++f)
    for (int k = 0; k < 8; ++k) {
      worst = std::max(worst, (filled[f].col(k) - s.truth.position(f, k)).norm());
    }
  // Holding c at frame 4 would be this far off at frame 29:
  held_worst = (s.truth.position(4, 2) - s.truth.position(29, 2)).norm();
  std::printf("moved %ld, held %ld, worst error %.2e m (holding: %.3f m)\n", report.moved, report.held,
              worst, held_worst);
  EXPECT_EQ(report.moved, 25 + 4);
  EXPECT_EQ(report.held, 0);
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(held_worst, 0.5);
  ASSERT_EQ(report.frames.size(), 29u);
  EXPECT_EQ(report.frames.front(), 0);
  EXPECT_EQ(report.frames.back(), 29);
}

TEST(MarkerFill, TooFewNeighboursSeenHoldsTheNearestValue) {
  Scene s;
  MarkerTrajectories seen = s.truth;
  // b hidden in frames 10-12 while c, d and e are hidden too: two neighbours (a and a far
  // marker) are not enough, so b is held at its nearest seen value.
  for (int f = 10; f <= 12; ++f)
    for (int k : {1, 2, 3, 4}) seen.SetMissing(f, k);
  for (int k : {5, 6, 7})
    for (int f = 10; f <= 12; ++f) seen.SetMissing(f, k);
  MarkerFillReport report;
  const std::vector<Eigen::Matrix3Xd> filled =
      FillMissingMarkers(seen, kColumns, kNames, s.layout, MarkerFillOptions(), &report);
  EXPECT_EQ(report.moved, 0);
  EXPECT_EQ(report.held, 3 * 7);
  EXPECT_EQ((filled[10].col(1) - s.truth.position(9, 1)).norm(), 0.0);   // nearest: frame 9
  EXPECT_EQ((filled[12].col(1) - s.truth.position(13, 1)).norm(), 0.0);  // nearest: frame 13
}

TEST(MarkerFill, MarkerNeverSeenIsAClearError) {
  Scene s;
  MarkerTrajectories seen = s.truth;
  for (int f = 0; f < 40; ++f) seen.SetMissing(f, 6);
  const std::string message = testing::InputErrorMessage(
      [&] { FillMissingMarkers(seen, kColumns, kNames, s.layout, MarkerFillOptions(), nullptr); });
  EXPECT_NE(message.find("marker 'q'"), std::string::npos) << message;
  EXPECT_NE(message.find("no valid value in any frame"), std::string::npos) << message;
}

// One frame at a time (live fills only the newest frame of its window) gives exactly the values
// and counts of filling the whole sequence, on noisy markers with random gaps.
TEST(MarkerFill, OneFrameEqualsTheWholeSequenceFill) {
  Scene s;
  MarkerTrajectories seen = s.truth;
  std::mt19937 rng(testing::TestSeed());
  std::normal_distribution<double> noise(0.0, 0.002);
  std::bernoulli_distribution hidden(0.3);
  for (int f = 0; f < 40; ++f)
    for (int k = 0; k < 8; ++k) {
      if (f > 0 && hidden(rng)) {
        seen.SetMissing(f, k);
      } else {
        seen.Set(f, k, s.truth.position(f, k) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
      }
    }
  MarkerFillReport all;
  const std::vector<Eigen::Matrix3Xd> filled =
      FillMissingMarkers(seen, kColumns, kNames, s.layout, MarkerFillOptions(), &all);
  long moved = 0, held = 0;
  std::vector<int> frames;
  for (int f = 0; f < 40; ++f) {
    MarkerFillReport one;
    const Eigen::Matrix3Xd frame =
        FillMissingMarkersInFrame(seen, kColumns, kNames, s.layout, MarkerFillOptions(), f, &one);
    EXPECT_EQ((frame - filled[f]).norm(), 0.0) << "frame " << f;
    moved += one.moved;
    held += one.held;
    frames.insert(frames.end(), one.frames.begin(), one.frames.end());
  }
  std::printf("%ld moved, %ld held over 40 frames\n", all.moved, all.held);
  EXPECT_GT(all.moved, 40);
  EXPECT_EQ(moved, all.moved);
  EXPECT_EQ(held, all.held);
  EXPECT_EQ(frames, all.frames);
}

}  // namespace
}  // namespace meshsteer
