// The gather's ray rate against plain Embree on the same rays, in one run (data/cornell-box, RSM 32², camera
// 192², every unculled (pixel, VPL) pair of the gather, in the gather's order: tile by tile, VPL by VPL,
// pixels in Morton order).
//   raw_occluded1:  one rtcOccluded1 per ray, parallel over tiles
//   raw_occluded16: the same rays in packets of 16 consecutive rays (rtcOccluded16), parallel over tiles
//   raw_occluded8:  the same rays in packets of 8 consecutive rays (rtcOccluded8): where the CPU has no AVX-512,
//                   Embree has no 16-wide kernel and runs rtcOccluded16 as two 8-wide packets through its stream
//                   filter, copying each
//   raw_occluded16_near: rtcOccluded16 on the rays the gather with the near field casts (its sub-texel lights'
//                   rays instead of their texels' within their near fields), from its own ray ends
//   gather:         gatherReference (pair evaluation, culling, accumulation and the rays), every ray cast
//   gather_certain: the default gatherReference, which skips the rays of certain visibility
// Sizes: BENCH_RSM (32), BENCH_CAM (192); another scene: BENCH_SCENE (path) and BENCH_SETUP (setup file). After the
// runs it prints the medians and gather / max(raw) (issue 31's goal: ≥ 0.95 with the near field on).
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "reference/gather/gather.h"
#include "reference/gather/ray_ends.h"
#include "reference/gather/texel_refinement.h"

namespace rsmref {
namespace {

struct Fixture {
  Scene scene;
  Rsm rsm;
  GBuffer gbuffer;
  std::unique_ptr<EmbreeScene> embree;
  GatherOptions options;
  float epsilon = 0.0f;
  // The rays, per tile: (VPL index into the compacted list, pixel index), in the gather's order.
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> tileRays;
  std::vector<glm::vec3> vplOrigin;
  uint64_t rayCount = 0;
  // The rays the gather with the near field in float casts (every one: no certain visibility), by gatherSet's rules
  // from its own shading points, ray ends, pixel lights and sub-texel lights, per tile in its order: (origin, end)
  // indices into nearOrigin (the pixel lights' lifted origins, then the sub-texel lights') and nearEnd.
  std::vector<std::vector<std::pair<uint32_t, uint32_t>>> nearTileRays;
  std::vector<glm::vec3> nearOrigin, nearEnd;
  uint64_t nearRayCount = 0;

  Fixture() {
    const int rsmSize = std::getenv("BENCH_RSM") ? std::atoi(std::getenv("BENCH_RSM")) : 32;
    const int camSize = std::getenv("BENCH_CAM") ? std::atoi(std::getenv("BENCH_CAM")) : 192;
    const char* scenePath = std::getenv("BENCH_SCENE");
    scene = loadGltf(resolveScenePath(scenePath ? scenePath : std::string(RSMREF_SOURCE_DIR) + "/data/cornell-box"));
    const char* setupPath = std::getenv("BENCH_SETUP");
    ResolvedSetup setup = resolveSetup(scene, setupPath ? parseSetupFile(setupPath) : SetupOverrides{});
    RsmOptions ro;
    ro.size = rsmSize;
    rsm = renderRsm(scene, setup.onlyLight(), ro);
    setup.camera.width = setup.camera.height = camSize;
    gbuffer = renderGBuffer(scene, setup.camera, rsm, GBufferOptions{});
    embree = std::make_unique<EmbreeScene>(scene);
    epsilon = kAutoRayEpsilonScale * embree->sceneScale();
    // The gather's VPL list: valid texels with some flux, row-major.
    std::vector<glm::vec3> vplP, vplN;
    std::vector<float> vplA;
    for (size_t i = 0; i < rsm.texelCount(); ++i) {
      const glm::vec3 f = rsm.flux[i];
      if (!rsm.valid[i] || !(f.x > 0 || f.y > 0 || f.z > 0)) continue;
      vplP.push_back(rsm.pWorld[i]);
      vplN.push_back(rsm.nWorld[i]);
      vplA.push_back(rsm.area[i]);
      vplOrigin.push_back(rsm.pWorld[i] + epsilon * rsm.nWorld[i]);
    }
    const int tiles = tileCount(gbuffer.width, gbuffer.height, options.tileSize);
    tileRays.resize(tiles);
    for (int t = 0; t < tiles; ++t) {
      const Tile tt = tileAt(gbuffer.width, gbuffer.height, options.tileSize, t);
      std::vector<std::pair<uint32_t, uint32_t>> pixels;  // (morton, pixel)
      for (int y = tt.y0; y < tt.y1; ++y)
        for (int x = tt.x0; x < tt.x1; ++x) {
          if (!gbuffer.valid[gbuffer.index(x, y)]) continue;
          uint32_t m = 0;
          for (int b = 0; b < 16; ++b)
            m |= (((x - tt.x0) >> b) & 1u) << (2 * b) | (((y - tt.y0) >> b) & 1u) << (2 * b + 1);
          pixels.emplace_back(m, static_cast<uint32_t>(gbuffer.index(x, y)));
        }
      std::sort(pixels.begin(), pixels.end());
      for (uint32_t v = 0; v < vplP.size(); ++v)
        for (const auto& px : pixels)
          if (vplGeometryTerm(options.kernel, gbuffer.pWorld[px.second], gbuffer.nWorld[px.second], vplP[v], vplN[v],
                              vplA[v]) > 0.0f)
            tileRays[t].emplace_back(v, px.second);
      rayCount += tileRays[t].size();
    }
    collectNearFieldRays(vplP, vplN, vplA);
  }

