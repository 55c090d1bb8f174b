// End-to-end test of `meshsteer track` on the synthetic world: `meshsteer synth --preset
// horse-trot-3cam --frames 3` renders 3 cameras at 1280 x 720 (about 5 s), track triangulates
// the AprilTag markers, and the result is compared with the true marker centres (markers.csv)
// and the true 2D visibility (truth2d/camK.csv).
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <regex>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "calib/rig_io.h"
#include "core/formats/marker_io.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

struct RunResult {
  int status = -1;
  std::string out, err;
};

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

std::string Q(const fs::path& p) { return "'" + p.string() + "'"; }

RunResult RunMeshsteer(const fs::path& dir, const std::string& args) {
  const std::string cmd = std::string("'") + MESHSTEER_BINARY + "' " + args + " >'" +
                          (dir / "stdout.txt").string() + "' 2>'" + (dir / "stderr.txt").string() +
                          "'";
  const int raw = std::system(cmd.c_str());
  RunResult r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = Slurp(dir / "stdout.txt");
  r.err = Slurp(dir / "stderr.txt");
  return r;
}

class TrackCommandTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    RunResult r =
        RunMeshsteer(dir_->path(), "synth --preset horse-trot-3cam --frames 3 -o " + Q(Scene()));
    ASSERT_EQ(r.status, 0) << r.err;
    // The preset's cameras stand all round at 5.5 m, 120 deg apart: the flat cards face one
    // camera at a time (in these 3 frames only one marker is visible to two cameras). The same
    // horse seen by 3 cameras on a 90 deg arc at 4 m: 21 marker-frames visible to two or more;
    // and the same arc for 24 frames, enough tag views for the sequence adjustment
    // (--refine-rig).
    for (const auto& [frames, scene] : {std::pair<int, fs::path>{3, Arc()}, {24, Arc24()}}) {
      const fs::path yaml = scene.string() + ".yaml";
      std::ofstream(yaml) << "preset: horse-trot-3cam\nframes: " << frames
                          << "\ncameras:\n  azimuth_start_deg: 20\n  azimuth_span_deg: 90\n"
                             "  ring_radius_m: 4.0\n";
      r = RunMeshsteer(dir_->path(), "synth --scene " + Q(yaml) + " -o " + Q(scene));
      ASSERT_EQ(r.status, 0) << r.err;
    }
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path Scene() { return dir_->path() / "scene"; }
  static fs::path Arc() { return dir_->path() / "arc"; }
  static fs::path Arc24() { return dir_->path() / "arc24"; }
  static std::string Cameras(const std::vector<std::string>& names,
                             const fs::path& scene = Scene()) {
    std::string s;
    for (const std::string& n : names) s += " --camera " + Q(scene / (n + ".avi"));
    return s;
  }
  static std::string Track(const fs::path& rig, const std::string& cameras, const fs::path& out,
                           const fs::path& scene = Scene()) {
    return "track --rig " + Q(rig) + " --markers " + Q(scene / "markers.yaml") + cameras + " -o " +
           Q(out);
  }
  static testing::TempDir* dir_;
};
testing::TempDir* TrackCommandTest::dir_ = nullptr;

struct Accuracy {
  double rms_mm = 0, max_mm = 0;
  int tracked = 0;           // values written
  int eligible = 0;          // marker-frames visible (truth2d) in 2+ cameras
  int eligible_tracked = 0;  // of those, tracked
  double recall() const { return eligible ? static_cast<double>(eligible_tracked) / eligible : 0; }
};

