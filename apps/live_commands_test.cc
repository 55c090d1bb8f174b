// `meshsteer live` (issue 7) on the synthetic world: the procedural horse's gallop model steered
// by a rendered trot (16 AprilTag cards, three 1280x720 cameras on a 90 degree arc).
// - Processed as fast as possible, live tracks exactly the markers `track` tracks from the same
//   videos, and makes a mesh for every frame once its markers have been seen.
// - Played in real time, its web view runs in headless Chromium (playwright-core): the page
//   shows mesh frames that move, the three camera images, and the latency.
// - The user's mistakes get clear messages.
// Speed is not asserted here (noisy machines): `docs/live.md` has the measured figures.
#include <gtest/gtest.h>

#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/formats/marker_io.h"
#include "apps/apps_test_util.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

namespace fs = std::filesystem;

using apps_testing::Meshsteer;
using apps_testing::Q;

std::string ReadText(const fs::path& path) { return testing::ReadTextFile(path); }

class LiveCommandTest : public ::testing::Test {
 protected:
  static constexpr int kFrames = 45;
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    const fs::path d = dir_->path();
    auto synth = [&](const std::string& name, const std::string& yaml) {
      apps_testing::Synth(d, name, yaml);
    };
    apps_testing::TrainGallopModel(d, Model());
    // Cameras on a 90 degree arc at 4 m (the preset's ring at 5.5 m shows most cards to one
    // camera only).
    const std::string arc =
        "cameras:\n  azimuth_start_deg: 20\n  azimuth_span_deg: 90\n  ring_radius_m: 4.0\n"
        "output:\n  truth2d: false\n";
    synth("trot", "preset: horse-trot-3cam\nframes: " + std::to_string(kFrames) + "\n" + arc);
    synth("short", "preset: horse-trot-3cam\nframes: 10\n" + arc);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static fs::path Dir() { return dir_->path(); }
  static fs::path Model() { return dir_->path() / "horse.msm"; }
  static std::string Cameras(const fs::path& take = Dir() / "trot") {
    std::string s;
    for (int c = 0; c < 3; ++c) s += " --camera " + Q(take / ("cam" + std::to_string(c) + ".avi"));
    return s;
  }
  static std::string Live(const std::string& cameras = Cameras(),
                          const fs::path& spec = Dir() / "trot" / "markers.yaml",
                          const fs::path& rig = Dir() / "trot" / "rig.yaml") {
    return "live --rig " + Q(rig) + " --markers " + Q(spec) + " --model " + Q(Model()) + cameras;
  }
  static testing::TempDir* dir_;
};
testing::TempDir* LiveCommandTest::dir_ = nullptr;

TEST_F(LiveCommandTest, TracksWhatTrackTracksAndMakesAMeshEveryFrame) {
  const fs::path d = Dir();
  const testing::ProgramResult live =
      Meshsteer(d, Live() + " --no-view --no-tracking-windows --markers-out " + Q(d / "live.csv") + " --stats-out " +
                       Q(d / "live.json"));
  ASSERT_EQ(live.status, 0) << live.err << live.out;
  std::printf("%s", live.out.c_str());
  const testing::ProgramResult track =
      Meshsteer(d, "track --rig " + Q(d / "trot" / "rig.yaml") + " --markers " +
                       Q(d / "trot" / "markers.yaml") + Cameras() + " --fill-gaps 0 -o " +
                       Q(d / "track.csv"));
  ASSERT_EQ(track.status, 0) << track.err;
  // With --fill-gaps 0 every gap between tracked values is left missing, and track says so.
  EXPECT_NE(track.out.find("left missing: "), std::string::npos) << track.out;
  const MarkerTrajectories a = ReadMarkers((d / "live.csv").string());
  const MarkerTrajectories b = ReadMarkers((d / "track.csv").string());
  ASSERT_EQ(a.num_frames(), kFrames);
  ASSERT_EQ(b.num_frames(), kFrames);
  ASSERT_EQ(a.num_markers(), b.num_markers());
  int values = 0;
  for (int f = 0; f < kFrames; ++f)
    for (int m = 0; m < a.num_markers(); ++m) {
      ASSERT_EQ(a.valid(f, m), b.valid(f, m)) << "frame " << f << " marker " << m;
      if (!a.valid(f, m)) continue;
      ++values;
      EXPECT_LT((a.position(f, m) - b.position(f, m)).norm(), 1e-6) << f << " " << m;
    }
  EXPECT_GT(values, 60);
  // Every frame set gives a mesh once each marker has been seen or placed by the rest layout.
  const std::string stats = ReadText(d / "live.json");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(stats, m, std::regex(R"("sets":(\d+),"meshes":(\d+),"waiting_sets":(\d+))")))
      << stats;
  EXPECT_EQ(std::stoi(m[1].str()), kFrames);
  EXPECT_EQ(std::stoi(m[2].str()) + std::stoi(m[3].str()), kFrames);
  EXPECT_GT(std::stoi(m[2].str()), kFrames / 2);
  EXPECT_NE(live.out.find("latency frame arrival -> mesh"), std::string::npos) << live.out;
}