  void collectNearFieldRays(const std::vector<glm::vec3>& vplP, const std::vector<glm::vec3>& vplN,
                            const std::vector<float>& vplA) {
    GatherOptions near = options;
    near.nearFieldFloat = true;
    near.certainVisibility = false;
    const Gather gather(*embree, rsm, gbuffer, near);
    const TexelRefinement& refinement = gather.refinement();
    nearOrigin.resize(vplP.size());
    liftRayEnds(*embree, vplP.data(), vplN.data(), vplP.size(), gather.rayEpsilon(),
                ViewerSide::ofView(rsm.view.lightFromWorld, rsm.view.clipFromLight), nearOrigin.data());
    std::vector<int> refinedOfVpl(vplP.size(), -1), withoutVpl;
    for (size_t r = 0; r < refinement.texels.size(); ++r)
      if (refinement.texels[r].vpl >= 0)
        refinedOfVpl[static_cast<size_t>(refinement.texels[r].vpl)] = static_cast<int>(r);
      else
        withoutVpl.push_back(static_cast<int>(r));
    const uint32_t firstSubTexel = static_cast<uint32_t>(nearOrigin.size());
    for (const SubTexelLight& l : refinement.lights) nearOrigin.push_back(l.rayOrigin);
    nearTileRays.resize(static_cast<size_t>(gather.tileCount()));
    for (int t = 0; t < gather.tileCount(); ++t) {
      std::vector<uint32_t> local;
      std::vector<glm::vec3> p, n, end;
      gather.tilePoints(t, local, p, n, end);
      const uint32_t firstEnd = static_cast<uint32_t>(nearEnd.size());
      nearEnd.insert(nearEnd.end(), end.begin(), end.end());
      auto& rays = nearTileRays[static_cast<size_t>(t)];
      auto within = [&](const RefinedTexel& rt, size_t i) {
        const glm::vec3 d = p[i] - rt.centre;
        return glm::dot(d, d) < rt.nearD2;
      };
      // A refined texel's sub-texel lights at the points within its near field: light by light, point by point.
      auto subTexelRays = [&](const RefinedTexel& rt) {
        for (uint32_t s = 0; s < rt.count; ++s) {
          const SubTexelLight& l = refinement.lights[rt.first + s];
          for (size_t i = 0; i < p.size(); ++i) {
            if (!within(rt, i)) continue;
            const float g = l.patchArea > 0.0f ? texelPatchGeometryTermOf<float>(p[i], n[i], l.n, l.patch.data(),
                                                                                 l.patchVertices, l.patchArea)
                                               : vplGeometryTerm(near.kernel, p[i], n[i], l.p, l.n, l.pointArea);
            if (g > 0.0f) rays.emplace_back(firstSubTexel + rt.first + s, firstEnd + static_cast<uint32_t>(i));
          }
        }
      };
      for (size_t v = 0; v < vplP.size(); ++v) {
        const RefinedTexel* rt =
            refinedOfVpl[v] >= 0 ? &refinement.texels[static_cast<size_t>(refinedOfVpl[v])] : nullptr;
        if (rt) subTexelRays(*rt);
        for (size_t i = 0; i < p.size(); ++i)
          if (vplGeometryTerm(near.kernel, p[i], n[i], vplP[v], vplN[v], vplA[v]) > 0.0f && !(rt && within(*rt, i)))
            rays.emplace_back(static_cast<uint32_t>(v), firstEnd + static_cast<uint32_t>(i));
      }
      for (int r : withoutVpl) subTexelRays(refinement.texels[static_cast<size_t>(r)]);
      nearRayCount += rays.size();
    }
  }

