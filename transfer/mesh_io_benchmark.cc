// Reading speed of mesh sequences (the Sumner horse, 48 OBJ frames, must load in under 2 s).
//
//   transfer_mesh_io_benchmark [PATH ...] [--benchmark_...]
//
// Each PATH (a frame folder or a mesh file) becomes one benchmark; without PATHs the
// MESHSTEER_BENCH_MESH_PATHS environment variable (':'-separated) is used, and then Horse.glb
// and the Sumner reference OBJ from ../shared/data if present. The horse gallop ships as a
// .tar.xz: unpack it (cmake -E tar xf horse-gallop-obj.tar.xz) and pass the folder.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "core/error.h"
#include "transfer/mesh_io.h"

namespace {

void BM_ReadMeshSequence(benchmark::State& state, const std::string& path) {
  int frames = 0;
  int vertices = 0;
  for (auto _ : state) {
    const meshsteer::MeshSequence sequence = meshsteer::ReadMeshSequence(path);
    frames = sequence.num_frames();
    vertices = sequence.num_vertices();
    benchmark::DoNotOptimize(sequence.frames.data());
  }
  state.counters["frames"] = frames;
  state.counters["vertices"] = vertices;
  state.counters["frames_per_s"] = benchmark::Counter(
      static_cast<double>(frames) * state.iterations(), benchmark::Counter::kIsRate);
}

std::vector<std::string> Split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find(separator, start), text.size());
    if (end > start) parts.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return parts;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);  // removes --benchmark_* flags
  std::vector<std::string> paths(argv + 1, argv + argc);
  if (paths.empty()) {
    if (const char* env = std::getenv("MESHSTEER_BENCH_MESH_PATHS")) paths = Split(env, ':');
  }
  if (paths.empty()) {
    const std::filesystem::path data = MESHSTEER_SHARED_DATA_DIR;
    for (const char* relative :
         {"threejs-horse-morph/Horse.glb", "sumner-horse-gallop/horse-gallop-reference.obj"}) {
      std::error_code ec;
      if (std::filesystem::exists(data / relative, ec)) paths.push_back((data / relative).string());
    }
  }
  int registered = 0;
  for (const std::string& path : paths) {
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) {
      std::cerr << "skipping " << path << ": not found\n";
      continue;
    }
    benchmark::RegisterBenchmark(("ReadMeshSequence/" + path).c_str(), BM_ReadMeshSequence, path)
        ->Unit(benchmark::kMillisecond);
    ++registered;
  }
  if (registered == 0) {
    std::cerr << "no mesh data found: pass a path (e.g. the unpacked horse-gallop folder)\n";
    return 0;
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
