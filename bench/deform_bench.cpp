// Deformation + normals against a memcpy of the same output buffers (the floor for any
// function that writes them). Target: deform ≤ 5× memcpy, default head and ~100k vertices.
#include <cstring>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "mien/deform.hpp"

namespace {

using namespace mien;

std::shared_ptr<const FaceModel> model_for(int64_t copies) {
  return copies == 1 ? bench::default_model() : bench::tiled_model(int(copies));
}

void BM_Deform(benchmark::State& state) {
  const auto model = model_for(state.range(0));
  const ParameterValues pose = bench::busy_pose(*model);
  std::vector<glm::vec3> positions(model->vertex_count()), normals(model->vertex_count());
  for (auto _ : state) {
    Status status = deform_into(*model, pose, positions, normals);
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(positions.data());
    benchmark::ClobberMemory();
  }
  state.counters["vertices"] = double(model->vertex_count());
}

void BM_MemcpyOutputs(benchmark::State& state) {
  const auto model = model_for(state.range(0));
  std::vector<glm::vec3> source(model->vertex_count() * 2, glm::vec3(1.0f)), positions(model->vertex_count()),
      normals(model->vertex_count());
  for (auto _ : state) {
    std::memcpy(positions.data(), source.data(), positions.size() * sizeof(glm::vec3));
    std::memcpy(normals.data(), source.data() + positions.size(), normals.size() * sizeof(glm::vec3));
    benchmark::DoNotOptimize(positions.data());
    benchmark::DoNotOptimize(normals.data());
    benchmark::ClobberMemory();
  }
  state.counters["vertices"] = double(model->vertex_count());
}

}  // namespace

BENCHMARK(BM_Deform)->Arg(1)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MemcpyOutputs)->Arg(1)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
