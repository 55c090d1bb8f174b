// Creature build time and per-frame posing cost (single thread).
#include <benchmark/benchmark.h>

#include "samples/creatures/creature.h"
#include "samples/creatures/gait.h"
#include "samples/creatures/markers.h"

namespace meshsteer::creatures {
namespace {

void BM_MakeQuadruped(benchmark::State& state) {
  QuadrupedOptions options;
  options.build.target_vertices = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(MakeQuadruped(options));
}
BENCHMARK(BM_MakeQuadruped)->Arg(10000)->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_MakeBiped(benchmark::State& state) {
  BipedOptions options;
  options.build.target_vertices = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(MakeBiped(options));
}
BENCHMARK(BM_MakeBiped)->Arg(10000)->Unit(benchmark::kMillisecond)->Iterations(2);

const Creature& Horse() {
  static const Creature* horse = new Creature(MakeQuadruped(QuadrupedOptions()));
  return *horse;
}

void BM_PoseVertices(benchmark::State& state) {
  const Creature& horse = Horse();
  const std::vector<Pose> poses =
      GenerateGait(horse, GaitOptions::ForStyle(GaitStyle::kGallop, CreatureKind::kQuadruped));
  size_t f = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(PoseVertices(horse, poses[f]));
    f = (f + 1) % poses.size();
  }
  state.counters["vertices"] = horse.num_vertices();
}
BENCHMARK(BM_PoseVertices)->Unit(benchmark::kMicrosecond);

void BM_GenerateGaitFrame(benchmark::State& state) {
  const Creature& horse = Horse();
  GaitOptions options = GaitOptions::ForStyle(GaitStyle::kTrot, CreatureKind::kQuadruped);
  options.num_frames = 1;
  for (auto _ : state) benchmark::DoNotOptimize(GenerateGait(horse, options));
}
BENCHMARK(BM_GenerateGaitFrame)->Unit(benchmark::kMicrosecond);

void BM_SampleMarkersFrame(benchmark::State& state) {
  const Creature& horse = Horse();
  GaitOptions gait = GaitOptions::ForStyle(GaitStyle::kTrot, CreatureKind::kQuadruped);
  gait.num_frames = 1;
  const std::vector<Pose> poses = GenerateGait(horse, gait);
  MarkerOptions options;
  options.num_spread_markers = 9;
  options.offset_along_normal_m = 0.01;
  for (auto _ : state) benchmark::DoNotOptimize(SampleMarkers(horse, poses, options));
}
BENCHMARK(BM_SampleMarkersFrame)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace meshsteer::creatures

BENCHMARK_MAIN();