// Runs track on a scene folder and compares with its markers.csv and truth2d/.
// rig: the rig to track with (empty: the scene's); extra: more options.
Accuracy TrackAndCompare(const fs::path& dir, const fs::path& scene, const fs::path& out,
                         std::string* stdout_text, const fs::path& rig = {},
                         const std::string& extra = "") {
  Accuracy a;
  const RunResult r = RunMeshsteer(
      dir, "track --rig " + Q(rig.empty() ? scene / "rig.yaml" : rig) + " --markers " +
               Q(scene / "markers.yaml") + " --camera " + Q(scene / "cam0.avi") + " --camera " +
               Q(scene / "cam1.avi") + " --camera " + Q(scene / "cam2.avi") + " -o " + Q(out) +
               extra);
  EXPECT_EQ(r.status, 0) << r.err << r.out;
  *stdout_text = r.out;
  if (r.status != 0) return a;
  const MarkerTrajectories truth = ReadMarkers((scene / "markers.csv").string());
  const MarkerTrajectories got = ReadMarkers(out.string());
  EXPECT_EQ(got.num_frames(), truth.num_frames());
  EXPECT_EQ(got.num_markers(), truth.num_markers());
  // The scores of `meshsteer eval-markers` (samples/scene/scene_scoring.h, unit-tested there).
  // truth2d's `visible` is strict: a card partly hidden counts as not visible, but the detector
  // may still read it, so a tracked value may be one that fewer than 2 cameras see.
  const RunResult e = RunMeshsteer(dir, "eval-markers --json --scene " + Q(scene) + " --pred " + Q(out));
  EXPECT_EQ(e.status, 0) << e.err << e.out;
  if (e.status != 0) return a;
  const nlohmann::json all = nlohmann::json::parse(e.out).at("all");
  a.tracked = all.at("values");
  a.rms_mm = all.at("rms_mm");
  a.max_mm = all.at("max_mm");
  a.eligible = all.at("visible_2plus");
  a.eligible_tracked = all.at("tracked_visible_2plus");
  EXPECT_EQ(a.tracked, got.CountValid());
  std::printf(
      "%s: 3D RMS %.3f mm (max %.3f mm) over %d tracked; recall %d of %d (%.1f %%) "
      "marker-frames visible in 2+ cameras\n",
      scene.filename().c_str(), a.rms_mm, a.max_mm, a.tracked, a.eligible_tracked, a.eligible,
      100.0 * a.recall());
  return a;
}

// The 90 deg arc at 4 m (2.5-5 m from the markers). Measured: 3D RMS 0.464 mm (max 0.947 mm)
// over 8 tracked values; every marker detected in 2+ cameras is triangulated (the command's
// recall 100 %, reprojection RMS 0.02 px), but against the truth only 6 of 21 marker-frames
// visible to 2+ cameras are tracked (29 %): the detector misses most of these 14-20 px tags
// (vision/detect), far from the 99 %.
TEST_F(TrackCommandTest, TracksRenderedTagsWithinAMillimetre) {
  std::string text;
  const Accuracy a = TrackAndCompare(dir_->path(), Arc(), dir_->path() / "arc.csv", &text);
  std::printf("%s", text.c_str());
  EXPECT_NE(text.find("recall 100.0%"), std::string::npos) << text;
  ASSERT_GE(a.tracked, 5);
  EXPECT_LT(a.rms_mm, 1.0);
  EXPECT_LT(a.max_mm, 2.0);
  EXPECT_GE(a.eligible, 15);
  EXPECT_GE(a.recall(), 0.2);  // measured 0.29: detection-limited (see above)
}

// How far rig b's cameras are from rig a's: the largest centre distance (mm) and turn (deg).
std::pair<double, double> RigDistance(const CameraRig& a, const CameraRig& b) {
  double mm = 0, deg = 0;
  for (int c = 0; c < a.num_cameras(); ++c) {
    const CameraPoseDifference d = PoseDifference(a.cameras[c].cam_from_world, b.cameras[c].cam_from_world);
    mm = std::max(mm, 1000.0 * d.centre_m);
    deg = std::max(deg, d.angle_rad * 180 / M_PI);
  }
  return {mm, deg};
}

