#include "common/estimate/estimator.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/core/cpu.h"
#include "common/core/error.h"
#include "common/core/parallel.h"
#include "common/estimate/radial_lanes.h"
#include "common/estimate/radial_sampling_fast.h"
#include "common/estimate/rsm_gather.h"

namespace rsmref {

int indirectDimension(int gbufferDimension, float scale) {
  const double d = std::floor(static_cast<double>(gbufferDimension) * scale + 0.5);
  return static_cast<int>(std::max(1.0, std::min(d, static_cast<double>(gbufferDimension) * 4.0)));
}

Estimator::Estimator(const Rsm& rsm, const EstimateOptions& options)
    : options_(options), rsm_(prepareRsm(rsm, options.fp16)), slotMap_(options.slots) {
  if (rsm.width < 1 || rsm.height < 1) throw Error("the RSM is empty");
  // In the parameters' names (common/contract/params.h); the CLI has refused these under its flags already.
  if (options.paths < 1 || options.paths > kMaxPaths)
    throw Error("paths must be in [1, " + std::to_string(kMaxPaths) + "]");
  if (options.samplesPerPath < 1 || options.samplesPerPath > kMaxSamplesPerPath)
    throw Error("samplesPerPath must be in [1, " + std::to_string(kMaxSamplesPerPath) + "]");
  if (options.slots < 1 || options.slots > kMaxSlots)
    throw Error("slots must be in [1, " + std::to_string(kMaxSlots) + "]");
  if (!(options.rmax > 0.0f) || !(options.rmax <= kMaxRmax)) throw Error("rmax must be in (0, 4]");
  if (!(options.indirectScale > 0.0f) || !(options.indirectScale <= 1.0f))
    throw Error("indirectScale must be in (0, 1]");
  rmaxTexels_ = rmaxTexelsOf(options, rsm.width);
  radial_.paths = options.paths;
  radial_.samplesPerPath = options.samplesPerPath;
  radial_.rmaxTexels = rmaxTexels_;
  radial_.angleJitter = options.angleJitter;
  radial_.scaleJitter = options.scaleJitter;
  radial_.seed = options.seed;
  if (options.method == EstimateMethod::Rsm)
    pattern_ = makeRsmPattern(options.rsmSamples, rmaxTexels_, options.weights);
}

Estimator::Result Estimator::gatherPlain(const ShadingPoint& x, EstimatorStats& stats, MicroLinearBuffer* mlb,
                                         const SlotMapping* slotMapping, std::vector<SampleRecord>* trace) const {
  if (options_.method == EstimateMethod::Rsm) {
    const glm::vec3 E = rsmGather(rsm_, pattern_, options_.kernel, x, stats, trace);
    return Result{E, E};
  }
  if (options_.method == EstimateMethod::Radial || !mlb) return radialSampling(radialSetup(), x, stats, trace);
  if (slotMapping) return radialSampling(radialSetup(), x, *slotMapping, options_.slots, *mlb, stats, trace);
  return radialSampling(radialSetup(), x, slotMap_, *mlb, stats, trace);
}

bool Estimator::estimatePixel(uint32_t px, uint32_t py, const glm::vec3& pWorld, const glm::vec3& nWorld, Result& out,
                              EstimatorStats& stats, MicroLinearBuffer* mlb, std::vector<SampleRecord>* trace) const {
  out = Result{};
  ShadingPoint x{px, py, pWorld, nWorld, RsmProjection{}};
  if (!projectToRsm(rsm_, pWorld, x.projection)) {
    ++stats.pixelsBehindLight;
    return false;
  }
  out = gatherPlain(x, stats, mlb, nullptr, trace);
  return true;
}

namespace {

// The G-buffer pixel that indirect pixel (x, row gy of the G-buffer) at out index oi shades, recorded in `out`
// (its index, validity and depth) and counted in st.pixels; −1 when it shows no surface.
int64_t shadedGBufferPixel(const GBuffer& g, int x, int gy, size_t oi, IndirectBuffer& out, EstimatorStats& st) {
  const size_t gi = g.index(gbufferCoordinate(x, g.width, out.width), gy);
  out.gbufferIndex[oi] = static_cast<int32_t>(gi);
  if (!g.valid[gi]) return -1;
  out.valid[oi] = 1;
  out.depth[oi] = g.depth[gi];
  ++st.pixels;
  return static_cast<int64_t>(gi);
}

}  // namespace

// A tile's pixels one at a time, each by `gather`.
void Estimator::estimateTilePixels(const GBuffer& g, const Tile& tile, const PixelGather& gather, IndirectBuffer& out,
                                   EstimatorStats& st) const {
  MicroLinearBuffer mlb(options_.slots, options_.variant);
  for (int y = tile.y0; y < tile.y1; ++y) {
    const int gy = gbufferCoordinate(y, g.height, out.height);
    for (int x = tile.x0; x < tile.x1; ++x) {
      const size_t oi = static_cast<size_t>(y) * out.width + x;
      const int64_t shaded = shadedGBufferPixel(g, x, gy, oi, out, st);
      if (shaded < 0) continue;
      const size_t gi = static_cast<size_t>(shaded);
      ShadingPoint point{static_cast<uint32_t>(x), static_cast<uint32_t>(y), g.pWorld[gi], g.nWorld[gi], {}};
      if (!projectToRsm(rsm_, point.pWorld, point.projection)) {
        ++st.pixelsBehindLight;
        continue;
      }
      const Result r = gather(point, st, mlb);
      out.irradiance[oi] = r.irradiance;
      if (!out.irradianceNoVis.empty()) out.irradianceNoVis[oi] = r.irradianceNoVis;
    }
  }
}

// A tile's pixels eight at a time along each row (radial_lanes.h): the bits estimatePixel gives each of them.
void Estimator::estimateTileLanes(const GBuffer& g, const Tile& tile, bool avx2, IndirectBuffer& out,
                                  EstimatorStats& st) const {
  RadialLanesSetup setup;
  setup.method = options_.method;
  setup.variant = options_.variant;
  setup.pattern = &radial_;
  setup.kernel = options_.kernel;
  setup.slotMap = &slotMap_;
  setup.rsmPattern = &pattern_;
  setup.texels = rsm_.texels.data();
  setup.width = rsm_.width;
  setup.height = rsm_.height;
  setup.rmaxTexels = rmaxTexels_;
  setup.withNoVis = !out.irradianceNoVis.empty();
  // One input and output for the tile (value-initialised once, not per eight pixels): a lane that is not active
  // keeps the finite values of an earlier pixel or zeros, which the sampler masks out.
  RadialLanesInput in;
  RadialLanesOutput res;
  for (int y = tile.y0; y < tile.y1; ++y) {
    const int gy = gbufferCoordinate(y, g.height, out.height);
    for (int x0 = tile.x0; x0 < tile.x1; x0 += kRadialLanes) {
      size_t outIndex[kRadialLanes];
      bool any = false;
      for (int l = 0; l < kRadialLanes; ++l) {
        const int x = x0 + l;
        in.px[l] = static_cast<uint32_t>(x);
        in.py[l] = static_cast<uint32_t>(y);
        in.active[l] = false;
        if (x >= tile.x1) continue;
        outIndex[l] = static_cast<size_t>(y) * out.width + x;
        const int64_t shaded = shadedGBufferPixel(g, x, gy, outIndex[l], out, st);
        if (shaded < 0) continue;
        const size_t gi = static_cast<size_t>(shaded);
        RsmProjection proj;
        if (!projectToRsm(rsm_, g.pWorld[gi], proj)) {
          ++st.pixelsBehindLight;
          continue;
        }
        in.s[l] = proj.s;
        in.t[l] = proj.t;
        for (int c = 0; c < 3; ++c) {
          in.pWorld[c][l] = g.pWorld[gi][c];
          in.nWorld[c][l] = g.nWorld[gi][c];
          in.pLightView[c][l] = proj.pLightView[c];
        }
        in.active[l] = true;
        any = true;
      }
      if (!any) continue;
      radialPixelsLanes(setup, in, res, st, avx2 ? LanesIsa::Best : LanesIsa::Baseline);
      for (int l = 0; l < kRadialLanes; ++l) {
        if (!in.active[l]) continue;
        out.irradiance[outIndex[l]] = glm::vec3(res.E[0][l], res.E[1][l], res.E[2][l]);
        if (setup.withNoVis)
          out.irradianceNoVis[outIndex[l]] = glm::vec3(res.Enovis[0][l], res.Enovis[1][l], res.Enovis[2][l]);
      }
    }
  }
}

IndirectBuffer Estimator::estimateTiles(const GBuffer& g, bool withNoVis, const TileGather& gatherTile) const {
  if (g.width < 1 || g.height < 1) throw Error("the G-buffer is empty");
  IndirectBuffer out = makeIndirectBuffer(indirectDimension(g.width, options_.indirectScale),
                                          indirectDimension(g.height, options_.indirectScale), withNoVis);
  constexpr int kTile = 16;
  std::vector<EstimatorStats> tileStats(tileCount(out.width, out.height, kTile));
  parallelForTilesInOrder(out.width, out.height, kTile,
                          [&](const Tile& tile) { gatherTile(tile, out, tileStats[tile.index]); });
  for (const EstimatorStats& s : tileStats) out.stats += s;
  storeIndirectBufferAs(options_.fp16, out);
  return out;
}

IndirectBuffer Estimator::estimate(const GBuffer& g, Schedule schedule, bool withNoVis) const {
  // Without AVX2 the lanes (then two SSE2 registers per value, variable shifts and selects emulated) are slower
  // than pixel by pixel (246 vs 177 ms for mlb in bench_estimate): Lanes samples pixel by pixel there.
  const bool lanes = (schedule == Schedule::LanesBaseline || (schedule == Schedule::Lanes && cpuHasAvx2())) &&
                     (options_.method == EstimateMethod::Rsm || radialLanesSupported(radial_, options_.slots)) &&
                     radialLanesAddressable(rsm_.texels.size());
  const PixelGather plain = [this](const ShadingPoint& x, EstimatorStats& st, MicroLinearBuffer& mlb) {
    return gatherPlain(x, st, &mlb, nullptr, nullptr);
  };
  const PixelGather fast = [this](const ShadingPoint& x, EstimatorStats& st, MicroLinearBuffer& mlb) {
    if (options_.method == EstimateMethod::Rsm) return gatherPlain(x, st, &mlb, nullptr, nullptr);
    return radialSamplingFast(radialSetup(), x, options_.method, slotMap_, options_.variant, mlb, st);
  };
  return estimateTiles(g, withNoVis, [&](const Tile& tile, IndirectBuffer& out, EstimatorStats& st) {
    if (lanes)
      estimateTileLanes(g, tile, schedule == Schedule::Lanes, out, st);
    else
      estimateTilePixels(g, tile, schedule == Schedule::Plain ? plain : fast, out, st);
  });
}

IndirectBuffer Estimator::estimate(const GBuffer& g, const SlotMapping& slotMapping) const {
  if (options_.method != EstimateMethod::Mlb) return estimate(g);
  const PixelGather plain = [&](const ShadingPoint& x, EstimatorStats& st, MicroLinearBuffer& mlb) {
    return gatherPlain(x, st, &mlb, &slotMapping, nullptr);
  };
  return estimateTiles(g, true, [&](const Tile& tile, IndirectBuffer& out, EstimatorStats& st) {
    estimateTilePixels(g, tile, plain, out, st);
  });
}

}  // namespace rsmref
