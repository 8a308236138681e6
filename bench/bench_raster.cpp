// RSM + G-buffer generation at 512² (thesis Table 5.3: 4.5 ms for both passes on a 2011 GPU; our goal on the
// 2-core machine: both passes of the 270k-triangle dining room under 30 ms together).
//
//   build/bench/bench_raster --benchmark_repetitions=9 --benchmark_report_aggregates_only=true
//
// Measured 2026-12-16 (reuse:1, medians of 5, alternating with the previous build b0ea148 on the shared 2-core
// machine): dining room, both passes, 2 threads 29.0 ms on a quiet machine (b0ea148 about 34), 34.9 under load
// (b0ea148 37.8); 1 thread 58–61 ms (b0ea148 70–73). Cornell box both passes 26.8 / 14.3 ms on 1 / 2 threads
// (b0ea148 43.1 / 19.4). BM_ShadowDensity: 5.65 ms a G-buffer point by point, 3.45 ms batched.
//
// Scenes: the bundled data/cornell-box (its glTF light and camera) and ../shared/scenes/bitterli-dining-room
// (269,538 triangles; the original sun, direction (0.88698, 0.288862, 0.360313) towards the sun, as a
// directional light; the glTF camera). Arguments: threads = the TBB thread count; reuse = 1 renders into
// buffers kept from the previous iteration (a renderer's steady state), 0 allocates fresh ones (the CLI).
// Benchmarks whose scene is absent report an error and are skipped.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <memory>
#include <string>

#include <glm/geometric.hpp>

#include "common/core/parallel.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/light_rsms.h"
#include "common/raster/raster_setup.h"
#include "common/raster/raster_setup_lanes.h"
#include "common/raster/raster_tile.h"
#include "common/raster/rsm_render.h"
#include "common/raster/shadow_density_fast.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"

using namespace rsmref;