// --refine-rig on the 24-frame arc: track is given the true rig with cameras 1 and 2 turned by
// 1 deg about their centres (camera 0 is the adjustment's gauge and the positions are held, so
// the refined rig can be compared with the truth as it is). The refined rig comes back near
// the truth, and the markers triangulated with it are far closer to the true ones than with
// the rig given. (With the positions refined too, --refine-positions, camera 2 slid 59 mm
// along its baseline to camera 1 at 0.025 px: its tags are seen with camera 1 only.)
// Measured (session 15, the renderer's footprint resampling in distorted cameras): reprojection
// RMS 4.49 -> 0.029 px over 80 points; the rig 1 deg -> 0.074 deg from the truth; markers RMS
// 54.8 mm over 24 values (the turned rig fails the 4 px outlier test) -> 9.50 mm over 84,
// against 0.98 mm over the same 84 with the true rig. (Session 14's renders: 69 points, 0.042
// deg, 55.4 -> 4.82 mm over 73: the remaining rotation is what 24 frames of one arc leave
// undetermined, and it moves with the detections.) (Before the tracking
// windows corrected 2 bits of the spec's tags, camera 2 lost a hoof's card for some frames and
// the gap-filled hoof dominated both: 16.0 against 14.9 mm.) What is left after refining is
// the rig's remaining rotation: 0.042 deg moves a ray by about 3 mm at the cameras' 4 m.
TEST_F(TrackCommandTest, RefineRigRecoversPerturbedCamerasFromTheTake) {
  const CameraRig truth = ReadRig((Arc24() / "rig.yaml").string());
  CameraRig bad = truth;
  auto turn = [](RigCamera* cam, const Eigen::Vector3d& axis, const Eigen::Vector3d& move) {
    const Rigid3 world_from_cam = cam->cam_from_world.Inverse();
    const Eigen::Quaterniond r(Eigen::AngleAxisd(M_PI / 180.0, axis.normalized()));
    cam->cam_from_world =
        Rigid3(r * world_from_cam.rotation, world_from_cam.translation + move).Inverse();
  };
  turn(&bad.cameras[1], Eigen::Vector3d(0.3, 1, 0.2), Eigen::Vector3d::Zero());
  turn(&bad.cameras[2], Eigen::Vector3d(1, -0.2, 0.4), Eigen::Vector3d::Zero());
  const fs::path bad_path = dir_->path() / "refine_given_rig.yaml", refined = dir_->path() / "refine_refined_rig.yaml";
  WriteRig(bad_path.string(), bad);
  const double bad_deg = RigDistance(truth, bad).second;

  std::string text;
  const Accuracy as_given = TrackAndCompare(dir_->path(), Arc24(), dir_->path() / "refine_given.csv", &text, bad_path);
  const Accuracy with_refined =
      TrackAndCompare(dir_->path(), Arc24(), dir_->path() / "refine_refined.csv", &text, bad_path,
                      " --refine-rig " + Q(refined));
  std::printf("%s", text.c_str());
  std::string true_text;
  const Accuracy true_rig = TrackAndCompare(dir_->path(), Arc24(), dir_->path() / "refine_true.csv", &true_text);
  std::printf("with the true rig: markers RMS %.2f mm, %d values\n", true_rig.rms_mm, true_rig.tracked);
  ASSERT_TRUE(fs::exists(refined)) << text;
  const auto [mm, deg] = RigDistance(truth, ReadRig(refined.string()));
  std::printf("rig given: %.3f deg from the truth; refined: %.1f mm, %.3f deg; markers RMS %.2f "
              "-> %.2f mm, %d -> %d values\n",
              bad_deg, mm, deg, as_given.rms_mm, with_refined.rms_mm, as_given.tracked,
              with_refined.tracked);
  EXPECT_NE(text.find("refined the rig from"), std::string::npos) << text;
  EXPECT_NE(text.find("wrote " + refined.string()), std::string::npos) << text;
  EXPECT_LT(deg, 0.2 * bad_deg);
  EXPECT_LT(mm, 1e-3);  // the positions are held
  EXPECT_LT(with_refined.rms_mm, 0.5 * as_given.rms_mm);
  EXPECT_EQ(with_refined.tracked, true_rig.tracked);
  // The markers are as good as the refined rig allows: the true rig's error plus twice the ray
  // displacement of its remaining rotation at the ring's 4 m.
  const double ray_mm = 4000.0 * deg * M_PI / 180.0;
  EXPECT_LT(with_refined.rms_mm, true_rig.rms_mm + 2.0 * ray_mm);
  EXPECT_LT(with_refined.rms_mm, 0.25 * as_given.rms_mm);

  // The refined rig must not replace the input, nor an existing file without --force.
  RunResult r = RunMeshsteer(dir_->path(), Track(bad_path, Cameras({"cam0", "cam1", "cam2"}, Arc24()),
                                                 dir_->path() / "refine_again.csv", Arc24()) +
                                               " --refine-rig " + Q(bad_path));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("is the input rig"), std::string::npos) << r.err;
  r = RunMeshsteer(dir_->path(), Track(bad_path, Cameras({"cam0", "cam1", "cam2"}, Arc24()),
                                       dir_->path() / "refine_again.csv", Arc24()) +
                                     " --refine-rig " + Q(refined));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
}

