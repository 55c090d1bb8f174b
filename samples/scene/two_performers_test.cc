// The two-performer scene (the paper's Figure 1: two people walking one behind the other steer a
// horse's forelegs and hind legs): the preset is deterministic, its markers sit on the body
// parts their names say, the rear performer follows the front one on the same path and the two
// bodies never touch; the marker spec in samples/specs still matches the procedural horse.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "core/error.h"
#include "core/formats/marker_io.h"
#include "samples/scene/scene_world.h"
#include "samples/scene/scene_writer.h"
#include "tests/testing/testing.h"
#include "transfer/mesh_io.h"

namespace meshsteer::scene {
namespace {

namespace fs = std::filesystem;

// The preset without videos and with fewer frames (the bodies and the motion are the preset's).
SceneOptions SmallTake() {
  SceneOptions o = PresetOptions("two-performers-3cam");
  o.frames = 40;
  o.output.video = VideoFormat::kNone;
  return o;
}

std::string ReadText(const fs::path& path) { return meshsteer::testing::ReadTextFile(path); }
std::map<std::string, std::string> Snapshot(const fs::path& root) {
  return meshsteer::testing::SnapshotFolder(root);
}

class TwoPerformersTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new meshsteer::testing::TempDir();
    take_ = new fs::path(dir_->path() / "take");
    summary_ = new SynthSummary(WriteScene(SmallTake(), take_->string()));
  }
  static void TearDownTestSuite() {
    delete summary_;
    delete take_;
    delete dir_;
  }
  static meshsteer::testing::TempDir* dir_;
  static fs::path* take_;
  static SynthSummary* summary_;
};
meshsteer::testing::TempDir* TwoPerformersTest::dir_ = nullptr;
fs::path* TwoPerformersTest::take_ = nullptr;
SynthSummary* TwoPerformersTest::summary_ = nullptr;

TEST(TwoPerformersPresetTest, PresetIsValidWithThreeCamerasAndTwoBipeds) {
  const SceneOptions o = PresetOptions("two-performers-3cam");
  EXPECT_NO_THROW(o.Check());
  EXPECT_TRUE(o.two_performers());
  EXPECT_EQ(o.creature.kind, "biped");
  EXPECT_EQ(o.cameras.count, 3);
  EXPECT_EQ(o.markers.kind, MarkerKind::kSphere);
  EXPECT_NEAR(o.performers.follow_distance_m, 1.2, 0.3);
  // Every camera sees the capture volume, which holds both performers' paths.
  const CaptureVolume v = EstimateCaptureVolume(o);
  EXPECT_EQ(MakeSceneRig(o, v).num_cameras(), 3);
  const double path = o.frames / o.fps * MakeSceneGait(o).speed_mps;
  EXPECT_GT(v.max_m.z() - v.min_m.z(), path + o.performers.follow_distance_m);
  // scene.yaml writes the performers section and reads it back.
  const std::string yaml = FormatSceneYaml(o);
  EXPECT_NE(yaml.find("performers:\n  count: 2\n"), std::string::npos);
  const SceneOptions back = ParseSceneText(yaml, "two.yaml", false);
  EXPECT_EQ(back.performers.count, 2);
  EXPECT_EQ(back.performers.follow_distance_m, o.performers.follow_distance_m);
  EXPECT_EQ(back.performers.phase_offset, o.performers.phase_offset);
  EXPECT_EQ(back.performers.rear_seed, o.performers.rear_seed);
  // One-performer presets keep their scene.yaml (no performers section).
  EXPECT_EQ(FormatSceneYaml(PresetOptions("biped-walk-4cam")).find("performers"),
            std::string::npos);
}

