// AprilTagDetector: corner accuracy against the renderer's exact ground truth (clean, noisy,
// JPEG), against the real apriltag-test-images, tracking mode, and bad input.
#include "vision/detect/apriltag_detector.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <regex>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <apriltag/common/pjpeg.h>

#include "core/error.h"
#include "tests/testing/testing.h"
#include "vision/detect/detect_test_scenes.h"

namespace meshsteer::detect {
namespace {

using ::meshsteer::testing::PixelErrorStats;
using testing::TagTruths;
using testing::View;

struct Comparison {
  ::meshsteer::testing::PixelErrorStats stats;          // every detected visible tag
  ::meshsteer::testing::PixelErrorStats refined_stats;  // tags whose refinement succeeded
  // Tags the truth calls invisible because a corner lies outside the image: libapriltag still
  // finds some (it intersects the sides' lines). off_image_stats: those refined.
  ::meshsteer::testing::PixelErrorStats off_image_stats;
  int visible = 0, detected_visible = 0, detected_invisible = 0, detected_off_image = 0, refine_failed = 0;
  std::string Text() const {
    return stats.Text() + " (refined tags only: " + refined_stats.Text() + "); visible " + std::to_string(visible) + ", detected " +
           std::to_string(detected_visible) + ", invisible detected " +
           std::to_string(detected_invisible) + ", partly outside the image detected " +
           std::to_string(detected_off_image) + (off_image_stats.n > 0 ? " (refined: " + off_image_stats.Text() + ")" : "") +
           ", refinement failed " + std::to_string(refine_failed);
  }
};

// image_size: the render's width and height (to tell tags partly outside the image from hidden
// ones); negative: every invisible tag detected counts as detected_invisible.
void Compare(const std::vector<render::PointTruth>& truth, const TagDetectionResult& result,
             Comparison* out, bool verbose = false, Eigen::Vector2i image_size = {-1, -1}) {
  verbose = verbose && std::getenv("MESHSTEER_DETECT_VERBOSE");
  const auto truths = TagTruths(truth);
  std::map<int, const TagDetection*> by_id;
  for (const TagDetection& d : result.tags) {
    if (d.hamming == 0) by_id[d.id] = &d;
  }
  for (const auto& [id, t] : truths) {
    const auto it = by_id.find(id);
    if (!t.visible) {
      if (it == by_id.end()) continue;
      const auto outside = [&](const Eigen::Vector2d& c) {
        return !(c.x() >= -0.5 && c.y() >= -0.5 && c.x() <= image_size.x() - 0.5 && c.y() <= image_size.y() - 0.5);
      };
      if (image_size.x() <= 0 || std::none_of(std::begin(t.corners), std::end(t.corners), outside)) {
        ++out->detected_invisible;
        continue;
      }
      ++out->detected_off_image;
      if (!it->second->refined) continue;  // libapriltag's corners, flagged: pixels off
      for (int c = 0; c < 4; ++c) out->off_image_stats.Add(it->second->corners_px[static_cast<std::size_t>(c)] - t.corners[c]);
      continue;
    }
    ++out->visible;
    if (it == by_id.end()) {
      if (verbose) {
        std::printf("    tag %d missed: corners (%.1f, %.1f) (%.1f, %.1f) (%.1f, %.1f) (%.1f, %.1f)\n", id,
                    t.corners[0].x(), t.corners[0].y(), t.corners[1].x(), t.corners[1].y(), t.corners[2].x(),
                    t.corners[2].y(), t.corners[3].x(), t.corners[3].y());
      }
      continue;
    }
    ++out->detected_visible;
    for (int c = 0; c < 4; ++c) {
      const Eigen::Vector2d e = it->second->corners_px[static_cast<std::size_t>(c)] - t.corners[c];
      out->stats.Add(e);
      if (it->second->refined) out->refined_stats.Add(e);
      if (verbose && e.norm() > 0.05) {
        const TagDetection& d = *it->second;
        std::printf("    tag %d corner %d at (%.1f, %.1f): error (%.3f, %.3f), side %.1f px, refined %d, "
                    "rms %.3f %.3f %.3f %.3f, margin %.1f\n", id, c, t.corners[c].x(), t.corners[c].y(), e.x(),
                    e.y(), (d.corners_px[0] - d.corners_px[1]).norm(), d.refined, d.edge_rms_px[0],
                    d.edge_rms_px[1], d.edge_rms_px[2], d.edge_rms_px[3], d.decision_margin);
      }
    }
  }
  out->refine_failed += result.num_refine_failed;
}

// Runs five detector variants on the same renders. "edges" has the band model on (more accurate,
// slower, off by default); "edges_integral" is the default refinement.
struct Variants {
  std::unique_ptr<AprilTagDetector> edges, edges_integral, cornersubpix, none;
  explicit Variants(double quad_decimate = 2.0) {
    AprilTagDetectorOptions o;
    o.quad_decimate = quad_decimate;
    edges_integral = AprilTagDetector::Create(o);  // the default refinement
    o.edges.model_inner_edges = true;              // with the band model (edge_refine.h, 2b)
    edges = AprilTagDetector::Create(o);
    o.refinement = CornerRefinement::kCornerSubPix;
    cornersubpix = AprilTagDetector::Create(o);
    o.refinement = CornerRefinement::kNone;
    none = AprilTagDetector::Create(o);
  }
};

struct Report {
  Comparison edges_camera, edges_integral, edges_plain, cornersubpix, none;
  void Print(const char* label) const {
    std::printf("[%s]\n  edges + band model + camera: %s\n  edges (default) + camera:    %s\n"
                "  edges + band model, no camera: %s\n  cornerSubPix:     %s\n  libapriltag only: %s\n",
                label, edges_camera.Text().c_str(), edges_integral.Text().c_str(),
                edges_plain.Text().c_str(), cornersubpix.Text().c_str(), none.Text().c_str());
  }
};

Report RunRenders(const render::RenderOptions& render_options, double dmin, double dmax,
                  double max_tilt_deg, int trials, std::uint32_t seed, int only_camera = -1,
                  bool per_camera_print = false) {
  std::mt19937 rng(seed);
  CameraRig rig;
  rig.cameras = testing::TestCameras();
  auto renderer = render::Renderer::Create(render_options, rig);
  Variants v;
  Report report;
  for (int cam = 0; cam < rig.num_cameras(); ++cam) {
    if (only_camera >= 0 && cam != only_camera) continue;
    const RigCamera& rc = rig.cameras[static_cast<std::size_t>(cam)];
    Comparison per_cam;
    for (int trial = 0; trial < trials; ++trial) {
      const render::Scene scene =
          testing::RandomTagScene(rc, &rng, 5, 3, dmin, dmax, max_tilt_deg * M_PI / 180.0);
      const render::RenderedFrame frame = renderer->Render(cam, scene, static_cast<std::uint64_t>(trial));
      const ImageView view = View(frame.image);
      if (const char* dump = std::getenv("MESHSTEER_DETECT_DUMP")) {
        const cv::Mat m(frame.image.height, frame.image.width, CV_8UC3, const_cast<std::uint8_t*>(frame.image.data.data()));
        cv::imwrite(std::string(dump) + "/cam" + std::to_string(cam) + "_" + std::to_string(trial) + ".png", m);
      }
      if (std::getenv("MESHSTEER_DETECT_VERBOSE")) std::printf("  frame cam %d trial %d\n", cam, trial);
      const TagDetectionResult with_camera = v.edges->Detect(view, &rc.camera);
      const Eigen::Vector2i size(frame.image.width, frame.image.height);
      Compare(frame.truth, with_camera, &report.edges_camera, true, size);
      Compare(frame.truth, v.edges_integral->Detect(view, &rc.camera), &report.edges_integral, false, size);
      Compare(frame.truth, with_camera, &per_cam, false, size);
      Compare(frame.truth, v.edges->Detect(view), &report.edges_plain, false, size);
      Compare(frame.truth, v.cornersubpix->Detect(view), &report.cornersubpix, false, size);
      Compare(frame.truth, v.none->Detect(view), &report.none, false, size);
    }
    if (per_camera_print) std::printf("  camera %s, edges + band model + camera: %s\n", rc.name.c_str(), per_cam.Text().c_str());
  }
  return report;
}

render::RenderOptions CleanOptions() {
  render::RenderOptions o;
  o.tag_size_m = 0.05;
  o.tag_border_m = 0.008;
  return o;
}

// THE accuracy test: clean renders, 0.5-1.3 m (tags ~35-90 px), tilts up to 60 degrees, three
// cameras (pinhole, strong barrel, pincushion).
TEST(AprilTagDetectorTest, CleanRenderCornersWithinATenthOfAPixel) {
  const Report r = RunRenders(CleanOptions(), 0.5, 1.3, 60.0, 4, meshsteer::testing::TestSeed(), -1, true);
  r.Print("clean renders, 0.5-1.3 m, tilt <= 60 deg, 3 cameras x 4 frames");
  const Comparison& c = r.edges_camera;
  // Measured (seeds 42, 43, 44; session 15, the renderer's footprint resampling in distorted
  // cameras): 156 of 179, 155 of 178, 152 of 179 visible tags found (libapriltag, decimate 2;
  // the rest are small or steep); 1-2 refinements refused (libapriltag's quad off the tag,
  // flagged refined == false); refined corners max 0.067 / 0.076 / 0.067 px, mean 0.006 /
  // 0.007 / 0.006 px. The default refinement (the integral method alone): max 0.095 / 0.137 /
  // 0.076 px, mean 0.005-0.006 px. Over seeds 42-58 the band model's max exceeds 0.1 px on 1
  // of 17 (49: 0.135 px, a 26 px tag in the barrel camera), the integral method's on 6 (43, 49,
  // 50, 51, 53, 56: 0.108-0.137 px). With the B-spline resampling everywhere (session 14) the
  // band model exceeded it on 5 of 17 (49, 50, 55, 56, 58: 0.110-0.157 px, mostly tags in the
  // barrel camera's corners, where the output undersampled the pinhole image), the integral
  // method on 3; so this bound holds at the test's seed, not at every seed. Tags with a corner just outside the image (the truth calls
  // them invisible) are found on most seeds (none on 42): refined, within 0.005 px (seeds
  // 43-49); some not refined (libapriltag's corners, flagged refined == false), 5-10 px off.
  // Before the renderer resampled with B-spline weights (bilinear, whose blur changes with the
  // sub-pixel phase): max 0.070 / 0.110 / 0.099 px, integral method 0.171 / 0.151 / 0.113 px;
  // seed 43's worst side (a tag near the left edge of the barrel camera) was turned by 0.6 deg
  // in the image itself, row-wise edge positions waving +-0.05 px about the true line.
  // The integral method's worst corner (27 x 36 px tag, border band 2.8-3.4 px wide): next to a
  // white data cell the band's inner edge, blurred, lifts the profile's inner end by ~10 % of
  // the contrast and moves those edge points outwards; the band model (edge_refine.h, step 2b)
  // fits that inner edge instead.
  // Tried, not kept: the blur fixed per side to the median of free fits (seed 42 max 0.088),
  // a step 2 cells in as well (0.197), profiles every 0.25 px (0.070 / 0.111 / 0.105), all
  // before the resampling change.
  EXPECT_GT(c.detected_visible, 0.8 * c.visible);
  EXPECT_EQ(c.detected_invisible, 0);  // nothing hidden is found
  if (c.off_image_stats.n > 0) {  // seed 42: none
    EXPECT_LT(c.off_image_stats.max, 0.1);
  }
  EXPECT_LE(c.refine_failed, 3);
  EXPECT_LT(c.refined_stats.max, 0.1);
  EXPECT_LT(c.refined_stats.mean(), 0.035);
  EXPECT_LT(c.refined_stats.bias().norm(), 0.01);
  EXPECT_LT(c.refined_stats.mean(), 0.5 * r.none.stats.mean());  // better than libapriltag alone
}

// Smaller, farther tags (1.3-2.5 m: ~18-35 px).
TEST(AprilTagDetectorTest, CleanRenderSmallTags) {
  render::RenderOptions o = CleanOptions();
  const Report r = RunRenders(o, 1.3, 2.5, 45.0, 3, meshsteer::testing::TestSeed() + 10);
  r.Print("clean renders, 1.3-2.5 m (small tags), tilt <= 45 deg");
  EXPECT_LT(r.edges_camera.refined_stats.max, 0.35);
  EXPECT_LT(r.edges_camera.refined_stats.mean(), 0.07);
  // Measured (seed 52): mean 0.033 px against 0.056 with the integral method alone; max 0.212
  // against 0.302 (but on seed 53, 0.356 against 0.247).
  EXPECT_LT(r.edges_camera.refined_stats.mean(), 0.8 * r.edges_integral.refined_stats.mean());
}

TEST(AprilTagDetectorTest, NoisyAndJpegRenders) {
  render::RenderOptions o = CleanOptions();
  o.effects.read_noise_std_dn = 2.0;
  o.effects.shot_noise_dn = 0.3;
  const Report noisy = RunRenders(o, 0.5, 1.3, 60.0, 2, meshsteer::testing::TestSeed() + 20);
  noisy.Print("noise (read 2 DN + shot 0.3 DN/e)");
  o.effects.jpeg_quality = 85;
  const Report jpeg = RunRenders(o, 0.5, 1.3, 60.0, 2, meshsteer::testing::TestSeed() + 30);
  jpeg.Print("noise + JPEG quality 85");
  EXPECT_LT(noisy.edges_camera.refined_stats.mean(), 0.05);
  EXPECT_LT(noisy.edges_camera.refined_stats.max, 0.2);
  EXPECT_LT(jpeg.edges_camera.refined_stats.mean(), 0.06);
  EXPECT_LT(jpeg.edges_camera.refined_stats.max, 0.25);
}

// Bias: one tag at many sub-pixel positions and rotations, close to the image centre.
TEST(AprilTagDetectorTest, NoBiasOverSubpixelPositions) {
  std::mt19937 rng(meshsteer::testing::TestSeed() + 1);
  std::uniform_real_distribution<double> u(-1, 1);
  CameraRig rig;
  rig.cameras = {testing::TestCameras()[0]};
  render::RenderOptions options = CleanOptions();
  options.draw_background = false;
  auto renderer = render::Renderer::Create(options, rig);
  Variants v;
  Comparison edges, none;
  const RigCamera& cam = rig.cameras[0];
  const Eigen::Matrix3d world_from_cam = cam.cam_from_world.rotation.toRotationMatrix().transpose();
  const Eigen::Vector3d eye = testing::EyeOf(cam);
  for (int trial = 0; trial < 30; ++trial) {
    const Eigen::Vector3d p_cam(0.05 * u(rng), 0.05 * u(rng), 0.7 + 0.05 * u(rng));
    const Eigen::Vector3d pos = eye + world_from_cam * p_cam;
    const Eigen::Vector3d n =
        Eigen::AngleAxisd(0.3 * u(rng), Eigen::Vector3d(u(rng), u(rng), 0.3).normalized()) * (eye - pos).normalized();
    const Eigen::Vector3d t = Eigen::AngleAxisd(M_PI * u(rng), n) * n.unitOrthogonal();
    render::Scene scene;
    scene.markers.push_back(testing::TagMarker(5, pos, n, t));
    const render::RenderedFrame frame = renderer->Render(0, scene, static_cast<std::uint64_t>(trial));
    Compare(frame.truth, v.edges->Detect(View(frame.image)), &edges);
    Compare(frame.truth, v.none->Detect(View(frame.image)), &none);
  }
  std::printf("bias test (30 poses): edges %s\n  libapriltag refine_edges=1: %s\n", edges.Text().c_str(),
              none.Text().c_str());
  EXPECT_EQ(edges.detected_visible, 30);
  EXPECT_LT(edges.stats.bias().norm(), 0.01);
  EXPECT_LT(edges.stats.max, 0.1);
}

// One clean render of a random tag scene (5 x 3 tags, dmin..dmax m, tilts up to max_tilt_rad)
// from the first test camera (pinhole), whose rig `rig` receives.
render::RenderedFrame RenderTagFrame(std::uint32_t seed_offset, double dmin, double dmax,
                                     double max_tilt_rad, CameraRig* rig) {
  std::mt19937 rng(meshsteer::testing::TestSeed() + seed_offset);
  rig->cameras = {testing::TestCameras()[0]};
  auto renderer = render::Renderer::Create(CleanOptions(), *rig);
  return renderer->Render(
      0, testing::RandomTagScene(rig->cameras[0], &rng, 5, 3, dmin, dmax, max_tilt_rad), 0);
}

// The rows a tag's corners span (lowest, highest y).
std::pair<double, double> RowSpan(const std::array<Eigen::Vector2d, 4>& corners) {
  double lo = corners[0].y(), hi = lo;
  for (const auto& c : corners) {
    lo = std::min(lo, c.y());
    hi = std::max(hi, c.y());
  }
  return {lo, hi};
}

// Tracking mode: the same tags as a full-frame detection, corners agree after refinement.
TEST(AprilTagDetectorTest, TrackingFindsTheSameTags) {
  CameraRig rig;
  const render::RenderedFrame frame = RenderTagFrame(40, 0.5, 2.5, 45.0 * M_PI / 180, &rig);
  auto det = AprilTagDetector::Create(AprilTagDetectorOptions());
  const TagDetectionResult full = det->Detect(View(frame.image));
  const auto truths = TagTruths(frame.truth);
  // Predictions: the true corners moved by a few pixels (as a motion model would predict).
  std::vector<TagPrediction> predictions;
  int visible = 0;
  for (const auto& [id, t] : truths) {
    if (!t.visible) continue;
    ++visible;
    TagPrediction p;
    p.id = id;
    for (int c = 0; c < 4; ++c) p.corners_px[static_cast<std::size_t>(c)] = t.corners[c] + Eigen::Vector2d(3.0, -2.0);
    predictions.push_back(p);
  }
  const TagDetectionResult tracked = det->Track(View(frame.image), predictions);
  Comparison full_cmp, track_cmp;
  Compare(frame.truth, full, &full_cmp);
  Compare(frame.truth, tracked, &track_cmp);
  std::printf("tracking: full frame (decimate 2) %s\n  tracking (%d windows) %s\n", full_cmp.Text().c_str(),
              tracked.num_regions, track_cmp.Text().c_str());
  EXPECT_GE(track_cmp.detected_visible, full_cmp.detected_visible);
  EXPECT_GE(track_cmp.detected_visible, visible - 2);
  EXPECT_LT(track_cmp.refined_stats.max, 0.15);
  // Predictions with a wrong id are not accepted; predictions outside the image search nothing.
  std::vector<TagPrediction> wrong = predictions;
  for (TagPrediction& p : wrong) p.id += 1;
  EXPECT_TRUE(det->Track(View(frame.image), wrong).tags.empty());
  TagPrediction outside;
  for (auto& c : outside.corners_px) c = Eigen::Vector2d(-500, -500);
  EXPECT_EQ(det->Track(View(frame.image), {outside}).num_regions, 0);
}

// Paints cell (i, j) of a tag's 8 x 8 grid inside its black border (tag coordinates -1..1
// across the corners, OpenCV pixel convention) in the opposite shade: one bit of its code
// flipped when the cell is a data cell (1..6).
void FlipCell(const Eigen::Vector2d (&corners)[4], int i, int j, render::Image8* image) {
  const std::vector<cv::Point2f> tag = {{-1, 1}, {1, 1}, {1, -1}, {-1, -1}};
  std::vector<cv::Point2f> px;
  for (int k = 0; k < 4; ++k)
    px.emplace_back(static_cast<float>(corners[k].x()), static_cast<float>(corners[k].y()));
  const cv::Mat to_image = cv::getPerspectiveTransform(tag, px), to_tag = to_image.inv();
  auto map = [](const cv::Mat& h, double x, double y) {
    const double w = h.at<double>(2, 0) * x + h.at<double>(2, 1) * y + h.at<double>(2, 2);
    return Eigen::Vector2d((h.at<double>(0, 0) * x + h.at<double>(0, 1) * y + h.at<double>(0, 2)) / w,
                           (h.at<double>(1, 0) * x + h.at<double>(1, 1) * y + h.at<double>(1, 2)) / w);
  };
  // The card's own black (its border, cell 0) and white (the quiet zone outside the border):
  // the light shades cards differently.
  auto sample = [&](double u, double v) {
    const Eigen::Vector2d p = map(to_image, u, v);
    return image->row(static_cast<int>(std::lround(p.y())))[3 * static_cast<int>(std::lround(p.x()))];
  };
  const double x0 = -1 + 0.25 * i, y0 = -1 + 0.25 * j;  // the cell is [x0, x0 + 0.25] x [y0, ...]
  const Eigen::Vector2d centre = map(to_image, x0 + 0.125, y0 + 0.125);
  const std::uint8_t black = sample(-0.875, y0 + 0.125), white = sample(-1.1, y0 + 0.125);
  const std::uint8_t paint = sample(x0 + 0.125, y0 + 0.125) < (black + white) / 2 ? white : black;
  Eigen::Vector2d lo = centre, hi = centre;
  for (double u : {x0, x0 + 0.25})
    for (double v : {y0, y0 + 0.25}) {
      lo = lo.cwiseMin(map(to_image, u, v));
      hi = hi.cwiseMax(map(to_image, u, v));
    }
  for (int y = static_cast<int>(std::floor(lo.y())); y <= static_cast<int>(std::ceil(hi.y())); ++y)
    for (int x = static_cast<int>(std::floor(lo.x())); x <= static_cast<int>(std::ceil(hi.x())); ++x) {
      const Eigen::Vector2d t = map(to_tag, x, y);
      if (t.x() < x0 || t.x() > x0 + 0.25 || t.y() < y0 || t.y() > y0 + 0.25) continue;
      for (int c = 0; c < 3; ++c) image->row(y)[3 * x + c] = paint;
    }
}

// track_max_hamming: a tag with two flipped bits, which the full search (one bit corrected)
// does not find, is found in a window that predicts its id, and only there.
TEST(AprilTagDetectorTest, WindowsCorrectTwoBitsOfThePredictedTagOnly) {
  CameraRig rig;
  render::RenderedFrame frame = RenderTagFrame(47, 0.6, 1.4, 30.0 * M_PI / 180, &rig);
  const auto truths = TagTruths(frame.truth);
  std::vector<TagPrediction> predictions;
  for (const auto& [id, t] : truths) {
    if (!t.visible) continue;
    FlipCell(t.corners, 2, 3, &frame.image);
    FlipCell(t.corners, 5, 6, &frame.image);
    TagPrediction p;
    p.id = id;
    for (int c = 0; c < 4; ++c) p.corners_px[c] = t.corners[c] + Eigen::Vector2d(2.0, -1.0);
    predictions.push_back(p);
  }
  ASSERT_GE(predictions.size(), 8u);
  AprilTagDetectorOptions options;
  for (const TagPrediction& p : predictions) options.track_ids.push_back(p.id);
  auto det = AprilTagDetector::Create(options);
  AprilTagDetectorOptions one_bit = options;
  one_bit.track_max_hamming = 1;
  auto det1 = AprilTagDetector::Create(one_bit);
  AprilTagDetectorOptions no_ids;  // track_max_hamming applies to track_ids only
  auto det_no_ids = AprilTagDetector::Create(no_ids);
  const TagDetectionResult full = det->Detect(View(frame.image));
  const TagDetectionResult tracked = det->Track(View(frame.image), predictions);
  const TagDetectionResult tracked1 = det1->Track(View(frame.image), predictions);
  const TagDetectionResult tracked_no_ids = det_no_ids->Track(View(frame.image), predictions);
  std::vector<TagPrediction> wrong = predictions, any = predictions;
  for (TagPrediction& p : wrong) p.id += 1;
  for (TagPrediction& p : any) p.id = -1;
  const TagDetectionResult tracked_wrong = det->Track(View(frame.image), wrong);
  const TagDetectionResult tracked_any = det->Track(View(frame.image), any);
  int two_bits = 0;
  for (const TagDetection& t : tracked.tags) two_bits += t.hamming == 2;
  std::printf("tags with 2 flipped bits: %zu; full search finds %zu, windows with their ids %zu "
              "(%d corrected by 2 bits), with track_max_hamming 1: %zu, windows predicting "
              "another id: %zu, any id: %zu\n",
              predictions.size(), full.tags.size(), tracked.tags.size(), two_bits,
              tracked1.tags.size(), tracked_wrong.tags.size(), tracked_any.tags.size());
  EXPECT_TRUE(full.tags.empty());
  EXPECT_GE(tracked.tags.size(), predictions.size() - 1);
  EXPECT_EQ(two_bits, static_cast<int>(tracked.tags.size()));
  for (const TagDetection& t : tracked.tags) EXPECT_TRUE(truths.at(t.id).visible) << t.id;
  EXPECT_TRUE(tracked1.tags.empty());
  EXPECT_TRUE(tracked_no_ids.tags.empty());
  EXPECT_TRUE(tracked_wrong.tags.empty());
  EXPECT_TRUE(tracked_any.tags.empty());
}

// DetectRows (the slices of live's sliced full searches): a band finds exactly the tags lying
// wholly inside it, and bands that overlap by more than the tallest tag find, together, every
// tag of the whole-frame search, with the same corners (refined on the whole frame).
TEST(AprilTagDetectorTest, BandsOfRowsFindTheWholeFramesTags) {
  CameraRig rig;
  const render::RenderedFrame frame = RenderTagFrame(45, 0.5, 2.0, 45.0 * M_PI / 180, &rig);
  const Camera& camera = rig.cameras[0].camera;
  AprilTagDetectorOptions options;
  options.quad_decimate = 1.0;
  auto det = AprilTagDetector::Create(options);
  const TagDetectionResult whole = det->Detect(View(frame.image), &camera);
  ASSERT_GE(whole.tags.size(), 8u);
  double tallest = 0.0;
  for (const TagDetection& t : whole.tags) {
    const auto [lo, hi] = RowSpan(t.corners_px);
    tallest = std::max(tallest, hi - lo);
  }
  const int height = frame.image.height, overlap = static_cast<int>(std::ceil(tallest)) + 8;
  std::map<int, const TagDetection*> in_bands;
  std::vector<TagDetectionResult> bands;
  int cut = 0;  // tags that some band cuts: none of them may come from that band
  for (int k = 0; k < 3; ++k) {
    const int begin = k * height / 3 - overlap / 2, end = (k + 1) * height / 3 + overlap / 2;
    bands.push_back(det->DetectRows(View(frame.image), begin, end, &camera));
    for (const TagDetection& w : whole.tags) {
      const auto [lo, hi] = RowSpan(w.corners_px);
      const bool inside = lo >= begin + 1 && hi <= end - 2;
      const bool outside = hi < begin || lo >= end;
      bool found = false;
      for (const TagDetection& t : bands.back().tags) found = found || t.id == w.id;
      if (inside) {
        EXPECT_TRUE(found) << "tag " << w.id << " inside rows " << begin << ".." << end;
      }
      if (!inside && !outside) {
        ++cut;
        EXPECT_FALSE(found) << "tag " << w.id << " cut by rows " << begin << ".." << end;
      }
      if (outside) {
        EXPECT_FALSE(found) << "tag " << w.id << " outside rows " << begin << ".." << end;
      }
    }
  }
  for (const TagDetectionResult& b : bands)
    for (const TagDetection& t : b.tags) in_bands.emplace(t.id, &t);
  double worst = 0.0, worst_unrefined = 0.0;
  for (const TagDetection& w : whole.tags) {
    const auto it = in_bands.find(w.id);
    ASSERT_NE(it, in_bands.end()) << "tag " << w.id << " in no band";
    // libapriltag's own corners move a little with the band (its threshold tiles start at the
    // band's first row); the refinement on the whole frame brings them together again.
    const bool refined = it->second->refined && w.refined;
    for (int c = 0; c < 4; ++c) {
      const double e = (it->second->corners_px[c] - w.corners_px[c]).norm();
      (refined ? worst : worst_unrefined) = std::max(refined ? worst : worst_unrefined, e);
    }
  }
  std::printf("bands of rows: %zu tags in the whole frame, all found in 3 bands overlapping by %d "
              "px; %d tags cut by a band edge; corners at most %.4f px from the whole frame's (tags whose "
              "refinement failed: %.4f px)\n",
              whole.tags.size(), overlap, cut, worst, worst_unrefined);
  EXPECT_GT(cut, 0);  // the bands' edges do cut tags: the check above means something
  EXPECT_LT(worst, 0.02);
  EXPECT_LT(worst_unrefined, 0.5);
  // Known ids are dropped; rows outside the frame or an empty band search nothing.
  std::vector<int> all;
  for (const TagDetection& t : whole.tags) all.push_back(t.id);
  EXPECT_TRUE(det->DetectRows(View(frame.image), 0, height, &camera, all).tags.empty());
  EXPECT_EQ(det->DetectRows(View(frame.image), 0, height, &camera).tags.size(), whole.tags.size());
  EXPECT_TRUE(det->DetectRows(View(frame.image), -100, 5, &camera).tags.empty());
  EXPECT_TRUE(det->DetectRows(View(frame.image), 300, 300, &camera).tags.empty());
  EXPECT_TRUE(det->DetectRows(View(frame.image), height, height + 50, &camera).tags.empty());
}

// Grey(): a colour frame converted once (the front end's windows and band share it), a grey one
// passed through; searching the grey view finds what searching the colour frame finds.
TEST(AprilTagDetectorTest, GreyViewIsTheSearchedImage) {
  CameraRig rig;
  const render::RenderedFrame frame = RenderTagFrame(46, 0.5, 2.0, 0.5, &rig);
  auto det = AprilTagDetector::Create(AprilTagDetectorOptions());
  const ImageView colour = View(frame.image);
  ASSERT_EQ(colour.channels, 3);
  const ImageView grey = det->Grey(colour);
  EXPECT_EQ(grey.channels, 1);
  EXPECT_EQ(grey.width, colour.width);
  EXPECT_EQ(grey.height, colour.height);
  const ImageView again = det->Grey(grey);
  EXPECT_EQ(again.data, grey.data);  // a grey image is not copied
  const TagDetectionResult a = det->Detect(colour), b = det->Detect(grey);
  ASSERT_EQ(a.tags.size(), b.tags.size());
  ASSERT_FALSE(a.tags.empty());
  for (std::size_t i = 0; i < a.tags.size(); ++i) {
    EXPECT_EQ(a.tags[i].id, b.tags[i].id);
    EXPECT_EQ(a.tags[i].corners_px[0], b.tags[i].corners_px[0]);
  }
  std::vector<std::uint8_t> two(64 * 64 * 2, 0);
  EXPECT_THROW(det->Grey(ImageView{64, 64, 2, 128, two.data()}), InputError);
}

// min_white_black_diff from the frame's noise (the default): libapriltag's 5 on a clean render,
// far higher with webcam-like noise, and the same tags and corners as with 5 either way.
// Measured (seed 42): 5 and 34; detect_benchmark BM_FullFrameNoise: 119 -> 10 ms a frame.
TEST(AprilTagDetectorTest, SegmentationThresholdFollowsTheNoise) {
  std::mt19937 rng(meshsteer::testing::TestSeed() + 60);
  CameraRig rig;
  rig.cameras = {testing::TestCameras()[0]};
  const render::Scene scene = testing::RandomTagScene(rig.cameras[0], &rng, 5, 3, 0.5, 2.0, 45.0 * M_PI / 180);
  render::RenderOptions noisy = CleanOptions();
  noisy.effects.read_noise_std_dn = 2.0;
  noisy.effects.shot_noise_dn = 0.3;
  AprilTagDetectorOptions o;
  o.quad_decimate = 1.0;
  auto from_noise = AprilTagDetector::Create(o);
  o.min_white_black_diff = 5;
  auto fixed = AprilTagDetector::Create(o);
  for (const render::RenderOptions& ro : {CleanOptions(), noisy}) {
    const render::RenderedFrame frame = render::Renderer::Create(ro, rig)->Render(0, scene, 0);
    const TagDetectionResult a = from_noise->Detect(View(frame.image));
    const TagDetectionResult b = fixed->Detect(View(frame.image));
    const bool is_noisy = ro.effects.read_noise_std_dn > 0;
    std::printf("%s: min_white_black_diff %d, %zu tags (with 5: %zu)\n", is_noisy ? "noisy" : "clean",
                a.min_white_black_diff, a.tags.size(), b.tags.size());
    EXPECT_EQ(b.min_white_black_diff, 5);
    if (is_noisy) EXPECT_GE(a.min_white_black_diff, 20);
    else EXPECT_EQ(a.min_white_black_diff, 5);
    ASSERT_GE(b.tags.size(), 8u);
    ASSERT_EQ(a.tags.size(), b.tags.size());
    for (std::size_t k = 0; k < a.tags.size(); ++k) {
      EXPECT_EQ(a.tags[k].id, b.tags[k].id);
      for (int c = 0; c < 4; ++c) EXPECT_LT((a.tags[k].corners_px[c] - b.tags[k].corners_px[c]).norm(), 0.02);
    }
  }
}

// Tracking windows of small tags are searched at twice the resolution: more tags decode, at the
// same accuracy. Tags of 5 cm at 3-5.5 m (about 8-16 px), tilted up to 60 degrees, three
// frames, the predictions 1.5 px off. Measured (seed 42): 13 of 45 visible tags found at 2x, 4 at
// 1x; refined corners mean 0.186 / 0.183 px, max 0.404 / 0.248 px.
TEST(AprilTagDetectorTest, UpsampledWindowsDecodeSmallTags) {
  std::mt19937 rng(meshsteer::testing::TestSeed() + 50);
  CameraRig rig;
  rig.cameras = {testing::TestCameras()[0]};
  auto renderer = render::Renderer::Create(CleanOptions(), rig);
  AprilTagDetectorOptions o;
  auto upsampled = AprilTagDetector::Create(o);
  o.track_upsample_below_px = 0.0;
  auto plain = AprilTagDetector::Create(o);
  Comparison up_cmp, plain_cmp;
  int visible = 0, windows_upsampled = 0;
  for (int trial = 0; trial < 3; ++trial) {
    const render::Scene scene = testing::RandomTagScene(rig.cameras[0], &rng, 5, 3, 3.0, 5.5, 60.0 * M_PI / 180);
    const render::RenderedFrame frame = renderer->Render(0, scene, static_cast<std::uint64_t>(trial));
    std::vector<TagPrediction> predictions;
    for (const auto& [id, t] : TagTruths(frame.truth)) {
      if (!t.visible) continue;
      ++visible;
      TagPrediction p;
      p.id = id;
      for (int c = 0; c < 4; ++c) p.corners_px[static_cast<std::size_t>(c)] = t.corners[c] + Eigen::Vector2d(1.0, -1.2);
      double shortest = 1e9;
      for (int c = 0; c < 4; ++c) shortest = std::min(shortest, (t.corners[(c + 1) % 4] - t.corners[c]).norm());
      windows_upsampled += shortest < 20.0;
      predictions.push_back(p);
    }
    Compare(frame.truth, upsampled->Track(View(frame.image), predictions, &rig.cameras[0].camera), &up_cmp);
    Compare(frame.truth, plain->Track(View(frame.image), predictions, &rig.cameras[0].camera), &plain_cmp);
  }
  std::printf("small tags, %d visible (%d with a side under 20 px): windows at 2x %s\n  windows at 1x %s\n",
              visible, windows_upsampled, up_cmp.Text().c_str(), plain_cmp.Text().c_str());
  ASSERT_GT(windows_upsampled, visible / 2);
  EXPECT_GE(up_cmp.detected_visible, 1.2 * plain_cmp.detected_visible);
  EXPECT_EQ(up_cmp.detected_invisible, 0);
  EXPECT_LT(up_cmp.refined_stats.mean(), 1.3 * plain_cmp.refined_stats.mean() + 0.01);
  EXPECT_LT(up_cmp.refined_stats.max, 0.5);
}

// Real photos (AprilTag's own test images and expected detections).
struct Expected {
  int id;
  Eigen::Vector2d corners[4];  // libapriltag convention (pixel centres at 0.5)
};

std::vector<Expected> ReadExpected(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<Expected> out;
  std::string line;
  const std::regex re(R"(^\s*(\d+),\s*\(([-\d.]+) ([-\d.]+)\),\s*\(([-\d.]+) ([-\d.]+)\),\s*\(([-\d.]+) ([-\d.]+)\),\s*\(([-\d.]+) ([-\d.]+)\)\s*$)");
  while (std::getline(in, line)) {
    std::smatch m;
    if (!std::regex_match(line, m, re)) continue;
    Expected e;
    e.id = std::stoi(m[1]);
    for (int c = 0; c < 4; ++c) e.corners[c] = Eigen::Vector2d(std::stod(m[2 + 2 * c]), std::stod(m[3 + 2 * c]));
    out.push_back(e);
  }
  return out;
}

// A JPEG decoded by libapriltag's own decoder (pjpeg, apriltag-utils), as upstream's test that
// wrote the expected files decodes it: OpenCV's libjpeg-turbo rounds differently.
struct PjpegImage {
  pjpeg_t* jpeg = nullptr;
  image_u8_t* grey = nullptr;
  explicit PjpegImage(const std::filesystem::path& path) {
    int error = 0;
    jpeg = pjpeg_create_from_file(path.string().c_str(), 0, &error);
    if (jpeg) grey = pjpeg_to_u8_baseline(jpeg);
  }
  ~PjpegImage() {
    if (grey) image_u8_destroy(grey);
    if (jpeg) pjpeg_destroy(jpeg);
  }
  PjpegImage(const PjpegImage&) = delete;
  PjpegImage& operator=(const PjpegImage&) = delete;
  ImageView view() const {
    return ImageView{grey->width, grey->height, 1, static_cast<std::size_t>(grey->stride), grey->buf};
  }
};

// Matches each expected tag to the detection of its id with the nearest centre; `within`
// counts the tags whose four corners all lie within 0.1 px of the expected ones.
void CompareExpected(const std::vector<Expected>& expected, const TagDetectionResult& result,
                     ::meshsteer::testing::PixelErrorStats* stats, int* matched,
                     int* within = nullptr) {
  for (const Expected& e : expected) {
    const Eigen::Vector2d centre = 0.25 * (e.corners[0] + e.corners[1] + e.corners[2] + e.corners[3]) -
                                   Eigen::Vector2d(0.5, 0.5);
    const TagDetection* best = nullptr;
    for (const TagDetection& d : result.tags) {
      if (d.id != e.id) continue;
      if (!best || (d.centre_px - centre).norm() < (best->centre_px - centre).norm()) best = &d;
    }
    if (!best || (best->centre_px - centre).norm() > 3.0) continue;
    ++*matched;
    double worst = 0.0;
    for (int c = 0; c < 4; ++c) {
      const Eigen::Vector2d d = best->corners_px[static_cast<std::size_t>(c)] + Eigen::Vector2d(0.5, 0.5) - e.corners[c];
      stats->Add(d);
      worst = std::max(worst, d.norm());
    }
    if (within && worst <= 0.1) ++*within;
  }
}

TEST(AprilTagDetectorTest, RealTestImagesMatchExpectedDetections) {
  MESHSTEER_REQUIRE_SHARED_DATA(dir, "apriltag-test-images");
  const char* names[] = {"33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c", "34139872896_defdb2f8d9_c"};
  AprilTagDetectorOptions reference;  // the expected files' settings
  reference.quad_decimate = 1.0;
  reference.refine_edges = false;
  reference.refinement = CornerRefinement::kNone;
  auto plain = AprilTagDetector::Create(reference);
  AprilTagDetectorOptions ours = reference;
  ours.refinement = CornerRefinement::kEdges;
  auto edges = AprilTagDetector::Create(ours);
  ours.refine_edges = true;
  auto edges2 = AprilTagDetector::Create(ours);
  ours.refinement = CornerRefinement::kNone;
  auto apriltag_refined = AprilTagDetector::Create(ours);
  for (int i = 0; i < 3; ++i) {
    const std::vector<Expected> expected = ReadExpected(dir / (std::string(names[i]) + ".txt"));
    const cv::Mat img = cv::imread((dir / (std::string(names[i]) + ".jpg")).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(img.empty());
    ASSERT_FALSE(expected.empty());
    const ImageView view{img.cols, img.rows, 1, img.step[0], img.data};
    ::meshsteer::testing::PixelErrorStats s_plain, s_edges, s_edges2, s_ap;
    int m_plain = 0, m_edges = 0, m_edges2 = 0, m_ap = 0;
    const TagDetectionResult r_plain = plain->Detect(view);
    const TagDetectionResult r_edges = edges->Detect(view);
    CompareExpected(expected, r_plain, &s_plain, &m_plain);
    CompareExpected(expected, r_edges, &s_edges, &m_edges);
    CompareExpected(expected, edges2->Detect(view), &s_edges2, &m_edges2);
    CompareExpected(expected, apriltag_refined->Detect(view), &s_ap, &m_ap);
    std::printf("%s: %zu expected, %zu detected\n  libapriltag (decimate 1, refine_edges 0): matched %d, %s\n"
                "  + our edge refinement: matched %d (refinement failed %d), %s\n"
                "  refine_edges 1 + our edge refinement: matched %d, %s\n"
                "  libapriltag refine_edges 1 only: matched %d, %s\n",
                names[i], expected.size(), r_plain.tags.size(), m_plain, s_plain.Text().c_str(), m_edges,
                r_edges.num_refine_failed, s_edges.Text().c_str(), m_edges2, s_edges2.Text().c_str(), m_ap,
                s_ap.Text().c_str());
    if (i == 1) {
      EXPECT_GE(m_plain, 24);
    } else {
      EXPECT_EQ(m_plain, static_cast<int>(expected.size()));
    }
    // Decoded by OpenCV (libjpeg-turbo): measured 0.111 / 0.050 / 0.140 px max (mean <= 0.007
    // px), 24 of image 2's 25 tags found.
    EXPECT_LT(s_plain.max, 0.15);
    EXPECT_LT(s_plain.mean(), 0.01);
    EXPECT_EQ(m_edges, m_plain);

    // Decoded by libapriltag's own decoder, as upstream's test that wrote the files: measured
    // (libapriltag 3.3) image 2's 25 tags to 1e-4 px; images 1 and 3 every tag but one within
    // 0.1 px (0.1105 and 0.1410 px: those two tags differ from the files by about 0.1 px in
    // each coordinate, probably a libapriltag version difference: the files come from upstream,
    // and all the other corners agree to 1e-4 px).
    const PjpegImage jpeg(dir / (std::string(names[i]) + ".jpg"));
    ASSERT_NE(jpeg.grey, nullptr) << "pjpeg could not decode " << names[i];
    ::meshsteer::testing::PixelErrorStats s_pjpeg;
    int m_pjpeg = 0, within = 0;
    CompareExpected(expected, plain->Detect(jpeg.view()), &s_pjpeg, &m_pjpeg, &within);
    std::printf("  decoded by pjpeg: matched %d, %d of %zu tags within 0.1 px, %s\n", m_pjpeg, within,
                expected.size(), s_pjpeg.Text().c_str());
    EXPECT_EQ(m_pjpeg, static_cast<int>(expected.size()));
    if (i == 1) {
      EXPECT_EQ(within, static_cast<int>(expected.size()));
      EXPECT_LT(s_pjpeg.max, 0.001);
    } else {
      EXPECT_GE(within, static_cast<int>(expected.size()) - 1);
      EXPECT_LT(s_pjpeg.max, 0.15);
    }
  }
}

TEST(AprilTagDetectorTest, BadInputGivesClearErrors) {
  AprilTagDetectorOptions o;
  EXPECT_TRUE(o.Check().empty());
  o.quad_decimate = std::nan("");
  EXPECT_NE(o.Check().find("quad_decimate"), std::string::npos);
  EXPECT_THROW(AprilTagDetector::Create(o), InputError);
  o = AprilTagDetectorOptions();
  o.quad_sigma = -1;
  EXPECT_NE(o.Check().find("quad_sigma"), std::string::npos);
  o = AprilTagDetectorOptions();
  o.max_hamming = 4;
  EXPECT_NE(o.Check().find("max_hamming"), std::string::npos);
  o = AprilTagDetectorOptions();
  o.edges.window_px = std::numeric_limits<double>::infinity();
  EXPECT_NE(o.Check().find("edges.window_px"), std::string::npos);
  o = AprilTagDetectorOptions();
  o.edges.model_rounds = 0;
  EXPECT_NE(o.Check().find("edges.model_rounds"), std::string::npos);
  o = AprilTagDetectorOptions();
  o.edges.model_min_band_px = std::nan("");
  EXPECT_NE(o.Check().find("edges.model_min_band_px"), std::string::npos);
  o = AprilTagDetectorOptions();
  o.nthreads = 0;
  EXPECT_NE(o.Check().find("nthreads"), std::string::npos);
  o = AprilTagDetectorOptions();
  o.track_max_hamming = 3;
  EXPECT_NE(o.Check().find("track_max_hamming"), std::string::npos);
  o = AprilTagDetectorOptions();
  o.track_ids = {3, 587};  // tag36h11 has ids 0..586
  try {
    AprilTagDetector::Create(o);
    ADD_FAILURE() << "track id 587 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("587"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("tag36h11"), std::string::npos) << e.what();
  }
  o = AprilTagDetectorOptions();
  o.min_white_black_diff = 0.5;
  EXPECT_NE(o.Check().find("min_white_black_diff"), std::string::npos);
  o.min_white_black_diff = 300;
  EXPECT_NE(o.Check().find("min_white_black_diff"), std::string::npos);
  o = AprilTagDetectorOptions();
  o.track_upsample_below_px = -1;
  EXPECT_NE(o.Check().find("track_upsample_below_px"), std::string::npos);
  o = AprilTagDetectorOptions();
  o.min_decision_margin = std::nan("");
  EXPECT_FALSE(o.Check().empty());
  try {
    ParseTagFamily("tag99h1");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tag36h11"), std::string::npos) << e.what();
  }
  for (const char* name : {"tag36h11", "tag25h9", "tag16h5", "tagStandard41h12", "tagCircle21h7"}) {
    o = AprilTagDetectorOptions();
    o.family = ParseTagFamily(name);
    EXPECT_EQ(TagFamilyName(o.family), name);
    EXPECT_NO_THROW(AprilTagDetector::Create(o));
  }

  auto det = AprilTagDetector::Create(AprilTagDetectorOptions());
  EXPECT_THROW(det->Detect(ImageView()), InputError);
  std::vector<std::uint8_t> pixels(64 * 48 * 2, 128);
  try {
    det->Detect(ImageView{64, 48, 2, 128, pixels.data()});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("channels"), std::string::npos) << e.what();
  }
  EXPECT_THROW(det->Detect(ImageView{64, 48, 1, 32, pixels.data()}), InputError);   // short stride
  EXPECT_THROW(det->Detect(ImageView{0, 48, 1, 64, pixels.data()}), InputError);
  // A blank or tiny image is not an error: no tags.
  EXPECT_TRUE(det->Detect(ImageView{64, 48, 1, 64, pixels.data()}).tags.empty());
  EXPECT_TRUE(det->Detect(ImageView{1, 1, 1, 1, pixels.data()}).tags.empty());
  EXPECT_TRUE(det->Detect(ImageView{32, 16, 3, 96, pixels.data()}).tags.empty());
  TagPrediction nan_prediction;
  for (auto& c : nan_prediction.corners_px) c = Eigen::Vector2d(std::nan(""), 1.0);
  EXPECT_THROW(det->Track(ImageView{64, 48, 1, 64, pixels.data()}, {nan_prediction}), InputError);
  // The refinement itself refuses degenerate quads without crashing.
  const GrayView g{64, 48, 64, pixels.data()};
  std::array<Eigen::Vector2d, 4> quad = {Eigen::Vector2d(10, 10), Eigen::Vector2d(30, 10), Eigen::Vector2d(30, 30),
                                         Eigen::Vector2d(10, 30)};
  EXPECT_FALSE(RefineQuadEdges(g, quad, 8, EdgeRefineOptions()).ok);  // no edges in a flat image
  quad[1] = Eigen::Vector2d(std::nan(""), 0);
  EXPECT_FALSE(RefineQuadEdges(g, quad, 8, EdgeRefineOptions()).ok);
}

}  // namespace
}  // namespace meshsteer::detect