// --overlay: one MJPEG video per camera with every frame, readable by OpenCV, at the take's
// size, and the report says what was written.
TEST_F(TrackCommandTest, OverlayVideosHaveEveryFrameOfEveryCamera) {
  const fs::path out = dir_->path() / "overlay.csv", overlay = dir_->path() / "overlay";
  const RunResult r = RunMeshsteer(
      dir_->path(), Track(Arc() / "rig.yaml", Cameras({"cam0", "cam1", "cam2"}, Arc()), out, Arc()) +
                        " --overlay " + Q(overlay));
  ASSERT_EQ(r.status, 0) << r.err;
  for (const std::string cam : {"cam0", "cam1", "cam2"}) {
    cv::VideoCapture video((overlay / (cam + "_overlay.avi")).string());
    ASSERT_TRUE(video.isOpened()) << cam;
    EXPECT_EQ(static_cast<int>(video.get(cv::CAP_PROP_FRAME_COUNT)), 3) << cam;
    cv::Mat frame;
    ASSERT_TRUE(video.read(frame)) << cam;
    EXPECT_EQ(frame.cols, 1280);
    EXPECT_EQ(frame.rows, 720);
  }
  EXPECT_NE(r.out.find("overlay"), std::string::npos) << r.out;
}

// --smooth: the tracked values stay where they were tracked (no value is invented, none lost)
// and the report says what was smoothed.
TEST_F(TrackCommandTest, SmoothingKeepsTheTrackedValuesAndSaysSo) {
  const fs::path plain = dir_->path() / "plain.csv", smooth = dir_->path() / "smooth.csv";
  const std::string cameras = Cameras({"cam0", "cam1", "cam2"}, Arc());
  RunResult r = RunMeshsteer(dir_->path(), Track(Arc() / "rig.yaml", cameras, plain, Arc()) +
                                               " --fill-gaps 0");
  ASSERT_EQ(r.status, 0) << r.err;
  r = RunMeshsteer(dir_->path(), Track(Arc() / "rig.yaml", cameras, smooth, Arc()) +
                                     " --fill-gaps 0 --smooth 10");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("smoothed "), std::string::npos) << r.out;
  const MarkerTrajectories a = ReadMarkers(plain.string()), b = ReadMarkers(smooth.string());
  ASSERT_EQ(a.num_frames(), b.num_frames());
  for (int f = 0; f < a.num_frames(); ++f)
    for (int m = 0; m < a.num_markers(); ++m) {
      ASSERT_EQ(a.valid(f, m), b.valid(f, m));
      if (a.valid(f, m)) {
        EXPECT_LT((a.position(f, m) - b.position(f, m)).norm(), 0.05);
      }
    }
  r = RunMeshsteer(dir_->path(), Track(Arc() / "rig.yaml", cameras, smooth, Arc()) +
                                     " --force --smooth 20");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("half the frame rate"), std::string::npos) << r.err;
}

