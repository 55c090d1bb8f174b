// ColourMarkerDetector: sphere centroids against the renderer's exact projected centres.
#include "vision/detect/colour_marker_detector.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <memory>
#include <random>

#include "core/error.h"
#include "tests/testing/testing.h"
#include "vision/detect/detect_test_scenes.h"

namespace meshsteer::detect {
namespace {

using ::meshsteer::testing::PixelErrorStats;
using testing::View;

ColourMarkerDetectorOptions Options() { return testing::SphereDetectorOptions(); }

// The detection of `colour` nearest to `truth` if within `within_px` (its index in *index).
const ColourMarkerDetection* Nearest(const ColourMarkerResult& result, int colour, const Eigen::Vector2d& truth,
                                     double within_px, std::size_t* index = nullptr) {
  const ColourMarkerDetection* best = nullptr;
  for (std::size_t j = 0; j < result.markers.size(); ++j) {
    const ColourMarkerDetection& d = result.markers[j];
    if (d.colour_id != colour) continue;
    if (!best || (d.centre_px - truth).norm() < (best->centre_px - truth).norm()) {
      best = &d;
      if (index) *index = j;
    }
  }
  return best && (best->centre_px - truth).norm() < within_px ? best : nullptr;
}

// The three test cameras (pinhole, strong barrel, pincushion) and a renderer of 3 cm spheres.
struct SphereFitRig {
  render::RenderOptions ro;
  CameraRig rig;
  std::unique_ptr<render::Renderer> renderer;
};
SphereFitRig MakeSphereFitRig() {
  SphereFitRig r;
  r.ro.sphere_radius_m = 0.03;
  r.rig.cameras = testing::TestCameras();
  r.renderer = render::Renderer::Create(r.ro, r.rig);
  return r;
}

struct SphereReport {
  ::meshsteer::testing::PixelErrorStats camera, plain, binary;
  int visible = 0, found = 0, false_positives = 0;
  double max_offset = 0;
};

// 12 spheres per camera (2 per colour) at 1-2.5 m over the image, 3 cameras x `frames`.
SphereReport RunSpheres(const render::RenderOptions& options, int frames, std::uint32_t seed,
                        bool background_choice = true) {
  std::mt19937 rng(seed);
  CameraRig rig;
  rig.cameras = testing::TestCameras();
  auto renderer = render::Renderer::Create(options, rig);
  ColourMarkerDetectorOptions detector_options = Options();
  detector_options.background_choice = background_choice;
  auto with_camera = ColourMarkerDetector::Create(detector_options);
  ColourMarkerDetectorOptions bo = Options();
  bo.coverage_weighted = false;
  auto binary = ColourMarkerDetector::Create(bo);
  SphereReport rep;
  for (int cam = 0; cam < rig.num_cameras(); ++cam) {
    const RigCamera& rc = rig.cameras[static_cast<std::size_t>(cam)];
    for (int f = 0; f < frames; ++f) {
      const render::Scene scene = testing::RandomSphereScene(rc, &rng, options.sphere_radius_m);
      const render::RenderedFrame frame = renderer->Render(cam, scene, static_cast<std::uint64_t>(f));
      const ColourMarkerResult rc_res = with_camera->Detect(View(frame.image), &rc.camera);
      const ColourMarkerResult plain_res = with_camera->Detect(View(frame.image));
      const ColourMarkerResult bin_res = binary->Detect(View(frame.image));
      std::vector<char> used(rc_res.markers.size(), 0);
      for (std::size_t k = 0; k < scene.markers.size(); ++k) {
        const render::PointTruth& t = frame.truth[k];
        if (!t.visible) continue;
        ++rep.visible;
        const int colour = static_cast<int>(k % 6);
        std::size_t index = 0;
        const ColourMarkerDetection* d = Nearest(rc_res, colour, t.pixel, 3.0, &index);
        if (!d) continue;
        used[index] = 1;
        ++rep.found;
        rep.camera.Add(d->centre_px - t.pixel);
        if (std::getenv("MESHSTEER_DETECT_VERBOSE") && (d->centre_px - t.pixel).norm() > 0.12) {
          std::printf("    camera %d frame %d sphere %zu (colour %d) at (%.1f, %.1f), area %.1f px: error (%.3f, %.3f)\n",
                      cam, f, k, colour, t.pixel.x(), t.pixel.y(), d->area_px, d->centre_px.x() - t.pixel.x(),
                      d->centre_px.y() - t.pixel.y());
        }
        rep.max_offset = std::max(rep.max_offset, d->perspective_offset_px);
        if (const auto* p = Nearest(plain_res, colour, t.pixel, 3.0)) rep.plain.Add(p->centre_px - t.pixel);
        if (const auto* b = Nearest(bin_res, colour, t.pixel, 3.0)) rep.binary.Add(b->centre_px - t.pixel);
      }
      for (char u8 : used) rep.false_positives += !u8;
    }
  }
  return rep;
}

// The depth (camera z) of a test sphere's centre.
double centre_cam_z(const RigCamera& rc, const render::SceneMarker& m, double radius_m) {
  return (rc.cam_from_world * (m.position_in_world_m + radius_m * Eigen::Vector3d::UnitY())).z();
}

void Print(const char* label, const SphereReport& r) {
  std::printf("[%s] visible %d, found %d, unmatched blobs %d\n  coverage + perspective: %s (max correction %.4f px)\n"
              "  coverage, no camera:    %s\n  binary mask centroid:   %s\n",
              label, r.visible, r.found, r.false_positives, r.camera.Text().c_str(), r.max_offset,
              r.plain.Text().c_str(), r.binary.Text().c_str());
}

TEST(ColourMarkerDetectorTest, SphereCentroidsWithinAFifthOfAPixel) {
  render::RenderOptions o;
  o.sphere_radius_m = 0.015;
  const SphereReport lit = RunSpheres(o, 2, meshsteer::testing::TestSeed() + 2);
  Print("default directional light", lit);
  const SphereReport lit_outward = RunSpheres(o, 2, meshsteer::testing::TestSeed() + 2, false);
  Print("default directional light, background always outwards", lit_outward);
  o.ambient = 1.0;
  o.diffuse = 0.0;
  const SphereReport flat = RunSpheres(o, 2, meshsteer::testing::TestSeed() + 3);
  Print("ambient light only", flat);
  for (const SphereReport* r : {&lit, &flat}) {
    EXPECT_EQ(r->found, r->visible);
    EXPECT_EQ(r->false_positives, 0);
  }
  // Symmetric (ambient) shading: within 0.2 px (measured max 0.080, mean 0.015 px).
  EXPECT_LT(flat.camera.max, 0.2);
  EXPECT_LT(flat.camera.max, flat.plain.max);  // the perspective correction helps
  // Directional light. Cause of the former bias (~(0.05, -0.17) px towards the light, max
  // 0.39 px): the coverage of a silhouette pixel was its score over the mean interior score
  // within 3 px, but Lambert shading changes fastest just inside the silhouette, so the
  // shaded side's coverage was underestimated and the lit side's overestimated. The renderer
  // is right (ambient light: 0.08 px; its own blob test used the same score-based centroid).
  // Shaded blobs are now unmixed (colour_marker_detector.h): measured (seed 42) max 0.242,
  // mean 0.031 px, bias (-0.000, -0.015) px, with the background always taken outwards. The 4
  // of 72 above 0.12 px all sat on the room's floor-wall line (image rows ~400-425), whose
  // step in brightness (~140 -> 110 DN) runs along the bottom of their silhouette, so the
  // background outwards is the floor where the one behind the pixel is the wall. With the
  // background chosen by colour (background_choice): max 0.153, mean 0.029 px (seeds 43 / 44:
  // 0.156 / 0.162 px, outwards 0.172 / 0.231 px); the noisy test below is unchanged (0.3219 px).
  // With the renderer's B-spline resampling (session 14): max 0.147, mean 0.027 px (seeds 43 / 44:
  // 0.127 / 0.164 px; outwards 0.226 / 0.147 / 0.208 px); the noisy test 0.259 px.
  EXPECT_LT(lit.camera.max, 0.2);  // issue 3
  EXPECT_LT(lit.camera.max, lit_outward.camera.max);
  EXPECT_LT(lit.camera.mean(), 0.05);
  EXPECT_LT(lit.camera.bias().norm(), 0.03);
  EXPECT_LT(lit.camera.mean(), 0.5 * lit.binary.mean());
}

TEST(ColourMarkerDetectorTest, NoisyAndJpegSpheres) {
  render::RenderOptions o;
  o.effects.read_noise_std_dn = 2.0;
  o.effects.shot_noise_dn = 0.3;
  o.effects.jpeg_quality = 85;
  const SphereReport r = RunSpheres(o, 1, meshsteer::testing::TestSeed() + 4);
  Print("noise + JPEG 85, directional light", r);
  EXPECT_GE(r.found, r.visible - 1);
  EXPECT_LT(r.camera.mean(), 0.15);  // measured 0.095 px (0.31 px before shaded blobs were unmixed)
}

// Discs drawn over a grey ground, later ones over earlier ones (4 x 4 supersampled coverage).
struct Disc {
  double x, y, r;
  std::array<int, 3> bgr;
};
render::Image8 DrawDiscs(const std::vector<Disc>& discs) {
  render::Image8 img(640, 200, 3);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      double c[3] = {100, 100, 100};
      for (int sy = 0; sy < 4; ++sy)
        for (int sx = 0; sx < 4; ++sx) {
          const double px = x - 0.375 + 0.25 * sx, py = y - 0.375 + 0.25 * sy;
          std::array<int, 3> colour = {100, 100, 100};
          for (const Disc& d : discs)
            if (std::hypot(px - d.x, py - d.y) < d.r) colour = d.bgr;
          for (int k = 0; k < 3; ++k) c[k] += (colour[k] - 100) / 16.0;
        }
      for (int k = 0; k < 3; ++k) img.row(y)[3 * x + k] = static_cast<std::uint8_t>(std::lround(c[k]));
    }
  return img;
}

// A small blob of one colour touching a much larger one of another is a colour fringe at the
// larger sphere's rim (magenta over brown skin reads red): dropped. Two touching spheres of
// similar size, and a lone small sphere, are kept.
TEST(ColourMarkerDetectorTest, FringesAtAnotherColoursBlobAreDropped) {
  const std::array<int, 3> red = {30, 30, 230}, magenta = {230, 30, 230}, green = {30, 200, 30};
  const render::Image8 img = DrawDiscs({
      {110.0, 100.0, 4.5, red},     // under the magenta sphere: a sliver of red at its rim
      {100.0, 100.0, 10.0, magenta},
      {300.0, 100.0, 4.0, red},     // alone
      {500.0, 100.0, 9.0, green},   // touching spheres of similar size
      {516.5, 100.0, 8.0, magenta},
  });
  ColourMarkerDetectorOptions o;
  for (const auto& [id, hue] : std::vector<std::pair<int, double>>{{0, 0.0}, {1, 300.0}, {2, 120.0}}) {
    ColourRange r;
    r.id = id;
    r.hue_deg = hue;
    r.hue_tolerance_deg = 15;
    o.colours.push_back(r);
  }
  ColourMarkerDetectorOptions keep_all = o;
  keep_all.max_fringe_area_ratio = 0;
  const ColourMarkerResult all = ColourMarkerDetector::Create(keep_all)->Detect(View(img));
  const ColourMarkerResult kept = ColourMarkerDetector::Create(o)->Detect(View(img));
  auto near = [](const ColourMarkerResult& r, double x) {
    int n = 0;
    for (const ColourMarkerDetection& d : r.markers) n += std::abs(d.centre_px.x() - x) < 6;
    return n;
  };
  ASSERT_EQ(all.markers.size(), 5u);  // the sliver passes the size and shape gates
  EXPECT_EQ(all.num_rejected_fringe, 0);
  EXPECT_EQ(near(all, 100.0) + near(all, 112.0), 2);  // the magenta sphere and the red sliver
  EXPECT_EQ(kept.markers.size(), 4u);
  EXPECT_EQ(kept.num_rejected_fringe, 1);
  EXPECT_EQ(near(kept, 100.0) + near(kept, 112.0), 1);  // the magenta sphere only
  for (const ColourMarkerDetection& d : kept.markers) {
    if (std::abs(d.centre_px.x() - 100.0) < 6) {
      EXPECT_EQ(d.colour_id, 1);  // the one kept there is the magenta sphere
    }
  }
  EXPECT_EQ(near(kept, 300.0), 1);
  EXPECT_EQ(near(kept, 500.0) + near(kept, 516.5), 2);
  ColourMarkerDetectorOptions bad = o;
  bad.max_fringe_area_ratio = 1.5;
  EXPECT_NE(bad.Check().find("max_fringe_area_ratio"), std::string::npos);
}

// Partly hidden spheres: a grey card in front of each sphere (halfway to the camera) hides a
// segment of it from one side, the chord at e = 0.1, 0.3 or 0.5 radii from the centre (44, 31,
// 20 % of the silhouette hidden). The blob's centroid lies towards the visible part; the
// silhouette cone fitted on the outline (FitOccludedSphere) puts it back. 12 spheres per camera
// over the image (3 cameras: pinhole, barrel, pincushion), 3 cm at 1.5-2.5 m.
TEST(ColourMarkerDetectorTest, PartlyHiddenSpheresPlacedByTheirSilhouette) {
  const SphereFitRig setup = MakeSphereFitRig();
  const render::RenderOptions& ro = setup.ro;
  const CameraRig& rig = setup.rig;
  auto fitting = ColourMarkerDetector::Create(Options());
  ColourMarkerDetectorOptions no_fit_options = Options();
  no_fit_options.max_visible_fraction = 0;
  no_fit_options.min_roundness = 0;  // (the shape gates refuse most of these blobs)
  no_fit_options.min_fill = 0;
  auto centroid_only = ColourMarkerDetector::Create(no_fit_options);
  std::mt19937 rng(meshsteer::testing::TestSeed() + 5);
  std::uniform_real_distribution<double> u(0, 1);
  PixelErrorStats fitted, centroid;
  int visible = 0, fits = 0;
  int refused_by_shape[3] = {0, 0, 0};  // per hidden fraction: 44, 31, 20 %
  double worst_radius_ratio = 0;
  for (int cam = 0; cam < rig.num_cameras(); ++cam) {
    const RigCamera& rc = rig.cameras[static_cast<std::size_t>(cam)];
    const Eigen::Matrix3d world_from_cam = rc.cam_from_world.rotation.toRotationMatrix().transpose();
    const Eigen::Vector3d eye = render::testing::EyeOf(rc);
    render::Scene scene = render::testing::RandomSphereScene(rc, &rng, ro.sphere_radius_m, 0.5);
    for (std::size_t k = 0; k < scene.markers.size(); ++k) {
      const render::SceneMarker& m = scene.markers[k];
      const Eigen::Vector3d centre_cam = rc.cam_from_world * (m.position_in_world_m + ro.sphere_radius_m * Eigen::Vector3d::UnitY());
      // The card: in the plane through the camera-side midpoint, perpendicular to the ray;
      // its edge a chord at e radii from the centre (scaled to the card's depth), across
      // direction d.
      const double e = 0.1 + 0.2 * static_cast<double>(k % 3), a = 2 * M_PI * u(rng);
      const Eigen::Vector3d ray = centre_cam.normalized();
      const Eigen::Vector3d x_axis = ray.unitOrthogonal(), y_axis = ray.cross(x_axis);
      const Eigen::Vector3d d = std::cos(a) * x_axis + std::sin(a) * y_axis, t = ray.cross(d);
      const double depth = 0.5 * centre_cam.norm(), scale = 0.5, r = ro.sphere_radius_m * scale;
      const Eigen::Vector3d mid = ray * depth;
      const Eigen::Vector3d corners[4] = {mid + d * (e * r) - t * 0.1, mid + d * (e * r + 0.1) - t * 0.1,
                                          mid + d * (e * r + 0.1) + t * 0.1, mid + d * (e * r) + t * 0.1};
      render::SceneMesh card;
      card.name = "card" + std::to_string(k);
      card.albedo_rgb = {0.5f, 0.5f, 0.5f};
      card.vertices_in_world_m.resize(3, 4);
      for (int c = 0; c < 4; ++c) card.vertices_in_world_m.col(c) = eye + world_from_cam * corners[c];
      card.triangles.resize(3, 2);
      card.triangles << 0, 0, 1, 2, 2, 3;
      scene.meshes.push_back(card);
    }
    const render::RenderedFrame frame = setup.renderer->Render(cam, scene, 0);
    const ColourMarkerResult with_fit = fitting->Detect(View(frame.image), &rc.camera);
    const ColourMarkerResult without = centroid_only->Detect(View(frame.image), &rc.camera);
    fits += with_fit.num_circle_fits;
    EXPECT_EQ(without.num_circle_fits, 0);
    for (std::size_t k = 0; k < scene.markers.size(); ++k) {
      const render::PointTruth& truth = frame.truth[k];
      if (!truth.visible) continue;
      ++visible;
      const int colour = static_cast<int>(k % 6);
      const ColourMarkerDetection* f = Nearest(with_fit, colour, truth.pixel, 20.0);
      const ColourMarkerDetection* c = Nearest(without, colour, truth.pixel, 20.0);
      ASSERT_TRUE(c) << "camera " << cam << " sphere " << k << " not found";
      if (!f) {  // refused by the shape gates (roundness, fill)
        ++refused_by_shape[k % 3];
        continue;
      }
      fitted.Add(f->centre_px - truth.pixel);
      centroid.Add(c->centre_px - truth.pixel);
      // A whole sphere's silhouette radius there: the fitted radius is that, not the blob's.
      const double z = centre_cam_z(rc, scene.markers[k], ro.sphere_radius_m);
      const double whole = rc.camera.fx() * ro.sphere_radius_m / z;
      EXPECT_TRUE(f->circle_fit) << "camera " << cam << " sphere " << k;
      worst_radius_ratio = std::max(worst_radius_ratio, std::abs(f->radius_px / whole - 1.0));
    }
  }
  std::printf("[partly hidden spheres] visible %d, circle fits %d, refused by the shape gates (44 / 31 / 20 %% "
              "hidden) %d / %d / %d, worst radius ratio off by %.3f\n  silhouette fit: %s\n  centroid:       %s\n",
              visible, fits, refused_by_shape[0], refused_by_shape[1], refused_by_shape[2], worst_radius_ratio,
              fitted.Text().c_str(), centroid.Text().c_str());
  // Measured (seed 42): 33 visible; the 11 with 44 % hidden are refused by the shape gates
  // (which stay: docs/end-to-end.md), the other 22 fitted: max 0.471, mean 0.227 px, bias
  // (0.073, -0.169) px towards the light (the outline is the colour threshold's, which lies
  // farther out on the lit side than on the shaded one); their centroids max 7.54, mean 3.75 px.
  // Radius: within 17 % of f R / z (itself an approximation off the optical axis).
  EXPECT_GE(visible, 30);
  EXPECT_EQ(refused_by_shape[1] + refused_by_shape[2], 0);
  EXPECT_EQ(fits, visible - refused_by_shape[0]);
  EXPECT_GE(fits, 20);
  EXPECT_LT(fitted.max, 0.7);
  EXPECT_LT(fitted.mean(), 0.3);
  EXPECT_GT(centroid.mean(), 10 * fitted.mean());  // what the fit corrects
  EXPECT_LT(worst_radius_ratio, 0.25);
}

// Spheres cut by the image border (centres from 0.4 radii outside to 0.6 radii inside, along
// all four sides) under the three test cameras: their outline off the border lies on the
// silhouette cone, so with a camera they are placed by it; without the fit they are dropped
// (their centroids are pixels off).
TEST(ColourMarkerDetectorTest, SpheresCutByTheImageBorderPlacedByTheirSilhouette) {
  const SphereFitRig setup = MakeSphereFitRig();
  const render::RenderOptions& ro = setup.ro;
  const CameraRig& rig = setup.rig;
  auto fitting = ColourMarkerDetector::Create(Options());
  ColourMarkerDetectorOptions no_fit = Options();
  no_fit.max_visible_fraction = 0;
  auto dropping = ColourMarkerDetector::Create(no_fit);
  no_fit.drop_clipped = false;
  no_fit.min_roundness = 0;
  no_fit.min_fill = 0;
  auto centroid_only = ColourMarkerDetector::Create(no_fit);
  std::mt19937 rng(meshsteer::testing::TestSeed() + 6);
  std::uniform_real_distribution<double> u(0, 1);
  PixelErrorStats fitted, centroid;
  int spheres = 0, placed = 0, dropped_without_fit_found = 0, false_positives = 0;
  for (int cam = 0; cam < rig.num_cameras(); ++cam) {
    const RigCamera& rc = rig.cameras[static_cast<std::size_t>(cam)];
    const double w = rc.camera.width_px(), h = rc.camera.height_px();
    const Eigen::Matrix3d world_from_cam = rc.cam_from_world.rotation.toRotationMatrix().transpose();
    const Eigen::Vector3d eye = render::testing::EyeOf(rc);
    render::Scene scene;
    for (int k = 0; k < 12; ++k) {
      const double depth = 1.2 + 1.2 * u(rng);
      const double r_px = rc.camera.fx() * ro.sphere_radius_m / depth;
      const double inside = (-0.4 + 1.0 * u(rng)) * r_px;  // centre's distance inside the border
      const double along = 0.15 + 0.7 * u(rng);
      Eigen::Vector2d px;
      switch (k % 4) {
        case 0: px = {along * w, -0.5 + inside}; break;
        case 1: px = {along * w, h - 0.5 - inside}; break;
        case 2: px = {-0.5 + inside, along * h}; break;
        default: px = {w - 0.5 - inside, along * h}; break;
      }
      const auto ray = rc.camera.Unproject(px);
      ASSERT_TRUE(ray);
      render::SceneMarker m;
      m.name = "s" + std::to_string(k);
      m.style = render::MarkerStyle::kSphere;
      m.colour_rgb = render::testing::SphereColours()[static_cast<std::size_t>(k % 6)];
      m.normal_in_world = Eigen::Vector3d::UnitY();
      m.position_in_world_m = eye + world_from_cam * (*ray * depth) - ro.sphere_radius_m * Eigen::Vector3d::UnitY();
      scene.markers.push_back(m);
    }
    const render::RenderedFrame frame = setup.renderer->Render(cam, scene, 0);
    const ColourMarkerResult with_fit = fitting->Detect(View(frame.image), &rc.camera);
    const ColourMarkerResult without = dropping->Detect(View(frame.image), &rc.camera);
    const ColourMarkerResult centroids = centroid_only->Detect(View(frame.image), &rc.camera);
    EXPECT_EQ(without.num_circle_fits, 0);
    std::vector<char> used(with_fit.markers.size(), 0);
    for (std::size_t k = 0; k < scene.markers.size(); ++k) {
      const Eigen::Vector2d truth = frame.truth[k].pixel;
      ASSERT_TRUE(truth.allFinite());
      ++spheres;
      const int colour = static_cast<int>(k % 6);
      dropped_without_fit_found += Nearest(without, colour, truth, 20.0) != nullptr;
      if (const ColourMarkerDetection* c = Nearest(centroids, colour, truth, 20.0)) centroid.Add(c->centre_px - truth);
      std::size_t index = 0;
      const ColourMarkerDetection* f = Nearest(with_fit, colour, truth, 20.0, &index);
      if (!f) continue;
      used[index] = 1;
      EXPECT_TRUE(f->circle_fit) << "camera " << cam << " sphere " << k;
      ++placed;
      fitted.Add(f->centre_px - truth);
    }
    for (char u8 : used) false_positives += !u8;
  }
  std::printf("[spheres cut by the border] %d spheres, placed %d (without the fit %d)\n  silhouette fit: %s\n"
              "  centroid:       %s\n", spheres, placed, dropped_without_fit_found, fitted.Text().c_str(),
              centroid.Text().c_str());
  EXPECT_EQ(dropped_without_fit_found, 0);
  EXPECT_EQ(false_positives, 0);
  EXPECT_GE(placed, spheres * 3 / 4);
  EXPECT_LT(fitted.max, 0.8);
  EXPECT_LT(fitted.mean(), 0.35);
  EXPECT_GT(centroid.mean(), 5 * fitted.mean());
}

TEST(ColourMarkerDetectorTest, SilhouetteOffsetFormula) {
  EXPECT_DOUBLE_EQ(SphereSilhouetteOffset(0.0, 0.02), 0.0);
  // Against the definition: mid of tan(theta +- alpha) minus tan(theta).
  for (double th : {0.1, 0.4, 0.7}) {
    for (double al : {0.005, 0.02, 0.05}) {
      const double mid = 0.5 * (std::tan(th + al) + std::tan(th - al));
      EXPECT_NEAR(SphereSilhouetteOffset(th, al), mid - std::tan(th), 1e-12);
    }
  }
}

TEST(ColourMarkerDetectorTest, BadInputGivesClearErrors) {
  ColourMarkerDetectorOptions o;
  EXPECT_NE(o.Check().find("colours"), std::string::npos);
  EXPECT_THROW(ColourMarkerDetector::Create(o), InputError);
  o = Options();
  EXPECT_TRUE(o.Check().empty());
  o.colours[2].hue_deg = std::nan("");
  EXPECT_NE(o.Check().find("colours[2]"), std::string::npos);
  o = Options();
  o.min_area_px = std::numeric_limits<double>::infinity();
  EXPECT_NE(o.Check().find("min_area_px"), std::string::npos);
  o = Options();
  o.shading_spread = std::nan("");
  EXPECT_NE(o.Check().find("shading_spread"), std::string::npos);
  o = Options();
  o.min_unmix_contrast_dn = -1;
  EXPECT_NE(o.Check().find("min_unmix_contrast_dn"), std::string::npos);
  o = Options();
  o.background_choice_margin = std::nan("");
  EXPECT_NE(o.Check().find("background_choice_margin"), std::string::npos);
  o = Options();
  o.colours[0].min_saturation = 2;
  EXPECT_FALSE(o.Check().empty());
  o = Options();
  o.max_visible_fraction = 1.5;
  EXPECT_NE(o.Check().find("max_visible_fraction"), std::string::npos);
  o = Options();
  o.occluded_sphere.inlier_tolerance_px = std::nan("");
  EXPECT_NE(o.Check().find("occluded_sphere"), std::string::npos);
  o = Options();
  o.occluded_sphere.iterations = 0;
  EXPECT_NE(o.Check().find("occluded_sphere"), std::string::npos);
  // The fit itself: too few outline rays, a bad tolerance or angle range, NaN rays: no fit.
  std::vector<Eigen::Vector3d> rays;
  for (int k = 0; k < 40; ++k) {
    const double t = 2 * M_PI * k / 40;
    rays.push_back(Eigen::Vector3d(0.01 * std::cos(t), 0.01 * std::sin(t), 1.0).normalized());
  }
  const OccludedSphereFit circle = FitOccludedSphere(rays, 1e-4, 0.005, 0.02);
  EXPECT_TRUE(circle.ok);
  EXPECT_NEAR(circle.angle_rad, std::atan(0.01), 1e-6);
  EXPECT_NEAR(circle.axis.z(), 1.0, 1e-9);
  EXPECT_FALSE(FitOccludedSphere({rays.begin(), rays.begin() + 8}, 1e-4, 0.005, 0.02).ok);
  EXPECT_FALSE(FitOccludedSphere(rays, std::nan(""), 0.005, 0.02).ok);
  EXPECT_FALSE(FitOccludedSphere(rays, 1e-4, 0.02, 0.005).ok);
  std::vector<Eigen::Vector3d> bad(40, Eigen::Vector3d::Constant(std::nan("")));
  EXPECT_FALSE(FitOccludedSphere(bad, 1e-4, 0.005, 0.02).ok);
  auto det = ColourMarkerDetector::Create(Options());
  EXPECT_THROW(det->Detect(ImageView()), InputError);
  std::vector<std::uint8_t> px(32 * 32 * 3, 90);
  try {
    det->Detect(ImageView{32, 32, 1, 32, px.data()});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("1-channel"), std::string::npos) << e.what();
  }
  EXPECT_THROW(det->Detect(ImageView{32, 32, 3, 50, px.data()}), InputError);
  EXPECT_TRUE(det->Detect(ImageView{32, 32, 3, 96, px.data()}).markers.empty());
}

}  // namespace
}  // namespace meshsteer::detect
