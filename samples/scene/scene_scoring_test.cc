// ScoreTrackedMarkers on a small hand-made scene folder whose every count is known.
#include "samples/scene/scene_scoring.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "core/error.h"
#include "core/formats/marker_io.h"
#include "tests/testing/testing.h"

namespace meshsteer::scene {
namespace {

// Two markers over 10 frames. Marker "a" (a tag) is seen by cameras 0 and 1 in every frame, as
// a 20 px square in camera 0 and a 10 px square in camera 1 (so "large in 2+" never holds);
// camera 2 sees it in frames 0-4 as a 30 px square. Marker "b" is seen by camera 0 only in
// frames 0-4 and by cameras 0 and 2 (centre only) in frames 5-9.
class SceneScoringTest : public ::testing::Test {
 protected:
  void SetUp() override {
    MarkerTrajectories truth({"a", "b"}, 10, 30.0);
    for (int f = 0; f < 10; ++f) {
      truth.Set(f, 0, Eigen::Vector3d(0.1 * f, 1.0, 2.0));
      truth.Set(f, 1, Eigen::Vector3d(-0.1 * f, 1.5, 2.0));
    }
    truth_ = truth;
    WriteMarkers((dir_ / "markers.csv").string(), truth);
    std::filesystem::create_directories(dir_ / "truth2d");
    for (int c = 0; c < 3; ++c) {
      std::ofstream out(dir_ / "truth2d" / ("cam" + std::to_string(c) + ".csv"));
      out << "frame,target,point,u,v,visible\n";
      for (int f = 0; f < 10; ++f) {
        const double side = c == 0 ? 20 : c == 1 ? 10 : 30;
        const bool a_seen = c < 2 || f < 5;
        Square(out, f, "a", side, a_seen);
        const bool b_seen = c == 0 || (c == 2 && f >= 5);
        out << f << ",b,0,300,300," << (b_seen ? 1 : 0) << "\n";
      }
    }
  }
  static void Square(std::ostream& out, int f, const char* name, double side, bool seen) {
    out << f << "," << name << ",0,100,100," << seen << "\n";
    const double h = side / 2;
    const double corner[4][2] = {{-h, h}, {h, h}, {h, -h}, {-h, -h}};
    for (int k = 0; k < 4; ++k)
      out << f << "," << name << "," << k + 1 << "," << 100 + corner[k][0] << "," << 100 + corner[k][1] << ","
          << seen << "\n";
  }

