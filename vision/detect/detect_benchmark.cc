// Detection time on a rendered 1280 x 720 frame with 15 tags (0.5-2.5 m): full frame at
// quad_decimate 2 and 1, and tracking mode (windows around the true tags); without our edge
// refinement (refinement arg 0), with it (1: the default, the integral method), and with the
// band model too (2: EdgeRefineOptions::model_inner_edges, more accurate on small and tilted
// tags). One thread.
#include <benchmark/benchmark.h>

#include <random>

#include "vision/detect/apriltag_detector.h"
#include "vision/detect/colour_marker_detector.h"
#include "vision/detect/detect_test_scenes.h"

namespace meshsteer::detect {
namespace {

struct Frame {
  render::RenderedFrame frame;
  std::vector<TagPrediction> predictions;
  Camera camera;
};

// The 15-tag scene, rendered clean or with webcam-like sensor noise (read 2 DN + shot 0.3 DN/e).
Frame RenderTagFrame(bool noisy) {
  std::mt19937 rng(7);
  CameraRig rig;
  rig.cameras = {testing::TestCameras()[0]};
  render::RenderOptions o;
  o.tag_size_m = 0.05;
  o.tag_border_m = 0.008;
  if (noisy) {
    o.effects.read_noise_std_dn = 2.0;
    o.effects.shot_noise_dn = 0.3;
  }
  auto renderer = render::Renderer::Create(o, rig);
  Frame out;
  out.camera = rig.cameras[0].camera;
  out.frame = renderer->Render(0, testing::RandomTagScene(rig.cameras[0], &rng, 5, 3, 0.5, 2.5, 0.8), 0);
  for (const auto& [id, t] : testing::TagTruths(out.frame.truth)) {
    if (!t.visible) continue;
    TagPrediction p;
    p.id = id;
    for (int c = 0; c < 4; ++c) p.corners_px[static_cast<std::size_t>(c)] = t.corners[c] + Eigen::Vector2d(2, -2);
    out.predictions.push_back(p);
  }
  return out;
}

const Frame& TagFrame() {
  static const Frame f = RenderTagFrame(false);
  return f;
}

void BM_FullFrame(benchmark::State& state) {
  const Frame& f = TagFrame();
  AprilTagDetectorOptions o;
  o.quad_decimate = static_cast<double>(state.range(0));
  o.refinement = state.range(1) ? CornerRefinement::kEdges : CornerRefinement::kNone;
  o.edges.model_inner_edges = state.range(1) == 2;
  auto det = AprilTagDetector::Create(o);
  std::size_t tags = 0;
  for (auto _ : state) {
    const TagDetectionResult r = det->Detect(testing::View(f.frame.image));
    tags = r.tags.size();
    benchmark::DoNotOptimize(r.tags.data());
  }
  state.counters["tags"] = static_cast<double>(tags);
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FullFrame)->Args({2, 0})->Args({2, 1})->Args({2, 2})->Args({1, 1})->Args({1, 2})->Unit(benchmark::kMillisecond);

// The same scene with sensor noise, full frame at full resolution: libapriltag's
// min_white_black_diff fixed at its default 5 (arg 5) or from the frame's noise (arg 0, our
// default).
const Frame& NoisyTagFrame() {
  static const Frame f = RenderTagFrame(true);
  return f;
}

void BM_FullFrameNoise(benchmark::State& state) {
  const Frame& f = NoisyTagFrame();
  AprilTagDetectorOptions o;
  o.quad_decimate = 1.0;
  o.min_white_black_diff = static_cast<double>(state.range(0));
  auto det = AprilTagDetector::Create(o);
  std::size_t tags = 0;
  int used = 0;
  for (auto _ : state) {
    const TagDetectionResult r = det->Detect(testing::View(f.frame.image));
    tags = r.tags.size();
    used = r.min_white_black_diff;
    benchmark::DoNotOptimize(r.tags.data());
  }
  state.counters["tags"] = static_cast<double>(tags);
  state.counters["white_black_diff"] = used;
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FullFrameNoise)->Arg(5)->Arg(0)->Unit(benchmark::kMillisecond);

void BM_Tracking(benchmark::State& state) {
  const Frame& f = TagFrame();
  AprilTagDetectorOptions o;
  o.refinement = state.range(0) ? CornerRefinement::kEdges : CornerRefinement::kNone;
  o.edges.model_inner_edges = state.range(0) == 2;
  auto det = AprilTagDetector::Create(o);
  std::size_t tags = 0;
  for (auto _ : state) {
    const TagDetectionResult r = det->Track(testing::View(f.frame.image), f.predictions);
    tags = r.tags.size();
    benchmark::DoNotOptimize(r.tags.data());
  }
  state.counters["tags"] = static_cast<double>(tags);
  state.counters["predicted"] = static_cast<double>(f.predictions.size());
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Tracking)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// Colour spheres: 12 spheres (6 colours, 1-2.5 m) on the pinhole camera, default light.
const Frame& SphereFrame() {
  static const Frame f = [] {
    std::mt19937 rng(7);
    CameraRig rig;
    rig.cameras = {testing::TestCameras()[0]};
    render::RenderOptions o;
    o.sphere_radius_m = 0.015;
    auto renderer = render::Renderer::Create(o, rig);
    Frame out;
    out.camera = rig.cameras[0].camera;
    out.frame = renderer->Render(0, testing::RandomSphereScene(rig.cameras[0], &rng, o.sphere_radius_m), 0);
    return out;
  }();
  return f;
}

// Arg 0: no camera; 1: with the camera (perspective correction and the partly-hidden-sphere
// fit, which every blob of 3 px radius or more tries); 2: with the camera, fit off; 3: no
// camera, the unmixing's background always taken outwards (background_choice off).
void BM_ColourMarkers(benchmark::State& state) {
  const Frame& f = SphereFrame();
  ColourMarkerDetectorOptions options = testing::SphereDetectorOptions();
  if (state.range(0) == 2) options.max_visible_fraction = 0;
  if (state.range(0) == 3) options.background_choice = false;
  auto det = ColourMarkerDetector::Create(options);
  const bool with_camera = state.range(0) == 1 || state.range(0) == 2;
  std::size_t found = 0;
  for (auto _ : state) {
    const ColourMarkerResult r = det->Detect(testing::View(f.frame.image), with_camera ? &f.camera : nullptr);
    found = r.markers.size();
    benchmark::DoNotOptimize(r.markers.data());
  }
  state.counters["markers"] = static_cast<double>(found);
  state.counters["fps"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ColourMarkers)->Arg(0)->Arg(1)->Arg(2)->Arg(3)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace meshsteer::detect

BENCHMARK_MAIN();