TEST(TwoPerformersPresetTest, BadPerformerOptionsAreNamed) {
  auto message = [](const std::string& yaml) -> std::string {
    try {
      ParseSceneText(yaml, "bad.yaml", false);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message("preset: horse-trot-3cam\nperformers:\n  count: 2\n").find("biped"),
            std::string::npos);
  EXPECT_NE(message("preset: two-performers-3cam\nperformers:\n  count: 3\n")
                .find("performers.count"),
            std::string::npos);
  EXPECT_NE(message("preset: two-performers-3cam\nperformers:\n  follow_distance_m: 0.1\n")
                .find("performers.follow_distance_m"),
            std::string::npos);
  EXPECT_NE(message("preset: two-performers-3cam\nperformers:\n  phase_offset: 1.5\n")
                .find("performers.phase_offset"),
            std::string::npos);
  EXPECT_NE(message("preset: two-performers-3cam\nperformers:\n  colour: red\n")
                .find("unknown key"),
            std::string::npos);
}

TEST_F(TwoPerformersTest, DeterministicSceneOfBothBodies) {
  const SceneOptions o = SmallTake();
  const creatures::Creature front = MakeSceneCreature(o);
  const creatures::Creature rear = MakeRearPerformer(o);
  // Two different people (individual variation, another seed).
  EXPECT_NE(front.rest_vertices_m.cols() == rear.rest_vertices_m.cols()
                ? (front.rest_vertices_m - rear.rest_vertices_m).cwiseAbs().maxCoeff()
                : 1.0,
            0.0);
  EXPECT_EQ(summary_->num_vertices, front.num_vertices() + rear.num_vertices());
  EXPECT_EQ(summary_->num_markers, static_cast<int>(o.markers.names.size()));
  const MeshSequence mesh = ReadMeshSequence((*take_ / "mesh").string());
  ASSERT_EQ(mesh.num_frames(), o.frames);
  ASSERT_EQ(mesh.num_vertices(), front.num_vertices() + rear.num_vertices());
  // The mesh is exactly the two posed bodies, front first.
  const std::vector<creatures::Pose> fp = MakeScenePoses(front, o), rp = MakeRearPoses(rear, o);
  for (int f : {0, o.frames / 2, o.frames - 1}) {
    const Eigen::Matrix3Xd expected = JoinPerformerVertices(creatures::PoseVertices(front, fp[f]),
                                                            creatures::PoseVertices(rear, rp[f]));
    EXPECT_EQ((mesh.frames[f] - expected).cwiseAbs().maxCoeff(), 0.0) << "frame " << f;
  }
  // Same options, same bytes.
  const fs::path again = dir_->path() / "again";
  WriteScene(o, again.string());
  const auto a = Snapshot(*take_), b = Snapshot(again);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_TRUE(b.at(name) == bytes) << name << " differs";
  }
  EXPECT_NE(ReadText(*take_ / "README.md").find("two performers"), std::string::npos);
}

