// End-to-end tests of `meshsteer calibrate` and `meshsteer board` on a small synthetic scene
// (3 cameras of 640 x 360, 30 frames of a chessboard, written once per run in a few seconds).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <regex>
#include <sstream>

#include "calib/anipose_io.h"
#include "calib/board.h"
#include "calib/rig_io.h"
#include "core/error.h"
#include "samples/scene/scene_options.h"
#include "samples/scene/scene_writer.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

using RunResult = testing::ProgramResult;
using testing::CountLines;

std::string Slurp(const fs::path& p) { return testing::ReadTextFile(p); }

RunResult RunMeshsteer(const fs::path& dir, const std::string& args) {
  return testing::RunProgram(dir, std::string("'") + MESHSTEER_BINARY + "' " + args);
}

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

// The error line of a failed run (progress lines may precede it on stderr).
std::string ErrorLines(const std::string& err) {
  std::istringstream in(err);
  std::string line, errors;
  while (std::getline(in, line))
    if (line.rfind("meshsteer", 0) == 0) errors += line + "\n";
  return errors;
}

// A chessboard (9 x 6 inner corners, 8 cm squares) moved for 15 s in front of 3 cameras
// 2.5 m away, 30 deg apart; 30 frames (one every 0.5 s), 640 x 360, PNG folders cam0/ ...
// and the same frames as MJPG videos cam0.avi ...
class CalibrateCommandTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    scene::SceneOptions o = scene::PresetOptions("calib-chessboard-3cam");
    o.frames = 30;
    o.fps = 2.0;
    o.cameras.width_px = 640;
    o.cameras.height_px = 360;
    o.cameras.fx_px = 500;
    o.cameras.ring_radius_m = 2.5;
    o.cameras.height_m = 1.5;
    o.cameras.target_height_m = 1.1;
    o.cameras.azimuth_start_deg = -30;
    o.cameras.azimuth_span_deg = 60;
    o.board.range_m = Eigen::Vector3d(0.35, 0.15, 0.35);
    o.board.yaw_period_s = 60.0;
    o.output.video = scene::VideoFormat::kPng;
    o.output.truth2d = false;
    scene_ = *dir_ / "scene";
    scene::WriteScene(o, scene_.string());
    for (int c = 0; c < 3; ++c) {
      const std::string name = "cam" + std::to_string(c);
      std::vector<fs::path> frames;
      for (const auto& e : fs::directory_iterator(scene_ / name)) frames.push_back(e.path());
      std::sort(frames.begin(), frames.end());
      cv::VideoWriter video((scene_ / (name + ".avi")).string(),
                            cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 2.0, cv::Size(640, 360));
      ASSERT_TRUE(video.isOpened());
      for (const fs::path& f : frames) video.write(cv::imread(f.string()));
    }
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static testing::TempDir* dir_;
  static fs::path scene_;
};
testing::TempDir* CalibrateCommandTest::dir_ = nullptr;
fs::path CalibrateCommandTest::scene_;

// Worst rotation (deg) and translation (mm) of each camera relative to camera 0, and focal (%).
void CompareRigs(const CameraRig& truth, const CameraRig& est, double* rot_deg, double* trans_mm,
                 double* focal_pct) {
  *rot_deg = *trans_mm = *focal_pct = 0;
  ASSERT_EQ(truth.num_cameras(), est.num_cameras());
  const Rigid3 t0 = truth.cameras[0].cam_from_world, e0 = est.cameras[0].cam_from_world;
  for (int c = 0; c < truth.num_cameras(); ++c) {
    EXPECT_EQ(truth.cameras[c].name, est.cameras[c].name);
    const Rigid3 tr = truth.cameras[c].cam_from_world * t0.Inverse();
    const Rigid3 er = est.cameras[c].cam_from_world * e0.Inverse();
    *rot_deg = std::max(*rot_deg, tr.rotation.angularDistance(er.rotation) * 180 / M_PI);
    *trans_mm = std::max(*trans_mm, 1000 * (tr.translation - er.translation).norm());
    for (int k = 0; k < 2; ++k) {
      const double ft = truth.cameras[c].camera.params()[k], fe = est.cameras[c].camera.params()[k];
      *focal_pct = std::max(*focal_pct, 100 * std::abs(fe - ft) / ft);
    }
  }
}

