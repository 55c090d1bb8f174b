// Triangulation on synthetic ground truth: random points 2-3 m from three or four webcams like
// the synthetic world's (1280 x 720, fx ~ 900, k1 ~ -0.1), pixel noise 0.3 px; beside it
// OpenCV's two-view cv::triangulatePoints on the same (undistorted, normalised) detections.
#include "vision/reconstruct/triangulate.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <random>

#include "core/error.h"
#include "tests/testing/testing.h"
#include "vision/reconstruct/tag_centre.h"
#include "vision/reconstruct/test_rigs.h"

namespace meshsteer::reconstruct {
namespace {

struct Sample {
  Eigen::Vector3d truth;
  std::vector<PointView> views;  // one per camera, noisy
};

// Random points in a 0.8 m cube around (0, 1, 0) (2.1-2.9 m from the cameras), seen by every
// camera, pixels with Gaussian noise of sigma_px.
std::vector<Sample> MakeSamples(const CameraRig& rig, int count, double sigma_px,
                                std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  std::normal_distribution<double> noise(0.0, sigma_px);
  std::vector<Sample> out;
  while (static_cast<int>(out.size()) < count) {
    Sample s;
    s.truth = Eigen::Vector3d(u(rng), 1.0 + u(rng), u(rng));
    bool inside = true;
    for (int c = 0; c < rig.num_cameras(); ++c) {
      const auto p = rig.Project(CameraId(c), s.truth);
      if (!p || p->x() < 0 || p->y() < 0 || p->x() > 1279 || p->y() > 719) inside = false;
      if (!inside) break;
      s.views.push_back(PointView{CameraId(c), *p + Eigen::Vector2d(noise(rng), noise(rng))});
    }
    if (inside) out.push_back(s);
  }
  return out;
}

// OpenCV's baseline: cv::undistortPoints then cv::triangulatePoints on two views.
Eigen::Vector3d OpenCvTwoView(const CameraRig& rig, const PointView& a, const PointView& b) {
  cv::Mat points[2];
  cv::Mat poses[2];
  const PointView* v[2] = {&a, &b};
  for (int i = 0; i < 2; ++i) {
    const RigCamera& c = rig.camera(v[i]->camera);
    cv::Mat k(3, 3, CV_64F), d(1, 5, CV_64F), pose(3, 4, CV_64F);
    const Eigen::Matrix3d km = c.camera.CameraMatrix();
    const Eigen::Matrix<double, 5, 1> dm = c.camera.Distortion();
    const Eigen::Matrix<double, 3, 4> pm = c.cam_from_world.ToMatrix();
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) k.at<double>(r, col) = km(r, col);
    for (int j = 0; j < 5; ++j) d.at<double>(0, j) = dm[j];
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 4; ++col) pose.at<double>(r, col) = pm(r, col);
    const std::vector<cv::Point2d> px = {cv::Point2d(v[i]->pixel_px.x(), v[i]->pixel_px.y())};
    std::vector<cv::Point2d> normalised;
    cv::undistortPoints(px, normalised, k, d);
    points[i] = cv::Mat(2, 1, CV_64F);
    points[i].at<double>(0, 0) = normalised[0].x;
    points[i].at<double>(1, 0) = normalised[0].y;
    poses[i] = pose;
  }
  cv::Mat h;
  cv::triangulatePoints(poses[0], poses[1], points[0], points[1], h);
  return Eigen::Vector3d(h.at<double>(0, 0), h.at<double>(1, 0), h.at<double>(2, 0)) /
         h.at<double>(3, 0);
}

struct Errors3d {
  double sse = 0;
  int n = 0;
  void Add(const Eigen::Vector3d& e) {
    sse += e.squaredNorm();
    ++n;
  }
  double rms_mm() const { return 1000.0 * std::sqrt(sse / std::max(n, 1)); }
};

struct Comparison {
  Errors3d ours3, ours2, opencv2;
};

Comparison Compare(const CameraRig& rig, std::uint32_t seed) {
  Comparison c;
  for (const Sample& s : MakeSamples(rig, 400, 0.3, seed)) {
    const TriangulationResult r3 = TriangulatePoint(rig, s.views);
    EXPECT_TRUE(r3.ok()) << TriangulationStatusName(r3.status);
    EXPECT_EQ(r3.num_views_used, 3);
    c.ours3.Add(r3.x_in_world_m - s.truth);
    const TriangulationResult r2 = TriangulatePoint(rig, {s.views[0], s.views[1]});
    EXPECT_TRUE(r2.ok());
    c.ours2.Add(r2.x_in_world_m - s.truth);
    c.opencv2.Add(OpenCvTwoView(rig, s.views[0], s.views[1]) - s.truth);
  }
  return c;
}

