#include "samples/creatures/creature.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "core/error.h"
#include "samples/creatures/creatures_test_util.h"
#include "samples/creatures/mesh_checks.h"

namespace meshsteer::creatures {
namespace {

using testing::DefaultCreature;

class CreatureMeshTest : public ::testing::TestWithParam<CreatureKind> {
 protected:
  const Creature& creature() const { return DefaultCreature(GetParam()); }
};

TEST_P(CreatureMeshTest, IsOneClosedOrientedManifoldOfGenusZero) {
  const MeshTopologyReport r = CheckTopology(creature().num_vertices(), creature().triangles);
  std::cout << creature().name << ": " << r.ToString() << std::endl;
  EXPECT_TRUE(r.IsClosedManifold()) << r.ToString();
  EXPECT_EQ(r.euler_characteristic, 2);
  EXPECT_EQ(r.Genus(), 0);
}

TEST_P(CreatureMeshTest, VertexCountInRange) {
  EXPECT_GE(creature().num_vertices(), 5000);
  EXPECT_LE(creature().num_vertices(), 20000);
}

TEST_P(CreatureMeshTest, TrianglesAreWellShaped) {
  const TriangleQualityReport q = MeasureTriangleQuality(creature().rest_vertices_m,
                                                         creature().triangles);
  std::cout << creature().name << ": " << q.ToString() << std::endl;
  // Isotropic remeshing of a smooth surface: no triangle below 20 degrees (measured: about
  // 35 degrees minimum, 54 degrees mean of the per-triangle minimum).
  EXPECT_GT(q.min_angle_deg, 20.0);
  EXPECT_GT(q.mean_min_angle_deg, 45.0);
  EXPECT_LT(q.max_edge_m, 3.0 * q.min_edge_m);
}

TEST_P(CreatureMeshTest, HasNoSelfIntersectionsAtRest) {
  std::vector<std::pair<int, int>> pairs;
  EXPECT_EQ(CountSelfIntersections(creature().rest_vertices_m, creature().triangles, &pairs), 0);
}

TEST_P(CreatureMeshTest, NormalsPointOutwards) {
  const double volume = SignedVolume(creature().rest_vertices_m, creature().triangles);
  std::cout << creature().name << ": volume " << volume << " m^3" << std::endl;
  EXPECT_GT(volume, 0.0);
  // The rest normals point away from the skeleton: the normal at the top of the body points up.
  int top = 0;
  creature().rest_vertices_m.row(1).maxCoeff(&top);
  EXPECT_GT(creature().rest_normals(1, top), 0.9);
}

TEST_P(CreatureMeshTest, StandsOnTheGroundFacingPlusZ) {
  const Creature& c = creature();
  EXPECT_NEAR(c.rest_vertices_m.row(1).minCoeff(), 0.0, 1e-12);
  const Skeleton& sk = c.skeleton;
  const int head = sk.JointIndex("head");
  EXPECT_GT(sk.bone_ends_m(2, head) - sk.rest_positions_m(2, 0), 0.0);
  // Left (+x) limbs.
  const std::string left = c.kind == CreatureKind::kQuadruped ? "fl_hoof" : "foot_l";
  EXPECT_GT(sk.rest_positions_m(0, sk.JointIndex(left)), 0.05);
  // The foot joints sit above the ground by their recorded height.
  for (size_t i = 0; i < c.legs.size(); ++i) {
    EXPECT_GT(c.foot_heights_m[i], 0.0);
    EXPECT_LT(c.foot_heights_m[i], 0.25);
  }
}

TEST_P(CreatureMeshTest, SkinWeightsArePartitionsOfUnity) {
  const Creature& c = creature();
  for (int v = 0; v < c.num_vertices(); ++v) {
    ASSERT_NEAR(c.skin.weights.col(v).sum(), 1.0, 1e-12);
    ASSERT_GE(c.skin.weights.col(v).minCoeff(), 0.0);
    ASSERT_EQ(c.part_labels[v], c.skin.joints(0, v));
  }
  // Every joint owns a body part.
  for (const auto& part : PartVertices(c)) EXPECT_GT(part.size(), 20u);
}

TEST_P(CreatureMeshTest, RestPoseReproducesRestVertices) {
  const Creature& c = creature();
  Pose pose = RestPose(c.skeleton);
  EXPECT_LT((PoseVertices(c, pose) - c.rest_vertices_m).cwiseAbs().maxCoeff(), 1e-12);
  // A rigid placement moves all vertices rigidly.
  pose.world_from_root = Rigid3(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitY())),
                                Eigen::Vector3d(1, 2, 3));
  const Eigen::Matrix3Xd x = PoseVertices(c, pose);
  const RigidFitResult fit = FitRigid(c.rest_vertices_m, x);
  EXPECT_LT(fit.rms_m, 1e-12);
}