// Fraction of the view area's pixels (left of the camera column, below the status line) that
// differ by more than 24 grey levels, and that look like the mesh's skin (R > G > B, warm).
struct ViewPixels {
  double changed = 0.0, skin_a = 0.0, skin_b = 0.0;
};
ViewPixels CompareViews(const fs::path& a_path, const fs::path& b_path) {
  const cv::Mat a = cv::imread(a_path.string()), b = cv::imread(b_path.string());
  ViewPixels v;
  if (a.empty() || b.empty() || a.size() != b.size()) return v;
  long changed = 0, skin_a = 0, skin_b = 0, total = 0;
  auto skin = [](const cv::Vec3b& p) { return p[2] > p[1] && p[1] > p[0] && p[2] - p[0] > 40; };
  for (int y = 40; y < a.rows; ++y)
    for (int x = 0; x < a.cols - 345; ++x) {
      const cv::Vec3b pa = a.at<cv::Vec3b>(y, x), pb = b.at<cv::Vec3b>(y, x);
      ++total;
      if (std::abs(pa[0] - pb[0]) + std::abs(pa[1] - pb[1]) + std::abs(pa[2] - pb[2]) > 72) ++changed;
      skin_a += skin(pa);
      skin_b += skin(pb);
    }
  v.changed = static_cast<double>(changed) / total;
  v.skin_a = static_cast<double>(skin_a) / total;
  v.skin_b = static_cast<double>(skin_b) / total;
  return v;
}