// The synthetic world's ring (cameras all round, 120 deg apart). Measured with seed 42:
// ours, 3 views 1.115 mm RMS; ours, 2 views 1.546 mm; OpenCV, 2 views 1.548 mm: ratio 0.721
// (28 % lower; seeds 1, 7, 123: 0.729, 0.744, 0.730). For this geometry the information of a
// third camera 120 deg from the other two bounds the gain of any unbiased estimator at about
// 27 % (Cramer-Rao, in-plane and vertical: sqrt(1.667 / 3.167) = 0.73), so the 30 %
// cannot be reached on this rig; we ask for 22 %.
TEST(TriangulateTest, RingRigAccuracyAndOpenCvBaseline) {
  const CameraRig rig = RingRig({20.0, 140.0, 260.0});
  const Comparison c = Compare(rig, testing::TestSeed());
  const double ratio = c.ours3.rms_mm() / c.opencv2.rms_mm();
  RecordProperty("ours3_rms_mm", std::to_string(c.ours3.rms_mm()));
  RecordProperty("opencv2_rms_mm", std::to_string(c.opencv2.rms_mm()));
  std::printf(
      "ring rig: ours 3 views %.3f mm, ours 2 views %.3f mm, OpenCV 2 views %.3f mm, "
      "ratio %.3f\n",
      c.ours3.rms_mm(), c.ours2.rms_mm(), c.opencv2.rms_mm(), ratio);
  EXPECT_LT(c.ours3.rms_mm(), 1.4);
  // With two views ours equals the linear method up to noise (no gain is possible).
  EXPECT_LT(c.ours2.rms_mm(), 1.05 * c.opencv2.rms_mm());
  EXPECT_LT(ratio, 0.78);
}

// Three webcams on an arc (0, 45, 90 deg), the usual setup in a room corner; OpenCV gets the
// first two (45 deg apart). Measured with seed 42: ours 3 views 1.233 mm RMS, ours 2 views
// 1.964 mm, OpenCV 2 views 1.963 mm: ratio 0.628 (37 % lower; seeds 1, 7, 123: 0.629, 0.598,
// 0.627; the Cramer-Rao ratio of this geometry is 0.64).
TEST(TriangulateTest, ArcRigAtLeast30PercentBelowOpenCv) {
  const CameraRig rig = RingRig({0.0, 45.0, 90.0});
  const Comparison c = Compare(rig, testing::TestSeed());
  const double ratio = c.ours3.rms_mm() / c.opencv2.rms_mm();
  std::printf(
      "arc rig: ours 3 views %.3f mm, ours 2 views %.3f mm, OpenCV 2 views %.3f mm, "
      "ratio %.3f\n",
      c.ours3.rms_mm(), c.ours2.rms_mm(), c.opencv2.rms_mm(), ratio);
  EXPECT_LT(c.ours3.rms_mm(), 1.5);
  EXPECT_LT(ratio, 0.70);
}