TEST_F(TwoPerformersTest, MarkersSitOnTheBodyPartsTheirNamesSay) {
  const SceneOptions o = SmallTake();
  const creatures::Creature front = MakeSceneCreature(o);
  const creatures::Creature rear = MakeRearPerformer(o);
  const int nf = front.num_vertices();
  const YAML::Node spec = YAML::LoadFile((*take_ / "marker_spec.yaml").string())["markers"];
  ASSERT_EQ(spec.size(), o.markers.names.size());
  // name suffix -> the joint whose bone carries the marker.
  const std::map<std::string, std::string> part = {{"head", "head"},       {"upper_back", "chest"},
                                                   {"pelvis", "pelvis"},   {"foot_l", "foot_l"},
                                                   {"foot_r", "foot_r"}};
  for (const std::string& name : o.markers.names) {
    SCOPED_TRACE(name);
    const bool is_front = name.rfind("front_", 0) == 0;
    ASSERT_TRUE(is_front || name.rfind("rear_", 0) == 0);
    const std::string base = name.substr(is_front ? 6 : 5);
    const creatures::Creature& body = is_front ? front : rear;
    const int vertex = spec[name].as<int>();
    const int local = is_front ? vertex : vertex - nf;
    ASSERT_GE(local, 0);
    ASSERT_LT(local, body.num_vertices());
    EXPECT_EQ(local, body.MarkerVertex(base));
    const std::optional<int> joint = body.skeleton.FindJoint(part.at(base));
    ASSERT_TRUE(joint.has_value());
    EXPECT_EQ(body.part_labels[local], *joint);
  }
  // Heights over the take: feet near the floor, backs at back height, the head on top; the
  // upper back is behind the chest (-z, the body faces +z and walks that way).
  const MarkerTrajectories m = ReadMarkers((*take_ / "markers.csv").string());
  for (int k = 0; k < m.num_markers(); ++k) {
    const std::string& name = m.names()[k];
    double lo = 1e9, hi = -1e9;
    for (int f = 0; f < m.num_frames(); ++f) {
      lo = std::min(lo, m.position(f, k).y());
      hi = std::max(hi, m.position(f, k).y());
    }
    SCOPED_TRACE(name);
    if (name.find("foot") != std::string::npos) {
      EXPECT_GE(lo, 0.0);
      EXPECT_LT(hi, 0.35);
    } else if (name.find("head") != std::string::npos) {
      EXPECT_GT(lo, 1.55);
    } else if (name.find("upper_back") != std::string::npos) {
      EXPECT_GT(lo, 1.2);
      EXPECT_LT(hi, 1.55);
    } else {  // pelvis (lower back)
      EXPECT_GT(lo, 0.8);
      EXPECT_LT(hi, 1.15);
    }
  }
  const creatures::Creature both = JoinPerformers(front, rear, o.performers.follow_distance_m);
  const int back = both.MarkerVertex("front_upper_back");
  const int chest_joint = *front.skeleton.FindJoint("chest");
  EXPECT_LT(both.rest_vertices_m(2, back), front.skeleton.rest_positions_m(2, chest_joint));
  EXPECT_THROW(both.MarkerVertex("upper_back"), InputError);  // every name has its performer
}

TEST_F(TwoPerformersTest, RearFollowsOnTheSamePathAndTheBodiesNeverTouch) {
  const SceneOptions o = SmallTake();
  const creatures::Creature front = MakeSceneCreature(o);
  const creatures::Creature rear = MakeRearPerformer(o);
  const int nf = front.num_vertices();
  const std::vector<creatures::Pose> fp = MakeScenePoses(front, o), rp = MakeRearPoses(rear, o);
  const MeshSequence mesh = ReadMeshSequence((*take_ / "mesh").string());
  const double lag = RearTimeLag(o);
  const double speed = MakeSceneGait(o).speed_mps;
  EXPECT_NEAR(lag * speed, o.performers.follow_distance_m, 1e-12);
  double min_gap = 1e9;
  for (int f = 0; f < o.frames; ++f) {
    const Eigen::Vector3d a = fp[f].world_from_root.translation;
    const Eigen::Vector3d b = rp[f].world_from_root.translation;
    // Straight path along +z: the rear root is follow_distance_m behind, on the same line.
    EXPECT_NEAR(a.z() - b.z(), o.performers.follow_distance_m, 1e-9) << "frame " << f;
    EXPECT_NEAR(a.x(), b.x(), 1e-9) << "frame " << f;
    // ... and where the front root was `lag` seconds earlier.
    if (f / o.fps >= lag) {
      const Eigen::Vector3d earlier =
          ScenePoseAt(front, o, f / o.fps - lag).world_from_root.translation;
      EXPECT_NEAR(earlier.z(), b.z(), 1e-9) << "frame " << f;
    }
    // A plane between them: every rear vertex is behind every front vertex.
    const double front_min_z = mesh.frames[f].leftCols(nf).row(2).minCoeff();
    const double rear_max_z = mesh.frames[f].rightCols(mesh.num_vertices() - nf).row(2).maxCoeff();
    min_gap = std::min(min_gap, front_min_z - rear_max_z);
  }
  EXPECT_GT(min_gap, 0.05) << "the performers come within " << min_gap << " m of each other";
  // Phase: at every instant, the rear's leg i is phase_offset cycles behind the front's leg i.
  const creatures::GaitOptions g = MakeSceneGait(o), r = MakeRearGait(o);
  ASSERT_EQ(g.leg_phases.size(), r.leg_phases.size());
  for (std::size_t i = 0; i < g.leg_phases.size(); ++i) {
    const double t = 0.7;
    const double front_cycle = g.stride_frequency_hz * t - g.leg_phases[i];
    const double rear_cycle = r.stride_frequency_hz * (t + r.start_time_s) - r.leg_phases[i];
    double lag_cycles = front_cycle - rear_cycle;
    lag_cycles -= std::floor(lag_cycles + 1e-9);
    EXPECT_NEAR(lag_cycles, o.performers.phase_offset, 1e-9) << "leg " << i;
  }
}

