#include "samples/render/effects.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <opencv2/videoio.hpp>
#include <sstream>

#include "core/error.h"
#include "samples/render/renderer.h"
#include "samples/render/test_scenes.h"
#include "samples/render/writers.h"
#include "tests/testing/testing.h"

namespace meshsteer::render {
namespace {

double StdOf(const Image8& img, int channel, double* mean_out = nullptr) {
  double s = 0, s2 = 0;
  const int n = img.width * img.height;
  for (int i = 0; i < n; ++i) {
    const double v = img.data[static_cast<std::size_t>(3 * i + channel)];
    s += v;
    s2 += v * v;
  }
  const double mean = s / n;
  if (mean_out) *mean_out = mean;
  return std::sqrt(s2 / n - mean * mean);
}

TEST(EffectsTest, NoiseStdMatchesRequest) {
  const int w = 400, h = 300;
  for (double level : {40.0, 120.0}) {
    std::vector<float> flat(static_cast<std::size_t>(w * h * 3), static_cast<float>(level));
    ImageEffectsOptions o;
    o.read_noise_std_dn = 3.0;
    Image8 out;
    ApplyImageEffects(o, 1, flat, w, h, &out);
    double mean;
    const double sd = StdOf(out, 1, &mean);
    // Quantisation adds 1/12 DN^2.
    EXPECT_NEAR(sd, std::sqrt(9.0 + 1.0 / 12), 0.05) << level;
    EXPECT_NEAR(mean, level, 0.05);
    o.shot_noise_dn = 0.5;  // variance 9 + 0.5 * level
    ApplyImageEffects(o, 2, flat, w, h, &out);
    EXPECT_NEAR(StdOf(out, 2), std::sqrt(9.0 + 0.5 * level + 1.0 / 12), 0.08) << level;
  }
}

TEST(EffectsTest, GainWhiteBalanceAndJpeg) {
  const int w = 64, h = 48;
  std::vector<float> flat(static_cast<std::size_t>(w * h * 3), 100.f);
  ImageEffectsOptions o;
  o.exposure_gain = 1.5;
  o.white_balance_rgb = Eigen::Vector3d(1.2, 1.0, 0.5);  // R G B
  Image8 out;
  ApplyImageEffects(o, 0, flat, w, h, &out);
  EXPECT_EQ(out.at(3, 4, 0), 75);   // B: 100 * 1.5 * 0.5
  EXPECT_EQ(out.at(3, 4, 1), 150);  // G
  EXPECT_EQ(out.at(3, 4, 2), 180);  // R
  o = ImageEffectsOptions();
  o.jpeg_quality = 50;
  std::vector<float> ramp(flat.size());
  for (std::size_t i = 0; i < ramp.size(); ++i) ramp[i] = static_cast<float>((i * 7) % 256);
  Image8 plain, jpeg;
  ApplyImageEffects(ImageEffectsOptions(), 0, ramp, w, h, &plain);
  ApplyImageEffects(o, 0, ramp, w, h, &jpeg);
  EXPECT_NE(plain.data, jpeg.data);
  o.jpeg_quality = 101;
  EXPECT_FALSE(o.Check().empty());
  o = ImageEffectsOptions();
  o.exposure_gain = std::nan("");
  EXPECT_FALSE(o.Check().empty());
  EXPECT_THROW(ApplyImageEffects(o, 0, flat, w, h, &out), InputError);
}

TEST(EffectsTest, FrameTimesStatistics) {
  FrameTimingOptions o;
  o.fps = 30;
  o.jitter_std_s = 0.002;
  o.drop_probability = 0.05;
  o.seed = meshsteer::testing::TestSeed();
  const int n = 40000;
  const std::vector<FrameTime> t = GenerateFrameTimes(o, n);
  ASSERT_EQ(static_cast<int>(t.size()), n);
  int dropped = 0;
  double s = 0, s2 = 0;
  for (int i = 0; i < n; ++i) {
    dropped += t[static_cast<std::size_t>(i)].dropped;
    const double j = t[static_cast<std::size_t>(i)].timestamp_s - t[static_cast<std::size_t>(i)].nominal_time_s;
    s += j;
    s2 += j * j;
    if (i > 0) {
      EXPECT_GT(t[static_cast<std::size_t>(i)].timestamp_s,
                t[static_cast<std::size_t>(i - 1)].timestamp_s);
    }
  }
  const double rate = static_cast<double>(dropped) / n;
  EXPECT_NEAR(rate, 0.05, 4 * std::sqrt(0.05 * 0.95 / n));
  EXPECT_NEAR(s / n, 0.0, 4 * 0.002 / std::sqrt(n));
  EXPECT_NEAR(std::sqrt(s2 / n), 0.002, 0.002 * 0.03);
  // Deterministic.
  EXPECT_EQ(GenerateFrameTimes(o, 100)[57].timestamp_s, t[57].timestamp_s);
  o.drop_probability = 1.0;
  EXPECT_THROW(GenerateFrameTimes(o, 10), InputError);
  o.drop_probability = 0;
  o.jitter_std_s = 0.01;  // >= 0.25 / fps
  EXPECT_FALSE(o.Check().empty());
  o.jitter_std_s = 0;
  o.fps = -1;
  EXPECT_THROW(GenerateFrameTimes(o, 10), InputError);
}

TEST(WritersTest, AviFolderAndCsv) {
  meshsteer::testing::TempDir dir;
  CameraRig rig;
  rig.cameras = {testing::MakeRigCamera("cam0", testing::MakeCamera(320, 240, 260, -0.1),
                                        Eigen::Vector3d(0, 1, 2), Eigen::Vector3d(0, 0.8, 0))};
  auto renderer = Renderer::Create(RenderOptions(), rig);
  FrameTimingOptions timing;
  timing.drop_probability = 0.2;
  timing.jitter_std_s = 0.001;
  const std::vector<FrameTime> times = GenerateFrameTimes(timing, 12);
  MjpegAviWriter avi(dir / "cam0.avi", 320, 240, timing.fps, 90);
  ImageFolderWriter folder(dir / "cam0_png");
  std::vector<std::pair<int, double>> stamps;
  std::vector<FrameTruth> truth;
  for (const FrameTime& t : times) {
    if (t.dropped) continue;
    Scene s;
    SceneMarker m;
    m.name = "m0";
    m.position_in_world_m = Eigen::Vector3d(0.1 * std::sin(t.timestamp_s * 6), 0.8, 0);
    m.normal_in_world = Eigen::Vector3d::UnitZ();
    s.markers.push_back(m);
    const RenderedFrame f = renderer->Render(0, s, static_cast<std::uint64_t>(t.nominal_index));
    const int index = avi.num_frames();
    avi.Write(f.image);
    folder.Write(f.image);
    stamps.emplace_back(index, t.timestamp_s);
    truth.push_back(FrameTruth{index, f.truth});
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "cam0.avi"));  // not before Commit
  avi.Commit();
  folder.Commit();
  WriteTimestampsCsv(dir / "timestamps.csv", stamps);
  WriteTruthCsv(dir / "truth2d.csv", truth);
  const int written = static_cast<int>(stamps.size());
  ASSERT_GT(written, 3);
  cv::VideoCapture cap((dir / "cam0.avi").string(), cv::CAP_OPENCV_MJPEG);
  ASSERT_TRUE(cap.isOpened());
  int read = 0;
  cv::Mat frame;
  while (cap.read(frame)) {
    EXPECT_EQ(frame.cols, 320);
    EXPECT_EQ(frame.rows, 240);
    ++read;
  }
  EXPECT_EQ(read, written);
  EXPECT_TRUE(std::filesystem::exists(dir / "cam0_png" / "000001.png"));
  char last[32];
  std::snprintf(last, sizeof(last), "%06d.png", written);
  EXPECT_TRUE(std::filesystem::exists(dir / "cam0_png" / last));
  std::ifstream ts(dir / "timestamps.csv");
  std::string line;
  std::getline(ts, line);
  EXPECT_EQ(line, "frame_index,timestamp_s");
  int lines = 0;
  while (std::getline(ts, line)) ++lines;
  EXPECT_EQ(lines, written);
  std::ifstream tr(dir / "truth2d.csv");
  std::getline(tr, line);
  EXPECT_EQ(line, "frame,target,point,u,v,visible");
  std::getline(tr, line);
  EXPECT_EQ(line.rfind("0,m0,0,", 0), 0u) << line;
  EXPECT_THROW(ImageFolderWriter(dir / "x", "bmp"), InputError);
}

}  // namespace
}  // namespace meshsteer::render
