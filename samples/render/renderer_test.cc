// Ground-truth accuracy of the renderer, checked with real detectors: libapriltag for tags and
// AprilGrids, OpenCV for chessboards and ChArUco, a colour-blob centroid for spheres.
#include "samples/render/renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>
#include <set>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

extern "C" {
#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
}

#include "core/error.h"
#include "samples/render/patterns.h"
#include "samples/render/test_scenes.h"
#include "tests/testing/testing.h"

namespace meshsteer::render {
namespace {

using testing::MakeCamera;
using testing::MakeRigCamera;
using testing::RandomTagScene;
using testing::TagMarker;
using testing::TestCameras;

struct Detection {
  int id;
  Eigen::Vector2d corners[4];  // AprilTag's p[0..3], AprilTag pixel convention
};

// RAII wrapper of a tag36h11 detector.
class TagDetector {
 public:
  explicit TagDetector(bool refine_edges) {
    family_ = tag36h11_create();
    td_ = apriltag_detector_create();
    apriltag_detector_add_family(td_, family_);
    td_->quad_decimate = 1.0f;
    td_->quad_sigma = 0.0f;
    td_->refine_edges = refine_edges ? 1 : 0;
    td_->decode_sharpening = 0.25;
    td_->nthreads = 1;
  }
  ~TagDetector() {
    apriltag_detector_destroy(td_);
    tag36h11_destroy(family_);
  }
  std::vector<Detection> Detect(const Image8& bgr) const {
    cv::Mat colour(bgr.height, bgr.width, CV_8UC3, const_cast<std::uint8_t*>(bgr.data.data()));
    cv::Mat gray;
    cv::cvtColor(colour, gray, cv::COLOR_BGR2GRAY);
    image_u8_t im{gray.cols, gray.rows, static_cast<int32_t>(gray.step[0]), gray.data};
    zarray_t* dets = apriltag_detector_detect(td_, &im);
    std::vector<Detection> out;
    for (int i = 0; i < zarray_size(dets); ++i) {
      apriltag_detection_t* d;
      zarray_get(dets, i, &d);
      if (d->hamming != 0) continue;
      Detection o;
      o.id = d->id;
      for (int c = 0; c < 4; ++c) o.corners[c] = Eigen::Vector2d(d->p[c][0], d->p[c][1]);
      out.push_back(o);
    }
    apriltag_detections_destroy(dets);
    return out;
  }

