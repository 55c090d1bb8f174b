// Scene folders on small seeded scenes: the documented files, and ground truth that agrees with
// itself exactly (mesh -> markers.csv -> rig.yaml projection -> truth2d).
#include "samples/scene/scene_writer.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "calib/rig_io.h"
#include "core/error.h"
#include "core/formats/marker_io.h"
#include "samples/scene/scene_world.h"
#include "tests/testing/testing.h"
#include "transfer/mesh_io.h"

namespace meshsteer::scene {
namespace {

namespace fs = std::filesystem;

SceneOptions SmallHorse() {
  SceneOptions o = PresetOptions("smoke-tiny");
  o.frames = 4;
  o.seed = meshsteer::testing::TestSeed();
  o.render.supersampling = 1;
  return o;
}

SceneOptions SmallBoard() {
  SceneOptions o = PresetOptions("calib-aprilgrid-3cam");
  o.frames = 3;
  o.seed = meshsteer::testing::TestSeed();
  o.cameras.count = 2;
  o.cameras.width_px = 480;
  o.cameras.height_px = 270;
  o.cameras.fx_px = 340;
  o.cameras.principal_point_std_px = 2;
  o.render.supersampling = 1;
  return o;
}

struct TruthRow {
  int frame;
  std::string target;
  int point;
  double u, v;
  bool visible;
};

std::vector<TruthRow> ReadTruth(const fs::path& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "frame,target,point,u,v,visible");
  std::vector<TruthRow> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string cell[6];
    for (std::string& c : cell) std::getline(ss, c, ',');
    rows.push_back({std::stoi(cell[0]), cell[1], std::stoi(cell[2]), std::stod(cell[3]),
                    std::stod(cell[4]), cell[5] == "1"});
  }
  return rows;
}

std::string ReadText(const fs::path& path) { return meshsteer::testing::ReadTextFile(path); }
std::map<std::string, std::string> Snapshot(const fs::path& root) {
  return meshsteer::testing::SnapshotFolder(root);
}

class SceneWriterTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new meshsteer::testing::TempDir();
    horse_ = (dir_->path() / "horse").string();
    std::vector<double> fractions;
    summary_ = new SynthSummary(WriteScene(SmallHorse(), horse_, [&](double f, const std::string&) {
      fractions.push_back(f);
    }));
    progress_ok_ = !fractions.empty() && fractions.back() == 1.0 &&
                   std::is_sorted(fractions.begin(), fractions.end());
  }
  static void TearDownTestSuite() {
    delete summary_;
    delete dir_;
  }
  static meshsteer::testing::TempDir* dir_;
  static std::string horse_;
  static SynthSummary* summary_;
  static bool progress_ok_;
};
meshsteer::testing::TempDir* SceneWriterTest::dir_ = nullptr;
std::string SceneWriterTest::horse_;
SynthSummary* SceneWriterTest::summary_ = nullptr;
bool SceneWriterTest::progress_ok_ = false;

TEST_F(SceneWriterTest, WritesEveryDocumentedFile) {
  const fs::path d = horse_;
  for (const char* f : {"README.md", "scene.yaml", "rig.yaml", "cam0.avi", "cam1.avi",
                        "cam0_timestamps.csv", "cam1_timestamps.csv", "truth2d/cam0.csv",
                        "truth2d/cam1.csv", "markers.csv", "markers.yaml", "marker_spec.yaml",
                        "mesh/000001.obj", "mesh/000004.obj"}) {
    EXPECT_TRUE(fs::is_regular_file(d / f)) << f;
  }
  EXPECT_FALSE(fs::exists(d / "mesh/000005.obj"));
  EXPECT_EQ(ReadText(d / "README.md").rfind("# meshsteer synthetic scene", 0), 0u);
  EXPECT_TRUE(progress_ok_);
  EXPECT_EQ(summary_->num_frames, 4);
  EXPECT_EQ(summary_->num_markers, 16);
  ASSERT_EQ(summary_->cameras.size(), 2u);
  EXPECT_EQ(summary_->cameras[0].frames_written, 4);
  EXPECT_GT(summary_->cameras[0].mean_visible_points + summary_->cameras[1].mean_visible_points,
            0.0);
  // The videos: MJPG, 4 frames of 320 x 180.
  cv::VideoCapture video((d / "cam0.avi").string(), cv::CAP_OPENCV_MJPEG);
  ASSERT_TRUE(video.isOpened());
  int n = 0;
  cv::Mat image;
  while (video.read(image)) {
    EXPECT_EQ(image.cols, 320);
    EXPECT_EQ(image.rows, 180);
    ++n;
  }
  EXPECT_EQ(n, 4);
  // Timestamps: one line per frame at i / fps.
  std::ifstream ts(d / "cam1_timestamps.csv");
  std::string line;
  std::getline(ts, line);
  EXPECT_EQ(line, "frame_index,timestamp_s");
  int rows = 0;
  while (std::getline(ts, line)) {
    int i;
    double t;
    ASSERT_EQ(std::sscanf(line.c_str(), "%d,%lf", &i, &t), 2);
    EXPECT_EQ(i, rows);
    EXPECT_NEAR(t, rows / 30.0, 1e-9);
    ++rows;
  }
  EXPECT_EQ(rows, 4);
  // The scene file reproduces the options.
  EXPECT_EQ(FormatSceneYaml(ReadSceneFile((d / "scene.yaml").string())),
            FormatSceneYaml(SmallHorse()));
}

