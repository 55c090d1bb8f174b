// End to end from rendered videos to mesh (issue 7): `meshsteer synth` renders an AprilGrid
// board and the procedural horse trotting with 16 coloured spheres for three 1280x720 webcams;
// `meshsteer train` learns the horse's gallop; `meshsteer run` calibrates, tracks and animates,
// and with --truth scores every stage against the synthetic world: the rig, the 3D markers and
// the mesh, beside the same model driven by the exact markers. Plus the user's mistakes run
// must name: a model of another marker spec, videos of different lengths, a wrong rig.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <regex>

#include "apps/apps_test_util.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

using apps_testing::Meshsteer;
using apps_testing::Q;

class RunCommandTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const fs::path d = dir_->path();
    auto synth = [&](const std::string& name, const std::string& yaml) {
      apps_testing::Synth(d, name, yaml);
    };
    apps_testing::TrainGallopModel(d, Model());
    // A larger grid than the preset's, so that cameras 120 deg apart see it at once (as the demo).
    synth("calib", "preset: calib-aprilgrid-3cam\nframes: 360\nboard:\n  cols: 5\n  rows: 5\n"
                   "  square_m: 0.16\n  range_m: [2.0, 0.5, 2.0]\noutput:\n  truth2d: false\n");
    synth("trot", "preset: horse-trot-3cam-colour\nframes: 60\noutput:\n  truth2d: false\n");
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path Dir() { return dir_->path(); }
  static fs::path Model() { return dir_->path() / "horse.msm"; }
  static std::string TakeArgs(const fs::path& take = Dir() / "trot",
                              const fs::path& spec = Dir() / "trot" / "markers.yaml") {
    std::string s;
    for (int c = 0; c < 3; ++c) s += " --camera " + Q(take / ("cam" + std::to_string(c) + ".avi"));
    return s + " --markers " + Q(spec);
  }
  static std::string CalibArgs() {
    std::string s = " --board " + Q(Dir() / "calib" / "board.yaml");
    for (int c = 0; c < 3; ++c)
      s += " --calib-camera " + Q(Dir() / "calib" / ("cam" + std::to_string(c) + ".avi"));
    return s;
  }
  static testing::TempDir* dir_;
};
testing::TempDir* RunCommandTest::dir_ = nullptr;

double Number(const std::string& text, const std::string& pattern) {
  std::smatch m;
  if (!std::regex_search(text, m, std::regex(pattern))) {
    ADD_FAILURE() << "no match for " << pattern << " in:\n" << text;
    return NAN;
  }
  return std::stod(m[1].str());
}

// Calibrated from the board videos, the world expressed in the synthetic world's frame.
TEST_F(RunCommandTest, VideosToMeshWithinOneAndAHalfTimesTheExactMarkersError) {
  const fs::path out = Dir() / "out";
  const testing::ProgramResult r =
      Meshsteer(Dir(), "run" + CalibArgs() + " --world-from " + Q(Dir() / "calib" / "rig.yaml") +
                           TakeArgs() + " --model " + Q(Model()) + " --use-marker-positions 1" +
                           " --truth " + Q(Dir() / "trot") + " -o " + Q(out));
  std::printf("%s\n", r.out.c_str());
  ASSERT_EQ(r.status, 0) << r.err << r.out;
  for (const char* f : {"rig.yaml", "calibration/report.md", "markers.c3d", "animation.glb",
                        "animation_obj", "contact_sheet.png", "report.md"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const double calib_mm = Number(r.out, R"(max: ([0-9.]+) mm)");
  const double marker_median = Number(r.out, R"(3D markers: RMS [0-9.]+ mm, median ([0-9.]+) mm)");
  const double tracked = Number(r.out, R"(end to end: mesh RMS ([0-9.]+) % from the tracked)");
  const double exact = Number(r.out, R"(, ([0-9.]+) % from the exact markers)");
  std::printf("calibration max %.1f mm, markers median %.3f mm, mesh RMS %.3f %% vs %.3f %% (ratio %.2f)\n",
              calib_mm, marker_median, tracked, exact, tracked / exact);
  // Measured (60 frames): cameras within 19.1 mm and 0.28 deg after the gauge is fixed, 3D
  // markers median 13.3 mm, RMS 16.4 mm (50 mm before colour fringes were told from spheres),
  // mesh 2.30 % against 2.13 % from the exact markers: ratio 1.08 (issue 7: within 1.5).
  EXPECT_LT(calib_mm, 40.0);
  EXPECT_LT(marker_median, 20.0);
  EXPECT_LE(tracked, 1.5 * exact);
  EXPECT_NE(testing::ReadTextFile(out / "report.md").find("Against the ground truth"), std::string::npos);
}

TEST_F(RunCommandTest, ModelOfAnotherMarkerSpecIsRefusedBeforeAnyWork) {
  // A spec whose names differ from the model's.
  const fs::path spec = Dir() / "other.yaml";
  std::ofstream(spec) << "tracking:\n  kind: sphere\n  list:\n    - {name: a, colour: red}\n"
                         "    - {name: b, colour: green}\n";
  const testing::ProgramResult r =
      Meshsteer(Dir(), "run --rig " + Q(Dir() / "trot" / "rig.yaml") + TakeArgs(Dir() / "trot", spec) +
                           " --model " + Q(Model()) + " -o " + Q(Dir() / "bad1"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("the model was trained with another marker spec"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(Dir() / "bad1" / "markers.c3d"));
}

TEST_F(RunCommandTest, VideosOfDifferentLengthsAreRefused) {
  const fs::path take = Dir() / "mixed";
  fs::create_directories(take);
  fs::copy_file(Dir() / "trot" / "cam0.avi", take / "cam0.avi");
  fs::copy_file(Dir() / "trot" / "cam1.avi", take / "cam1.avi");
  fs::copy_file(Dir() / "calib" / "cam2.avi", take / "cam2.avi");  // 360 frames, not 60
  const testing::ProgramResult r =
      Meshsteer(Dir(), "run --rig " + Q(Dir() / "trot" / "rig.yaml") + TakeArgs(take) +
                           " --model " + Q(Model()) + " -o " + Q(Dir() / "bad2"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("has 360 frames but"), std::string::npos) << r.err;
}

TEST_F(RunCommandTest, MissingStagesAndMismatchedInputsAreClearErrors) {
  testing::ProgramResult r = Meshsteer(Dir(), "run" + TakeArgs() + " --model " + Q(Model()) +
                                                  " -o " + Q(Dir() / "bad3"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("run needs --rig RIG.yaml, or --board BOARD"), std::string::npos) << r.err;
  r = Meshsteer(Dir(), "run --board " + Q(Dir() / "calib" / "board.yaml") + " --calib-camera " +
                           Q(Dir() / "calib" / "cam0.avi") + TakeArgs() + " --model " + Q(Model()) +
                           " -o " + Q(Dir() / "bad4"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("1 board videos for 3 take videos"), std::string::npos) << r.err;
  // A rig of two cameras for a take of three.
  r = Meshsteer(Dir(), "run --rig " + Q(Dir() / "trot" / "rig.yaml") +
                           " --camera " + Q(Dir() / "trot" / "cam0.avi") + " --camera " +
                           Q(Dir() / "trot" / "cam1.avi") + " --markers " +
                           Q(Dir() / "trot" / "markers.yaml") + " --model " + Q(Model()) + " -o " +
                           Q(Dir() / "bad5"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("the rig has 3 cameras"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace meshsteer
