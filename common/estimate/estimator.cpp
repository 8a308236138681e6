#include "common/estimate/estimator.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <emmintrin.h>
#include <xmmintrin.h>

#include <glm/vec4.hpp>

#include "common/core/cpu.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/core/parallel.h"
#include "common/estimate/radial_lanes.h"

namespace rsmref {

int indirectDimension(int gbufferDimension, float scale) {
  const double d = std::floor(static_cast<double>(gbufferDimension) * scale + 0.5);
  return static_cast<int>(std::max(1.0, std::min(d, static_cast<double>(gbufferDimension) * 4.0)));
}

PreparedRsm prepareRsm(const Rsm& rsm, bool fp16) {
  PreparedRsm out;
  out.width = rsm.width;
  out.height = rsm.height;
  out.lightFromWorld = rsm.view.lightFromWorld;
  out.lightClipFromWorld = rsm.view.clipFromLight * rsm.view.lightFromWorld;
  const size_t n = rsm.texelCount();
  if (rsm.pWorld.size() != n || rsm.nWorld.size() != n || rsm.flux.size() != n || rsm.valid.size() != n)
    throw Error("RSM buffers do not match its size " + std::to_string(rsm.width) + "x" + std::to_string(rsm.height));
  const bool hasArea = rsm.area.size() == n;
  out.texels.resize(n);
  auto q = [fp16](float v) { return fp16 ? quantizeHalf(v) : v; };
  for (size_t i = 0; i < n; ++i) {
    PackedTexel& t = out.texels[i];
    const glm::vec3 p(q(rsm.pWorld[i].x), q(rsm.pWorld[i].y), q(rsm.pWorld[i].z));
    t.px = p.x; t.py = p.y; t.pz = p.z;
    t.area = hasArea ? q(rsm.area[i]) : 0.0f;
    t.nx = q(rsm.nWorld[i].x); t.ny = q(rsm.nWorld[i].y); t.nz = q(rsm.nWorld[i].z);
    t.valid = rsm.valid[i] ? 1.0f : 0.0f;
    t.fr = q(rsm.flux[i].x); t.fg = q(rsm.flux[i].y); t.fb = q(rsm.flux[i].z);
    t.pad0 = 0.0f;
    const glm::vec4 l = out.lightFromWorld * glm::vec4(p, 1.0f);
    t.lx = l.x; t.ly = l.y; t.lz = l.z;
    t.pad1 = 0.0f;
  }
  return out;
}

Estimator::Estimator(const Rsm& rsm, const EstimateOptions& options)
    : options_(options), rsm_(prepareRsm(rsm, options.fp16)), slotMap_(options.slots) {
  if (rsm.width < 1 || rsm.height < 1) throw Error("the RSM is empty");
  if (options.paths < 1 || options.paths > 4096) throw Error("--paths must be in [1, 4096]");
  if (options.samplesPerPath < 1 || options.samplesPerPath > 4096)
    throw Error("--samples-per-path must be in [1, 4096]");
  if (options.slots < 1 || options.slots > (1 << 22)) throw Error("--slots must be in [1, 4194304]");
  if (!(options.rmax > 0.0f) || !(options.rmax <= 4.0f)) throw Error("--rmax must be in (0, 4] (a fraction of the RSM width)");
  if (!(options.indirectScale > 0.0f) || !(options.indirectScale <= 1.0f))
    throw Error("--indirect-scale must be in (0, 1]");
  rmaxTexels_ = options.rmax * static_cast<float>(rsm.width);
  radial_.paths = options.paths;
  radial_.samplesPerPath = options.samplesPerPath;
  radial_.rmaxTexels = rmaxTexels_;
  radial_.angleJitter = options.angleJitter;
  radial_.scaleJitter = options.scaleJitter;
  radial_.seed = options.seed;
  if (options.method == EstimateMethod::Rsm) pattern_ = makeRsmPattern(options.rsmSamples, rmaxTexels_, options.weights);
}

namespace {

// Texel of a sample position (continuous texel coordinates, texel (i, j) covers [i, i+1) × [j, j+1)); false
// outside the RSM.
// For u ≥ 0, ⌊u⌋ is the truncation, and 0 ≤ ⌊u⌋ < W ⇔ 0 ≤ u < W for integer W: the same texels as floor.
inline bool texelOf(float u, float v, int width, int height, int& tx, int& ty) {
  if (!(u >= 0.0f && v >= 0.0f && u < static_cast<float>(width) && v < static_cast<float>(height))) return false;
  tx = static_cast<int>(u);
  ty = static_cast<int>(v);
  return true;
}

}  // namespace

// Algorithm 1 (V = None), Algorithm 1 + 2 / 3 (Basic, Improved) and Algorithm 5 + 6 (Branchless) for one
// shading point. Samples are processed in groups of whole paths: first every sample's texel and a prefetch of
// its record (the RSM reads are the cost: a 512² RSM is 16 MiB of records, and issuing them together lets the
// memory system overlap the misses), then the retrievals in path order, near to far. The order of evaluation
// and of the sums is that of Algorithm 1 whatever the grouping.
template <Estimator::Visibility V>
void Estimator::radialPixel(const RadialContext& ctx, uint32_t px, uint32_t py, PixelSums& sums,
                            EstimatorStats& stats, MicroLinearBuffer* mlb, std::vector<SampleRecord>* trace) const {
  constexpr int kGroup = 256;
  int32_t texelIndexLocal[kGroup];
  float weightLocal[kGroup];
  const int S = radial_.samplesPerPath;
  // Paths longer than kGroup samples (tests, sweeps) use heap scratch, one path per group.
  std::vector<int32_t> texelIndexHeap;
  std::vector<float> weightHeap;
  int32_t* texelIndex = texelIndexLocal;
  float* weight = weightLocal;
  // Per retrieved sample of a group: its index in the group, kernel value and slot (+3 lanes of padding).
  alignas(16) int32_t orderLocal[kGroup + 4], slotLocal[kGroup + 4];
  alignas(16) float geometryLocal[kGroup + 4];
  std::vector<int32_t> orderHeap, slotHeap;
  std::vector<float> geometryHeap;
  int32_t* order = orderLocal;
  int32_t* slotOf = slotLocal;
  float* geometry = geometryLocal;
  if (S > kGroup) {
    texelIndexHeap.resize(S);
    weightHeap.resize(S);
    texelIndex = texelIndexHeap.data();
    weight = weightHeap.data();
    orderHeap.resize(S + 4);
    slotHeap.resize(S + 4);
    geometryHeap.resize(S + 4);
    order = orderHeap.data();
    slotOf = slotHeap.data();
    geometry = geometryHeap.data();
  }
  const int pathsPerGroup = std::max(1, kGroup / S);
  const float invS = radialInvS(radial_);
  constexpr int kSmallSlots = 16;
  const int slots = slotMap_.slots();
  const bool smallMlb = slots <= kSmallSlots;
  const bool fourWideSlots = slots <= MlbSlotMap::kMaxFourWideSlots;
  float localSlots[kSmallSlots];
  int idxPrev = -1;
  float nuPrev = 1.0f;
  const float rotation = radialRotation(radial_, px, py);
  const float rScaled = radialPixelScale(radial_, px, py);
  const float R = rmaxTexels_;
  const VplKernel kernel = options_.kernel;
  const PackedTexel* __restrict texels = ctx.texels;
  uint64_t retrieved = 0, outside = 0, invalid = 0, beyond = 0, occluded = 0;
  glm::vec3 E(0.0f), Enovis(0.0f);
  for (int j0 = 0; j0 < radial_.paths; j0 += pathsPerGroup) {
    const int j1 = std::min(radial_.paths, j0 + pathsPerGroup);
    for (int j = j0; j < j1; ++j) {
      const RadialPath path = radialPath(radial_, px, py, j, rotation, rScaled);
      const float weightScale = radialWeightScale(radial_, path);
      for (int k = 0; k < S; ++k) {
        const int c = (j - j0) * S + k;
        const RadialSample smp = radialSample(path, k, invS, weightScale);
        weight[c] = smp.w;
        int tx, ty;
        if (!(smp.r <= R)) {
          texelIndex[c] = -1;
        } else if (!texelOf(ctx.s + smp.r * path.cosTheta, ctx.t + smp.r * path.sinTheta, ctx.W, ctx.H, tx, ty)) {
          texelIndex[c] = -2;
        } else {
          texelIndex[c] = ty * ctx.W + tx;
          __builtin_prefetch(&texels[texelIndex[c]]);
        }
      }
    }
    // The retrieved samples of the group, in path order (near to far within a path).
    const int groupSamples = (j1 - j0) * S;
    int m = 0;
    for (int c = 0; c < groupSamples; ++c) {
      const int32_t ti = texelIndex[c];
      if (ti < 0) {
        if (ti == -1) ++beyond;
        else ++outside;
        continue;
      }
      if (texels[ti].valid == 0.0f) {
        ++invalid;
        continue;
      }
      order[m++] = c;
    }
    // The kernel (and the slot) of four pixel lights at a time: vplGeometryTerm4 and MlbSlotMap::slot4 are
    // lane by lane the scalar definitions, so this changes no bit; the sums below stay in Algorithm 1's order.
    for (int q = 0; q < m; q += 4) {
      const PackedTexel* t4[4];
      for (int l = 0; l < 4; ++l) t4[l] = &texels[texelIndex[order[std::min(q + l, m - 1)]]];
      __m128 p0 = _mm_loadu_ps(&t4[0]->px), p1 = _mm_loadu_ps(&t4[1]->px), p2 = _mm_loadu_ps(&t4[2]->px),
             p3 = _mm_loadu_ps(&t4[3]->px);
      _MM_TRANSPOSE4_PS(p0, p1, p2, p3);  // px, py, pz, area
      __m128 n0 = _mm_loadu_ps(&t4[0]->nx), n1 = _mm_loadu_ps(&t4[1]->nx), n2 = _mm_loadu_ps(&t4[2]->nx),
             n3 = _mm_loadu_ps(&t4[3]->nx);
      _MM_TRANSPOSE4_PS(n0, n1, n2, n3);  // nx, ny, nz, valid
      _mm_storeu_ps(&geometry[q], vplGeometryTerm4(kernel, ctx.pWorld, ctx.nWorld, p0, p1, p2, n0, n1, n2, p3));
      if constexpr (V != Visibility::None) {
        if (fourWideSlots) {
          __m128 l0 = _mm_loadu_ps(&t4[0]->lx), l1 = _mm_loadu_ps(&t4[1]->lx), l2 = _mm_loadu_ps(&t4[2]->lx),
                 l3 = _mm_loadu_ps(&t4[3]->lx);
          _MM_TRANSPOSE4_PS(l0, l1, l2, l3);  // lx, ly, lz, pad
          const __m128i idx = slotMap_.slot4(_mm_sub_ps(l0, _mm_set1_ps(ctx.pLightView.x)),
                                             _mm_sub_ps(l1, _mm_set1_ps(ctx.pLightView.y)),
                                             _mm_sub_ps(l2, _mm_set1_ps(ctx.pLightView.z)));
          _mm_storeu_si128(reinterpret_cast<__m128i*>(&slotOf[q]), idx);
        } else {
          for (int l = 0; l < 4 && q + l < m; ++l)
            slotOf[q + l] = slotMap_.slot(t4[l]->lx - ctx.pLightView.x, t4[l]->ly - ctx.pLightView.y,
                                          t4[l]->lz - ctx.pLightView.z);
        }
      }
    }
    int currentPath = -1;
    for (int q = 0; q < m; ++q) {
      const int c = order[q];
      const int j = j0 + c / S, k = c % S;
      const int32_t ti = texelIndex[c];
      const PackedTexel& T = texels[ti];
      if constexpr (V != Visibility::None) {
        if (j != currentPath) {  // a new path: a new micro linear buffer (Algorithm 5 line 3)
          currentPath = j;
          if (smallMlb) {
            for (int s2 = 0; s2 < slots; ++s2) localSlots[s2] = 1.0f;
            idxPrev = -1;
            nuPrev = 1.0f;
          } else {
            mlb->beginPath();
          }
        }
      }
      ++retrieved;
      const float g = geometry[q];
      const glm::vec3 contribution = (weight[c] * g) * glm::vec3(T.fr, T.fg, T.fb);
      Enovis += contribution;
      float nu = 1.0f;
      int slot = -1;
      if constexpr (V != Visibility::None) {
        slot = slotOf[q];
        constexpr MlbVariant kVariant = V == Visibility::Basic      ? MlbVariant::Basic
                                        : V == Visibility::Improved ? MlbVariant::Improved
                                                                    : MlbVariant::Branchless;
        nu = smallMlb ? mlbLookup<kVariant>(localSlots, slot, idxPrev, nuPrev) : mlb->visibilityAs<kVariant>(slot);
        occluded += (nu == 0.0f) ? 1 : 0;
        if constexpr (V == Visibility::Branchless) {
          E += nu * contribution;  // Algorithm 5: always evaluated, multiplied by clamp(ν, 0, 1) ∈ {0, 1}
        } else {
          // Algorithms 1 + 2/3: accumulated only when visible (a select: adding +0 leaves E's bits as they are)
          E += (nu != 0.0f) ? contribution : glm::vec3(0.0f);
        }
      }
      if (trace) trace->push_back({j, k, ti % ctx.W, ti / ctx.W, weight[c], g, slot, nu});
    }
  }
  stats.samplesRetrieved += retrieved;
  stats.samplesOutside += outside;
  stats.samplesInvalid += invalid;
  stats.samplesBeyondRmax += beyond;
  stats.samplesOccluded += occluded;
  sums.E = (V == Visibility::None) ? Enovis : E;
  sums.Enovis = Enovis;
}

bool projectToRsm(const PreparedRsm& rsm, const glm::vec3& pWorld, RsmProjection& out) {
  const glm::vec4 clip = rsm.lightClipFromWorld * glm::vec4(pWorld, 1.0f);
  if (!(clip.w > 0.0f)) return false;
  // Texel coordinates of the projection: NDC ((2x+1)/W − 1, 1 − (2y+1)/H) is the centre of texel (x, y).
  out.s = (clip.x / clip.w + 1.0f) * 0.5f * static_cast<float>(rsm.width);
  out.t = (1.0f - clip.y / clip.w) * 0.5f * static_cast<float>(rsm.height);
  out.pLightView = glm::vec3(rsm.lightFromWorld * glm::vec4(pWorld, 1.0f));
  return true;
}

bool Estimator::estimatePixel(uint32_t px, uint32_t py, const glm::vec3& pWorld, const glm::vec3& nWorld,
                              Result& out, EstimatorStats& stats, MicroLinearBuffer* mlb,
                              std::vector<SampleRecord>* trace) const {
  out = Result{};
  RsmProjection proj;
  if (!projectToRsm(rsm_, pWorld, proj)) {
    ++stats.pixelsBehindLight;
    return false;
  }
  const float s = proj.s, t = proj.t;
  const VplKernel& kernel = options_.kernel;
  const PackedTexel* texels = rsm_.texels.data();
  const int W = rsm_.width, H = rsm_.height;

  glm::vec3 E(0.0f), Enovis(0.0f);

  if (options_.method == EstimateMethod::Rsm) {
    const int n = static_cast<int>(pattern_.du.size());
    for (int i = 0; i < n; ++i) {
      int tx, ty;
      if (!texelOf(s + pattern_.du[i], t + pattern_.dv[i], W, H, tx, ty)) {
        ++stats.samplesOutside;
        continue;
      }
      const PackedTexel& T = texels[static_cast<size_t>(ty) * W + tx];
      if (T.valid == 0.0f) {
        ++stats.samplesInvalid;
        continue;
      }
      ++stats.samplesRetrieved;
      const float g = vplGeometryTerm(kernel, pWorld, nWorld, glm::vec3(T.px, T.py, T.pz),
                                      glm::vec3(T.nx, T.ny, T.nz), T.area);
      const float wg = pattern_.weight[i] * g;
      E += wg * glm::vec3(T.fr, T.fg, T.fb);
      if (trace) trace->push_back({0, i, tx, ty, pattern_.weight[i], g, -1, 1.0f});
    }
    out.irradiance = E;
    out.irradianceNoVis = E;
    return true;
  }

  const bool useMlb = options_.method == EstimateMethod::Mlb && mlb != nullptr;
  RadialContext ctx{s, t, proj.pLightView, pWorld, nWorld, texels, W, H};
  PixelSums sums;
  if (!useMlb) {
    radialPixel<Visibility::None>(ctx, px, py, sums, stats, nullptr, trace);
  } else {
    switch (mlb->variant()) {
      case MlbVariant::Basic: radialPixel<Visibility::Basic>(ctx, px, py, sums, stats, mlb, trace); break;
      case MlbVariant::Improved: radialPixel<Visibility::Improved>(ctx, px, py, sums, stats, mlb, trace); break;
      case MlbVariant::Branchless: radialPixel<Visibility::Branchless>(ctx, px, py, sums, stats, mlb, trace); break;
    }
  }
  E = sums.E;
  Enovis = sums.Enovis;
  out.irradiance = useMlb ? E : Enovis;
  out.irradianceNoVis = Enovis;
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

// A tile's pixels eight at a time along each row (radial_lanes.h): the bits estimatePixel gives each of them.
void Estimator::estimateTileLanes(const GBuffer& g, const Tile& tile, bool avx2, IndirectBuffer& out,
                                  EstimatorStats& st) const {
  RadialLanesSetup setup;
  setup.pattern = &radial_;
  setup.kernel = options_.kernel;
  setup.slotMap = options_.method == EstimateMethod::Mlb ? &slotMap_ : nullptr;
  setup.rsmPattern = options_.method == EstimateMethod::Rsm ? &pattern_ : nullptr;
  setup.variant = options_.variant;
  setup.texels = rsm_.texels.data();
  setup.width = rsm_.width;
  setup.height = rsm_.height;
  setup.rmaxTexels = rmaxTexels_;
  for (int y = tile.y0; y < tile.y1; ++y) {
    const int gy = gbufferCoordinate(y, g.height, out.height);
    for (int x0 = tile.x0; x0 < tile.x1; x0 += kRadialLanes) {
      RadialLanesInput in;
      size_t outIndex[kRadialLanes];
      bool any = false;
      for (int l = 0; l < kRadialLanes; ++l) {
        const int x = x0 + l;
        in.px[l] = static_cast<uint32_t>(x);
        in.py[l] = static_cast<uint32_t>(y);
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
      RadialLanesOutput res;
      radialPixelsLanes(setup, in, res, st, avx2 ? LanesIsa::Best : LanesIsa::Baseline);
      for (int l = 0; l < kRadialLanes; ++l) {
        if (!in.active[l]) continue;
        out.irradiance[outIndex[l]] = glm::vec3(res.E[0][l], res.E[1][l], res.E[2][l]);
        out.irradianceNoVis[outIndex[l]] = glm::vec3(res.Enovis[0][l], res.Enovis[1][l], res.Enovis[2][l]);
      }
    }
  }
}

IndirectBuffer Estimator::estimate(const GBuffer& g, Schedule schedule) const {
  if (g.width < 1 || g.height < 1) throw Error("the G-buffer is empty");
  IndirectBuffer out;
  out.width = indirectDimension(g.width, options_.indirectScale);
  out.height = indirectDimension(g.height, options_.indirectScale);
  const size_t n = static_cast<size_t>(out.width) * out.height;
  out.irradiance.assign(n, glm::vec3(0.0f));
  out.irradianceNoVis.assign(n, glm::vec3(0.0f));
  out.depth.assign(n, 0.0f);
  out.valid.assign(n, 0);
  out.gbufferIndex.assign(n, 0);
  constexpr int kTile = 16;
  // Without AVX2 the lanes (then two SSE2 registers per value, variable shifts and selects emulated) are slower
  // than pixel by pixel (246 vs 177 ms for mlb in bench_estimate): Lanes samples pixel by pixel there.
  const bool lanes = (schedule == Schedule::LanesBaseline || (schedule == Schedule::Lanes && cpuHasAvx2())) &&
                     (options_.method == EstimateMethod::Rsm || radialLanesSupported(radial_, options_.slots));
  std::vector<EstimatorStats> tileStats(tileCount(out.width, out.height, kTile));
  parallelForTiles(out.width, out.height, kTile, [&](const Tile& tile) {
    EstimatorStats& st = tileStats[tile.index];
    if (lanes) {
      estimateTileLanes(g, tile, schedule == Schedule::Lanes, out, st);
      return;
    }
    MicroLinearBuffer mlb(options_.slots, options_.variant);
    for (int y = tile.y0; y < tile.y1; ++y) {
      const int gy = gbufferCoordinate(y, g.height, out.height);
      for (int x = tile.x0; x < tile.x1; ++x) {
        const size_t oi = static_cast<size_t>(y) * out.width + x;
        const int64_t shaded = shadedGBufferPixel(g, x, gy, oi, out, st);
        if (shaded < 0) continue;
        const size_t gi = static_cast<size_t>(shaded);
        Result r;
        estimatePixel(static_cast<uint32_t>(x), static_cast<uint32_t>(y), g.pWorld[gi], g.nWorld[gi], r, st, &mlb,
                      nullptr);
        out.irradiance[oi] = r.irradiance;
        out.irradianceNoVis[oi] = r.irradianceNoVis;
      }
    }
  });
  for (const EstimatorStats& s : tileStats) {
    out.stats.pixels += s.pixels;
    out.stats.pixelsBehindLight += s.pixelsBehindLight;
    out.stats.samplesRetrieved += s.samplesRetrieved;
    out.stats.samplesOutside += s.samplesOutside;
    out.stats.samplesInvalid += s.samplesInvalid;
    out.stats.samplesBeyondRmax += s.samplesBeyondRmax;
    out.stats.samplesOccluded += s.samplesOccluded;
  }
  if (options_.fp16) {
    for (size_t i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) {
        out.irradiance[i][c] = quantizeHalf(out.irradiance[i][c]);
        out.irradianceNoVis[i][c] = quantizeHalf(out.irradianceNoVis[i][c]);
      }
      out.depth[i] = quantizeHalf(out.depth[i]);
    }
  }
  return out;
}

}  // namespace rsmref
