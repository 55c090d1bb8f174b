// One 1280 x 720 frame of a ~10k-vertex body with 20 markers, per camera model.
#include <benchmark/benchmark.h>

#include "samples/render/renderer.h"
#include "samples/render/test_scenes.h"

namespace meshsteer::render {
namespace {

Scene BenchScene(bool tags) {
  Scene s;
  // 98 stacks x 100 slices: 9702 vertices, 19400 triangles; about a horse's size.
  SceneMesh body = testing::MakeUvSphere(Eigen::Vector3d(0, 0.9, 0), 0.5, 98, 100);
  body.vertices_in_world_m.row(0) *= 1.8;  // elongated body
  s.meshes.push_back(body);
  for (int k = 0; k < 20; ++k) {
    const double a = 2 * M_PI * k / 20;
    SceneMarker m;
    m.name = "m" + std::to_string(k);
    m.style = tags ? MarkerStyle::kAprilTag : MarkerStyle::kSphere;
    m.tag_id = k;
    // On the ellipsoid's surface, with its true normal.
    const Eigen::Vector3d u = Eigen::Vector3d(std::cos(a), 0.3 * std::sin(3 * a), std::sin(a)).normalized();
    m.normal_in_world = Eigen::Vector3d(u.x() / 0.9, u.y() / 0.5, u.z() / 0.5).normalized();
    m.position_in_world_m = Eigen::Vector3d(0, 0.9, 0) + Eigen::Vector3d(0.9 * u.x(), 0.5 * u.y(), 0.5 * u.z());
    m.tangent_in_world = Eigen::Vector3d::UnitY();
    m.colour_rgb = Eigen::Vector3f(k % 3 == 0, k % 3 == 1, k % 3 == 2);
    s.markers.push_back(m);
  }
  return s;
}

void BM_RenderFrame(benchmark::State& state) {
  RenderOptions o;
  o.supersampling = static_cast<int>(state.range(0));
  CameraRig rig;
  rig.cameras = {testing::MakeRigCamera("cam", testing::MakeCamera(1280, 720, 900, -0.25, 0.07),
                                        Eigen::Vector3d(0.5, 1.3, 3.2), Eigen::Vector3d(0, 0.8, 0))};
  auto renderer = Renderer::Create(o, rig);
  const Scene scene = BenchScene(state.range(1) != 0);
  std::uint64_t frame = 0;
  double raster = 0, composite = 0, effects = 0;
  for (auto _ : state) {
    const RenderedFrame f = renderer->Render(0, scene, frame++);
    benchmark::DoNotOptimize(f.image.data.data());
    raster += f.summary.rasterise_ms;
    composite += f.summary.composite_ms;
    effects += f.summary.effects_ms;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["raster_ms"] = raster / n;
  state.counters["composite_ms"] = composite / n;
  state.counters["effects_ms"] = effects / n;
}
BENCHMARK(BM_RenderFrame)->ArgsProduct({{1, 2}, {0, 1}})->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace meshsteer::render

BENCHMARK_MAIN();
