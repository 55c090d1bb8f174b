#include "samples/creatures/gait.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "core/error.h"
#include "samples/creatures/creatures_test_util.h"

namespace meshsteer::creatures {
namespace {

struct GaitCase {
  CreatureKind kind;
  GaitStyle style;
};

class GaitTest : public ::testing::TestWithParam<GaitCase> {
 protected:
  const Creature& creature() const { return testing::DefaultCreature(GetParam().kind); }
  GaitOptions options() const {
    GaitOptions o = GaitOptions::ForStyle(GetParam().style, GetParam().kind);
    o.num_frames = 90;
    return o;
  }
};

// Lowest vertex of each leg's foot part, per frame.
std::vector<std::vector<double>> FootHeights(const Creature& c, const std::vector<Pose>& poses) {
  const std::vector<std::vector<int>> parts = PartVertices(c);
  std::vector<std::vector<double>> heights;
  for (const Pose& pose : poses) {
    const Eigen::Matrix3Xd x = PoseVertices(c, pose);
    std::vector<double> h;
    for (const Limb& leg : c.legs) {
      double lowest = 1e9;
      for (int v : parts[leg.joints.back()]) lowest = std::min(lowest, x(1, v));
      h.push_back(lowest);
    }
    heights.push_back(h);
  }
  return heights;
}

TEST_P(GaitTest, FeetTouchTheGroundInStanceAndLiftInSwing) {
  GaitSummary summary;
  const std::vector<Pose> poses = GenerateGait(creature(), options(), &summary);
  ASSERT_EQ(poses.size(), 90u);
  std::cout << creature().name << " " << GaitStyleName(GetParam().style) << ": stride "
            << summary.stride_length_m << " m, crouch " << summary.crouch_m
            << " m, max foot error " << 1000.0 * summary.max_foot_error_m << " mm" << std::endl;
  EXPECT_LT(summary.max_foot_error_m, 0.01);
  const auto heights = FootHeights(creature(), poses);
  double worst_stance = 0.0, highest_swing = 0.0;
  for (size_t f = 0; f < poses.size(); ++f) {
    for (size_t i = 0; i < creature().legs.size(); ++i) {
      if (summary.stance[f][i]) {
        worst_stance = std::max(worst_stance, std::abs(heights[f][i]));
      } else {
        highest_swing = std::max(highest_swing, heights[f][i]);
      }
    }
  }
  std::cout << "  worst stance foot height " << 1000.0 * worst_stance << " mm, highest swing "
            << highest_swing << " m" << std::endl;
  // Stance: the lowest foot vertex within 1 cm of the ground (the foot is level; the error
  // comes from the leg IK's sideways approximation and skin blending at the fetlock/ankle).
  EXPECT_LT(worst_stance, 0.01);
  EXPECT_GT(highest_swing, 0.5 * options().swing_height_m);
}

TEST_P(GaitTest, MovesAtTheRequestedSpeed) {
  const GaitOptions o = options();
  const std::vector<Pose> poses = GenerateGait(creature(), o);
  double path = 0.0;
  for (size_t f = 1; f < poses.size(); ++f) {
    Eigen::Vector3d d = poses[f].world_from_root.translation - poses[f - 1].world_from_root.translation;
    d.y() = 0.0;
    path += d.norm();
  }
  const double speed = path / ((poses.size() - 1) / o.rate_hz);
  EXPECT_NEAR(speed, o.speed_mps, 0.01 * o.speed_mps);
  // Forward = the heading's +z.
  const Eigen::Vector3d forward = poses[0].world_from_root.rotation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d step = poses[1].world_from_root.translation - poses[0].world_from_root.translation;
  EXPECT_GT(forward.dot(step), 0.0);
}

TEST_P(GaitTest, IsPeriodicWithTheStrideFrequency) {
  GaitOptions o = options();
  o.stride_frequency_hz = 1.0;  // 30 frames per cycle at 30 Hz
  o.turn_rate_rad_per_s = 0.0;
  o.num_frames = 45;
  const std::vector<Pose> poses = GenerateGait(creature(), o);
  const Eigen::Vector3d shift(0.0, 0.0, o.stride_length_m());
  for (int f = 0; f + 30 < o.num_frames; f += 5) {
    const Eigen::Matrix3Xd a = PoseVertices(creature(), poses[f]);
    const Eigen::Matrix3Xd b = PoseVertices(creature(), poses[f + 30]);
    EXPECT_LT(((b.colwise() - shift) - a).cwiseAbs().maxCoeff(), 1e-9) << "frame " << f;
  }
  // Not periodic at half the cycle.
  const Eigen::Matrix3Xd a = PoseVertices(creature(), poses[0]);
  const Eigen::Matrix3Xd h = PoseVertices(creature(), poses[15]);
  EXPECT_GT(((h.colwise() - 0.5 * shift) - a).cwiseAbs().maxCoeff(), 0.01);
}

TEST_P(GaitTest, IsDeterministic) {
  const std::vector<Pose> a = GenerateGait(creature(), options());
  const std::vector<Pose> b = GenerateGait(creature(), options());
  for (size_t f = 0; f < a.size(); f += 7) {
    EXPECT_EQ((PoseVertices(creature(), a[f]) - PoseVertices(creature(), b[f])).cwiseAbs().maxCoeff(),
              0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Styles, GaitTest,
    ::testing::Values(GaitCase{CreatureKind::kQuadruped, GaitStyle::kWalk},
                      GaitCase{CreatureKind::kQuadruped, GaitStyle::kTrot},
                      GaitCase{CreatureKind::kQuadruped, GaitStyle::kGallop},
                      GaitCase{CreatureKind::kBiped, GaitStyle::kWalk},
                      GaitCase{CreatureKind::kBiped, GaitStyle::kRun},
                      GaitCase{CreatureKind::kBiped, GaitStyle::kCurvedWalk}),
    [](const auto& info) {
      std::string name = (info.param.kind == CreatureKind::kQuadruped ? "Quadruped_" : "Biped_") +
                         GaitStyleName(info.param.style);
      for (char& ch : name) {
        if (ch == ' ') ch = '_';
      }
      return name;
    });

// Fraction of frames in which two legs are both in stance or both in swing.
double Agreement(const GaitSummary& s, int a, int b) {
  int same = 0;
  for (const auto& frame : s.stance) same += frame[a] == frame[b];
  return static_cast<double>(same) / s.stance.size();
}

TEST(Gait, TrotAndGallopFootfallPatternsDiffer) {
  const Creature& horse = testing::DefaultQuadruped();
  GaitSummary trot, gallop;
  GenerateGait(horse, GaitOptions::ForStyle(GaitStyle::kTrot, CreatureKind::kQuadruped), &trot);
  GenerateGait(horse, GaitOptions::ForStyle(GaitStyle::kGallop, CreatureKind::kQuadruped), &gallop);
  enum { kFl, kFr, kHl, kHr };
  // Trot: diagonal pairs move together, lateral pairs do not.
  EXPECT_EQ(Agreement(trot, kFl, kHr), 1.0);
  EXPECT_EQ(Agreement(trot, kFr, kHl), 1.0);
  EXPECT_LT(Agreement(trot, kFl, kFr), 0.5);
  // Gallop: no diagonal pair in phase; the hind pair and the fore pair each land close together;
  // a suspension phase with no foot on the ground.
  EXPECT_LT(Agreement(gallop, kFl, kHr), 0.8);
  EXPECT_GT(Agreement(gallop, kHl, kHr), 0.6);
  EXPECT_GT(Agreement(gallop, kFl, kFr), 0.6);
  int airborne = 0;
  for (const auto& frame : gallop.stance) {
    airborne += !(frame[0] || frame[1] || frame[2] || frame[3]);
  }
  EXPECT_GT(airborne, 0);
  // Walk: always at least two feet down.
  GaitSummary walk;
  GenerateGait(horse, GaitOptions::ForStyle(GaitStyle::kWalk, CreatureKind::kQuadruped), &walk);
  for (const auto& frame : walk.stance) {
    EXPECT_GE(frame[0] + frame[1] + frame[2] + frame[3], 2);
  }
}

TEST(Gait, CurvedWalkTurns) {
  const Creature& biped = testing::DefaultBiped();
  GaitOptions o = GaitOptions::ForStyle(GaitStyle::kCurvedWalk, CreatureKind::kBiped);
  o.num_frames = 91;
  const std::vector<Pose> poses = GenerateGait(biped, o);
  const double yaw = Eigen::AngleAxisd(poses.back().world_from_root.rotation).angle();
  EXPECT_NEAR(yaw, o.turn_rate_rad_per_s * 3.0, 1e-6);
  EXPECT_GT(poses.back().world_from_root.translation.x(), 0.1);  // turned towards +x
}

TEST(GaitOptions, CheckRejectsImpossibleValues) {
  EXPECT_NO_THROW(GaitOptions().Check());
  GaitOptions o;
  o.speed_mps = -1.0;
  EXPECT_THROW(o.Check(), InputError);
  o = GaitOptions();
  o.duty_factor = 1.2;
  EXPECT_THROW(o.Check(), InputError);
  o = GaitOptions();
  o.rate_hz = 0.0;
  EXPECT_THROW(o.Check(), InputError);
  o = GaitOptions();
  o.leg_phases = {0.0, 1.5};
  EXPECT_THROW(o.Check(), InputError);
  EXPECT_THROW(GaitOptions::ForStyle(GaitStyle::kGallop, CreatureKind::kBiped), InputError);
  EXPECT_THROW(GaitOptions::ForStyle(GaitStyle::kRun, CreatureKind::kQuadruped), InputError);
  // Four phases for a biped.
  EXPECT_THROW(GenerateGait(testing::DefaultBiped(), GaitOptions()), InputError);
  try {
    o = GaitOptions();
    o.duty_factor = 1.2;
    o.Check();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("duty_factor"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace meshsteer::creatures