 private:
  apriltag_family_t* family_;
  apriltag_detector_t* td_;
};

RenderOptions CleanOptions() {
  RenderOptions o;
  o.tag_size_m = 0.05;
  o.tag_border_m = 0.008;
  return o;
}

std::map<std::string, std::vector<const PointTruth*>> ByTarget(const std::vector<PointTruth>& t) {
  std::map<std::string, std::vector<const PointTruth*>> m;
  for (const PointTruth& p : t) m[p.target].push_back(&p);
  return m;
}

struct TagComparison {
  ::meshsteer::testing::PixelErrorStats stats;
  int visible = 0, detected_visible = 0, detected_invisible = 0;
};

void CompareTags(const std::vector<PointTruth>& truth, const std::vector<Detection>& dets,
                 double shift_px, TagComparison* out) {
  const auto by_target = ByTarget(truth);
  std::map<int, const Detection*> by_id;
  for (const Detection& d : dets) by_id[d.id] = &d;
  for (const auto& [name, pts] : by_target) {
    if (name.rfind("tag", 0) != 0) continue;
    const int id = std::stoi(name.substr(3));
    const auto it = by_id.find(id);
    if (!pts[0]->visible) {
      if (it != by_id.end()) ++out->detected_invisible;
      continue;
    }
    ++out->visible;
    if (it == by_id.end()) continue;
    ++out->detected_visible;
    for (int c = 0; c < 4; ++c) {
      const Eigen::Vector2d det = it->second->corners[c] - Eigen::Vector2d::Constant(shift_px);
      out->stats.Add(det - pts[static_cast<std::size_t>(c + 1)]->pixel);
    }
  }
}

TEST(RendererTest, Tag36h11CellsMatchApriltagToImage) {
  apriltag_family_t* f = tag36h11_create();
  for (int id : {0, 1, 77, 586}) {
    int total = 0, border = 0;
    const std::vector<std::uint8_t> cells = Tag36h11Cells(id, &total, &border);
    image_u8_t* im = apriltag_to_image(f, id);
    ASSERT_EQ(im->width, total);
    for (int y = 0; y < total; ++y) {
      for (int x = 0; x < total; ++x) {
        EXPECT_EQ(cells[static_cast<std::size_t>(y) * total + x] != 0,
                  im->buf[y * im->stride + x] != 0) << id << " " << x << " " << y;
      }
    }
    free(im->buf);  // image_u8_destroy() is not exported by Debian's libapriltag 3.3
    free(im);
  }
  tag36h11_destroy(f);
}

TEST(RendererTest, BoxTextureIntegratesExactly) {
  const internal::BoxTexture t(2, 1, {0.f, 1.f}, 0.5);
  EXPECT_NEAR(t.BoxMean(0.5, 1.5, 0.0, 1.0), 0.5, 1e-12);
  EXPECT_NEAR(t.BoxMean(0.75, 1.25, 0.2, 0.4), 0.5, 1e-12);
  EXPECT_NEAR(t.BoxMean(0.9, 1.3, 0.0, 1.0), 0.75, 1e-12);
  EXPECT_NEAR(t.BoxMean(-1.0, 1.0, 0.0, 1.0), 0.25, 1e-12);  // half outside (0.5)
  EXPECT_NEAR(t.BoxMean(1.5, 1.5, 0.5, 0.5), 1.0, 1e-12);    // point sample
}

// THE key test: libapriltag's corners on clean renders vs the written ground truth.
TEST(RendererTest, AprilTagCornersMatchGroundTruth) {
  std::mt19937 rng(meshsteer::testing::TestSeed());
  CameraRig rig;
  rig.cameras = TestCameras();
  auto renderer = Renderer::Create(CleanOptions(), rig);
  TagDetector refine(true), plain(false);
  TagComparison refine_cmp, plain_cmp, plus_cmp;
  for (int cam = 0; cam < rig.num_cameras(); ++cam) {
    TagComparison per_cam;
    for (int trial = 0; trial < 3; ++trial) {
      const Scene scene = RandomTagScene(rig.cameras[static_cast<std::size_t>(cam)], &rng, 5, 3,
                                         0.5, 1.3, 55.0 * M_PI / 180.0);
      const RenderedFrame frame = renderer->Render(cam, scene, static_cast<std::uint64_t>(trial));
      const auto dr = refine.Detect(frame.image);
      CompareTags(frame.truth, dr, 0.5, &refine_cmp);
      CompareTags(frame.truth, dr, -0.5, &plus_cmp);
      CompareTags(frame.truth, plain.Detect(frame.image), 0.5, &plain_cmp);
      CompareTags(frame.truth, dr, 0.5, &per_cam);
    }
    std::printf("  camera %s, refine_edges=1: %s\n", rig.cameras[static_cast<std::size_t>(cam)].name.c_str(),
                per_cam.stats.Text().c_str());
  }
  std::printf("refine_edges=1, corners - 0.5 px: %s; visible %d, detected %d, invisible detected %d\n",
              refine_cmp.stats.Text().c_str(), refine_cmp.visible, refine_cmp.detected_visible,
              refine_cmp.detected_invisible);
  std::printf("refine_edges=1, corners + 0.5 px (wrong sign): %s\n", plus_cmp.stats.Text().c_str());
  std::printf("refine_edges=0, corners - 0.5 px: %s; visible %d, detected %d\n",
              plain_cmp.stats.Text().c_str(), plain_cmp.visible, plain_cmp.detected_visible);
  EXPECT_GT(refine_cmp.detected_visible, 0.9 * refine_cmp.visible);
  EXPECT_EQ(refine_cmp.detected_invisible, 0);
  // libapriltag 3.3's refine_edges samples the image at integer-truncated positions in
  // 0.25 px steps, so single corners scatter by up to ~0.3 px even on perfect images; the
  // ground truth itself is validated to < 0.1 px by the chessboard test (same quad and texture
  // path). Here: no bias, small mean, bounded max.
  EXPECT_LT(refine_cmp.stats.mean(), 0.1);
  EXPECT_LT(refine_cmp.stats.bias().norm(), 0.02);
  EXPECT_LT(refine_cmp.stats.max, 0.4);
  EXPECT_LT(plain_cmp.stats.mean(), 0.25);
  EXPECT_GT(plus_cmp.stats.mean(), 1.0);  // the other sign is clearly wrong
}

// Zero bias: one tag at many sub-pixel positions and rotations.
TEST(RendererTest, AprilTagCornerBiasIsZero) {
  std::mt19937 rng(meshsteer::testing::TestSeed() + 1);
  std::uniform_real_distribution<double> u(-1, 1);
  CameraRig rig;
  rig.cameras = {TestCameras()[1]};
  RenderOptions options = CleanOptions();
  options.draw_background = false;
  auto renderer = Renderer::Create(options, rig);
  TagDetector refine(true), plain(false);
  TagComparison r, p;
  for (int trial = 0; trial < 40; ++trial) {
    const RigCamera& cam = rig.cameras[0];
    const Eigen::Matrix3d world_from_cam = cam.cam_from_world.rotation.toRotationMatrix().transpose();
    const Eigen::Vector3d eye = -(world_from_cam * cam.cam_from_world.translation);
    const Eigen::Vector3d p_cam(0.05 * u(rng), 0.05 * u(rng), 0.7 + 0.05 * u(rng));
    const Eigen::Vector3d pos = eye + world_from_cam * p_cam;
    const Eigen::Vector3d n = Eigen::AngleAxisd(0.3 * u(rng), Eigen::Vector3d(u(rng), u(rng), 0.3).normalized()) *
                              (eye - pos).normalized();
    const Eigen::Vector3d t = Eigen::AngleAxisd(M_PI * u(rng), n) * n.unitOrthogonal();
    Scene scene;
    scene.markers.push_back(TagMarker(5, pos, n, t));
    const RenderedFrame frame = renderer->Render(0, scene, static_cast<std::uint64_t>(trial));
    CompareTags(frame.truth, refine.Detect(frame.image), 0.5, &r);
    CompareTags(frame.truth, plain.Detect(frame.image), 0.5, &p);
  }
  std::printf("bias test refine_edges=1: %s (detected %d/%d)\n", r.stats.Text().c_str(),
              r.detected_visible, r.visible);
  std::printf("bias test refine_edges=0: %s (detected %d/%d)\n", p.stats.Text().c_str(),
              p.detected_visible, p.visible);
  EXPECT_EQ(r.detected_visible, 40);
  EXPECT_LT(r.stats.bias().norm(), 0.02);
  // Without edge refinement libapriltag's thresholded quad fit is itself biased (about
  // -0.05 px in x and y, measured): reported, not asserted.
  EXPECT_LT(p.stats.bias().norm(), 0.15);
}

// Centroid of the blob of the sphere's colour near `around`: score = chroma along the
// sphere's colour direction; binary: pixels with score > threshold_frac * max score; soft:
// weight = clamp(score / (0.9 max score), 0, 1) (coverage, if the sphere's shading is uniform).
bool BlobCentroid(const Image8& img, const Eigen::Vector3f& rgb, const Eigen::Vector2d& around,
                  int radius_px, double threshold_frac, bool soft, Eigen::Vector2d* centroid) {
  Eigen::Vector3d dir(rgb[2], rgb[1], rgb[0]);  // BGR
  dir -= Eigen::Vector3d::Constant(dir.mean());
  dir.normalize();
  const int cx = static_cast<int>(std::lround(around.x())), cy = static_cast<int>(std::lround(around.y()));
  const int x0 = std::max(0, cx - radius_px), x1 = std::min(img.width - 1, cx + radius_px);
  const int y0 = std::max(0, cy - radius_px), y1 = std::min(img.height - 1, cy + radius_px);
  auto score = [&](int x, int y) {
    Eigen::Vector3d c(img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2));
    c -= Eigen::Vector3d::Constant(c.mean());
    return c.dot(dir);
  };
  double max_score = 0;
  for (int y = y0; y <= y1; ++y) for (int x = x0; x <= x1; ++x) max_score = std::max(max_score, score(x, y));
  if (max_score < 40) return false;
  double sw = 0;
  Eigen::Vector2d s = Eigen::Vector2d::Zero();
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const double v = score(x, y);
      const double w = soft ? std::clamp(v / (0.9 * max_score), 0.0, 1.0) * (v > 0.1 * max_score)
                            : (v > threshold_frac * max_score ? 1.0 : 0.0);
      sw += w;
      s += w * Eigen::Vector2d(x, y);
    }
  }
  if (sw < 5) return false;
  *centroid = s / sw;
  return true;
}