// Videos: both bodies and the markers of both are rendered, also between mesh frames (motion
// blur samples times that are not frame times, which poses each performer afresh).
TEST(TwoPerformersRenderTest, BothPerformersAppearInTheVideosWithMotionBlur) {
  meshsteer::testing::TempDir dir;
  SceneOptions o = PresetOptions("two-performers-3cam");
  o.frames = 2;
  o.cameras.width_px = 320;
  o.cameras.height_px = 180;
  o.cameras.fx_px = 225;
  o.cameras.principal_point_std_px = 1.5;
  o.render.supersampling = 1;
  o.effects.exposure_s = 0.01;
  o.effects.blur_samples = 2;
  o.output.video = VideoFormat::kPng;
  const SynthSummary s = WriteScene(o, (dir.path() / "blur").string());
  ASSERT_EQ(s.cameras.size(), 3u);
  EXPECT_TRUE(fs::is_regular_file(dir.path() / "blur" / "cam0" / "000002.png"));
  // truth2d: markers of both performers are seen by some camera.
  bool front_seen = false, rear_seen = false;
  for (int c = 0; c < 3; ++c) {
    std::ifstream in(dir.path() / "blur" / "truth2d" / ("cam" + std::to_string(c) + ".csv"));
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::stringstream ss(line);
      std::string cell[6];
      for (std::string& x : cell) std::getline(ss, x, ',');
      if (cell[2] != "0" || cell[5] != "1") continue;
      front_seen |= cell[1].rfind("front_", 0) == 0;
      rear_seen |= cell[1].rfind("rear_", 0) == 0;
    }
  }
  EXPECT_TRUE(front_seen);
  EXPECT_TRUE(rear_seen);
}

TEST(TwoPerformersSpecTest, SpecFileMatchesTheProceduralHorse) {
  const creatures::Creature horse = MakeSceneCreature(PresetOptions("horse-gallop-mesh"));
  const fs::path file = fs::path(MESHSTEER_SOURCE_DIR) / "samples/specs/two-performers-horse.yaml";
  const YAML::Node spec = YAML::LoadFile(file.string());
  ASSERT_TRUE(spec["markers"]);
  EXPECT_EQ(spec["markers"].size(), TwoPerformerHorseMapping().size());
  for (const PerformerHorseMarker& m : TwoPerformerHorseMapping()) {
    SCOPED_TRACE(m.performer_marker);
    ASSERT_TRUE(spec["markers"][m.performer_marker]);
    EXPECT_EQ(spec["markers"][m.performer_marker].as<int>(), horse.MarkerVertex(m.horse_marker));
  }
  // The file is what TwoPerformerHorseSpecYaml writes (below its own comment header).
  const std::string text = ReadText(file);
  const std::string generated = TwoPerformerHorseSpecYaml(horse.marker_vertices, "");
  ASSERT_GE(text.size(), generated.size());
  EXPECT_EQ(text.substr(text.size() - generated.size()), generated);
  // A horse without one of the mapped markers is named.
  std::map<std::string, int> missing = horse.marker_vertices;
  missing.erase("hoof_hl");
  try {
    TwoPerformerHorseSpecYaml(missing, "");
    ADD_FAILURE() << "no error for a missing horse marker";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("hoof_hl"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace meshsteer::scene