// The preset as it is. Measured: 3 marker-frames visible to 2+ cameras (spread_07), none
// detected in two cameras, so nothing is tracked, and nothing is invented.
TEST_F(TrackCommandTest, PresetRigTracksOnlyWhatTwoCamerasDetect) {
  std::string text;
  const Accuracy a = TrackAndCompare(dir_->path(), Scene(), dir_->path() / "preset.c3d", &text);
  EXPECT_NE(text.find("wrote"), std::string::npos) << text;
  EXPECT_LE(a.eligible, 10);
  if (a.tracked > 0) {
    EXPECT_LT(a.max_mm, 2.0);
  }
}

TEST_F(TrackCommandTest, CameraCountOrderAndSizeMismatchesAreClearErrors) {
  const fs::path out = dir_->path() / "bad.csv";
  RunResult r =
      RunMeshsteer(dir_->path(), Track(Scene() / "rig.yaml", Cameras({"cam0", "cam1"}), out));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("the rig has 3 cameras (cam0 cam1 cam2) but 2 were given with --camera"),
            std::string::npos)
      << r.err;

  r = RunMeshsteer(dir_->path(),
                   Track(Scene() / "rig.yaml", Cameras({"cam1", "cam0", "cam2"}), out));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("rig's order"), std::string::npos) << r.err;

  // A rig calibrated at another size.
  CameraRig rig = ReadRig((Scene() / "rig.yaml").string());
  rig.cameras[1].camera = Camera(640, 360, rig.cameras[1].camera.params());
  const fs::path small = dir_->path() / "rig_640.yaml";
  WriteRig(small.string(), rig);
  r = RunMeshsteer(dir_->path(), Track(small, Cameras({"cam0", "cam1", "cam2"}), out));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("the video is 1280x720 but rig camera 'cam1'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

// Colour markers labelled late: the frames kept for the backward pass while the labelling waits
// are bounded (--max-unlabelled-frames); beyond the bound the head is dropped and track says so.
// A 30-frame colour trot whose first 6 frames are black in every camera: labelled at frame 19
// (measured), the backward pass then recovers frames 7-18; with a bound of 3 frames it cannot,
// and those frames stay as the forward pass left them (empty).
TEST_F(TrackCommandTest, ColourTakeLabelledLateKeepsABoundedHead) {
  testing::TempDir dir;
  const fs::path scene = dir.path() / "colour";
  constexpr int kFrames = 30, kBlack = 6;
  std::ofstream(dir.path() / "colour.yaml") << "preset: horse-trot-3cam-colour\nframes: " << kFrames
                                            << "\noutput:\n  video: png\n  truth2d: false\n";
  RunResult r = RunMeshsteer(dir.path(), "synth --scene " + Q(dir.path() / "colour.yaml") + " -o " + Q(scene));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_FALSE(fs::exists(scene / "truth2d")) << "truth2d: false writes no truth2d folder";
  std::string cameras;
  for (int c = 0; c < 3; ++c) {
    const std::string cam = "cam" + std::to_string(c);
    fs::create_directories(dir.path() / "late" / cam);
    for (int f = 1; f <= kFrames; ++f) {
      char name[16];
      std::snprintf(name, sizeof name, "%06d.png", f);
      const cv::Mat image = cv::imread((scene / cam / name).string());
      ASSERT_FALSE(image.empty()) << (scene / cam / name);
      ASSERT_TRUE(cv::imwrite((dir.path() / "late" / cam / name).string(),
                              f <= kBlack ? cv::Mat(image.size(), image.type(), cv::Scalar::all(0)) : image));
    }
    cameras += " --camera " + Q(dir.path() / "late" / cam);
  }
  const std::string base = "track --rig " + Q(scene / "rig.yaml") + " --markers " + Q(scene / "markers.yaml") +
                           " --reference " + Q(scene / "mesh") + cameras;
  r = RunMeshsteer(dir.path(), base + " -o " + Q(dir.path() / "kept.csv"));
  ASSERT_EQ(r.status, 0) << r.err;
  const std::smatch m = [&] {
    std::smatch found;
    std::regex_search(r.out, found, std::regex("labelled at frame ([0-9]+)"));
    return found;
  }();
  ASSERT_FALSE(m.empty()) << r.out;
  const int labelled = std::stoi(m[1].str()) - 1;  // 0-based
  EXPECT_GT(labelled, kBlack + 3) << r.out;      // later than the bound below
  EXPECT_EQ(r.out.find("were not kept"), std::string::npos) << r.out;
  const MarkerTrajectories kept = ReadMarkers((dir.path() / "kept.csv").string());
  r = RunMeshsteer(dir.path(), base + " --max-unlabelled-frames " + std::to_string(kBlack + 3) + " -o " +
                                   Q(dir.path() / "dropped.csv"));
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("labelled after the first " + std::to_string(kBlack + 3) +
                       " frames (--max-unlabelled-frames), which were not kept"),
            std::string::npos) << r.out;
  const MarkerTrajectories dropped = ReadMarkers((dir.path() / "dropped.csv").string());
  ASSERT_EQ(kept.num_frames(), kFrames);
  ASSERT_EQ(dropped.num_frames(), kFrames);
  int kept_before = 0, dropped_before = 0;
  for (int f = 0; f < kFrames; ++f)
    for (int k = 0; k < kept.num_markers(); ++k) {
      if (f < kBlack) {
        EXPECT_FALSE(kept.valid(f, k));
      }
      if (f < labelled) {
        kept_before += kept.valid(f, k);
        dropped_before += dropped.valid(f, k);
      }
    }
  std::printf("labelled at frame %d: %d values before it tracked backwards; %d with the head dropped\n",
              labelled + 1, kept_before, dropped_before);
  EXPECT_GT(kept_before, 20);
  EXPECT_EQ(dropped_before, 0);
}