TEST_F(SceneWriterTest, MeshAndMarkersAreExactlyTheCreature) {
  const SceneOptions o = SmallHorse();
  const creatures::Creature creature = MakeSceneCreature(o);
  const MeshSequence mesh = ReadMeshSequence((fs::path(horse_) / "mesh").string());
  ASSERT_EQ(mesh.num_frames(), 4);
  ASSERT_EQ(mesh.num_vertices(), creature.num_vertices());
  const std::vector<creatures::Pose> poses = MakeScenePoses(creature, o);
  for (int f = 0; f < 4; ++f) {
    EXPECT_EQ((mesh.frames[f] - creatures::PoseVertices(creature, poses[f])).cwiseAbs().maxCoeff(),
              0.0)
        << "frame " << f;
  }
  EXPECT_EQ(mesh.topology.Triangles(), creature.triangles);
  // markers.csv = marker vertex of each OBJ frame + offset * its normal, exactly.
  const YAML::Node spec = YAML::LoadFile((fs::path(horse_) / "markers.yaml").string());
  const double offset = spec["tracking"]["offset_along_normal_m"].as<double>();
  EXPECT_EQ(offset, MarkerCentreOffset(o));
  creatures::MarkerOptions mo = MakeSceneMarkerOptions(o);
  mo.offset_along_normal_m = offset;
  const MarkerTrajectories expected = creatures::MarkersFromVertexFrames(creature, mesh.frames, mo);
  const MarkerTrajectories written = ReadMarkers((fs::path(horse_) / "markers.csv").string());
  ASSERT_EQ(written.names(), expected.names());
  EXPECT_EQ(MaxAbsDifference(written, expected), 0.0);
  // markers.yaml and marker_spec.yaml agree on name -> vertex, which is the creature's.
  const YAML::Node plain = YAML::LoadFile((fs::path(horse_) / "marker_spec.yaml").string());
  EXPECT_EQ(plain.size(), 1u);  // only `markers:` (what ReadMarkerSpec accepts)
  const creatures::MarkerSet set = creatures::SelectMarkers(creature, mo);
  ASSERT_EQ(spec["markers"].size(), set.names.size());
  for (std::size_t k = 0; k < set.names.size(); ++k) {
    EXPECT_EQ(spec["markers"][set.names[k]].as<int>(), set.vertices[k]);
    EXPECT_EQ(plain["markers"][set.names[k]].as<int>(), set.vertices[k]);
    EXPECT_EQ(spec["tracking"]["list"][k]["tag_id"].as<int>(), static_cast<int>(k));
  }
}

// truth2d = projection of markers.csv through rig.yaml (clean, synchronised scene), for the
// marker centres; tag corners lie around them.
TEST_F(SceneWriterTest, Truth2dIsTheProjectionOfMarkersCsv) {
  const CameraRig rig = ReadRig((fs::path(horse_) / "rig.yaml").string());
  const MarkerTrajectories markers = ReadMarkers((fs::path(horse_) / "markers.csv").string());
  ASSERT_EQ(rig.num_cameras(), 2);
  int checked = 0, visible = 0;
  for (int c = 0; c < 2; ++c) {
    const std::vector<TruthRow> rows =
        ReadTruth(fs::path(horse_) / "truth2d" / ("cam" + std::to_string(c) + ".csv"));
    EXPECT_EQ(rows.size(), 4u * 16u * 5u);  // frames x markers x (centre + 4 corners)
    for (const TruthRow& r : rows) {
      if (r.point != 0) continue;
      const auto m = markers.FindMarker(r.target);
      ASSERT_TRUE(m.has_value()) << r.target;
      const auto uv = rig.Project(CameraId(c), markers.position(r.frame, *m));
      ASSERT_TRUE(uv.has_value());
      EXPECT_NEAR(uv->x(), r.u, 2e-6) << "cam" << c << " frame " << r.frame << " " << r.target;
      EXPECT_NEAR(uv->y(), r.v, 2e-6) << "cam" << c << " frame " << r.frame << " " << r.target;
      ++checked;
      visible += r.visible;
    }
  }
  EXPECT_EQ(checked, 2 * 4 * 16);
  EXPECT_GT(visible, 0);
}