TEST_F(LiveCommandTest, ThePageInHeadlessChromiumShowsTheMeshMoving) {
  const fs::path modules = fs::path(MESHSTEER_WEB_DIR) / "node_modules";
  if (std::system("command -v node > /dev/null 2>&1") != 0 || !fs::exists("/usr/bin/chromium") ||
      !fs::exists(modules / "playwright-core") || !fs::exists(modules / "three"))
    GTEST_SKIP() << "needs node, /usr/bin/chromium and npm's three and playwright-core in "
                 << modules << " (bash .ci/setup test installs them)";
  const fs::path d = Dir() / "view";
  fs::create_directories(d);
  const fs::path log = d / "live.log", pid_file = d / "live.pid";
  const std::string command = std::string("'") + MESHSTEER_BINARY + "' " + Live() +
                              " --realtime --loop --seconds 300 --port 0 --stats-out " +
                              Q(d / "stats.json");
  ASSERT_EQ(std::system(("sh -c \"exec " + command + "\" > " + Q(log) + " 2>&1 & echo $! > " +
                         Q(pid_file))
                            .c_str()),
            0);
  const int pid = std::stoi(ReadText(pid_file));
  std::string url;
  for (int i = 0; i < 600 && url.empty(); ++i) {
    std::smatch m;
    const std::string text = ReadText(log);
    if (std::regex_search(text, m, std::regex(R"(view: (http://\S+))"))) url = m[1].str();
    else std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_FALSE(url.empty()) << ReadText(log);
  const testing::ProgramResult page = testing::RunProgram(
      d, "node '" + std::string(MESHSTEER_SOURCE_DIR) + "/apps/live_view_check.cjs' '" + url +
             "' " + Q(d) + " " + Q(modules));
  kill(pid, SIGTERM);  // live stops cleanly on SIGTERM and writes its figures
  for (int i = 0; i < 300 && fs::exists("/proc/" + std::to_string(pid)); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const std::string live_log = ReadText(log);
  std::printf("page: %s\nlive:\n%s", page.out.c_str(), live_log.c_str());
  ASSERT_EQ(page.status, 0) << page.err;
  EXPECT_EQ(page.out.find("\"failure\""), std::string::npos) << page.out;
  EXPECT_EQ(page.out.find("{\"errors\":[]"), 0u) << "the page reported errors: " << page.out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(page.out, m,
                                std::regex(R"re("first":\{"frame":(\d+),"shown":(\d+).*"second":\{"frame":(\d+),"shown":(\d+),"text":"([^"]*)","cameras":(\d+),"camera_images":(\d+))re")))
      << page.out;
  const int first_frame = std::stoi(m[1].str()), second_frame = std::stoi(m[3].str());
  EXPECT_GE(std::stoi(m[2].str()), 3);
  EXPECT_GE(second_frame, first_frame + 15);
  EXPECT_GT(std::stoi(m[4].str()), std::stoi(m[2].str()));
  EXPECT_NE(m[5].str().find("latency frame"), std::string::npos) << m[5].str();
  EXPECT_EQ(std::stoi(m[6].str()), 3);
  EXPECT_EQ(std::stoi(m[7].str()), 3) << "camera images that reached the page: " << page.out;
  // The mesh is drawn (skin-coloured pixels in the view) and it moved between the screenshots.
  const ViewPixels v = CompareViews(d / "live_1.png", d / "live_2.png");
  std::printf("view: %.1f %% of the pixels changed; skin %.1f %% / %.1f %%\n", 100 * v.changed,
              100 * v.skin_a, 100 * v.skin_b);
  EXPECT_GT(v.skin_a, 0.02);
  EXPECT_GT(v.skin_b, 0.02);
  EXPECT_GT(v.changed, 0.005);
  // live saw the page's reports and stopped cleanly.
  EXPECT_NE(live_log.find("stopped: interrupted"), std::string::npos) << live_log;
  ASSERT_TRUE(std::regex_search(live_log, m, std::regex(R"(view: (\d+) frames shown)"))) << live_log;
  EXPECT_GT(std::stoi(m[1].str()), 3);
  EXPECT_NE(ReadText(d / "stats.json").find("\"frames_shown\""), std::string::npos);
}

TEST_F(LiveCommandTest, MistakesGetClearMessages) {
  const fs::path d = Dir();
  // A model trained with another marker spec.
  std::string spec = ReadText(d / "trot" / "markers.yaml");
  spec = std::regex_replace(spec, std::regex("hoof_fl"), "front_left_foot");
  std::ofstream(d / "renamed.yaml") << spec;
  testing::ProgramResult r = Meshsteer(d, Live(Cameras(), d / "renamed.yaml") + " --no-view");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("another marker spec"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("hoof_fl"), std::string::npos) << r.err;
  // Videos of different lengths.
  const std::string mixed = " --camera " + Q(d / "trot" / "cam0.avi") + " --camera " +
                            Q(d / "short" / "cam1.avi") + " --camera " + Q(d / "trot" / "cam2.avi");
  r = Meshsteer(d, Live(mixed) + " --no-view");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("frames"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("one take"), std::string::npos) << r.err;
  // Two cameras for a rig of three.
  r = Meshsteer(d, "live --rig " + Q(d / "trot" / "rig.yaml") + " --markers " +
                       Q(d / "trot" / "markers.yaml") + " --model " + Q(Model()) + " --camera " +
                       Q(d / "trot" / "cam0.avi") + " --camera " + Q(d / "trot" / "cam1.avi") +
                       " --no-view");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("the rig has 3 cameras"), std::string::npos) << r.err;
  // Sliced full searches with searches that are not blocking, or without tracking windows.
  r = Meshsteer(d, Live() + " --no-view --full-search-slices 3 --background-full-searches");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("--full-search-slices"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--background-full-searches"), std::string::npos) << r.err;
  r = Meshsteer(d, Live() + " --no-view --full-search-slices 2 --no-tracking-windows");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("--no-tracking-windows"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace meshsteer
