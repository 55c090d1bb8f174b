#include "samples/creatures/markers.h"

#include <gtest/gtest.h>

#include <set>

#include "core/error.h"
#include "samples/creatures/creatures_test_util.h"
#include "samples/creatures/gait.h"

namespace meshsteer::creatures {
namespace {

TEST(Markers, DefaultNames) {
  const Creature& horse = testing::DefaultQuadruped();
  const std::vector<std::string> expected = {"head",    "withers", "sacrum", "hoof_fl",
                                             "hoof_fr", "hoof_hl", "hoof_hr"};
  EXPECT_EQ(horse.default_marker_names, expected);
  const Creature& biped = testing::DefaultBiped();
  for (const char* name : {"head", "sternum", "pelvis", "hand_l", "hand_r", "knee_l", "knee_r",
                           "foot_l", "foot_r"}) {
    EXPECT_EQ(biped.marker_vertices.count(name), 1u) << name;
  }
  // Markers sit on the right parts of the body.
  const Skeleton& sk = horse.skeleton;
  EXPECT_EQ(horse.part_labels[horse.MarkerVertex("hoof_fl")], sk.JointIndex("fl_hoof"));
  EXPECT_EQ(horse.part_labels[horse.MarkerVertex("head")], sk.JointIndex("head"));
  EXPECT_GT(horse.rest_vertices_m(0, horse.MarkerVertex("hoof_fl")), 0.0);  // left = +x
  EXPECT_LT(horse.rest_vertices_m(0, horse.MarkerVertex("hoof_fr")), 0.0);
  EXPECT_EQ(biped.part_labels[biped.MarkerVertex("hand_l")], biped.skeleton.JointIndex("hand_l"));
}

TEST(Markers, FollowTheirVerticesAndSitOffTheSkin) {
  const Creature& horse = testing::DefaultQuadruped();
  GaitOptions gait = GaitOptions::ForStyle(GaitStyle::kGallop, CreatureKind::kQuadruped);
  gait.num_frames = 12;
  const std::vector<Pose> poses = GenerateGait(horse, gait);
  MarkerOptions options;
  options.rate_hz = gait.rate_hz;
  const MarkerTrajectories on_skin = SampleMarkers(horse, poses, options);
  ASSERT_EQ(on_skin.num_frames(), 12);
  ASSERT_EQ(on_skin.num_markers(), 7);
  EXPECT_EQ(on_skin.rate_hz(), 30.0);
  for (int f = 0; f < 12; ++f) {
    const Eigen::Matrix3Xd x = PoseVertices(horse, poses[f]);
    for (int m = 0; m < 7; ++m) {
      ASSERT_TRUE(on_skin.valid(f, m));
      EXPECT_EQ((on_skin.position(f, m) - x.col(horse.MarkerVertex(on_skin.name(m)))).norm(), 0.0);
    }
  }
  options.offset_along_normal_m = 0.01;
  std::vector<MarkerSurfaceFrame> surface;
  const MarkerTrajectories off = SampleMarkers(horse, poses, options, &surface);
  ASSERT_EQ(surface.size(), 12u);
  for (int f = 0; f < 12; ++f) {
    for (int m = 0; m < 7; ++m) {
      const Eigen::Vector3d d = off.position(f, m) - on_skin.position(f, m);
      EXPECT_NEAR(d.norm(), 0.01, 1e-12);
      EXPECT_NEAR(d.normalized().dot(surface[f].normals.col(m)), 1.0, 1e-12);
      EXPECT_NEAR(surface[f].tangents.col(m).norm(), 1.0, 1e-12);
      EXPECT_NEAR(surface[f].tangents.col(m).dot(surface[f].normals.col(m)), 0.0, 1e-12);
    }
  }
  // The normals point out of the body: at rest they agree with the rest normals.
  std::vector<MarkerSurfaceFrame> rest_surface;
  MarkersFromVertexFrames(horse, {horse.rest_vertices_m}, options, &rest_surface);
  for (int m = 0; m < 7; ++m) {
    EXPECT_GT(rest_surface[0].normals.col(m).dot(
                  horse.rest_normals.col(horse.MarkerVertex(options.names.empty()
                                                                ? horse.default_marker_names[m]
                                                                : options.names[m]))),
              0.99);
  }
}

TEST(Markers, SpreadMarkersAreDistinctAndFarApart) {
  const Creature& horse = testing::DefaultQuadruped();
  MarkerOptions options;
  options.names = {"withers"};
  options.num_spread_markers = 15;
  const MarkerSet set = SelectMarkers(horse, options);
  ASSERT_EQ(set.names.size(), 16u);
  EXPECT_EQ(set.names[1], "spread_00");
  EXPECT_EQ(set.names[15], "spread_14");
  EXPECT_EQ(std::set<int>(set.vertices.begin(), set.vertices.end()).size(), 16u);
  double closest = 1e9;
  for (size_t a = 0; a < set.vertices.size(); ++a) {
    for (size_t b = a + 1; b < set.vertices.size(); ++b) {
      closest = std::min(closest, (horse.rest_vertices_m.col(set.vertices[a]) -
                                   horse.rest_vertices_m.col(set.vertices[b])).norm());
    }
  }
  EXPECT_GT(closest, 0.2);  // 16 markers spread over a 2.7 m long horse
}

TEST(Markers, RejectsBadOptions) {
  const Creature& biped = testing::DefaultBiped();
  MarkerOptions options;
  options.names = {"head", "tail"};
  EXPECT_THROW(SelectMarkers(biped, options), InputError);
  options = MarkerOptions();
  options.offset_along_normal_m = -0.01;
  EXPECT_THROW(options.Check(), InputError);
  options = MarkerOptions();
  options.num_spread_markers = -1;
  EXPECT_THROW(options.Check(), InputError);
  options = MarkerOptions();
  EXPECT_THROW(MarkersFromVertexFrames(biped, {Eigen::Matrix3Xd::Zero(3, 10)}, options),
               InputError);
}

}  // namespace
}  // namespace meshsteer::creatures
