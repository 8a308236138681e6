// The thesis's configuration (thesis 5.1, Table 5.3): 512² RSM and G-buffer, 256² indirect buffer, 15 × 10
// samples, 5 slots, 17-tap edge-aware blur, per stage: RSM sampling (radial = no visibility, mlb = with the
// micro linear buffer, the thesis's Table 5.1 comparison) and post processing (upsampling + blur).
// Data: a synthetic heightfield (a V-shaped valley with a ridge) lit by a directional light, so the benchmark
// needs no scene files; every shading point has a surface and every sample lands in the RSM.
// Run: build/bench/bench_estimate --benchmark_repetitions=9 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "common/core/parallel.h"
#include "common/estimate/estimator.h"
#include "common/estimate/post_process.h"

using namespace rsmref;

namespace {

constexpr float kHalfExtent = 2.0f;

float height(float x) { return std::fabs(x) <= 0.1f ? 0.8f : 0.5f * std::fabs(x); }
glm::vec3 normal(float x) {
  if (std::fabs(x) <= 0.1f) return glm::vec3(0, 1, 0);
  return glm::normalize(glm::vec3(x < 0 ? 0.5f : -0.5f, 1.0f, 0.0f));
}

const Rsm& benchRsm() {
  static const Rsm rsm = [] {
    Rsm r;
    const int size = 512;
    r.view.type = LightType::Directional;
    r.view.width = r.view.height = size;
    r.view.lightFromWorld = glm::lookAt(glm::vec3(0, 10, 0), glm::vec3(0), glm::vec3(0, 0, -1));
    r.view.clipFromLight = glm::ortho(-kHalfExtent, kHalfExtent, -kHalfExtent, kHalfExtent, 0.1f, 40.0f);
    r.resize(size, size);
    std::fill(r.valid.begin(), r.valid.end(), uint8_t(1));
    const float side = 2 * kHalfExtent / size;
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        const size_t i = r.index(x, y);
        const float wx = ((2.0f * x + 1) / size - 1) * kHalfExtent, wz = -(1 - (2.0f * y + 1) / size) * kHalfExtent;
        r.pWorld[i] = glm::vec3(wx, height(wx), wz);
        r.depth[i] = 10 - height(wx);
        r.nWorld[i] = normal(wx);
        r.albedo[i] = glm::vec3(0.8f, 0.5f, 0.3f);
        r.area[i] = side * side / r.nWorld[i].y;
        r.flux[i] = r.albedo[i] * side * side;
      }
    return r;
  }();
  return rsm;
}

const GBuffer& benchGBuffer() {
  static const GBuffer gb = [] {
    GBuffer g;
    const int size = 512;
    g.resize(size, size);
    std::fill(g.albedo.begin(), g.albedo.end(), glm::vec3(0.5f));
    std::fill(g.valid.begin(), g.valid.end(), 1);
    for (int y = 0; y < size; ++y)
      for (int x = 0; x < size; ++x) {
        const size_t i = g.index(x, y);
        const float wx = ((2.0f * x + 1) / size - 1) * kHalfExtent * 0.95f;
        const float wz = ((2.0f * y + 1) / size - 1) * kHalfExtent * 0.95f;
        g.pWorld[i] = glm::vec3(wx, height(wx), wz) + 1e-3f * normal(wx);
        g.nWorld[i] = normal(wx);
        g.depth[i] = 5.0f + 0.3f * wz;
      }
    return g;
  }();
  return gb;
}

EstimateOptions thesisOptions(EstimateMethod m) {
  EstimateOptions o;  // defaults are the thesis's: 15 × 10 samples, 5 slots, indirect scale 1/2
  o.method = m;
  return o;
}

// Arg schedule (Estimator::Schedule): 0 = eight pixels per step (the default, with AVX2), 1 = the same with the SSE2
// build, 2 = the per-pixel accelerator (the sampler before the lanes), 3 = the plain definition every schedule is
// tested against: the baseline of the ratio.
void BM_Sampling(benchmark::State& state, EstimateMethod m) {
  EstimateOptions o = thesisOptions(m);
  o.rmax = static_cast<float>(state.range(0)) / 100.0f;  // r_max as a percentage of the RSM width
  const Estimator est(benchRsm(), o);
  ThreadLimit limit(static_cast<int>(state.range(1)));
  const Estimator::Schedule schedule = static_cast<Estimator::Schedule>(state.range(2));
  for (auto _ : state) {
    IndirectBuffer b = est.estimate(benchGBuffer(), schedule);
    benchmark::DoNotOptimize(b.irradiance.data());
  }
  state.counters["samples/s"] =
      benchmark::Counter(double(150) * 256 * 256, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_PostProcess(benchmark::State& state) {
  const Estimator est(benchRsm(), thesisOptions(EstimateMethod::Mlb));
  const IndirectBuffer b = est.estimate(benchGBuffer());
  BlurOptions o;
  o.separable = state.range(0) != 0;
  ThreadLimit limit(static_cast<int>(state.range(1)));
  const bool withNoVis = state.range(2) != 0;
  for (auto _ : state) {
    EstimateFrame f = postProcess(b, benchGBuffer(), o, withNoVis);
    benchmark::DoNotOptimize(f.indirect.data());
  }
}

// Sampling + post processing, the thesis's 21.8 + 9.6 ms (Table 5.3): the 36 ms goal. Arg: 1 = mlb, 0 = radial.
void BM_Frame(benchmark::State& state) {
  const Estimator est(benchRsm(), thesisOptions(state.range(0) ? EstimateMethod::Mlb : EstimateMethod::Radial));
  for (auto _ : state) {
    // E_ind only, as the thesis's frame: its post-process (withNoVis = false) reads no other signal.
    IndirectBuffer b = est.estimate(benchGBuffer(), Estimator::Schedule::Lanes, false);
    EstimateFrame f = postProcess(b, benchGBuffer(), BlurOptions{}, false);
    benchmark::DoNotOptimize(f.indirect.data());
  }
}

// BM_Frame on one thread: its CPU time (scripts/bench-compare --cpu-time counts the main thread only) compares
// builds on a loaded machine, where the two-thread wall time of BM_Frame does not.
void BM_FrameOneThread(benchmark::State& state) {
  ThreadLimit limit(1);
  BM_Frame(state);
}

// The sampling benchmarks' arguments, the same for every method.
void samplingArgs(benchmark::internal::Benchmark* b) {
  b->ArgNames({"rmaxPercent", "threads", "schedule"})
      ->ArgsProduct({{1, 25}, {1}, {0, 1, 2, 3}})
      ->Args({10, 2, 0})
      ->Args({25, 2, 0})
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
}
BENCHMARK_CAPTURE(BM_Sampling, radial, EstimateMethod::Radial)->Apply(samplingArgs);
BENCHMARK_CAPTURE(BM_Sampling, mlb, EstimateMethod::Mlb)->Apply(samplingArgs);
BENCHMARK(BM_PostProcess)
    ->ArgNames({"separable", "threads", "noVisToo"})
    ->Args({1, 1, 0})
    ->Args({1, 2, 0})
    ->Args({1, 2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Frame)->ArgName("mlb")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_FrameOneThread)->ArgName("mlb")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