// Centroid of a sphere's silhouette whatever its shading, by unmixing: a pixel is
// a * (sphere colour at some shade) + (1 - a) * background; the sphere's chroma-to-grey ratio
// q does not depend on the shade, so a = 1 - (q g - s) / (q g_bg - s_bg) (g: grey mean,
// s: chroma along the sphere's colour). q from the pixels of > 80 % of the peak score, the
// background (g_bg, s_bg) the median over a ring of 1.4-1.8 silhouette radii around `around`,
// weights summed over the disk of 1.25 radii (symmetric about `around`: no bias from it).
bool UnmixedCentroid(const Image8& img, const Eigen::Vector3f& rgb, const Eigen::Vector2d& around,
                     int radius_px, Eigen::Vector2d* centroid) {
  Eigen::Vector3d dir(rgb[2], rgb[1], rgb[0]);  // BGR
  dir -= Eigen::Vector3d::Constant(dir.mean());
  dir.normalize();
  const int cx = static_cast<int>(std::lround(around.x())), cy = static_cast<int>(std::lround(around.y()));
  const int x0 = std::max(0, cx - radius_px), x1 = std::min(img.width - 1, cx + radius_px);
  const int y0 = std::max(0, cy - radius_px), y1 = std::min(img.height - 1, cy + radius_px);
  auto grey = [&](int x, int y) { return (img.at(x, y, 0) + img.at(x, y, 1) + img.at(x, y, 2)) / 3.0; };
  auto score = [&](int x, int y) {
    Eigen::Vector3d c(img.at(x, y, 0), img.at(x, y, 1), img.at(x, y, 2));
    c -= Eigen::Vector3d::Constant(c.mean());
    return c.dot(dir);
  };
  double max_score = 0;
  for (int y = y0; y <= y1; ++y) for (int x = x0; x <= x1; ++x) max_score = std::max(max_score, score(x, y));
  if (max_score < 40) return false;
  std::vector<double> ratios;
  int half = 0;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const double v = score(x, y);
      half += v > 0.5 * max_score;
      if (v > 0.8 * max_score && grey(x, y) > 4) ratios.push_back(v / grey(x, y));
    }
  }
  if (ratios.size() < 3) return false;
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  const double q = median(ratios);
  const double r = std::sqrt(half / M_PI);
  std::vector<double> ring_g, ring_s;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const double d = (Eigen::Vector2d(x, y) - around).norm();
      if (d < 1.4 * r || d > 1.8 * r) continue;
      ring_g.push_back(grey(x, y));
      ring_s.push_back(score(x, y));
    }
  }
  if (ring_g.size() < 8) return false;
  const double denom = q * median(ring_g) - median(ring_s);
  if (denom < 20) return false;
  double sw = 0;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      if ((Eigen::Vector2d(x, y) - around).norm() > 1.25 * r) continue;
      const double w = std::clamp(1.0 - (q * grey(x, y) - score(x, y)) / denom, 0.0, 1.0);
      sw += w;
      sum += w * Eigen::Vector2d(x, y);
    }
  }
  if (sw < 5) return false;
  *centroid = sum / sw;
  return true;
}

