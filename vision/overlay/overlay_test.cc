// Overlay frames and videos on ground truth: a webcam of the reconstruct test rigs, a blank grey
// frame, known 3D markers and their observations; the colours are checked at the pixels where
// the geometry puts them, and the videos are read back through OpenCV.
#include "vision/overlay/overlay.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "core/error.h"
#include "tests/testing/testing.h"
#include "vision/reconstruct/test_rigs.h"

namespace meshsteer::overlay {
namespace {

namespace fs = std::filesystem;

constexpr std::uint8_t kGrey = 128;

struct GreyFrame {
  int width, height, channels;
  std::vector<std::uint8_t> pixels;
  GreyFrame(int w, int h, int c = 1, std::uint8_t value = kGrey)
      : width(w), height(h), channels(c), pixels(static_cast<std::size_t>(w) * h * c, value) {}
  ImageView view() const {
    return ImageView{width, height, channels, static_cast<std::size_t>(width) * channels,
                     pixels.data()};
  }
};

// The scene: marker 0 triangulated and detected 25 px right, 15 px up of its reprojection;
// marker 1 detected but not triangulated; marker 2 triangulated but not detected by this camera.
struct Scene {
  RigCamera camera = reconstruct::RingRig({0.0, 120.0}).cameras[0];
  MarkerFrame markers;
  FrameObservations observations;
  std::vector<std::string> names = {"nose", "tail", "hoof"};
  Eigen::Vector2d reprojection0, reprojection2, detection0, detection1;

