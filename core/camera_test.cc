#include "core/camera.h"

#include <gtest/gtest.h>

#include <random>

#include "core/camera_rig.h"
#include "tests/testing/testing.h"

namespace meshsteer {
namespace {

// A webcam-like camera with strong-ish distortion, as in the synthetic world.
Camera WebcamCamera() {
  Camera::Params p;
  p << 905.0, 898.0, 641.5, 358.2, -0.11, 0.05, 0.001, -0.0015, -0.01;
  return Camera(1280, 720, p);
}

TEST(Camera, ZeroDistortionIsPinhole) {
  Camera::Params p;
  p << 800, 810, 320, 240, 0, 0, 0, 0, 0;
  const Camera cam(640, 480, p);
  const auto px = cam.Project(Eigen::Vector3d(0.1, -0.2, 2.0));
  ASSERT_TRUE(px.has_value());
  EXPECT_NEAR((*px)[0], 320 + 800 * 0.05, 1e-12);
  EXPECT_NEAR((*px)[1], 240 - 810 * 0.1, 1e-12);
}

TEST(Camera, PointsBehindTheCameraDoNotProject) {
  const Camera cam = WebcamCamera();
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(0, 0, -1)).has_value());
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(0.1, 0, 0)).has_value());
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(NAN, 0, 1)).has_value());
}

TEST(Camera, MatchesTheTemplatedDistortion) {
  const Camera cam = WebcamCamera();
  const Eigen::Vector3d x(0.3, -0.2, 1.5);
  double xy[2] = {x[0] / x[2], x[1] / x[2]};
  double d[2];
  Camera::Distort(cam.params().data(), xy, d);
  const auto px = cam.Project(x);
  ASSERT_TRUE(px.has_value());
  EXPECT_NEAR((*px)[0], cam.fx() * d[0] + cam.cx(), 1e-12);
  EXPECT_NEAR((*px)[1], cam.fy() * d[1] + cam.cy(), 1e-12);
}

// Analytic Jacobians against central differences, over random points in the field of view.
TEST(Camera, JacobiansMatchNumericDifferences) {
  std::mt19937 rng(testing::TestSeed());
  std::uniform_real_distribution<double> u(-0.6, 0.6), z(0.5, 4.0);
  const Camera cam = WebcamCamera();
  for (int trial = 0; trial < 200; ++trial) {
    const double depth = z(rng);
    const Eigen::Vector3d x(u(rng) * depth, u(rng) * depth * 0.6, depth);
    Eigen::Matrix<double, 2, 3> j_point;
    Eigen::Matrix<double, 2, Camera::kNumParams> j_params;
    ASSERT_TRUE(cam.Project(x, &j_point, &j_params).has_value());
    const double h = 1e-6;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d a = x, b = x;
      a[k] += h;
      b[k] -= h;
      const Eigen::Vector2d num = (*cam.Project(a) - *cam.Project(b)) / (2 * h);
      EXPECT_NEAR((num - j_point.col(k)).norm(), 0.0, 1e-4 * (1 + num.norm())) << "point " << k;
    }
    for (int k = 0; k < Camera::kNumParams; ++k) {
      Camera a = cam, b = cam;
      a.mutable_params()[k] += h;
      b.mutable_params()[k] -= h;
      const Eigen::Vector2d num = (*a.Project(x) - *b.Project(x)) / (2 * h);
      EXPECT_NEAR((num - j_params.col(k)).norm(), 0.0, 1e-4 * (1 + num.norm())) << "param " << k;
    }
  }
}

TEST(Camera, UnprojectInvertsProjectAcrossTheImage) {
  const Camera cam = WebcamCamera();
  double worst_px = 0;
  for (int v = 0; v <= cam.height_px(); v += 40) {
    for (int u = 0; u <= cam.width_px(); u += 40) {
      const Eigen::Vector2d pixel(u, v);
      const auto ray = cam.Unproject(pixel);
      ASSERT_TRUE(ray.has_value()) << u << "," << v;
      EXPECT_DOUBLE_EQ((*ray)[2], 1.0);
      const auto back = cam.Project(*ray * 2.5);
      ASSERT_TRUE(back.has_value());
      worst_px = std::max(worst_px, (*back - pixel).norm());
    }
  }
  EXPECT_LT(worst_px, 1e-8);
}