// The silhouette of a sphere is an ellipse whose centre is displaced outwards from the
// projected centre: along the radial direction the ellipse spans tan(theta -+ alpha).
Eigen::Vector2d PerspectiveOffsetPx(const Camera& cam, const Eigen::Vector3d& c, double radius) {
  const double rho = std::hypot(c.x(), c.y());
  if (rho < 1e-12) return Eigen::Vector2d::Zero();
  const double theta = std::atan2(rho, c.z()), alpha = std::asin(radius / c.norm());
  const double mid = 0.5 * (std::tan(theta + alpha) + std::tan(theta - alpha));
  const Eigen::Vector2d e(c.x() / rho, c.y() / rho);
  const Eigen::Vector2d xy_mid = mid * e, xy_c(c.x() / c.z(), c.y() / c.z());
  const auto a = cam.Project(Eigen::Vector3d(xy_mid.x(), xy_mid.y(), 1.0));
  const auto b = cam.Project(Eigen::Vector3d(xy_c.x(), xy_c.y(), 1.0));
  return *a - *b;
}

void SphereCentroidTest(const RenderOptions& options, const char* label, bool soft,
                        double threshold_frac, double tolerance_px, bool unmixed = false) {
  std::mt19937 rng(meshsteer::testing::TestSeed() + 2);
  CameraRig rig;
  rig.cameras = TestCameras();
  auto renderer = Renderer::Create(options, rig);
  ::meshsteer::testing::PixelErrorStats raw, corrected;
  double max_offset = 0;
  for (int cam = 0; cam < rig.num_cameras(); ++cam) {
    const RigCamera& rc = rig.cameras[static_cast<std::size_t>(cam)];
    const Scene scene = testing::RandomSphereScene(rc, &rng, options.sphere_radius_m, 0.5);
    const RenderedFrame frame = renderer->Render(cam, scene, 0);
    for (std::size_t k = 0; k < scene.markers.size(); ++k) {
      const PointTruth& t = frame.truth[k];
      ASSERT_EQ(t.target, scene.markers[k].name);
      if (!t.visible) continue;
      Eigen::Vector2d c;
      if (unmixed) {
        ASSERT_TRUE(UnmixedCentroid(frame.image, scene.markers[k].colour_rgb, t.pixel, 25, &c));
      } else {
        ASSERT_TRUE(BlobCentroid(frame.image, scene.markers[k].colour_rgb, t.pixel, 25, threshold_frac, soft, &c));
      }
      const Eigen::Vector3d xc = rc.cam_from_world * t.point_in_world_m;
      const Eigen::Vector2d off = PerspectiveOffsetPx(rc.camera, xc, options.sphere_radius_m);
      max_offset = std::max(max_offset, off.norm());
      raw.Add(c - t.pixel);
      corrected.Add(c - t.pixel - off);
    }
  }
  std::printf("sphere centroids (%s): raw %s; perspective-corrected %s; max predicted perspective offset %.4f px\n",
              label, raw.Text().c_str(), corrected.Text().c_str(), max_offset);
  EXPECT_GE(raw.n, 30);
  EXPECT_LT(raw.max, tolerance_px);
}