TEST_F(CalibrateCommandTest, VideosToRigReportAndAniposeToml) {
  testing::TempDir out;
  const RunResult r = RunMeshsteer(
      out.path(), "calibrate --board " + Q(scene_ / "board.yaml") + " --camera " + Q(scene_ / "cam0.avi") +
                      " --camera " + Q(scene_ / "cam1.avi") + " --camera " + Q(scene_ / "cam2.avi") +
                      " -o " + Q(out / "rig.yaml") + " --report " + Q(out / "report") +
                      " --anipose " + Q(out / "rig.toml"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("board rigidity error"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("calibrate:"), std::string::npos) << "no progress shown: " << r.err;

  const CameraRig truth = ReadRig((scene_ / "rig.yaml").string());
  const CameraRig rig = ReadRig((out / "rig.yaml").string());
  double rot, trans, focal;
  CompareRigs(truth, rig, &rot, &trans, &focal);
  std::cout << "[figures] 640x360 rendered chessboard, 30 frames: rotation " << rot << " deg, translation "
            << trans << " mm, focal " << focal << " %\n";
  // Rendered at 640 x 360 with MJPG compression (corner RMS about 0.05 px) and 30 frames; measured 0.16 deg, 3.2 mm, 0.12 %: generous bounds
  // that still catch a wrong rig (a wrong pair pose is off by degrees and decimetres).
  const std::string txt = Slurp(out / "report" / "report.txt");
  EXPECT_LT(rot, 0.3) << txt;
  EXPECT_LT(trans, 8.0) << txt;
  EXPECT_LT(focal, 0.5) << txt;

  // The aniposelib TOML holds the same rig.
  const CameraRig toml = calib::ReadAniposeToml((out / "rig.toml").string());
  ASSERT_EQ(toml.num_cameras(), 3);
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(toml.cameras[c].name, rig.cameras[c].name);
    EXPECT_LT((toml.cameras[c].camera.params() - rig.cameras[c].camera.params()).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LT(toml.cameras[c].cam_from_world.rotation.angularDistance(rig.cameras[c].cam_from_world.rotation), 1e-8);
    EXPECT_LT((toml.cameras[c].cam_from_world.translation - rig.cameras[c].cam_from_world.translation).norm(), 1e-9);
  }
  // And back through meshsteer: the TOML as known intrinsics, fixed.
  const RunResult again = RunMeshsteer(
      out.path(), "calibrate --board " + Q(scene_ / "board.yaml") + " --camera " + Q(scene_ / "cam0") +
                      " --camera " + Q(scene_ / "cam1") + " --camera " + Q(scene_ / "cam2") +
                      " --intrinsics " + Q(out / "rig.toml") + " --fix-intrinsics -o " + Q(out / "rig2.yaml"));
  ASSERT_EQ(again.status, 0) << again.err;
  const CameraRig fixed = ReadRig((out / "rig2.yaml").string());
  for (int c = 0; c < 3; ++c)
    EXPECT_LT((fixed.cameras[c].camera.params() - rig.cameras[c].camera.params()).cwiseAbs().maxCoeff(), 1e-6);

  // The report: text, Markdown with the rigidity error in mm, one coverage PNG per camera.
  const std::string md = Slurp(out / "report" / "report.md");
  EXPECT_NE(txt.find("board rigidity:"), std::string::npos) << txt;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(md, m, std::regex(R"(Board rigidity error: ([0-9.]+) mm RMS)"))) << md;
  EXPECT_LT(std::stod(m[1]), 2.0) << md;
  for (int c = 0; c < 3; ++c) {
    const fs::path png = out / "report" / ("coverage_cam" + std::to_string(c) + ".png");
    const cv::Mat img = cv::imread(png.string());
    ASSERT_FALSE(img.empty()) << png;
    EXPECT_EQ(img.cols, 640);
    EXPECT_NE(md.find("coverage_cam" + std::to_string(c) + ".png"), std::string::npos);
    EXPECT_NE(txt.find("  cam" + std::to_string(c) + ":"), std::string::npos);
  }
}

TEST_F(CalibrateCommandTest, BadInputsGiveOneClearError) {
  testing::TempDir dir;
  const std::string cams = " --camera " + Q(scene_ / "cam0") + " --camera " + Q(scene_ / "cam1");
  // An unreadable video.
  std::ofstream(dir / "broken.avi") << "RIFF this is not a video";
  RunResult r = RunMeshsteer(dir.path(), "calibrate --board " + Q(scene_ / "board.yaml") + cams +
                                             " --camera " + Q(dir / "broken.avi") + " -o " + Q(dir / "rig.yaml"));
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(CountLines(ErrorLines(r.err)), 1) << r.err;
  EXPECT_NE(ErrorLines(r.err).find("broken.avi"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("cannot open as a video"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "rig.yaml"));

  // A board that is never found: the message says which and hints at the usual mistakes.
  r = RunMeshsteer(dir.path(), "calibrate --board aprilgrid:rows=6,cols=6,tag=0.088,spacing=0.3,family=tag36h11" +
                                   cams + " -o " + Q(dir / "rig.yaml"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("was found in none of 30 frames"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("tag family"), std::string::npos) << r.err;
  r = RunMeshsteer(dir.path(), "calibrate --board chessboard:cols=12,rows=9,square=0.08" + cams + " -o " +
                                   Q(dir / "rig.yaml"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("inner corners"), std::string::npos) << r.err;

  // A camera that shares no views: cam2's frames in reverse order (frame k shows another
  // instant than the others' frame k).
  fs::create_directories(dir / "cam2_reversed");
  std::vector<fs::path> frames;
  for (const auto& e : fs::directory_iterator(scene_ / "cam2")) frames.push_back(e.path());
  std::sort(frames.begin(), frames.end());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06zu.png", i);
    fs::copy_file(frames[frames.size() - 1 - i], dir / "cam2_reversed" / name);
  }
  r = RunMeshsteer(dir.path(), "calibrate --board " + Q(scene_ / "board.yaml") + cams + " --camera " +
                                   Q(dir / "cam2_reversed") + " -o " + Q(dir / "rig.yaml"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("'cam2_reversed'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("not linked to camera 'cam0'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("board poses per camera: cam0 "), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "rig.yaml"));

  // A corrupt rig file given as known intrinsics (YAML, and a TOML).
  std::ofstream(dir / "bad.yaml") << "%YAML:1.0\ncameras:\n  - name: cam0\n    image_width: 640\n";
  r = RunMeshsteer(dir.path(), "calibrate --board " + Q(scene_ / "board.yaml") + cams + " --intrinsics " +
                                   Q(dir / "bad.yaml") + " -o " + Q(dir / "rig.yaml"));
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(CountLines(ErrorLines(r.err)), 1) << r.err;
  EXPECT_NE(r.err.find("bad.yaml"), std::string::npos) << r.err;
  std::ofstream(dir / "bad.toml") << "[cam_0]\nname = \"cam0\"\nsize = [ 640, \n";
  r = RunMeshsteer(dir.path(), "calibrate --board " + Q(scene_ / "board.yaml") + cams + " --intrinsics " +
                                   Q(dir / "bad.toml") + " -o " + Q(dir / "rig.yaml"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("bad.toml"), std::string::npos) << r.err;
  // A board spec with an unknown key.
  r = RunMeshsteer(dir.path(), "calibrate --board chessboard:cols=9,rows=6,sqare=0.08" + cams + " -o " +
                                   Q(dir / "rig.yaml"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("sqare"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir / "rig.yaml"));
}

TEST(BoardCommand, DescribesABoard) {
  testing::TempDir dir;
  const RunResult r = RunMeshsteer(dir.path(), "board chessboard:cols=9,rows=6,square=0.025");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("9 x 6 inner corners"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("points:   54"), std::string::npos) << r.out;
  const RunResult file = RunMeshsteer(dir.path(), "board " + Q(fs::path(MESHSTEER_SOURCE_DIR) / "samples/boards/aprilgrid_6x6_88mm.yaml"));
  ASSERT_EQ(file.status, 0) << file.err;
  EXPECT_NE(file.out.find("points:   144"), std::string::npos) << file.out;
  const RunResult bad = RunMeshsteer(dir.path(), "board charuco:squares_x=5,squares_y=7,square=0.04,marker=0.05");
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.err.find("marker"), std::string::npos) << bad.err;
}

// Parses a PDF written by WriteBoardPdf and checks its structure: header, objects at the
// offsets of the cross-reference table, startxref, the page size, the JPEG image.
TEST(BoardCommand, PrintsPdfAtTrueSizeAndPng) {
  testing::TempDir dir;
  // 10 x 7 squares of 25 mm + 2 x 10 mm margin = 270 x 195 mm.
  const RunResult r = RunMeshsteer(dir.path(), "board --print chessboard:cols=9,rows=6,square=0.025 --dpi 150 -o " +
                                                   Q(dir / "board.pdf"));
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string pdf = Slurp(dir / "board.pdf");
  ASSERT_EQ(pdf.rfind("%PDF-1.4\n", 0), 0u);
  ASSERT_GE(pdf.size(), 6u);
  EXPECT_EQ(pdf.substr(pdf.size() - 6), "%%EOF\n");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(pdf, m, std::regex(R"(startxref\n(\d+)\n%%EOF\n$)")));
  const std::size_t xref = std::stoul(m[1]);
  ASSERT_EQ(pdf.compare(xref, 5, "xref\n"), 0);
  std::istringstream table(pdf.substr(xref + 5));
  int first, count;
  table >> first >> count;
  EXPECT_EQ(first, 0);
  EXPECT_EQ(count, 6);
  std::string offset, gen, kind;
  table >> offset >> gen >> kind;  // the free entry
  EXPECT_EQ(kind, "f");
  for (int i = 1; i < count; ++i) {
    table >> offset >> gen >> kind;
    EXPECT_EQ(kind, "n");
    EXPECT_EQ(offset.size(), 10u);
    const std::string header = std::to_string(i) + " 0 obj\n";
    EXPECT_EQ(pdf.compare(std::stoul(offset), header.size(), header), 0) << "object " << i;
  }
  EXPECT_NE(pdf.find("trailer\n<< /Size 6 /Root 1 0 R >>"), std::string::npos);
  ASSERT_TRUE(std::regex_search(pdf, m, std::regex(R"(/MediaBox \[0 0 ([0-9.]+) ([0-9.]+)\])")));
  EXPECT_NEAR(std::stod(m[1]), 270.0 / 25.4 * 72, 0.5);  // within 0.2 mm (pixel rounding)
  EXPECT_NEAR(std::stod(m[2]), 195.0 / 25.4 * 72, 0.5);
  // The image XObject: a JPEG whose size matches the dictionary and the resolution.
  ASSERT_TRUE(std::regex_search(
      pdf, m, std::regex(R"(/Width (\d+) /Height (\d+) /ColorSpace /DeviceGray /BitsPerComponent 8 /Filter /DCTDecode /Length (\d+) >>\nstream\n)")));
  const int w = std::stoi(m[1]), h = std::stoi(m[2]);
  const std::size_t length = std::stoul(m[3]), start = m.position(0) + m.length(0);
  EXPECT_NEAR(w, 270.0 / 25.4 * 150, 1);
  EXPECT_NEAR(h, 195.0 / 25.4 * 150, 1);
  ASSERT_LE(start + length, pdf.size());
  EXPECT_EQ(pdf.compare(start + length, 10, "\nendstream"), 0);
  const std::vector<unsigned char> jpeg(pdf.begin() + start, pdf.begin() + start + length);
  ASSERT_GE(jpeg.size(), 4u);
  EXPECT_EQ(jpeg[0], 0xFF);
  EXPECT_EQ(jpeg[1], 0xD8);
  const cv::Mat img = cv::imdecode(jpeg, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, w);
  EXPECT_EQ(img.rows, h);
  EXPECT_EQ(img.channels(), 1);
  // The content stream draws the image over the whole page.
  EXPECT_NE(pdf.find(" 0 0 cm /Im0 Do Q"), std::string::npos);

  const RunResult png = RunMeshsteer(dir.path(), "board --print " +
                                                     Q(fs::path(MESHSTEER_SOURCE_DIR) / "samples/boards/charuco_5x7_40mm.yaml") +
                                                     " -o " + Q(dir / "board.png"));
  ASSERT_EQ(png.status, 0) << png.err;
  const cv::Mat p = cv::imread((dir / "board.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(p.empty());
  EXPECT_NEAR(p.cols, 220.0 / 25.4 * 300, 1);  // 5 x 40 mm + 2 x 10 mm at 300 dpi
  const RunResult bad = RunMeshsteer(dir.path(), "board --print chessboard:cols=9,rows=6,square=0.025 -o " +
                                                     Q(dir / "board.svg"));
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.err.find(".pdf"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(dir / "board.svg"));
}

}  // namespace
}  // namespace meshsteer