// One gross outlier (a wrong detection 20-60 px away) among 3 or 4 views: the robust path
// drops that view and the error stays that of the clean views. With 3 cameras in one plane
// (the usual ring), an outlier shifted along an epipolar line is consistent with one good view,
// so two pairs of views agree on different points: such points are reported kAmbiguous, never
// guessed. Measured with seed 42: 3 cameras, 180 of 200 rejected and 20 ambiguous (10 %),
// robust 1.624 mm RMS = the clean views' alone, naive DLT of all views 65 mm; 4 cameras, 200 of
// 200 rejected, 1.168 mm RMS = clean, naive 47 mm. No wrong point in either.
TEST(TriangulateTest, RobustPathRejectsOneGrossOutlier) {
  for (int num_cameras : {3, 4}) {
    SCOPED_TRACE(num_cameras);
    const CameraRig rig =
        num_cameras == 3 ? RingRig({0.0, 45.0, 90.0}) : RingRig({0.0, 40.0, 80.0, 120.0});
    std::mt19937 rng(testing::TestSeed() + num_cameras);
    std::uniform_real_distribution<double> angle(0.0, 2.0 * M_PI), size(20.0, 60.0);
    Errors3d robust, clean, naive;
    int rejected = 0, ambiguous = 0, total = 0;
    for (const Sample& s : MakeSamples(rig, 200, 0.3, testing::TestSeed() + 7 * num_cameras)) {
      std::vector<PointView> views = s.views;
      const int bad = total % num_cameras;
      const double a = angle(rng);
      views[bad].pixel_px += size(rng) * Eigen::Vector2d(std::cos(a), std::sin(a));
      ++total;
      const TriangulationResult r = TriangulatePoint(rig, views);
      if (r.status == TriangulationStatus::kAmbiguous) {
        ++ambiguous;
        EXPECT_FALSE(r.x_in_world_m.allFinite());
        continue;
      }
      ASSERT_TRUE(r.ok()) << TriangulationStatusName(r.status);
      if (!r.inlier[bad] && r.num_views_used == num_cameras - 1) ++rejected;
      robust.Add(r.x_in_world_m - s.truth);
      // The clean views alone, and all views without robustness (a DLT of all of them).
      std::vector<PointView> good;
      std::vector<Rigid3> poses;
      std::vector<Eigen::Vector2d> xy;
      for (int k = 0; k < num_cameras; ++k) {
        if (k != bad) good.push_back(views[k]);
        poses.push_back(rig.camera(views[k].camera).cam_from_world);
        xy.push_back(rig.camera(views[k].camera).camera.Unproject(views[k].pixel_px)->head<2>());
      }
      clean.Add(TriangulatePoint(rig, good).x_in_world_m - s.truth);
      naive.Add(TriangulateDlt(poses, xy) - s.truth);
    }
    std::printf(
        "%d cameras, one outlier: rejected %d of %d, ambiguous %d; robust %.3f mm, "
        "clean views only %.3f mm, naive DLT %.3f mm\n",
        num_cameras, rejected, total, ambiguous, robust.rms_mm(), clean.rms_mm(), naive.rms_mm());
    EXPECT_EQ(rejected + ambiguous, total);
    EXPECT_LE(ambiguous, num_cameras == 3 ? total * 15 / 100 : total / 100);
    EXPECT_LT(robust.rms_mm(), 1.001 * clean.rms_mm());
    EXPECT_GT(naive.rms_mm(), 5.0 * robust.rms_mm());
  }
}

// With the true pixel noise given, the covariance is consistent: the mean squared Mahalanobis
// distance of the errors is 3 (the dimension).
TEST(TriangulateTest, CovarianceMatchesTheErrors) {
  const CameraRig rig = RingRig({20.0, 140.0, 260.0});
  TriangulationOptions o;
  o.pixel_sigma_px = 0.3;
  double sum = 0.0;
  int n = 0;
  for (const Sample& s : MakeSamples(rig, 400, 0.3, testing::TestSeed() + 3)) {
    const TriangulationResult r = TriangulatePoint(rig, s.views, o);
    ASSERT_TRUE(r.ok());
    const Eigen::Vector3d e = r.x_in_world_m - s.truth;
    sum += e.dot(r.covariance_m2.inverse() * e);
    EXPECT_GT(r.uncertainty_m, 0.0);
    EXPECT_LT(r.rms_reprojection_px, 1.5);
    ++n;
  }
  EXPECT_NEAR(sum / n, 3.0, 0.6);
}

// One view of three much noisier than the others (a partly hidden sphere): given its relative
// sigma, the refinement weights it down, the error falls against the unweighted estimate, and
// the covariance stays consistent with the errors.
TEST(TriangulateTest, RelativeSigmaWeightsANoisyView) {
  const CameraRig rig = RingRig({20.0, 140.0, 260.0});
  std::mt19937 rng(testing::TestSeed() + 21);
  std::normal_distribution<double> noisy(0.0, 1.5);  // 5 x the others' 0.3 px
  TriangulationOptions o;
  o.pixel_sigma_px = 0.3;
  double sum_plain = 0, sum_weighted = 0, mahalanobis = 0;
  int n = 0;
  for (Sample s : MakeSamples(rig, 300, 0.3, testing::TestSeed() + 22)) {
    s.views[1].pixel_px += Eigen::Vector2d(noisy(rng), noisy(rng));
    const TriangulationResult plain = TriangulatePoint(rig, s.views, o);
    s.views[1].relative_sigma = std::hypot(1.5, 0.3) / 0.3;
    const TriangulationResult weighted = TriangulatePoint(rig, s.views, o);
    if (!plain.ok() || !weighted.ok() || weighted.num_views_used != 3) continue;
    sum_plain += (plain.x_in_world_m - s.truth).squaredNorm();
    const Eigen::Vector3d e = weighted.x_in_world_m - s.truth;
    sum_weighted += e.squaredNorm();
    mahalanobis += e.dot(weighted.covariance_m2.inverse() * e);
    // The noisy view is trusted less, so the point is less certain than with all views at 0.3.
    EXPECT_GT(weighted.uncertainty_m, plain.uncertainty_m);
    ++n;
  }
  ASSERT_GT(n, 250);
  const double rms_plain = std::sqrt(sum_plain / n) * 1000, rms_weighted = std::sqrt(sum_weighted / n) * 1000;
  std::printf("one view at 5 x the noise: RMS %.3f mm unweighted, %.3f mm weighted (%d points)\n",
              rms_plain, rms_weighted, n);
  EXPECT_LT(rms_weighted, 0.85 * rms_plain);
  EXPECT_NEAR(mahalanobis / n, 3.0, 0.6);
}