TEST(RendererTest, SphereCentroidsMatchProjectedCentres) {
  RenderOptions o = CleanOptions();
  o.sphere_radius_m = 0.015;
  // Directional light makes the lit side of the blob stronger: a centroid of score weights
  // or of a score threshold moves towards the light (the detector's former bias). Reported
  // with a loose bound.
  SphereCentroidTest(o, "default light, binary 15% threshold", false, 0.15, 0.5);
  // Unmixed coverage does not depend on the shading: the silhouette of the shaded sphere is
  // where the truth says (so the renderer's shading and silhouette agree with its truth).
  SphereCentroidTest(o, "default light, unmixed coverage", false, 0.0, 0.2, true);
  // Without directional light the shading is symmetric about the view ray.
  o.ambient = 1.0;
  o.diffuse = 0.0;
  SphereCentroidTest(o, "ambient only, binary 50% threshold", false, 0.5, 0.3);
  SphereCentroidTest(o, "ambient only, soft coverage weights", true, 0.0, 0.2);
}

// Boards.
Rigid3 BoardPose(const RigCamera& cam, const Eigen::Vector3d& centre_in_cam,
                 const Eigen::Vector3d& board_centre_in_board, double yaw, double pitch,
                 double roll, bool front_is_plus_z) {
  // Board frame facing the camera: chessboard front is -z (board z along the view ray).
  Eigen::Matrix3d cam_from_board =
      (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
       Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ())).toRotationMatrix();
  if (front_is_plus_z) cam_from_board = cam_from_board * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Vector3d t = centre_in_cam - cam_from_board * board_centre_in_board;
  const Rigid3 cam_from_board_t(Eigen::Quaterniond(cam_from_board), t);
  return cam.cam_from_world.Inverse() * cam_from_board_t;
}

cv::Mat Gray(const Image8& img) {
  cv::Mat colour(img.height, img.width, CV_8UC3, const_cast<std::uint8_t*>(img.data.data()));
  cv::Mat gray;
  cv::cvtColor(colour, gray, cv::COLOR_BGR2GRAY);
  return gray;
}

