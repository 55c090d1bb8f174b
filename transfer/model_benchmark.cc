// Speed of the back end on the Sumner horse (skips without ../shared/data):
//   BM_SynthesizeFrame    one 8431-vertex frame, all stages (features, regression, greedy
//                         alignment, joint refinement, blending), single thread
//   BM_SynthesizeSubdivided  the same on the horse after one round of midpoint subdivision
//                         (33,703 vertices, same 16 parts), to show the cost grows linearly
//   BM_Train              analysis of the 48-frame horse (segmentation dominates)
//   BM_LoadModel          reading a saved model file
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include "transfer/mesh_io.h"
#include "transfer/model.h"

namespace meshsteer {
namespace {

const int kMarkers[] = {2884, 21, 5229, 2092, 2756, 6543, 7554, 100, 1500, 3000, 4000, 4500, 6000, 7000, 8000, 8400};

struct Horse {
  MeshSequence seq;
  MarkerSpec spec;
  std::vector<Eigen::Matrix3Xd> markers;
  std::unique_ptr<Model> model;
};

Horse* LoadHorse(int copies) {
  static std::unique_ptr<Horse> cache[8];
  if (cache[copies]) return cache[copies].get();
  const std::string data = MESHSTEER_SHARED_DATA_DIR;
  const std::string archive = data + "/sumner-horse-gallop/horse-gallop-obj.tar.xz";
  if (!std::filesystem::exists(archive)) return nullptr;
  const std::string dir = (std::filesystem::temp_directory_path() / "meshsteer_bench_horse").string();
  if (!std::filesystem::exists(dir + "/horse-gallop")) {
    std::filesystem::create_directories(dir);
    const std::string cmd = "cd '" + dir + "' && cmake -E tar xf '" + archive + "'";
    if (std::system(cmd.c_str()) != 0) return nullptr;
  }
  auto h = std::make_unique<Horse>();
  MeshReadOptions read;
  read.base_mesh = data + "/sumner-horse-gallop/horse-gallop-reference.obj";
  MeshSequence base = ReadMeshSequence(dir + "/horse-gallop", read);
  // `level` rounds of linear midpoint subdivision (1 triangle -> 4; new vertices are edge
  // midpoints in every frame): the same motion and parts at about 4x the vertices per round.
  h->seq = base;
  for (int round = 1; round < copies; ++round) {
    const int n = h->seq.num_vertices();
    std::map<std::pair<int, int>, int> mid;
    std::vector<std::pair<int, int>> edges;
    auto midpoint = [&](int a, int b) {
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      const int id = n + static_cast<int>(edges.size());
      edges.push_back(key);
      mid[key] = id;
      return id;
    };
    MeshTopology topo;
    const Eigen::Matrix3Xi tri = h->seq.topology.Triangles();
    for (int t = 0; t < tri.cols(); ++t) {
      const int a = tri(0, t), b = tri(1, t), c = tri(2, t);
      const int ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      topo.AddFace({a, ab, ca});
      topo.AddFace({ab, b, bc});
      topo.AddFace({ca, bc, c});
      topo.AddFace({ab, bc, ca});
    }
    auto refine = [&](const Eigen::Matrix3Xd& x) {
      Eigen::Matrix3Xd out(3, n + edges.size());
      out.leftCols(n) = x;
      for (size_t e = 0; e < edges.size(); ++e)
        out.col(n + e) = 0.5 * (x.col(edges[e].first) + x.col(edges[e].second));
      return out;
    };
    for (auto& f : h->seq.frames) f = refine(f);
    h->seq.rest = refine(*h->seq.rest);
    h->seq.topology = topo;
  }
  for (int k = 0; k < 16; ++k) {
    h->spec.names.push_back("m" + std::to_string(k));
    h->spec.vertices.push_back(kMarkers[k]);
  }
  for (const auto& f : h->seq.frames) {
    Eigen::Matrix3Xd m(3, 16);
    for (int k = 0; k < 16; ++k) m.col(k) = f.col(kMarkers[k]);
    h->markers.push_back(m);
  }
  TrainOptions options;
  options.synchronized = true;
  h->model = std::make_unique<Model>(TrainModelFromFrames(options, h->seq.topology, *h->seq.rest,
                                                          h->seq.frames, h->markers, h->spec));
  cache[copies] = std::move(h);
  return cache[copies].get();
}

void SynthesizeBench(benchmark::State& state, int copies) {
  Horse* h = LoadHorse(copies);
  if (!h) {
    state.SkipWithError("Sumner horse not found under ../shared/data");
    return;
  }
  int f = 0;
  for (auto _ : state) {
    const Eigen::Matrix3Xd out = h->model->SynthesizeFrame(h->model->synthesis, true, h->markers[f % 24],
                                                           &h->markers[(f + 1) % 24]);
    benchmark::DoNotOptimize(out.data());
    ++f;
  }
  state.counters["vertices"] = h->seq.num_vertices();
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_SynthesizeFrame(benchmark::State& state) { SynthesizeBench(state, 1); }
BENCHMARK(BM_SynthesizeFrame)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_SynthesizeSubdivided(benchmark::State& state) { SynthesizeBench(state, 2); }
BENCHMARK(BM_SynthesizeSubdivided)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_Train(benchmark::State& state) {
  Horse* h = LoadHorse(1);
  if (!h) {
    state.SkipWithError("Sumner horse not found under ../shared/data");
    return;
  }
  TrainOptions options;
  options.synchronized = true;
  for (auto _ : state) {
    Model m = TrainModelFromFrames(options, h->seq.topology, *h->seq.rest, h->seq.frames, h->markers, h->spec);
    benchmark::DoNotOptimize(m.num_parts());
  }
  state.counters["frames"] = h->seq.num_frames();
}
BENCHMARK(BM_Train)->Unit(benchmark::kSecond)->Iterations(2);

void BM_LoadModel(benchmark::State& state) {
  Horse* h = LoadHorse(1);
  if (!h) {
    state.SkipWithError("Sumner horse not found under ../shared/data");
    return;
  }
  const std::string path = (std::filesystem::temp_directory_path() / "meshsteer_bench_horse.msm").string();
  SaveModel(path, *h->model);
  for (auto _ : state) {
    Model m = LoadModel(path);
    benchmark::DoNotOptimize(m.num_parts());
  }
  state.counters["file_MB"] = std::filesystem::file_size(path) / 1e6;
  std::filesystem::remove(path);
}
BENCHMARK(BM_LoadModel)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace meshsteer

BENCHMARK_MAIN();