TEST(TriangulateTest, ExactPixelsGiveTheExactPoint) {
  const CameraRig rig = RingRig({0.0, 45.0, 90.0});
  for (const Sample& s : MakeSamples(rig, 20, 0.0, 5)) {
    const TriangulationResult r = TriangulatePoint(rig, s.views);
    ASSERT_TRUE(r.ok());
    EXPECT_LT((r.x_in_world_m - s.truth).norm(), 1e-9);
    EXPECT_LT(r.rms_reprojection_px, 1e-6);
  }
}

TEST(TriangulateTest, BadInputIsAnInputError) {
  const CameraRig rig = RingRig({0.0, 45.0, 90.0});
  const Sample s = MakeSamples(rig, 1, 0.3, 9)[0];
  EXPECT_INPUT_ERROR(TriangulatePoint(rig, {s.views[0]}), "at least 2 views");
  EXPECT_INPUT_ERROR(TriangulatePoint(rig, {}), "at least 2 views");
  std::vector<PointView> nan = s.views;
  nan[1].pixel_px.x() = std::nan("");
  EXPECT_INPUT_ERROR(TriangulatePoint(rig, nan), "not finite");
  std::vector<PointView> unknown = s.views;
  unknown[2].camera = CameraId(7);
  EXPECT_INPUT_ERROR(TriangulatePoint(rig, unknown), "camera index 7");
  std::vector<PointView> twice = s.views;
  twice[2].camera = CameraId(0);
  EXPECT_INPUT_ERROR(TriangulatePoint(rig, twice), "given twice");
  for (double sigma : {0.0, -1.0, std::nan(""), HUGE_VAL}) {
    std::vector<PointView> bad_sigma = s.views;
    bad_sigma[1].relative_sigma = sigma;
    EXPECT_INPUT_ERROR(TriangulatePoint(rig, bad_sigma), "relative_sigma");
  }
  TriangulationOptions o;
  o.huber_loss_px = 0;
  EXPECT_INPUT_ERROR(TriangulatePoint(rig, s.views, o), "huber_loss_px");
}

// Two cameras facing each other across the point see it along nearly one line: the depth
// between them is not fixed, so the point is refused (kSmallAngle), as for parallel rays.
TEST(TriangulateTest, OppositeCamerasOnOneLineGiveNoPoint) {
  const CameraRig rig = RingRig({0.0, 180.0});  // 5 m apart, both 1.5 m high
  auto views_of = [&](const Eigen::Vector3d& x) {
    return std::vector<PointView>{{CameraId(0), *rig.Project(CameraId(0), x)},
                                  {CameraId(1), *rig.Project(CameraId(1), x)}};
  };
  const Eigen::Vector3d on_line(0.05, 1.46, 0.2);  // lines of sight 177 deg apart
  const TriangulationResult r = TriangulatePoint(rig, views_of(on_line));
  EXPECT_EQ(r.status, TriangulationStatus::kSmallAngle);
  EXPECT_FALSE(r.ok());
  TriangulationOptions any_angle;
  any_angle.min_triangulation_angle_deg = 0;
  EXPECT_TRUE(TriangulatePoint(rig, views_of(on_line), any_angle).ok());  // exact pixels: fine
  const Eigen::Vector3d below(0.0, 0.8, 0.0);  // lines of sight 149 deg apart (31 deg)
  const TriangulationResult ok = TriangulatePoint(rig, views_of(below));
  ASSERT_TRUE(ok.ok());
  EXPECT_LT((ok.x_in_world_m - below).norm(), 1e-9);
}