TEST(RendererTest, ChessboardCornersMatchGroundTruth) {
  std::mt19937 rng(meshsteer::testing::TestSeed() + 3);
  std::uniform_real_distribution<double> u(-1, 1);
  CameraRig rig;
  rig.cameras = TestCameras();
  auto renderer = Renderer::Create(CleanOptions(), rig);
  ChessboardSpec spec;
  spec.inner_cols = 9;
  spec.inner_rows = 6;
  spec.square_m = 0.03;
  ::meshsteer::testing::PixelErrorStats stats;
  int found = 0, tries = 0;
  for (int cam = 0; cam < rig.num_cameras(); ++cam) {
    for (int trial = 0; trial < 3; ++trial) {
      const RigCamera& rc = rig.cameras[static_cast<std::size_t>(cam)];
      SceneBoard board{"chess", spec, {}};
      const Eigen::Vector3d mid(4 * spec.square_m, 2.5 * spec.square_m, 0);
      board.world_from_board =
          BoardPose(rc, Eigen::Vector3d(0.25 * u(rng), 0.12 * u(rng), 0.9 + 0.3 * u(rng)), mid,
                    0.5 * u(rng), 0.5 * u(rng), 0.4 * u(rng), false);
      Scene scene;
      scene.boards.push_back(board);
      const RenderedFrame frame = renderer->Render(cam, scene, 0);
      cv::Mat gray = Gray(frame.image);
      std::vector<cv::Point2f> corners;
      ++tries;
      if (!cv::findChessboardCorners(gray, cv::Size(9, 6), corners,
                                     cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
        continue;
      }
      ++found;
      cv::cornerSubPix(gray, corners, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
      for (const cv::Point2f& c : corners) {
        const Eigen::Vector2d d(c.x, c.y);
        const PointTruth* best = nullptr;
        for (const PointTruth& t : frame.truth) {
          if (!best || (t.pixel - d).norm() < (best->pixel - d).norm()) best = &t;
        }
        ASSERT_TRUE(best->visible);
        stats.Add(d - best->pixel);
      }
    }
  }
  std::printf("chessboard (findChessboardCorners + cornerSubPix 5x5): %s, found %d/%d\n",
              stats.Text().c_str(), found, tries);
  EXPECT_GE(found, tries - 1);
  EXPECT_LT(stats.max, 0.1);
}

TEST(RendererTest, AprilGridCornersMatchGroundTruth) {
  std::mt19937 rng(meshsteer::testing::TestSeed() + 4);
  std::uniform_real_distribution<double> u(-1, 1);
  CameraRig rig;
  rig.cameras = TestCameras();
  auto renderer = Renderer::Create(CleanOptions(), rig);
  AprilGridSpec spec;
  spec.cols = 6;
  spec.rows = 4;
  spec.tag_size_m = 0.04;
  spec.spacing_ratio = 0.3;
  spec.first_id = 10;
  TagDetector det(true), det0(false);
  ::meshsteer::testing::PixelErrorStats stats, stats0;
  int tags = 0;
  for (int cam = 0; cam < rig.num_cameras(); ++cam) {
    for (int trial = 0; trial < 2; ++trial) {
      const RigCamera& rc = rig.cameras[static_cast<std::size_t>(cam)];
      const double pitch = spec.tag_size_m * 1.3;
      const Eigen::Vector3d mid(2.5 * pitch + 0.02, 1.5 * pitch + 0.02, 0);
      SceneBoard board{"grid", spec, {}};
      board.world_from_board =
          BoardPose(rc, Eigen::Vector3d(0.2 * u(rng), 0.1 * u(rng), 0.8 + 0.2 * u(rng)), mid,
                    0.5 * u(rng), 0.5 * u(rng), 0.5 * u(rng), true);
      Scene scene;
      scene.boards.push_back(board);
      const RenderedFrame frame = renderer->Render(cam, scene, 0);
      std::map<int, const PointTruth*> by_id;
      for (const PointTruth& t : frame.truth) by_id[t.point_index] = &t;
      for (int pass = 0; pass < 2; ++pass) {
        for (const Detection& d : (pass == 0 ? det : det0).Detect(frame.image)) {
          const int k = d.id - spec.first_id;
          ASSERT_GE(k, 0);
          ASSERT_LT(k, spec.rows * spec.cols);
          const int r = k / spec.cols, c = k % spec.cols;
          const int base = 2 * r * (2 * spec.cols) + 2 * c;
          const int idx[4] = {base, base + 1, base + 2 * spec.cols + 1, base + 2 * spec.cols};
          if (pass == 0) ++tags;
          for (int j = 0; j < 4; ++j) {
            const PointTruth* t = by_id.at(idx[j]);
            EXPECT_TRUE(t->visible);
            (pass == 0 ? stats : stats0).Add(d.corners[j] - Eigen::Vector2d(0.5, 0.5) - t->pixel);
          }
        }
      }
    }
  }
  std::printf("aprilgrid via libapriltag: refine_edges=1 %s; refine_edges=0 %s; tags %d of %d\n",
              stats.Text().c_str(), stats0.Text().c_str(), tags, 6 * spec.rows * spec.cols);
  EXPECT_GT(tags, 5 * spec.rows * spec.cols);
  EXPECT_LT(stats.mean(), 0.1);
  EXPECT_LT(stats.bias().norm(), 0.02);
  EXPECT_LT(stats.max, 0.4);
}

TEST(RendererTest, CharucoCornersMatchGroundTruth) {
  std::mt19937 rng(meshsteer::testing::TestSeed() + 5);
  std::uniform_real_distribution<double> u(-1, 1);
  CameraRig rig;
  rig.cameras = TestCameras();
  auto renderer = Renderer::Create(CleanOptions(), rig);
  CharucoSpec spec;
  spec.squares_x = 7;
  spec.squares_y = 5;
  spec.square_m = 0.04;
  spec.marker_m = 0.03;
  spec.dictionary = cv::aruco::DICT_4X4_50;
  auto dict = cv::aruco::getPredefinedDictionary(spec.dictionary);
  auto cboard = cv::aruco::CharucoBoard::create(spec.squares_x, spec.squares_y, 0.04f, 0.03f, dict);
  ::meshsteer::testing::PixelErrorStats stats, direct;
  int corners_found = 0;
  for (int cam = 0; cam < rig.num_cameras(); ++cam) {
    for (int trial = 0; trial < 2; ++trial) {
      const RigCamera& rc = rig.cameras[static_cast<std::size_t>(cam)];
      SceneBoard board{"charuco", spec, {}};
      board.world_from_board = BoardPose(
          rc, Eigen::Vector3d(0.2 * u(rng), 0.1 * u(rng), 0.8 + 0.2 * u(rng)),
          Eigen::Vector3d(3.5 * spec.square_m, 2.5 * spec.square_m, 0), 0.5 * u(rng), 0.4 * u(rng),
          0.4 * u(rng), false);
      Scene scene;
      scene.boards.push_back(board);
      const RenderedFrame frame = renderer->Render(cam, scene, 0);
      cv::Mat gray = Gray(frame.image);
      std::vector<int> ids;
      std::vector<std::vector<cv::Point2f>> marker_corners;
      cv::aruco::detectMarkers(gray, dict, marker_corners, ids);
      ASSERT_GE(ids.size(), 10u);
      std::vector<cv::Point2f> cc;
      std::vector<int> cids;
      cv::aruco::interpolateCornersCharuco(marker_corners, ids, gray, cboard, cc, cids);
      // Reference: cornerSubPix started from the interpolated (unrefined) corner positions.
      std::vector<cv::Point2f> approx;
      for (std::size_t i = 0; i < cids.size(); ++i) approx.push_back(cc[i] - cv::Point2f(0.5f, 0.5f));
      if (!approx.empty()) {
        cv::cornerSubPix(gray, approx, cv::Size(5, 5), cv::Size(-1, -1),
                         cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
      }
      for (std::size_t i = 0; i < cids.size(); ++i) {
        direct.Add(Eigen::Vector2d(approx[i].x, approx[i].y) - frame.truth[static_cast<std::size_t>(cids[i])].pixel);
      }
      for (std::size_t i = 0; i < cids.size(); ++i) {
        const PointTruth& t = frame.truth[static_cast<std::size_t>(cids[i])];
        ASSERT_EQ(t.point_index, cids[i]);
        EXPECT_TRUE(t.visible);
        stats.Add(Eigen::Vector2d(cc[i].x, cc[i].y) - t.pixel);
        ++corners_found;
      }
    }
  }
  std::printf("charuco (detectMarkers + interpolateCornersCharuco): %s\n", stats.Text().c_str());
  std::printf("charuco (the same corners re-refined by cv::cornerSubPix 5x5): %s\n", direct.Text().c_str());
  EXPECT_GT(corners_found, 6 * 24 * 0.9);
  // OpenCV 4.6's interpolateCornersCharuco output is offset by about +0.48 px in x and y on
  // these images; cornerSubPix run on the same corners is unbiased.
  EXPECT_LT(direct.max, 0.15);
  EXPECT_LT(direct.bias().norm(), 0.02);
}

TEST(RendererTest, OccludedMarkersAreNotVisibleNorDetected) {
  CameraRig rig;
  rig.cameras = {TestCameras()[0]};
  auto renderer = Renderer::Create(CleanOptions(), rig);
  const RigCamera& rc = rig.cameras[0];
  const Eigen::Matrix3d world_from_cam = rc.cam_from_world.rotation.toRotationMatrix().transpose();
  const Eigen::Vector3d eye = -(world_from_cam * rc.cam_from_world.translation);
  auto at = [&](double x, double y, double z) { return Eigen::Vector3d(eye + world_from_cam * Eigen::Vector3d(x, y, z)); };
  Scene scene;
  const Eigen::Vector3d n = -world_from_cam.col(2);
  const Eigen::Vector3d t = world_from_cam.col(0);
  scene.markers.push_back(TagMarker(1, at(-0.15, 0, 1.0), n, t));   // free
  scene.markers.push_back(TagMarker(2, at(0.15, 0, 1.0), n, t));    // behind the box
  SceneMarker s1, s2;
  s1.name = "free_sphere";
  s1.position_in_world_m = at(-0.15, 0.15, 1.0);
  s2.name = "hidden_sphere";
  s2.position_in_world_m = at(0.15, 0.15, 1.0);
  s1.normal_in_world = s2.normal_in_world = n;
  scene.markers.push_back(s1);
  scene.markers.push_back(s2);
  // A box between the camera and the right-hand markers (the body).
  const Eigen::Vector3d c = at(0.15, 0.08, 0.7);
  SceneMesh box = testing::MakeBox(c - Eigen::Vector3d(0.08, 0.15, 0.08), c + Eigen::Vector3d(0.08, 0.15, 0.08));
  // MakeBox is axis-aligned in world; the camera looks down slightly, which is fine.
  scene.meshes.push_back(box);
  const RenderedFrame frame = renderer->Render(0, scene, 0);
  const auto by = ByTarget(frame.truth);
  EXPECT_TRUE(by.at("tag1")[0]->visible);
  EXPECT_FALSE(by.at("tag2")[0]->visible);
  EXPECT_TRUE(by.at("free_sphere")[0]->visible);
  EXPECT_FALSE(by.at("hidden_sphere")[0]->visible);
  TagDetector det(true);
  std::set<int> ids;
  for (const Detection& d : det.Detect(frame.image)) ids.insert(d.id);
  EXPECT_TRUE(ids.count(1));
  EXPECT_FALSE(ids.count(2));
  // The hidden sphere's colour does not appear at its projection.
  Eigen::Vector2d centroid;
  EXPECT_FALSE(BlobCentroid(frame.image, s2.colour_rgb, by.at("hidden_sphere")[0]->pixel, 15, 0.5, false, &centroid));
  // A tag facing away is not visible.
  Scene back;
  back.markers.push_back(TagMarker(3, at(0, 0, 1.0), -n, t));
  EXPECT_FALSE(renderer->ComputeTruth(0, back)[0].visible);
}

TEST(RendererTest, MeshOnFloorAndMotionBlurRender) {
  CameraRig rig;
  rig.cameras = {TestCameras()[1]};
  auto renderer = Renderer::Create(CleanOptions(), rig);
  std::vector<Scene> samples;
  for (int k = 0; k < 3; ++k) {
    Scene s;
    s.meshes.push_back(testing::MakeUvSphere(Eigen::Vector3d(0.02 * k, 0.9, 0), 0.3, 40, 80));
    SceneMarker m;
    m.name = "m";
    m.position_in_world_m = Eigen::Vector3d(0.02 * k, 0.9, 0.3);
    m.normal_in_world = Eigen::Vector3d::UnitZ();
    s.markers.push_back(m);
    samples.push_back(s);
  }
  const RenderedFrame sharp = renderer->Render(0, samples[1], 0);
  const RenderedFrame blurred = renderer->RenderBlurred(0, samples, 0);
  ASSERT_EQ(sharp.truth.size(), blurred.truth.size());
  EXPECT_EQ(sharp.truth[0].pixel, blurred.truth[0].pixel);  // truth from the middle sample
  EXPECT_TRUE(sharp.truth[0].visible);
  EXPECT_GT(sharp.summary.num_triangles_drawn, 1000);
  EXPECT_NE(sharp.image.data, blurred.image.data);
}

TEST(RendererTest, BadInputsAreReported) {
  RenderOptions o;
  o.tag_size_m = -1;
  EXPECT_NE(o.Check().find("tag_size_m"), std::string::npos);
  o = RenderOptions();
  o.supersampling = 0;
  EXPECT_NE(o.Check().find("supersampling"), std::string::npos);
  o = RenderOptions();
  o.effects.read_noise_std_dn = -2;
  EXPECT_NE(o.Check().find("read_noise"), std::string::npos);
  EXPECT_TRUE(RenderOptions().Check().empty());

  CameraRig rig;
  EXPECT_THROW(Renderer::Create(RenderOptions(), rig), InputError);
  rig.cameras = {TestCameras()[0]};
  o = RenderOptions();
  o.sphere_radius_m = 0;
  EXPECT_THROW(Renderer::Create(o, rig), InputError);
  CameraRig bad = rig;
  bad.cameras[0].cam_from_world.translation.x() = std::nan("");
  EXPECT_THROW(Renderer::Create(RenderOptions(), bad), InputError);
  bad = rig;
  bad.cameras[0].camera.mutable_params()[0] = -5;
  EXPECT_THROW(Renderer::Create(RenderOptions(), bad), InputError);

  RenderOptions small;
  auto renderer = Renderer::Create(small, rig);
  Scene scene;
  SceneMarker m;
  m.name = "nan";
  m.position_in_world_m = Eigen::Vector3d(0, std::nan(""), 0);
  scene.markers.push_back(m);
  EXPECT_THROW(renderer->Render(0, scene, 0), InputError);
  scene.markers[0] = TagMarker(600, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
  EXPECT_THROW(renderer->Render(0, scene, 0), InputError);
  scene.markers[0] = TagMarker(1, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ());
  EXPECT_THROW(renderer->Render(0, scene, 0), InputError);
  scene.markers.clear();
  SceneBoard b{"b", ChessboardSpec{}, {}};
  b.world_from_board.translation.z() = std::nan("");
  scene.boards.push_back(b);
  EXPECT_THROW(renderer->Render(0, scene, 0), InputError);
  scene.boards[0] = SceneBoard{"b", ChessboardSpec{1, 6, 0.02, 0.01}, {}};
  EXPECT_THROW(renderer->Render(0, scene, 0), InputError);
  EXPECT_THROW(renderer->Render(1, Scene(), 0), InputError);
  EXPECT_THROW(renderer->RenderBlurred(0, {}, 0), InputError);
  SceneMesh mesh = testing::MakeBox(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  mesh.triangles(0, 0) = 99;
  Scene ms;
  ms.meshes.push_back(mesh);
  EXPECT_THROW(renderer->Render(0, ms, 0), InputError);
  AprilGridSpec g;
  g.spacing_ratio = 0.1;
  EXPECT_FALSE(g.Check().empty());
  CharucoSpec c;
  c.marker_m = 0.05;
  EXPECT_FALSE(c.Check().empty());
}

TEST(RendererTest, SameSeedSameBytes) {
  CameraRig rig;
  rig.cameras = {TestCameras()[1]};
  RenderOptions o = CleanOptions();
  o.effects.read_noise_std_dn = 2.0;
  o.effects.shot_noise_dn = 0.5;
  o.effects.jpeg_quality = 80;
  Scene s;
  s.meshes.push_back(testing::MakeUvSphere(Eigen::Vector3d(0, 0.9, 0), 0.3, 20, 40));
  auto r1 = Renderer::Create(o, rig);
  auto r2 = Renderer::Create(o, rig);
  const RenderedFrame a = r1->Render(0, s, 5);
  r2->Render(0, s, 4);  // a different frame first: must not matter
  const RenderedFrame b = r2->Render(0, s, 5);
  EXPECT_EQ(a.image.data, b.image.data);
  const RenderedFrame c = r2->Render(0, s, 6);
  EXPECT_NE(a.image.data, c.image.data);
  o.effects.seed = 99;
  auto r3 = Renderer::Create(o, rig);
  EXPECT_NE(r3->Render(0, s, 5).image.data, a.image.data);
}

}  // namespace
}  // namespace meshsteer::render