  RTCRay ray(const std::pair<uint32_t, uint32_t>& r) const {
    const glm::vec3 o = vplOrigin[r.first];
    const glm::vec3 end = gbuffer.pWorld[r.second] + epsilon * gbuffer.nWorld[r.second];
    const glm::vec3 d = end - o;
    RTCRay ray;
    ray.org_x = o.x, ray.org_y = o.y, ray.org_z = o.z;
    ray.dir_x = d.x, ray.dir_y = d.y, ray.dir_z = d.z;
    ray.tnear = 0.0f, ray.tfar = 1.0f, ray.time = 0.0f, ray.mask = 0xFFFFFFFFu, ray.id = 0, ray.flags = 0;
    return ray;
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

std::map<std::string, std::vector<double>> g_rates;     // rays/s per iteration
std::map<std::string, std::vector<double>> g_seconds;   // wall seconds per iteration
std::map<std::string, std::vector<double>> g_cpuRates;  // rays per CPU second (the process's) per iteration

// Wall and process CPU time since construction: with BENCH_THREADS=1 on a loaded machine the CPU time is the
// steadier of the two.
struct Stopwatch {
  std::chrono::steady_clock::time_point wall0 = std::chrono::steady_clock::now();
  std::clock_t cpu0 = std::clock();
};

void record(benchmark::State& state, const std::string& name, const Stopwatch& watch, uint64_t rays) {
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - watch.wall0).count();
  const double cpu = double(std::clock() - watch.cpu0) / CLOCKS_PER_SEC;
  state.SetIterationTime(seconds);
  g_rates[name].push_back(rays / seconds);
  g_seconds[name].push_back(seconds);
  g_cpuRates[name].push_back(rays / cpu);
}

void BM_RawOccluded1(benchmark::State& state) {
  Fixture& f = fixture();
  uint64_t occluded = 0;
  for (auto _ : state) {
    const Stopwatch t0;
    std::vector<uint64_t> occ(f.tileRays.size());
    parallelForChunks(static_cast<int64_t>(f.tileRays.size()), 1, [&](int64_t b, int64_t e) {
      RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      for (int64_t t = b; t < e; ++t)
        for (const auto& r : f.tileRays[t]) {
          RTCRay ray = f.ray(r);
          rtcOccluded1(f.embree->handle(), &ctx, &ray);
          occ[t] += ray.tfar < 0.0f;
        }
    });
    occluded = 0;
    for (auto o : occ) occluded += o;
    record(state, "raw_occluded1", t0, f.rayCount);
  }
  state.counters["rays"] = static_cast<double>(f.rayCount);
  state.counters["occluded"] = static_cast<double>(occluded);
  state.counters["rays/s"] =
      benchmark::Counter(static_cast<double>(f.rayCount), benchmark::Counter::kIsIterationInvariantRate);
}

// Embree's packet of N rays and its occlusion query.
template <int N>
struct RayPacket;
template <>
struct RayPacket<8> {
  using Rays = RTCRay8;
  static void occluded(const int* valid, RTCScene s, RTCIntersectContext* c, Rays* r) { rtcOccluded8(valid, s, c, r); }
};
template <>
struct RayPacket<16> {
  using Rays = RTCRay16;
  static void occluded(const int* valid, RTCScene s, RTCIntersectContext* c, Rays* r) { rtcOccluded16(valid, s, c, r); }
};

// Every tile's rays, N at a time (rtcOccluded8 or rtcOccluded16), as the gather's packets are; segment(ray) gives its
// origin and its direction to the end (tfar 1).
template <int N, typename Ray, typename Segment>
void castRawPackets(const Fixture& f, const std::vector<std::vector<Ray>>& tileRays, Segment segment) {
  parallelForChunks(static_cast<int64_t>(tileRays.size()), 1, [&](int64_t b, int64_t e) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(64) typename RayPacket<N>::Rays packet;
    alignas(64) int valid[N];
    for (int64_t t = b; t < e; ++t) {
      const auto& rays = tileRays[t];
      for (size_t i = 0; i < rays.size(); i += N) {
        const size_t n = std::min<size_t>(N, rays.size() - i);
        for (size_t k = 0; k < N; ++k) {
          valid[k] = k < n ? -1 : 0;
          if (k >= n) continue;
          const auto [o, d] = segment(rays[i + k]);
          packet.org_x[k] = o.x, packet.org_y[k] = o.y, packet.org_z[k] = o.z;
          packet.dir_x[k] = d.x, packet.dir_y[k] = d.y, packet.dir_z[k] = d.z;
          packet.tnear[k] = 0.0f, packet.tfar[k] = 1.0f, packet.time[k] = 0.0f;
          packet.mask[k] = 0xFFFFFFFFu, packet.id[k] = 0, packet.flags[k] = 0;
        }
        RayPacket<N>::occluded(valid, f.embree->handle(), &ctx, &packet);
      }
    }
  });
}

// The raw loops' rays (Fixture::tileRays) as castRawPackets' segments.
template <int N>
void castRawPointPackets(const Fixture& f) {
  castRawPackets<N>(f, f.tileRays, [&](const auto& ray) {
    const RTCRay r = f.ray(ray);
    return std::pair{glm::vec3(r.org_x, r.org_y, r.org_z), glm::vec3(r.dir_x, r.dir_y, r.dir_z)};
  });
}

void BM_RawOccluded8(benchmark::State& state) {
  Fixture& f = fixture();
  for (auto _ : state) {
    const Stopwatch t0;
    castRawPointPackets<8>(f);
    record(state, "raw_occluded8", t0, f.rayCount);
  }
  state.counters["rays/s"] =
      benchmark::Counter(static_cast<double>(f.rayCount), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_RawOccluded16(benchmark::State& state) {
  Fixture& f = fixture();
  for (auto _ : state) {
    const Stopwatch t0;
    castRawPointPackets<16>(f);
    record(state, "raw_occluded16", t0, f.rayCount);
  }
  state.counters["rays/s"] =
      benchmark::Counter(static_cast<double>(f.rayCount), benchmark::Counter::kIsIterationInvariantRate);
}

// raw_occluded16 on the rays the gather with the near field casts (Fixture::nearTileRays): the sub-texel lights'
// rays are short and graze the two surfaces of a crease, so they need not cost what the point sum's rays do.
void BM_RawOccluded16NearRays(benchmark::State& state) {
  Fixture& f = fixture();
  for (auto _ : state) {
    const Stopwatch t0;
    castRawPackets<16>(f, f.nearTileRays, [&](const auto& ray) {
      const glm::vec3 o = f.nearOrigin[ray.first];
      return std::pair{o, f.nearEnd[ray.second] - o};
    });
    record(state, "raw_occluded16_near", t0, f.nearRayCount);
  }
  state.counters["rays"] = static_cast<double>(f.nearRayCount);
  state.counters["rays/s"] =
      benchmark::Counter(static_cast<double>(f.nearRayCount), benchmark::Counter::kIsIterationInvariantRate);
}

// state.range(0): the near field on (1, the default: texels as patches, crease texels split, whose sub-texel
// lights cast rays of their own; 2: the same with the polygon term in float, --near-field-precision float) or off
// (0: the point sum, which casts exactly the raw loops' rays).
void BM_Gather(benchmark::State& state) {
  Fixture& f = fixture();
  GatherOptions options = f.options;
  options.certainVisibility = false;  // the ray rate on the raw loops' rays (BM_GatherCertain skips the certain ones)
  const bool nearField = state.range(0) != 0;
  if (!nearField) options.nearFieldTexels = 0.0f;
  options.nearFieldFloat = state.range(0) == 2;
  const char* name = state.range(0) == 2 ? "gather_near_float" : nearField ? "gather" : "gather_points_only";
  uint64_t cast = 0, occluded = 0;
  for (auto _ : state) {
    const Stopwatch t0;
    const GatherResult r = gatherReference(*f.embree, f.rsm, f.gbuffer, options);
    cast = r.counters.raysCast;
    occluded = r.counters.raysOccluded;
    record(state, name, t0, cast);
    benchmark::DoNotOptimize(r.eInd.data());
  }
  if (nearField ? cast < f.rayCount : cast != f.rayCount)
    state.SkipWithError("the gather cast other rays than the raw loops");
  if (state.range(0) == 2 && cast != f.nearRayCount)
    state.SkipWithError("the gather cast other rays than raw_occluded16 on the near field's rays");
  state.counters["rays"] = static_cast<double>(cast);
  state.counters["occluded"] = static_cast<double>(occluded);
  state.counters["rays/s"] =
      benchmark::Counter(static_cast<double>(cast), benchmark::Counter::kIsIterationInvariantRate);
}

// The default gather, which casts no ray whose visibility is certain (certain_visibility.h): its time against
// BM_Gather's (every ray cast) is what the proofs save on this scene.
void BM_GatherCertain(benchmark::State& state) {
  Fixture& f = fixture();
  uint64_t certain = 0, cast = 0;
  for (auto _ : state) {
    const Stopwatch t0;
    const GatherResult r = gatherReference(*f.embree, f.rsm, f.gbuffer, f.options);
    certain = r.counters.raysCertain;
    cast = r.counters.raysCast;
    record(state, "gather_certain", t0, cast + certain);
    benchmark::DoNotOptimize(r.eInd.data());
  }
  state.counters["rays"] = static_cast<double>(cast);
  state.counters["certain"] = static_cast<double>(certain);
}

// The same gather without rays: what the pair evaluation, culling and accumulation cost alone.
void BM_GatherNoVisibility(benchmark::State& state) {
  Fixture& f = fixture();
  GatherOptions off = f.options;
  off.visibility = false;
  uint64_t pairs = 0;
  for (auto _ : state) {
    const Stopwatch t0;
    const GatherResult r = gatherReference(*f.embree, f.rsm, f.gbuffer, off);
    pairs = r.counters.pairs;
    record(state, "gather_novis_pairs", t0, pairs);
    benchmark::DoNotOptimize(r.eInd.data());
  }
  state.counters["pairs/s"] =
      benchmark::Counter(static_cast<double>(pairs), benchmark::Counter::kIsIterationInvariantRate);
}

// The ray ends of every valid G-buffer pixel (reference/gather/ray_ends.h: one Embree point query each): the
// part of the gather's set-up that the ray-end policy adds.
void BM_RayEnds(benchmark::State& state) {
  Fixture& f = fixture();
  std::vector<glm::vec3> p, n;
  for (size_t i = 0; i < f.gbuffer.pixelCount(); ++i)
    if (f.gbuffer.valid[i]) {
      p.push_back(f.gbuffer.pWorld[i]);
      n.push_back(f.gbuffer.nWorld[i]);
    }
  std::vector<glm::vec3> ends(p.size());
  const ViewerSide camera = ViewerSide::ofView(f.gbuffer.cameraFromWorld, f.gbuffer.clipFromCamera);
  for (auto _ : state) {
    const Stopwatch t0;
    liftRayEnds(*f.embree, p.data(), n.data(), p.size(), f.epsilon, camera, ends.data());
    record(state, "ray_ends", t0, p.size());
    benchmark::DoNotOptimize(ends.data());
  }
  state.counters["points/s"] =
      benchmark::Counter(static_cast<double>(p.size()), benchmark::Counter::kIsIterationInvariantRate);
}

BENCHMARK(BM_RayEnds)->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(5);
BENCHMARK(BM_RawOccluded1)->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(5);
BENCHMARK(BM_RawOccluded8)->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(5);
BENCHMARK(BM_RawOccluded16)->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(5);
BENCHMARK(BM_RawOccluded16NearRays)->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(5);
BENCHMARK(BM_Gather)
    ->ArgName("nearField")
    ->Arg(1)
    ->Arg(2)
    ->Arg(0)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->Repetitions(5);
BENCHMARK(BM_GatherCertain)->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(5);
BENCHMARK(BM_GatherNoVisibility)->UseManualTime()->Unit(benchmark::kMillisecond)->Iterations(1)->Repetitions(5);

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace
}  // namespace rsmref

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  rsmref::enableFlushDenormals();
  // BENCH_THREADS=1 puts all the work on the main thread, whose CPU time the "CPU" column reports: a steadier
  // comparison on a shared, loaded machine than wall time.
  rsmref::ThreadLimit limit(std::getenv("BENCH_THREADS") ? std::atoi(std::getenv("BENCH_THREADS")) : 0);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  using rsmref::g_rates;
  const double raw1 = rsmref::median(g_rates["raw_occluded1"]), raw16 = rsmref::median(g_rates["raw_occluded16"]),
               gather = rsmref::median(g_rates["gather"]);
  if (gather > 0 && (raw1 > 0 || raw16 > 0)) {
    std::printf("\nmedian Mrays/s: raw rtcOccluded1 %.2f, raw rtcOccluded16 %.2f, gather %.2f (%llu rays)\n",
                raw1 * 1e-6, raw16 * 1e-6, gather * 1e-6, static_cast<unsigned long long>(rsmref::fixture().rayCount));
    std::printf("gather without visibility: %.1f Mpairs/s\n", rsmref::median(g_rates["gather_novis_pairs"]) * 1e-6);
    std::printf("gather / best raw = %.3f (goal >= 0.8); gather / raw rtcOccluded1 = %.3f\n",
                gather / std::max(raw1, raw16), gather / raw1);
  }
  const double nearFloat = rsmref::median(g_rates["gather_near_float"]);
  if (nearFloat > 0 && (raw1 > 0 || raw16 > 0))
    std::printf(
        "gather, near field in float: %.2f Mrays/s; / best raw = %.3f (goal >= 0.95); / near field in double "
        "= %.3f\n",
        nearFloat * 1e-6, nearFloat / std::max(raw1, raw16), gather > 0 ? nearFloat / gather : 0.0);
  const double rawNear = rsmref::median(g_rates["raw_occluded16_near"]);
  if (nearFloat > 0 && rawNear > 0)
    std::printf(
        "the same rays: raw rtcOccluded16 on the near field's own %llu rays %.2f Mrays/s; near field in float / that "
        "= %.3f\n",
        static_cast<unsigned long long>(rsmref::fixture().nearRayCount), rawNear * 1e-6, nearFloat / rawNear);
  // The same ratios in rays per CPU second (each iteration's process CPU time), steadier under load.
  using rsmref::g_cpuRates;
  const double cpuRaw16 = rsmref::median(g_cpuRates["raw_occluded16"]),
               cpuRawNear = rsmref::median(g_cpuRates["raw_occluded16_near"]);
  for (const char* name : {"gather_points_only", "gather", "gather_near_float"}) {
    const double cpu = rsmref::median(g_cpuRates[name]);
    if (!(cpu > 0 && cpuRaw16 > 0)) continue;
    std::printf("per CPU second: %s %.2f Mrays/s, / raw rtcOccluded16 = %.3f", name, cpu * 1e-6, cpu / cpuRaw16);
    if (cpuRawNear > 0 && std::string(name) != "gather_points_only")
      std::printf(", / raw rtcOccluded16 on the near field's rays = %.3f", cpu / cpuRawNear);
    std::printf("\n");
  }
  const double withNear = rsmref::median(rsmref::g_seconds["gather"]),
               pointsOnly = rsmref::median(rsmref::g_seconds["gather_points_only"]);
  if (withNear > 0 && pointsOnly > 0)
    std::printf("gather time, near field on / off: %.1f / %.1f ms = %.3f\n", withNear * 1e3, pointsOnly * 1e3,
                withNear / pointsOnly);
  const double certain = rsmref::median(rsmref::g_seconds["gather_certain"]);
  if (withNear > 0 && certain > 0)
    std::printf("gather time, certain visibility on / off: %.1f / %.1f ms = %.3f\n", certain * 1e3, withNear * 1e3,
                certain / withNear);
  return 0;
}
