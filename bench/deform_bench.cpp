// Deformation + normals against a memcpy of the same output buffers (the floor for any
// function that writes them). Target: deform ≤ 5× memcpy, default head and ~100k vertices.
#include <chrono>
#include <cstring>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench_support.hpp"
#include "mien/model/deform.hpp"

namespace {

using namespace mien;

std::shared_ptr<const FaceModel> model_for(int64_t copies) {
  return copies == 1 ? bench::default_model() : bench::tiled_model(int(copies));
}

void BM_Deform(benchmark::State& state) {
  const auto model = model_for(state.range(0));
  const ParameterValues pose = bench::busy_pose(*model);
  std::vector<glm::vec3> positions(model->vertex_count()), normals(model->vertex_count());
  DeformScratch scratch;
  for (auto _ : state) {
    Status status = deform_into(*model, pose, positions, normals, scratch);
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

// Deform and memcpy in turn, a batch of each per iteration, so that load from the machine's
// neighbours falls on both alike (separately run, the two drifted apart by up to 40% here):
// the ratio comes from this one.
void BM_DeformRatioInterleaved(benchmark::State& state) {
  const auto model = model_for(state.range(0));
  const ParameterValues pose = bench::busy_pose(*model);
  const size_t n = model->vertex_count();
  std::vector<glm::vec3> positions(n), normals(n), source(2 * n, glm::vec3(1.0f));
  DeformScratch scratch;
  const int batch = n < 10000 ? 64 : 2;  // batches of about 0.1 ms
  using Clock = std::chrono::steady_clock;
  Clock::duration deform_time{}, memcpy_time{};
  for (auto _ : state) {
    const auto t0 = Clock::now();
    for (int i = 0; i < batch; ++i) {
      Status status = deform_into(*model, pose, positions, normals, scratch);
      benchmark::DoNotOptimize(status);
      benchmark::ClobberMemory();
    }
    const auto t1 = Clock::now();
    for (int i = 0; i < batch; ++i) {
      std::memcpy(positions.data(), source.data(), n * sizeof(glm::vec3));
      std::memcpy(normals.data(), source.data() + n, n * sizeof(glm::vec3));
      benchmark::DoNotOptimize(positions.data());
      benchmark::DoNotOptimize(normals.data());
      benchmark::ClobberMemory();
    }
    deform_time += t1 - t0, memcpy_time += Clock::now() - t1;
  }
  auto us = [&](Clock::duration d) {
    return std::chrono::duration<double, std::micro>(d).count() / double(state.iterations() * batch);
  };
  state.counters["deform_us"] = us(deform_time);
  state.counters["memcpy_us"] = us(memcpy_time);
  state.counters["ratio"] = us(deform_time) / us(memcpy_time);
  state.counters["vertices"] = double(n);
}

}  // namespace

BENCHMARK(BM_DeformRatioInterleaved)->Arg(1)->Arg(30)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();
BENCHMARK(BM_Deform)->Arg(1)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MemcpyOutputs)->Arg(1)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK_MAIN();