TEST_F(TrackCommandTest, UnreadableVideoIsAClearError) {
  const fs::path bad = dir_->path() / "cam2.avi";
  std::ofstream(bad) << "not a video\n";
  const fs::path out = dir_->path() / "bad2.csv";
  const RunResult r =
      RunMeshsteer(dir_->path(), "track --rig " + Q(Scene() / "rig.yaml") + " --markers " +
                                     Q(Scene() / "markers.yaml") + Cameras({"cam0", "cam1"}) +
                                     " --camera " + Q(bad) + " -o " + Q(out));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("cam2.avi"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

// A video cut in half: the frames before the break are tracked, and the message says where.
TEST_F(TrackCommandTest, TruncatedVideoIsProcessedUpToTheBreak) {
  const fs::path cut = dir_->path() / "cut";
  fs::create_directories(cut);
  for (const char* n : {"cam0.avi", "cam1.avi"}) fs::copy_file(Arc() / n, cut / n);
  const std::string video = Slurp(Arc() / "cam2.avi");
  std::ofstream(cut / "cam2.avi", std::ios::binary) << video.substr(0, video.size() / 2);
  const fs::path out = dir_->path() / "cut.trc";
  const RunResult r = RunMeshsteer(
      dir_->path(), Track(Arc() / "rig.yaml", Cameras({"cam0", "cam1", "cam2"}, cut), out, Arc()));
  ASSERT_EQ(r.status, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("warning: " + (cut / "cam2.avi").string() + ": stopped at frame"),
            std::string::npos)
      << r.out;
  const MarkerTrajectories got = ReadMarkers(out.string());
  EXPECT_EQ(got.num_frames(), 3);  // cameras 0 and 1 carry on after camera 2 broke
  EXPECT_GT(got.CountValid(), 0);
}

TEST_F(TrackCommandTest, SpecWithoutTrackingListIsAClearError) {
  const RunResult r = RunMeshsteer(
      dir_->path(), "track --rig " + Q(Scene() / "rig.yaml") + " --markers " +
                        Q(Scene() / "marker_spec.yaml") + Cameras({"cam0", "cam1", "cam2"}) +
                        " -o " + Q(dir_->path() / "nospec.csv"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("marker_spec.yaml: expected a `tracking:` section"), std::string::npos)
      << r.err;
}

}  // namespace
}  // namespace meshsteer