  meshsteer::testing::TempDir dir_;
  MarkerTrajectories truth_;
};

TEST_F(SceneScoringTest, CountsRecallAgainstVisibilityAndErrorsAgainstTheTruth) {
  // "a": tracked in frames 0-7, 3 mm off along x, except frame 7: 50 mm off (wrong).
  // "b": tracked in frames 2-6 (2-4 seen by one camera only), 1 mm off.
  MarkerTrajectories pred({"b", "a"}, 10, 30.0);
  for (int f = 0; f < 8; ++f)
    pred.Set(f, 1, truth_.position(f, 0) + Eigen::Vector3d(f == 7 ? 0.05 : 0.003, 0, 0));
  for (int f = 2; f < 7; ++f) pred.Set(f, 0, truth_.position(f, 1) + Eigen::Vector3d(0, 0, 0.001));
  MarkerScoreOptions o;
  o.min_side_px = 15;
  const MarkerScore s = ScoreTrackedMarkers(dir_.path().string(), pred, o);
  EXPECT_EQ(s.num_frames, 10);
  EXPECT_EQ(s.num_cameras, 3);
  ASSERT_EQ(s.markers.size(), 2u);
  const MarkerScoreRow& b = s.markers[0];
  const MarkerScoreRow& a = s.markers[1];
  EXPECT_EQ(a.name, "a");
  EXPECT_EQ(a.values, 8);
  EXPECT_EQ(a.wrong, 1);
  EXPECT_NEAR(a.max_mm, 50.0, 1e-9);
  EXPECT_NEAR(a.rms_mm, std::sqrt((7 * 9.0 + 2500.0) / 8), 1e-9);
  EXPECT_EQ(a.visible_2plus, 10);
  EXPECT_EQ(a.tracked_visible_2plus, 8);
  // Large (>= 15 px) in cameras 0 and 2 in frames 0-4 only.
  EXPECT_EQ(a.large_2plus, 5);
  EXPECT_EQ(a.tracked_large_2plus, 5);
  EXPECT_EQ(a.tracked_not_visible, 0);
  EXPECT_EQ(a.truth_values, 10);
  EXPECT_EQ(b.values, 5);
  EXPECT_EQ(b.wrong, 0);
  EXPECT_NEAR(b.rms_mm, 1.0, 1e-9);
  EXPECT_EQ(b.visible_2plus, 5);       // frames 5-9
  EXPECT_EQ(b.tracked_visible_2plus, 2);  // frames 5, 6
  EXPECT_EQ(b.large_2plus, 0);         // no corners: never large
  EXPECT_EQ(b.tracked_not_visible, 3);  // frames 2-4
  EXPECT_EQ(s.total.values, 13);
  EXPECT_EQ(s.total.visible_2plus, 15);
  EXPECT_EQ(s.total.tracked_visible_2plus, 10);
  EXPECT_EQ(s.total.truth_values, 20);
  EXPECT_NEAR(s.total.rms_mm, std::sqrt((7 * 9.0 + 2500.0 + 5 * 1.0) / 13), 1e-9);
  EXPECT_NEAR(s.median_mm, 3.0, 1e-9);
  const std::string table = FormatMarkerScore(s, o);
  EXPECT_NE(table.find("| a | 8 | "), std::string::npos) << table;
  EXPECT_NE(table.find("10 / 15 = 66.7%"), std::string::npos) << table;
}

TEST_F(SceneScoringTest, ScenesWhoseFramesAreNotMarkerFramesAreFlagged) {
  MarkerTrajectories pred({"a"}, 10, 30.0);
  pred.Set(0, 0, truth_.position(0, 0));
  EXPECT_EQ(ScoreTrackedMarkers(dir_.path().string(), pred).warning, "");
  std::ofstream(dir_ / "scene.yaml") << "preset: smoke-tiny\n";
  EXPECT_EQ(ScoreTrackedMarkers(dir_.path().string(), pred).warning, "");
  std::ofstream(dir_ / "scene.yaml") << "preset: smoke-tiny\neffects: {timestamp_jitter_s: 0.002}\n";
  const MarkerScore s = ScoreTrackedMarkers(dir_.path().string(), pred);
  EXPECT_NE(s.warning.find("jitter"), std::string::npos) << s.warning;
  EXPECT_NE(FormatMarkerScore(s).find("warning: the scene has timestamp jitter"), std::string::npos);
  EXPECT_EQ(s.total.values, 1);
}

TEST_F(SceneScoringTest, NoisyPredictionsGiveTheirNoiseBack) {
  std::mt19937 rng(meshsteer::testing::TestSeed());
  std::normal_distribution<double> noise(0.0, 0.001);  // 1 mm per coordinate: sqrt(3) mm RMS
  MarkerTrajectories pred({"a", "b"}, 10, 30.0);
  for (int f = 0; f < 10; ++f)
    for (int m = 0; m < 2; ++m)
      pred.Set(f, m, truth_.position(f, m) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  const MarkerScore s = ScoreTrackedMarkers(dir_.path().string(), pred);
  EXPECT_EQ(s.total.values, 20);
  EXPECT_GT(s.total.rms_mm, 0.8);
  EXPECT_LT(s.total.rms_mm, 3.0);
  EXPECT_EQ(s.total.wrong, 0);
  EXPECT_EQ(s.total.tracked_visible_2plus, s.total.visible_2plus);
}

TEST_F(SceneScoringTest, BadScenesAndPredictionsGetClearErrors) {
  auto message = [&](const MarkerTrajectories& pred) {
    try {
      ScoreTrackedMarkers(dir_.path().string(), pred);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(MarkerTrajectories({"c"}, 10, 30.0)).find("has no marker 'c'"), std::string::npos);
  EXPECT_NE(message(MarkerTrajectories({"a"}, 11, 30.0)).find("11 frames, the scene 10"), std::string::npos);
  {
    std::ofstream out(dir_ / "truth2d" / "cam2.csv", std::ios::app);
    out << "3,a,0,nan-ish\n";
  }
  const std::string bad_line = message(MarkerTrajectories({"a"}, 10, 30.0));
  EXPECT_NE(bad_line.find("cam2.csv"), std::string::npos) << bad_line;
  EXPECT_NE(bad_line.find("line 62"), std::string::npos) << bad_line;
  std::filesystem::remove(dir_ / "truth2d" / "cam2.csv");
  std::filesystem::remove(dir_ / "truth2d" / "cam1.csv");
  EXPECT_NE(message(MarkerTrajectories({"a"}, 10, 30.0)).find("found 1 cameras"), std::string::npos);
  // Without truth2d/ (or with it empty) the errors are still scored.
  std::filesystem::remove(dir_ / "truth2d" / "cam0.csv");
  MarkerTrajectories pred({"a"}, 10, 30.0);
  pred.Set(4, 0, truth_.position(4, 0) + Eigen::Vector3d(0, 0.002, 0));
  const MarkerScore s = ScoreTrackedMarkers(dir_.path().string(), pred);
  EXPECT_EQ(s.num_cameras, 0);
  EXPECT_EQ(s.total.values, 1);
  EXPECT_NEAR(s.total.rms_mm, 2.0, 1e-9);
  EXPECT_EQ(s.total.visible_2plus, 0);
  EXPECT_EQ(s.total.tracked_not_visible, 0);  // unknown, not "seen by fewer than 2"
  const std::string text = FormatMarkerScore(s);
  EXPECT_NE(text.find("no truth2d"), std::string::npos);
  EXPECT_NE(text.find("| all | 1 | 2.000 | 2.00 | 0 | 0 / 0 = - | 0 / 0 = - | - |"), std::string::npos) << text;
  std::filesystem::remove(dir_ / "markers.csv");
  EXPECT_NE(message(MarkerTrajectories({"a"}, 10, 30.0)).find("creature scene"), std::string::npos);
}

}  // namespace
}  // namespace meshsteer::scene