namespace {

struct BenchScene {
  Scene scene;
  Camera camera;
  Light light;
  std::vector<Light> lights;  // every light of the scene (several-lights: three); {light} otherwise
  Rsm rsm;                    // for the G-buffer pass
};

const BenchScene* loadBenchScene(const std::string& name) {
  static std::map<std::string, std::unique_ptr<BenchScene>> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second.get();
  const std::string root = RSMREF_SOURCE_DIR;
  std::string path;
  if (name == "cornell-box")
    path = root + "/data/cornell-box/cornell-box.gltf";
  else if (name == "several-lights")
    path = root + "/data/several-lights/several-lights.gltf";
  else
    path = root + "/../shared/scenes/bitterli-dining-room/gltf/dining-room.gltf";
  if (!std::filesystem::exists(path)) {
    cache[name] = nullptr;
    return nullptr;
  }
  auto b = std::make_unique<BenchScene>();
  b->scene = loadGltf(path);
  b->camera = resolveCamera(b->scene, CameraOverrides{});
  if (name != "dining-room") {
    b->light = b->scene.lights.at(0);
  } else {
    b->light.type = LightType::Directional;
    b->light.direction = -glm::normalize(glm::vec3(0.88698f, 0.288862f, 0.360313f));
    b->light.intensity = 10.0f;
  }
  b->lights = name == "several-lights" ? b->scene.lights : std::vector<Light>{b->light};
  b->camera.width = b->camera.height = 512;
  RsmOptions o;
  b->rsm = renderRsm(b->scene, b->light, o);
  BenchScene* raw = b.get();
  cache[name] = std::move(b);
  return raw;
}

void runPass(benchmark::State& state, const std::string& name, int pass) {
  const BenchScene* b = loadBenchScene(name);
  if (!b) {
    state.SkipWithError((name + " is absent").c_str());
    return;
  }
  ThreadLimit limit(static_cast<int>(state.range(0)));
  const bool reuse = state.range(1) != 0;
  RsmOptions ro;
  GBufferOptions go;
  Rsm rsm;
  GBuffer gbuffer;
  for (auto _ : state) {
    if (reuse) {  // buffers kept across frames, as a renderer keeps its render targets
      if (pass & 1) renderRsm(b->scene, b->light, ro, rsm);
      if (pass & 2) renderGBuffer(b->scene, b->camera, b->rsm, go, gbuffer);
      benchmark::DoNotOptimize(rsm.flux.data());
      benchmark::DoNotOptimize(gbuffer.pWorld.data());
    } else {  // fresh buffers every time, as the CLI does
      if (pass & 1) benchmark::DoNotOptimize(renderRsm(b->scene, b->light, ro));
      if (pass & 2) benchmark::DoNotOptimize(renderGBuffer(b->scene, b->camera, b->rsm, go));
    }
  }
  state.counters["triangles"] = static_cast<double>(b->scene.triangleCount());
}

// Algorithm 4 alone (the default 4 × 4 kernel) at every valid pixel of the scene's 512² G-buffer, one thread;
// batched = 1: ShadowMapLookup::densities over all of them (projections in SSE lanes), 0: density() per point.
void BM_ShadowDensity(benchmark::State& state, const std::string& name) {
  const BenchScene* b = loadBenchScene(name);
  if (!b) {
    state.SkipWithError((name + " is absent").c_str());
    return;
  }
  ThreadLimit limit(1);
  GBufferOptions go;
  const GBuffer g = renderGBuffer(b->scene, b->camera, b->rsm, go);
  const ShadowMapLookup lookup(b->rsm, go.shadowKernel, resolveShadowBias(b->scene, go));
  std::vector<glm::vec3> points;
  for (size_t i = 0; i < g.pixelCount(); ++i)
    if (g.valid[i]) points.push_back(g.pWorld[i]);
  std::vector<float> out(points.size());
  const bool batched = state.range(0) != 0;
  for (auto _ : state) {
    if (batched) {
      lookup.densities(points.data(), static_cast<int>(points.size()), out.data());
    } else {
      for (size_t i = 0; i < points.size(); ++i) out[i] = lookup.density(points[i]);
    }
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["points"] = static_cast<double>(points.size());
}
void BM_ShadowDensity_DiningRoom(benchmark::State& s) { BM_ShadowDensity(s, "dining-room"); }

// The commands' path for a light set (light_rsms.h): every light's RSMs, the G-buffer with the first light's
// Algorithm 4, and E_dir summed over the lights with theirs. lights = 1: the scene's one light, the path of every
// one-light command (compare with BM_RsmAndGBuffer reuse:0 in the same run); 3: data/several-lights' two spots
// and point light (8 RSMs).
void BM_LightSet(benchmark::State& state, const std::string& name) {
  const BenchScene* b = loadBenchScene(name);
  if (!b) {
    state.SkipWithError((name + " is absent").c_str());
    return;
  }
  ThreadLimit limit(static_cast<int>(state.range(0)));
  const RsmOptions ro;
  const GBufferOptions go;
  const float bias = resolveShadowBias(b->scene, go);
  for (auto _ : state) {
    const std::vector<LightRsms> lights = renderLightRsms(b->scene, b->lights, ro);
    const GBuffer g = renderGBuffer(b->scene, b->camera, lights[0], go);
    benchmark::DoNotOptimize(sumLayers(directIrradiancePerLight(g, lights, go.shadowKernel, bias, go.fp16)).data());
  }
  state.counters["rsms"] = static_cast<double>(rsmCountOf(b->lights));
}
void BM_LightSet_DiningRoom(benchmark::State& s) { BM_LightSet(s, "dining-room"); }
void BM_LightSet_SeveralLights(benchmark::State& s) { BM_LightSet(s, "several-lights"); }

// The rasterizer's stages alone, one thread, for the dining room's RSM (pass 1) or G-buffer (pass 2) view:
// stage 0 every vertex to clip space and fixed point (four-wide), 1 triangle set-up and binning of every chunk,
// 2 the tiles' edge loops, depth tests and barycentrics into a sink that does nothing. What BM_Rsm and BM_GBuffer
// add to stages 0 + 1 + 2 is the passes' attribute resolve (interpolation, textures, Algorithm 4, stores).
void BM_RasterStage_DiningRoom(benchmark::State& state) {
  const BenchScene* b = loadBenchScene("dining-room");
  if (!b) {
    state.SkipWithError("dining-room is absent");
    return;
  }
  ThreadLimit limit(1);
  const Scene& scene = b->scene;
  RasterView view;
  view.width = view.height = 512;
  if (state.range(1) == 1) {
    const LightView lv = makeLightView(scene, b->light, 512);
    view.clipFromWorld = lv.clipFromLight * lv.lightFromWorld;
    view.projection = lv.perspective() ? Projection::Perspective : Projection::Orthographic;
  } else {
    const CameraView cv = makeCameraView(scene, b->camera);
    view.clipFromWorld = cv.clipFromCamera * cv.cameraFromWorld;
  }
  const raster::Context ctx = raster::makeContext(view);
  std::vector<raster::ClipVertex> vertices(scene.positions.size());
  auto transform = [&] {
    size_t i = 0;  // as rasterize() does it (transformSceneVertices)
    if (ctx.avx2)
      for (; i + 8 <= vertices.size(); i += 8)
        raster::transformVertices8Avx2(&scene.positions[i], view.clipFromWorld, ctx, &vertices[i]);
    for (; i + 4 <= vertices.size(); i += 4)
      raster::transformVertices4(&scene.positions[i], view.clipFromWorld, ctx, &vertices[i]);
    for (; i < vertices.size(); ++i) raster::transformVertex(scene.positions[i], view.clipFromWorld, ctx, vertices[i]);
  };
  const int64_t triangles = static_cast<int64_t>(scene.triangleCount());
  std::vector<raster::Chunk> chunks(
      static_cast<size_t>((triangles + raster::kTriangleGrain - 1) / raster::kTriangleGrain));
  auto setup = [&] {
    const raster::SetupInputs in{scene, view, ctx, vertices.data()};
    for (size_t c = 0; c < chunks.size(); ++c) {
      const int64_t begin = static_cast<int64_t>(c) * raster::kTriangleGrain;
      raster::setupChunk(in, begin, std::min(triangles, begin + raster::kTriangleGrain), chunks[c]);
    }
  };
  struct NullSink final : PixelSink {
    uint64_t sum = 0;
    void pixel(int, int, uint32_t triangle, const glm::vec3&, bool) override { sum += triangle; }
    void row(const PixelRow& r) override { sum += r.triangle[0]; }
  } sink;
  auto tiles = [&] {
    parallelForTiles(view.width, view.height, raster::kTileSize,
                     [&](const Tile& tile) { raster::rasterizeTile(scene, ctx, chunks, tile, sink, nullptr); });
  };
  transform();
  setup();
  const int stage = static_cast<int>(state.range(0));
  for (auto _ : state) {
    if (stage == 0) transform();
    if (stage == 1) setup();
    if (stage == 2) tiles();
    benchmark::DoNotOptimize(sink.sum);
  }
  size_t records = 0, binEntries = 0;
  for (const raster::Chunk& c : chunks) {
    records += c.tris.size();
    binEntries += c.binEntries.size();
  }
  state.counters["records"] = static_cast<double>(records);  // set-up triangles the tiles rasterize
  state.counters["bin_entries"] = static_cast<double>(binEntries);
}

void BM_Rsm_CornellBox(benchmark::State& s) { runPass(s, "cornell-box", 1); }
void BM_GBuffer_CornellBox(benchmark::State& s) { runPass(s, "cornell-box", 2); }
void BM_RsmAndGBuffer_CornellBox(benchmark::State& s) { runPass(s, "cornell-box", 3); }
void BM_Rsm_DiningRoom(benchmark::State& s) { runPass(s, "dining-room", 1); }
void BM_GBuffer_DiningRoom(benchmark::State& s) { runPass(s, "dining-room", 2); }
void BM_RsmAndGBuffer_DiningRoom(benchmark::State& s) { runPass(s, "dining-room", 3); }

}  // namespace

BENCHMARK(BM_Rsm_CornellBox)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->ArgNames({"threads", "reuse"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_GBuffer_CornellBox)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->ArgNames({"threads", "reuse"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_RsmAndGBuffer_CornellBox)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->ArgNames({"threads", "reuse"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Rsm_DiningRoom)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->ArgNames({"threads", "reuse"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_GBuffer_DiningRoom)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->ArgNames({"threads", "reuse"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_RsmAndGBuffer_DiningRoom)
    ->ArgsProduct({{1, 2}, {0, 1}})
    ->ArgNames({"threads", "reuse"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK(BM_RasterStage_DiningRoom)
    ->ArgsProduct({{0, 1, 2}, {1, 2}})
    ->ArgNames({"stage", "pass"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK(BM_LightSet_DiningRoom)->Arg(1)->Arg(2)->ArgName("threads")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_LightSet_SeveralLights)->Arg(1)->Arg(2)->ArgName("threads")->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK(BM_ShadowDensity_DiningRoom)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("batched")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK_MAIN();