  Scene() {
    markers.positions_m.resize(3, 3);
    markers.positions_m.col(0) = Eigen::Vector3d(0.1, 1.1, 0.05);
    markers.positions_m.col(1).setConstant(std::numeric_limits<double>::quiet_NaN());
    markers.positions_m.col(2) = Eigen::Vector3d(-0.3, 0.8, -0.1);
    markers.valid = {true, false, true};
    reprojection0 = *camera.camera.Project(camera.cam_from_world * markers.positions_m.col(0));
    reprojection2 = *camera.camera.Project(camera.cam_from_world * markers.positions_m.col(2));
    detection0 = reprojection0 + Eigen::Vector2d(25.0, -15.0);
    detection1 = Eigen::Vector2d(900.3, 500.6);
    observations.camera = CameraId(0);
    observations.frame_index = 12;
    observations.observations = {Observation2D{MarkerId(0), detection0, 1.0},
                                 Observation2D{MarkerId(1), detection1, 1.0}};
  }
};

Bgr At(const OverlayImage& image, const Eigen::Vector2d& p) {
  return image.at(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
}

::testing::AssertionResult IsColour(const OverlayImage& image, const Eigen::Vector2d& p,
                                    const Bgr& expected) {
  const Bgr c = At(image, p);
  if (c == expected) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "pixel (" << p.x() << ", " << p.y() << ") is BGR (" << int(c.b) << ", " << int(c.g)
         << ", " << int(c.r) << "), expected (" << int(expected.b) << ", " << int(expected.g)
         << ", " << int(expected.r) << ")";
}

// Pixels of (about) a colour in a box: text is anti-aliased, so the test allows a margin.
int CountNear(const OverlayImage& image, int x0, int y0, int x1, int y1, const Bgr& colour) {
  int n = 0;
  for (int y = std::max(0, y0); y < std::min(image.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(image.width, x1); ++x) {
      const Bgr c = image.at(x, y);
      if (std::abs(c.b - colour.b) < 40 && std::abs(c.g - colour.g) < 40 &&
          std::abs(c.r - colour.r) < 40)
        ++n;
    }
  return n;
}

TEST(DrawOverlay, ColoursAtTheProjectedAndObservedPixels) {
  const Scene scene;
  const GreyFrame frame(1280, 720);
  const OverlayImage out = DrawOverlay({}, frame.view(), scene.camera, scene.observations,
                                       scene.markers, scene.names, OverlayHeader("cam0", 12, 0.4));
  ASSERT_EQ(out.width, 1280);
  ASSERT_EQ(out.height, 720);
  ASSERT_EQ(out.bgr.size(), 1280u * 720u * 3u);
  const double r = out.marker_radius_px;
  EXPECT_EQ(r, 10);  // automatic at 720 px

  // Reprojections: magenta crosses, at the centre and along the arms.
  for (const Eigen::Vector2d& p : {scene.reprojection0, scene.reprojection2}) {
    EXPECT_TRUE(IsColour(out, p, kReprojectionColour));
    EXPECT_TRUE(IsColour(out, p + Eigen::Vector2d(0.6 * r, 0), kReprojectionColour));
    EXPECT_TRUE(IsColour(out, p + Eigen::Vector2d(0, -0.6 * r), kReprojectionColour));
    // Between the arms: the image shows through.
    EXPECT_TRUE(IsColour(out, p + Eigen::Vector2d(0.6 * r, 0.6 * r), Bgr{kGrey, kGrey, kGrey}));
  }
  // Detections: rings of radius r around the observed pixel, hollow (the feature stays visible).
  for (const Eigen::Vector2d& dir : {Eigen::Vector2d(1, 0), Eigen::Vector2d(-1, 0),
                                     Eigen::Vector2d(0, 1), Eigen::Vector2d(0, -1)}) {
    EXPECT_TRUE(IsColour(out, scene.detection1 + r * dir, kUntriangulatedColour));
  }
  EXPECT_TRUE(IsColour(out, scene.detection1, Bgr{kGrey, kGrey, kGrey}));
  // Marker 0's ring: the side away from the residual line (which leaves towards lower left).
  EXPECT_TRUE(IsColour(out, scene.detection0 + r * Eigen::Vector2d(1, 0), kDetectionColour));
  EXPECT_TRUE(IsColour(out, scene.detection0 + r * Eigen::Vector2d(0, -1), kDetectionColour));
  // The residual: a yellow line from the detection to the reprojection of marker 0.
  EXPECT_TRUE(IsColour(out, 0.5 * (scene.detection0 + scene.reprojection0), kResidualColour));
  // Nothing where nothing is.
  EXPECT_TRUE(IsColour(out, Eigen::Vector2d(200, 650), Bgr{kGrey, kGrey, kGrey}));

  EXPECT_EQ(out.stats.detections, 2);
  EXPECT_EQ(out.stats.untriangulated, 1);
  EXPECT_EQ(out.stats.reprojected, 2);
  EXPECT_EQ(out.stats.residuals, 1);
  EXPECT_NEAR(out.stats.mean_residual_px, std::hypot(25.0, 15.0), 1e-9);
  EXPECT_NEAR(out.stats.max_residual_px, std::hypot(25.0, 15.0), 1e-9);
}

TEST(DrawOverlay, GreyBgrAndBgraFramesGiveTheSameOverlay) {
  const Scene scene;
  const GreyFrame grey(1280, 720, 1), bgr(1280, 720, 3), bgra(1280, 720, 4);
  const auto draw = [&](const GreyFrame& f) {
    return DrawOverlay({}, f.view(), scene.camera, scene.observations, scene.markers, scene.names,
                       "cam0");
  };
  const OverlayImage a = draw(grey);
  EXPECT_EQ(a.bgr, draw(bgr).bgr);
  EXPECT_EQ(a.bgr, draw(bgra).bgr);
}

TEST(DrawOverlay, NamesLegendAndResidualScale) {
  const Scene scene;
  const GreyFrame frame(1280, 720);
  OverlayOptions plain;
  plain.draw_names = false;
  plain.draw_legend = false;
  const OverlayImage with = DrawOverlay({}, frame.view(), scene.camera, scene.observations,
                                        scene.markers, scene.names, "cam0");
  const OverlayImage without = DrawOverlay(plain, frame.view(), scene.camera, scene.observations,
                                           scene.markers, scene.names, "cam0");
  // Names: right of the ring, in the ring's colour (orange for marker 1), magenta beside the
  // cross of marker 2 (not detected here).
  const int r = with.marker_radius_px;
  const auto label_box = [&](const OverlayImage& im, const Eigen::Vector2d& p, int dy,
                             const Bgr& c) {
    return CountNear(im, static_cast<int>(p.x()) + r + 4, static_cast<int>(p.y()) + dy - 25,
                     static_cast<int>(p.x()) + r + 80, static_cast<int>(p.y()) + dy + 25, c);
  };
  EXPECT_GT(label_box(with, scene.detection1, 0, kUntriangulatedColour), 10);
  EXPECT_EQ(label_box(without, scene.detection1, 0, kUntriangulatedColour), 0);
  EXPECT_GT(label_box(with, scene.reprojection2, 2 * r, kReprojectionColour), 10);
  EXPECT_EQ(label_box(without, scene.reprojection2, 2 * r, kReprojectionColour), 0);
  // The legend band darkens the top of the frame (its right end holds no text at this width).
  EXPECT_TRUE(IsColour(with, Eigen::Vector2d(1275, 3), Bgr{45, 45, 45}));
  EXPECT_TRUE(IsColour(without, Eigen::Vector2d(1275, 3), Bgr{kGrey, kGrey, kGrey}));
  EXPECT_GT(CountNear(with, 0, 0, 400, 60, Bgr{255, 255, 255}), 50);  // header text

  // Residual magnified 2x: the line reaches past the cross, to d + 2 (p - d).
  const Eigen::Vector2d d = scene.detection0, p = scene.reprojection0;
  const Eigen::Vector2d beyond = d + 1.8 * (p - d);
  EXPECT_TRUE(IsColour(without, beyond, Bgr{kGrey, kGrey, kGrey}));
  OverlayOptions scaled = plain;
  scaled.residual_scale = 2.0;
  const OverlayImage magnified = DrawOverlay(scaled, frame.view(), scene.camera, scene.observations,
                                             scene.markers, scene.names, "");
  EXPECT_TRUE(IsColour(magnified, beyond, kResidualColour));
  EXPECT_TRUE(IsColour(magnified, p, kReprojectionColour));  // the cross stays on top
}

TEST(DrawOverlay, TagOutlinesAndNo3D) {
  const Scene scene;
  const GreyFrame frame(1280, 720);
  OverlayOptions plain;
  plain.draw_names = false;
  plain.draw_legend = false;
  TagOutline tag;
  tag.marker = MarkerId(1);
  const Eigen::Vector2d c = scene.detection1;
  tag.corners_px = {c + Eigen::Vector2d(-30, 30), c + Eigen::Vector2d(30, 30),
                    c + Eigen::Vector2d(30, -30), c + Eigen::Vector2d(-30, -30)};
  const OverlayImage out = DrawOverlay(plain, frame.view(), scene.camera, scene.observations,
                                       scene.markers, scene.names, "", {tag});
  EXPECT_TRUE(IsColour(out, c + Eigen::Vector2d(0, 30), kUntriangulatedColour));   // bottom side
  EXPECT_TRUE(IsColour(out, c + Eigen::Vector2d(-30, 0), kUntriangulatedColour));  // left side

  // Without any 3D markers: every detection is green, nothing is reprojected.
  const OverlayImage none = DrawOverlay(plain, frame.view(), scene.camera, scene.observations,
                                        MarkerFrame(), scene.names, "");
  EXPECT_TRUE(IsColour(none, scene.detection1 + Eigen::Vector2d(none.marker_radius_px, 0),
                       kDetectionColour));
  EXPECT_TRUE(IsColour(none, scene.reprojection0, Bgr{kGrey, kGrey, kGrey}));
  EXPECT_EQ(none.stats.detections, 2);
  EXPECT_EQ(none.stats.untriangulated, 0);
  EXPECT_EQ(none.stats.reprojected, 0);
  EXPECT_EQ(none.stats.residuals, 0);
}

TEST(DrawOverlay, SizesScaleWithTheImage) {
  // The same camera at half resolution (intrinsics halved): the marks are half as big and at
  // the projected pixels of the small camera.
  Scene scene;
  Camera::Params p = scene.camera.camera.params();
  p.head<4>() *= 0.5;
  scene.camera.camera = Camera(640, 360, p);
  const GreyFrame frame(640, 360);
  const Eigen::Vector2d q =
      *scene.camera.camera.Project(scene.camera.cam_from_world * scene.markers.positions_m.col(2));
  const OverlayImage out = DrawOverlay({}, frame.view(), scene.camera, FrameObservations(),
                                       scene.markers, scene.names, "small");
  EXPECT_EQ(out.marker_radius_px, 5);
  EXPECT_TRUE(IsColour(out, q, kReprojectionColour));
  EXPECT_EQ(out.stats.reprojected, 2);
}

TEST(DrawOverlay, BadInputsSayWhatIsWrong) {
  const Scene scene;
  const GreyFrame small(640, 360);
  std::string msg = testing::InputErrorMessage([&] {
    DrawOverlay({}, small.view(), scene.camera, scene.observations, scene.markers, scene.names, "");
  });
  EXPECT_NE(msg.find("640 x 360"), std::string::npos) << msg;
  EXPECT_NE(msg.find("calibrated for 1280 x 720"), std::string::npos) << msg;
  EXPECT_NE(msg.find("cam0"), std::string::npos) << msg;

  msg = testing::InputErrorMessage([&] {
    DrawOverlay({}, ImageView(), scene.camera, scene.observations, scene.markers, scene.names, "");
  });
  EXPECT_NE(msg.find("empty"), std::string::npos) << msg;

  const GreyFrame frame(1280, 720);
  MarkerFrame broken = scene.markers;
  broken.valid.pop_back();
  msg = testing::InputErrorMessage([&] {
    DrawOverlay({}, frame.view(), scene.camera, scene.observations, broken, scene.names, "");
  });
  EXPECT_NE(msg.find("3 positions but 2 validity flags"), std::string::npos) << msg;

  OverlayOptions bad;
  bad.residual_scale = 0.0;
  msg = testing::InputErrorMessage([&] {
    DrawOverlay(bad, frame.view(), scene.camera, scene.observations, scene.markers, scene.names,
                "");
  });
  EXPECT_NE(msg.find("residual_scale"), std::string::npos) << msg;
}

TEST(DrawOverlay, HeaderText) {
  EXPECT_EQ(OverlayHeader("cam1", 41, 1.3666666), "cam1  frame 41  1.367 s");
}

// A frame of uniform grey `level` (BGR) with a white square whose left edge is at x = k * 10.
GreyFrame NumberedFrame(int w, int h, int k) {
  GreyFrame f(w, h, 3, static_cast<std::uint8_t>(40 + 20 * k));
  for (int y = h / 4; y < h / 2; ++y)
    for (int x = k * 10; x < k * 10 + 40 && x < w; ++x)
      for (int c = 0; c < 3; ++c) f.pixels[(static_cast<std::size_t>(y) * w + x) * 3 + c] = 255;
  return f;
}

TEST(OverlayWriter, WritesOneMjpegAviPerCameraThatOpenCvReadsBack) {
  testing::TempDir tmp;
  const fs::path dir = tmp / "overlay" / "take1";  // parents are created
  OverlayWriterOptions options;
  options.max_width = 640;
  options.rate_hz = 25.0;
  OverlayWriter writer(dir.string(), options);
  constexpr int kFrames = 6;
  for (int k = 0; k < kFrames; ++k) {
    const GreyFrame big = NumberedFrame(1280, 720, k);
    EXPECT_EQ(writer.Write("cam0", big.view()), "");
    const GreyFrame small(320, 180, 1, static_cast<std::uint8_t>(200 - 10 * k));
    EXPECT_EQ(writer.Write("/dev/video2", small.view()), "");
  }
  const OverlayWriterSummary summary = writer.Close();
  EXPECT_TRUE(summary.ok()) << summary.Message();
  EXPECT_EQ(summary.frames, 2 * kFrames);
  ASSERT_EQ(summary.videos.size(), 2u);
  EXPECT_EQ(summary.videos[0].camera_name, "cam0");
  EXPECT_EQ(summary.videos[0].path, (dir / "cam0_overlay.avi").string());
  EXPECT_EQ(summary.videos[0].width, 640);
  EXPECT_EQ(summary.videos[0].height, 360);
  EXPECT_EQ(summary.videos[1].path, (dir / "_dev_video2_overlay.avi").string());
  EXPECT_EQ(summary.videos[1].width, 320);  // narrower than max_width: kept
  EXPECT_EQ(summary.videos[1].frames, kFrames);
  EXPECT_NE(summary.Message().find("cam0_overlay.avi: 6 frames, 640x360"), std::string::npos)
      << summary.Message();
  EXPECT_EQ(writer.Close().frames, 2 * kFrames);  // idempotent

  cv::VideoCapture cam0((dir / "cam0_overlay.avi").string(), cv::CAP_FFMPEG);
  ASSERT_TRUE(cam0.isOpened());
  EXPECT_EQ(cam0.get(cv::CAP_PROP_FRAME_COUNT), kFrames);
  EXPECT_EQ(cam0.get(cv::CAP_PROP_FRAME_WIDTH), 640);
  EXPECT_EQ(cam0.get(cv::CAP_PROP_FRAME_HEIGHT), 360);
  EXPECT_NEAR(cam0.get(cv::CAP_PROP_FPS), 25.0, 1e-6);
  int read = 0;
  cv::Mat m;
  while (cam0.read(m)) {
    ASSERT_EQ(m.cols, 640);
    ASSERT_EQ(m.rows, 360);
    // The frames come back in order: background level and the square's position (halved).
    const cv::Vec3b bg = m.at<cv::Vec3b>(300, 600);
    EXPECT_NEAR(bg[1], 40 + 20 * read, 6) << "frame " << read;
    const cv::Vec3b square = m.at<cv::Vec3b>(135, read * 5 + 10);
    EXPECT_GT(square[1], 235) << "frame " << read;
    ++read;
  }
  EXPECT_EQ(read, kFrames);

  cv::VideoCapture cam2((dir / "_dev_video2_overlay.avi").string(), cv::CAP_FFMPEG);
  ASSERT_TRUE(cam2.isOpened());
  read = 0;
  while (cam2.read(m)) {
    EXPECT_EQ(m.cols, 320);
    EXPECT_EQ(m.rows, 180);
    EXPECT_NEAR(m.at<cv::Vec3b>(90, 160)[0], 200 - 10 * read, 6) << "frame " << read;
    ++read;
  }
  EXPECT_EQ(read, kFrames);
}

TEST(OverlayWriter, OverlayImagesFromSeveralThreads) {
  const Scene scene;
  testing::TempDir tmp;
  OverlayWriter writer(tmp.path().string());
  constexpr int kFrames = 4;
  auto work = [&](const std::string& name) {
    const GreyFrame frame(1280, 720);
    for (int k = 0; k < kFrames; ++k) {
      const OverlayImage img =
          DrawOverlay({}, frame.view(), scene.camera, scene.observations, scene.markers,
                      scene.names, OverlayHeader(name, k, k / 30.0));
      EXPECT_EQ(writer.Write(name, img.view()), "");
    }
  };
  std::thread a(work, "cam0"), b(work, "cam1");
  a.join();
  b.join();
  const OverlayWriterSummary summary = writer.Close();
  ASSERT_EQ(summary.videos.size(), 2u);
  EXPECT_EQ(summary.frames, 2 * kFrames);
  for (const OverlayVideo& v : summary.videos) {
    cv::VideoCapture cap(v.path, cv::CAP_FFMPEG);
    ASSERT_TRUE(cap.isOpened()) << v.path;
    int n = 0;
    cv::Mat m;
    while (cap.read(m)) {
      // The reprojection cross survives JPEG: magenta-ish at its centre.
      const cv::Vec3b c = m.at<cv::Vec3b>(static_cast<int>(std::lround(scene.reprojection0.y())),
                                          static_cast<int>(std::lround(scene.reprojection0.x())));
      EXPECT_GT(c[0], 150);
      EXPECT_LT(c[1], 110);
      EXPECT_GT(c[2], 150);
      ++n;
    }
    EXPECT_EQ(n, kFrames) << v.path;
  }
}

TEST(OverlayWriter, BadInputsSayWhatIsWrong) {
  testing::TempDir tmp;
  {
    OverlayWriter writer(tmp.path().string());
    const GreyFrame a(320, 180), b(322, 180);
    EXPECT_EQ(writer.Write("cam0", a.view()), "");
    std::string msg = testing::InputErrorMessage([&] { writer.Write("cam0", b.view()); });
    EXPECT_NE(msg.find("cam0_overlay.avi"), std::string::npos) << msg;
    EXPECT_NE(msg.find("frame 2"), std::string::npos) << msg;
    EXPECT_NE(msg.find("322 x 180"), std::string::npos) << msg;
    EXPECT_NE(msg.find("started with 320 x 180"), std::string::npos) << msg;
    // Another camera may have another size.
    EXPECT_EQ(writer.Write("cam1", b.view()), "");
    // Two names, one file.
    EXPECT_EQ(writer.Write("cam_0", a.view()), "");
    msg = testing::InputErrorMessage([&] { writer.Write("cam/0", a.view()); });
    EXPECT_NE(msg.find("already the overlay of camera 'cam_0'"), std::string::npos) << msg;
    msg = testing::InputErrorMessage([&] { writer.Write("", a.view()); });
    EXPECT_NE(msg.find("does not make a file name"), std::string::npos) << msg;
    msg = testing::InputErrorMessage([&] { writer.Write("cam0", ImageView()); });
    EXPECT_NE(msg.find("empty"), std::string::npos) << msg;
    const OverlayWriterSummary s = writer.Close();
    EXPECT_EQ(s.frames, 3);
    msg = testing::InputErrorMessage([&] { writer.Write("cam0", a.view()); });
    EXPECT_NE(msg.find("after Close()"), std::string::npos) << msg;
  }
  // A folder that cannot be created: its parent is a file.
  const fs::path file = tmp / "not_a_folder";
  std::ofstream(file) << "x";
  std::string msg =
      testing::InputErrorMessage([&] { OverlayWriter w((file / "overlay").string()); });
  EXPECT_NE(msg.find((file / "overlay").string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("cannot create the overlay folder"), std::string::npos) << msg;
  msg = testing::InputErrorMessage([&] { OverlayWriter w(file.string()); });
  EXPECT_NE(msg.find(file.string()), std::string::npos) << msg;
  OverlayWriterOptions bad;
  bad.jpeg_quality = 0;
  msg = testing::InputErrorMessage([&] { OverlayWriter w((tmp / "x").string(), bad); });
  EXPECT_NE(msg.find("jpeg_quality"), std::string::npos) << msg;
}

}  // namespace
}  // namespace meshsteer::overlay