// A flexed pose: every joint bent about its flexion axis.
Pose FlexedPose(const Creature& c, double angle_rad) {
  Pose pose = RestPose(c.skeleton);
  for (int j = 1; j < c.skeleton.num_joints(); ++j) {
    pose.local_rotations[j] =
        Eigen::Quaterniond(Eigen::AngleAxisd(angle_rad, c.skeleton.flexion_axes.col(j)));
  }
  return pose;
}

TEST_P(CreatureMeshTest, PartsDeformNonRigidlyWhenFlexed) {
  const Creature& c = creature();
  const std::vector<std::vector<int>> parts = PartVertices(c);
  const Eigen::Matrix3Xd rest = PoseVertices(c, RestPose(c.skeleton));
  const Eigen::Matrix3Xd flexed = PoseVertices(c, FlexedPose(c, 0.6));
  const Eigen::Matrix3Xd shape_only = DeformedRestVertices(c, FlexedPose(c, 0.6));
  auto gather = [](const Eigen::Matrix3Xd& x, const std::vector<int>& idx) {
    Eigen::Matrix3Xd out(3, idx.size());
    for (size_t k = 0; k < idx.size(); ++k) out.col(k) = x.col(idx[k]);
    return out;
  };
  double min_limb_rms = 1e9;
  for (const Limb& limb : c.legs) {
    for (size_t k = 0; k + 1 < limb.joints.size(); ++k) {  // segments above the foot
      const int j = limb.joints[k];
      const Eigen::Matrix3Xd a = gather(rest, parts[j]);
      const double rms = FitRigid(a, gather(flexed, parts[j])).rms_m;
      const double rest_rms = FitRigid(a, gather(rest, parts[j])).rms_m;
      std::cout << c.name << " part " << c.skeleton.names[j] << ": " << parts[j].size()
                << " vertices, rigid residual flexed " << 1000.0 * rms << " mm RMS" << std::endl;
      EXPECT_LT(rest_rms, 1e-9);
      min_limb_rms = std::min(min_limb_rms, rms);
    }
  }
  EXPECT_GT(min_limb_rms, 0.5e-3);
  // The shape changes alone (before skinning) move vertices by millimetres.
  EXPECT_GT((shape_only - c.rest_vertices_m).colwise().norm().maxCoeff(), 2e-3);
}

INSTANTIATE_TEST_SUITE_P(Creatures, CreatureMeshTest,
                         ::testing::Values(CreatureKind::kQuadruped, CreatureKind::kBiped),
                         [](const auto& info) {
                           return info.param == CreatureKind::kQuadruped ? "Quadruped" : "Biped";
                         });

TEST(Creature, DefaultDimensions) {
  const Creature& horse = testing::DefaultQuadruped();
  const std::vector<std::vector<int>> parts = PartVertices(horse);
  double withers = 0.0;
  for (int v : parts[horse.skeleton.JointIndex("chest")]) {
    withers = std::max(withers, horse.rest_vertices_m(1, v));
  }
  std::cout << "horse withers height " << withers << " m" << std::endl;
  EXPECT_NEAR(withers, 1.5, 0.08);
  const Creature& biped = testing::DefaultBiped();
  const double height = biped.rest_vertices_m.row(1).maxCoeff();
  std::cout << "biped height " << height << " m" << std::endl;
  EXPECT_NEAR(height, 1.75, 0.03);
}