// Two views that disagree (a wrong identity in one camera) give no point, not a guess.
TEST(TriangulateTest, TwoInconsistentViewsFail) {
  const CameraRig rig = RingRig({0.0, 45.0, 90.0});
  const Sample s = MakeSamples(rig, 1, 0.0, 11)[0];
  std::vector<PointView> views = {s.views[0], s.views[1]};
  views[1].pixel_px += Eigen::Vector2d(0.0, 80.0);  // far off the epipolar line
  const TriangulationResult r = TriangulatePoint(rig, views);
  EXPECT_FALSE(r.ok());
  EXPECT_FALSE(r.x_in_world_m.allFinite());
}

TEST(TriangulateTest, FrameLeavesMarkersSeenOnceMissing) {
  const CameraRig rig = RingRig({0.0, 45.0, 90.0});
  const std::vector<Sample> s = MakeSamples(rig, 3, 0.3, 13);
  std::vector<FrameObservations> cams(3);
  for (int c = 0; c < 3; ++c) {
    cams[c].camera = CameraId(c);
    cams[c].frame_index = 4;
  }
  // Marker 0: all three cameras. Marker 1: camera 2 only. Marker 2: cameras 0 and 1, but
  // camera 1 reports it twice (ambiguous), so only one usable view. Marker 3: nobody. Tag 9:
  // not a marker of the spec (ignored).
  for (int c = 0; c < 3; ++c)
    cams[c].observations.push_back({MarkerId(0), s[0].views[c].pixel_px, 1});
  cams[2].observations.push_back({MarkerId(1), s[1].views[2].pixel_px, 1});
  cams[0].observations.push_back({MarkerId(2), s[2].views[0].pixel_px, 1});
  cams[1].observations.push_back({MarkerId(2), s[2].views[1].pixel_px, 1});
  cams[1].observations.push_back({MarkerId(2), s[2].views[1].pixel_px + Eigen::Vector2d(9, 9), 1});
  cams[1].observations.push_back({MarkerId(9), s[0].views[1].pixel_px, 1});
  const FrameTriangulation f = TriangulateFrame(rig, cams, 4);
  ASSERT_EQ(f.markers.valid.size(), 4u);
  EXPECT_TRUE(f.markers.valid[0]);
  EXPECT_LT((f.markers.positions_m.col(0) - s[0].truth).norm(), 0.005);
  EXPECT_EQ(f.points[0].num_views_used, 3);
  for (int m : {1, 2, 3}) {
    EXPECT_FALSE(f.markers.valid[m]) << m;
    EXPECT_FALSE(f.markers.positions_m.col(m).allFinite()) << m;
    EXPECT_EQ(f.points[m].status, TriangulationStatus::kTooFewViews) << m;
  }
  cams[2].camera = CameraId(5);
  EXPECT_INPUT_ERROR(TriangulateFrame(rig, cams, 4), "camera 5");
}

// The centre of a square card seen through a distorted lens: TagCentrePx is exact, the mean
// of the corners is not.
TEST(TagCentreTest, DiagonalsInUndistortedCoordinatesGiveTheCentre) {
  const CameraRig rig = RingRig({0.0});
  const RigCamera& c = rig.cameras[0];
  std::mt19937 rng(testing::TestSeed());
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst_mean = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    // An 8 cm square, tilted, 0.6 m off the optical axis.
    const Eigen::Vector3d centre(0.6 * u(rng), 1.0 + 0.4 * u(rng), 0.3 * u(rng));
    const Eigen::Matrix3d r =
        Eigen::AngleAxisd(0.8 * u(rng), Eigen::Vector3d(u(rng), u(rng), 1.0).normalized())
            .toRotationMatrix();
    std::array<Eigen::Vector2d, 4> corners;
    const double h = 0.04;
    const Eigen::Vector2d tag[4] = {{-h, h}, {h, h}, {h, -h}, {-h, -h}};
    for (int k = 0; k < 4; ++k)
      corners[k] =
          *rig.Project(CameraId(0), centre + r * Eigen::Vector3d(tag[k].x(), tag[k].y(), 0));
    const Eigen::Vector2d truth = *rig.Project(CameraId(0), centre);
    const std::optional<Eigen::Vector2d> got = TagCentrePx(c.camera, corners);
    ASSERT_TRUE(got.has_value());
    EXPECT_LT((*got - truth).norm(), 1e-6);
    const Eigen::Vector2d mean = (corners[0] + corners[1] + corners[2] + corners[3]) / 4.0;
    worst_mean = std::max(worst_mean, (mean - truth).norm());
  }
  EXPECT_GT(worst_mean, 0.01);  // the shortcut's error is real at this size and tilt
}

}  // namespace
}  // namespace meshsteer::reconstruct