TEST(Camera, UnprojectRejectsNonFinitePixels) {
  EXPECT_FALSE(WebcamCamera().Unproject(Eigen::Vector2d(NAN, 3)).has_value());
}

TEST(Camera, OpenCvMatrixRoundTrip) {
  const Camera cam = WebcamCamera();
  const Camera back =
      Camera::FromOpenCv(cam.width_px(), cam.height_px(), cam.CameraMatrix(), cam.Distortion());
  EXPECT_EQ(back.params(), cam.params());
  EXPECT_TRUE(back.Validate().empty());
}

TEST(Camera, ValidateNamesTheProblem) {
  Camera::Params p;
  p << -5, 800, 320, 240, 0, 0, 0, 0, 0;
  EXPECT_NE(Camera(640, 480, p).Validate().find("focal"), std::string::npos);
  p[0] = 800;
  EXPECT_NE(Camera(0, 480, p).Validate().find("size"), std::string::npos);
  p[5] = NAN;
  EXPECT_NE(Camera(640, 480, p).Validate().find("finite"), std::string::npos);
}

TEST(Rigid3, ComposeAndInverse) {
  std::mt19937 rng(testing::TestSeed());
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    const Rigid3 a_from_b(Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized(),
                          Eigen::Vector3d(n(rng), n(rng), n(rng)));
    const Rigid3 b_from_c(Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized(),
                          Eigen::Vector3d(n(rng), n(rng), n(rng)));
    const Eigen::Vector3d x_in_c(n(rng), n(rng), n(rng));
    EXPECT_LT(((a_from_b * b_from_c) * x_in_c - a_from_b * (b_from_c * x_in_c)).norm(), 1e-12);
    EXPECT_LT(((a_from_b.Inverse() * a_from_b) * x_in_c - x_in_c).norm(), 1e-12);
    const Eigen::Matrix<double, 3, 4> m = a_from_b.ToMatrix();
    EXPECT_LT((m.leftCols<3>() * x_in_c + m.col(3) - a_from_b * x_in_c).norm(), 1e-12);
  }
}

TEST(CameraRig, ProjectsThroughThePose) {
  CameraRig rig;
  rig.cameras.push_back({"left", WebcamCamera(), Rigid3::Identity()});
  rig.cameras.push_back(
      {"right", WebcamCamera(), Rigid3(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.5, 0, 0))});
  const Eigen::Vector3d x_in_world(0.5, 0.0, 3.0);
  ASSERT_TRUE(rig.FindCamera("right").has_value());
  const auto px = rig.Project(*rig.FindCamera("right"), x_in_world);
  ASSERT_TRUE(px.has_value());
  EXPECT_NEAR((*px)[0], WebcamCamera().cx(), 1e-9);  // on the right camera's axis
  EXPECT_FALSE(rig.FindCamera("middle").has_value());
}

// A camera turned by 2 degrees about its own centre and then moved by 30 mm: the difference is
// exactly that, whatever the pose.
TEST(CameraRig, PoseDifferenceIsTheCentreDistanceAndTheTurn) {
  const Rigid3 cam_from_world(Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())),
                              Eigen::Vector3d(0.4, -1.2, 3.0));
  const Rigid3 world_from_cam = cam_from_world.Inverse();
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d(0.3, -1, 0.2).normalized()));
  const Rigid3 moved_world_from_cam(world_from_cam.rotation * turn,
                                    world_from_cam.translation + Eigen::Vector3d(0.018, 0.0, 0.024));
  const CameraPoseDifference d = PoseDifference(cam_from_world, moved_world_from_cam.Inverse());
  EXPECT_NEAR(d.centre_m, 0.030, 1e-12);
  EXPECT_NEAR(d.angle_rad * 180.0 / M_PI, 2.0, 1e-9);
  const CameraPoseDifference none = PoseDifference(cam_from_world, cam_from_world);
  EXPECT_NEAR(none.centre_m, 0.0, 1e-15);
  EXPECT_NEAR(none.angle_rad, 0.0, 1e-7);
}

}  // namespace
}  // namespace meshsteer