TEST(Creature, BuildIsDeterministicAndIndividualsDiffer) {
  BipedOptions options;
  options.build.target_vertices = 5000;
  options.build.individual_variation = 0.05;
  options.build.seed = 7;
  const Creature a = MakeBiped(options);
  const Creature b = MakeBiped(options);
  ASSERT_EQ(a.num_vertices(), b.num_vertices());
  EXPECT_EQ((a.rest_vertices_m - b.rest_vertices_m).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ(a.triangles, b.triangles);
  options.build.seed = 8;
  const Creature c = MakeBiped(options);
  EXPECT_GT((a.skeleton.rest_positions_m - c.skeleton.rest_positions_m).cwiseAbs().maxCoeff(),
            1e-3);
  const MeshTopologyReport r = CheckTopology(c.num_vertices(), c.triangles);
  EXPECT_TRUE(r.IsClosedManifold()) << r.ToString();
  EXPECT_EQ(r.Genus(), 0);
  // Left and right share their random factors: the skeleton stays symmetric.
  const Skeleton& sk = c.skeleton;
  const Eigen::Vector3d l = sk.rest_positions_m.col(sk.JointIndex("foot_l"));
  const Eigen::Vector3d r_foot = sk.rest_positions_m.col(sk.JointIndex("foot_r"));
  EXPECT_NEAR(l.x(), -r_foot.x(), 1e-12);
  EXPECT_NEAR(l.y(), r_foot.y(), 1e-12);
}

TEST(Creature, ProportionsScaleTheSkeleton) {
  QuadrupedOptions options;
  options.build.target_vertices = 5000;
  options.leg_length_scale = 1.15;
  options.withers_height_m = 1.3;
  const Creature tall = MakeQuadruped(options);
  const Skeleton& sk = tall.skeleton;
  const Skeleton& ref = testing::DefaultQuadruped().skeleton;
  const double leg = (sk.rest_positions_m.col(sk.JointIndex("fl_cannon")) -
                      sk.rest_positions_m.col(sk.JointIndex("fl_lower"))).norm();
  const double ref_leg = (ref.rest_positions_m.col(ref.JointIndex("fl_cannon")) -
                          ref.rest_positions_m.col(ref.JointIndex("fl_lower"))).norm();
  EXPECT_NEAR(leg / ref_leg, 1.15 * 1.3 / 1.5, 1e-9);
  const MeshTopologyReport r = CheckTopology(tall.num_vertices(), tall.triangles);
  EXPECT_TRUE(r.IsClosedManifold()) << r.ToString();
  EXPECT_EQ(r.Genus(), 0);
}

TEST(CreatureOptions, CheckRejectsImpossibleValues) {
  EXPECT_NO_THROW(QuadrupedOptions().Check());
  EXPECT_NO_THROW(BipedOptions().Check());
  QuadrupedOptions q;
  q.withers_height_m = -1.0;
  EXPECT_THROW(q.Check(), InputError);
  q = QuadrupedOptions();
  q.leg_length_scale = 3.0;
  EXPECT_THROW(q.Check(), InputError);
  q = QuadrupedOptions();
  q.build.target_vertices = 10;
  EXPECT_THROW(q.Check(), InputError);
  BipedOptions b;
  b.build.individual_variation = 0.5;
  EXPECT_THROW(b.Check(), InputError);
  b = BipedOptions();
  b.girth_scale = std::nan("");
  EXPECT_THROW(b.Check(), InputError);
  try {
    b.Check();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("girth_scale"), std::string::npos) << e.what();
  }
  EXPECT_THROW(MakeBiped(b), InputError);
}

TEST(Skeleton, TwistAngleAndCheck) {
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  EXPECT_NEAR(TwistAngle(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, x)), x), 0.4, 1e-12);
  EXPECT_NEAR(TwistAngle(Eigen::Quaterniond(Eigen::AngleAxisd(-0.4, x)), x), -0.4, 1e-12);
  EXPECT_NEAR(TwistAngle(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY())), x),
              0.0, 1e-12);
  Skeleton sk = testing::DefaultBiped().skeleton;
  EXPECT_NO_THROW(sk.Check());
  sk.parents[3] = 5;
  EXPECT_THROW(sk.Check(), InputError);
  EXPECT_THROW(testing::DefaultBiped().skeleton.JointIndex("tail"), InputError);
}

}  // namespace
}  // namespace meshsteer::creatures