TEST_F(SceneWriterTest, SameSeedSameFilesOtherSeedOtherRig) {
  const fs::path again = dir_->path() / "again";
  WriteScene(SmallHorse(), again.string());
  const auto a = Snapshot(horse_), b = Snapshot(again);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    EXPECT_TRUE(b.at(name) == bytes) << name << " differs";
  }
  SceneOptions other = SmallHorse();
  other.seed += 1;
  other.output.mesh = false;
  const fs::path third = dir_->path() / "other";
  WriteScene(other, third.string());
  EXPECT_NE(ReadText(third / "rig.yaml"), ReadText(fs::path(horse_) / "rig.yaml"));
  EXPECT_FALSE(fs::exists(third / "mesh"));
}

TEST_F(SceneWriterTest, RefusesToClobberOtherFolders) {
  const fs::path foreign = dir_->path() / "foreign";
  fs::create_directories(foreign);
  std::ofstream(foreign / "thesis.tex") << "precious";
  SceneOptions o = SmallHorse();
  o.frames = 1;
  o.output.overwrite = true;
  EXPECT_THROW(WriteScene(o, foreign.string()), InputError);
  EXPECT_TRUE(fs::exists(foreign / "thesis.tex"));
  // A previous scene: refused without overwrite, replaced with it.
  const fs::path scene = dir_->path() / "replace";
  WriteScene(o, scene.string());
  o.output.overwrite = false;
  EXPECT_THROW(WriteScene(o, scene.string()), InputError);
  o.output.overwrite = true;
  o.frames = 2;
  WriteScene(o, scene.string());
  EXPECT_TRUE(fs::exists(scene / "mesh/000002.obj"));
  // Nothing partial is left beside the folders.
  for (const auto& e : fs::directory_iterator(dir_->path())) {
    EXPECT_EQ(e.path().filename().string().find("partial"), std::string::npos) << e.path();
  }
}

TEST(SceneWriterBoardTest, BoardScene) {
  meshsteer::testing::TempDir dir;
  const SceneOptions o = SmallBoard();
  const SynthSummary s = WriteScene(o, (dir / "board").string());
  const fs::path d = dir / "board";
  for (const char* f : {"README.md", "scene.yaml", "rig.yaml", "cam0.avi", "cam1.avi",
                        "truth2d/cam0.csv", "board.yaml", "board_points.csv", "board_poses.csv",
                        "markers.csv"}) {
    EXPECT_TRUE(fs::is_regular_file(d / f)) << f;
  }
  EXPECT_FALSE(fs::exists(d / "mesh"));
  EXPECT_EQ(s.num_markers, 4 * 36);  // 6 x 6 tags, 4 corners each
  const CameraRig rig = ReadRig((d / "rig.yaml").string());
  const MarkerTrajectories corners = ReadMarkers((d / "markers.csv").string());
  int visible = 0;
  for (int c = 0; c < 2; ++c) {
    for (const TruthRow& r : ReadTruth(d / "truth2d" / ("cam" + std::to_string(c) + ".csv"))) {
      EXPECT_EQ(r.target, "board");
      const auto m = corners.FindMarker("board_" + std::to_string(r.point));
      ASSERT_TRUE(m.has_value());
      const auto uv = rig.Project(CameraId(c), corners.position(r.frame, *m));
      ASSERT_TRUE(uv.has_value());
      EXPECT_NEAR(uv->x(), r.u, 2e-6);
      EXPECT_NEAR(uv->y(), r.v, 2e-6);
      visible += r.visible;
    }
  }
  EXPECT_GT(visible, 0) << "the board should face a camera in some frame";
  // board_poses.csv frame 0 = SceneBoardPoseAt(0).
  std::ifstream poses(d / "board_poses.csv");
  std::string line;
  std::getline(poses, line);
  EXPECT_EQ(line, "frame,time_s,qw,qx,qy,qz,tx,ty,tz");
  std::getline(poses, line);
  double v[8];  // time, qw qx qy qz, tx ty tz
  int f;
  ASSERT_EQ(std::sscanf(line.c_str(), "%d,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &f, &v[0], &v[1],
                        &v[2], &v[3], &v[4], &v[5], &v[6], &v[7]),
            9);
  const Rigid3 p = SceneBoardPoseAt(o, 0.0);
  EXPECT_EQ(f, 0);
  EXPECT_EQ(v[1], p.rotation.w());
  EXPECT_EQ(v[5], p.translation.x());
  EXPECT_EQ(v[7], p.translation.z());
}

// Motion blur centred on the timestamp: the blurred image of a moving marker is centred where
// truth2d puts it (an even number of samples used to span -2/3 .. +1/3 of the exposure: 4
// samples of 8 ms moved the blobs by 1.3 ms of motion, 0.4 px median on a trot at 3.5 m).
TEST(SceneWriterEffectsTest, MotionBlurIsCentredOnTheTimestamp) {
  for (int n : {2, 3, 4, 7}) {
    const std::vector<double> t = MotionBlurTimes(0.008, n);
    ASSERT_EQ(static_cast<int>(t.size()), n);
    EXPECT_DOUBLE_EQ(t.front(), -0.004) << n;
    EXPECT_DOUBLE_EQ(t.back(), 0.004) << n;
    double sum = 0;
    for (double x : t) sum += x;
    EXPECT_NEAR(sum / n, 0.0, 1e-15) << n;
    if (n % 2 == 1) {
      EXPECT_NEAR(t[n / 2], 0.0, 1e-15) << n;
    }
  }
  // With an even number of samples the truth is still the timestamp's (the sharp scene's).
  meshsteer::testing::TempDir dir;
  SceneOptions o = SmallHorse();
  o.frames = 2;
  o.output.video = VideoFormat::kPng;
  o.output.mesh = false;
  WriteScene(o, (dir / "sharp").string());
  o.effects.exposure_s = 0.008;
  o.effects.blur_samples = 4;
  WriteScene(o, (dir / "blurred").string());
  for (int c = 0; c < 2; ++c) {
    const std::string name = "cam" + std::to_string(c) + ".csv";
    const std::vector<TruthRow> sharp = ReadTruth(dir / "sharp" / "truth2d" / name);
    const std::vector<TruthRow> blurred = ReadTruth(dir / "blurred" / "truth2d" / name);
    ASSERT_EQ(sharp.size(), blurred.size());
    for (std::size_t i = 0; i < sharp.size(); ++i) {
      EXPECT_EQ(sharp[i].u, blurred[i].u);
      EXPECT_EQ(sharp[i].v, blurred[i].v);
      EXPECT_EQ(sharp[i].visible, blurred[i].visible);
    }
  }
}

TEST(SceneWriterEffectsTest, ImageFolderJitterAndDrops) {
  meshsteer::testing::TempDir dir;
  SceneOptions o = SmallHorse();
  o.frames = 6;
  o.output.video = VideoFormat::kPng;
  o.output.mesh = false;
  o.effects.timestamp_jitter_s = 0.003;
  o.effects.drop_probability = 0.3;
  o.effects.read_noise_dn = 2;
  o.effects.exposure_s = 0.01;
  o.effects.blur_samples = 3;
  const SynthSummary s = WriteScene(o, (dir / "s").string());
  for (int c = 0; c < 2; ++c) {
    const std::string name = "cam" + std::to_string(c);
    const int written = s.cameras[c].frames_written;
    EXPECT_EQ(written + s.cameras[c].frames_dropped, 6);
    int images = 0;
    for (const auto& e : fs::directory_iterator(dir / "s" / name)) images += e.path().extension() == ".png";
    EXPECT_EQ(images, written);
    std::ifstream ts(dir / "s" / (name + "_timestamps.csv"));
    std::string line;
    int rows = -1;
    double last = -1;
    while (std::getline(ts, line)) {
      if (++rows == 0) continue;
      double t = 0;
      int i = 0;
      std::sscanf(line.c_str(), "%d,%lf", &i, &t);
      EXPECT_GT(t, last);
      last = t;
    }
    EXPECT_EQ(rows, written);
  }
  EXPECT_NE(ReadText(dir / "s" / "README.md").find("jitter"), std::string::npos);
}

}  // namespace
}  // namespace meshsteer::scene
