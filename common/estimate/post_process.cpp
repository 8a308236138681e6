// The blur's 8-lane vectors are passed between always_inline helpers of this file only: no ABI is involved.
#pragma GCC diagnostic ignored "-Wpsabi"

#include "common/estimate/post_process.h"

#include "common/core/lighting_channels.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <type_traits>

#include <immintrin.h>

#include <glm/geometric.hpp>

#include "common/core/channels.h"
#include "common/core/cpu.h"
#include "common/core/error.h"
#include "common/core/parallel.h"
#include "common/core/vpl_kernel.h"
#include "common/estimate/blur_plain.h"

namespace rsmref {

namespace {

// The indirect buffer as planes (r, g, b and valid as a −1 / 0 mask), eight floats of slack after each so that a
// row's last eight-float load stays inside.
struct IndirectPlanes {
  std::vector<float> r, g, b;
  std::vector<int32_t> valid;
};
IndirectPlanes indirectPlanes(const IndirectBuffer& ind, const std::vector<glm::vec3>& signal) {
  const size_t n = static_cast<size_t>(ind.width) * ind.height;
  IndirectPlanes p;
  p.r.resize(n + 8);
  p.g.resize(n + 8);
  p.b.resize(n + 8);
  p.valid.resize(n + 8);
  parallelForChunks(static_cast<int64_t>(n), 1 << 14, [&](int64_t i0, int64_t i1) {
    for (int64_t i = i0; i < i1; ++i) {
      p.r[i] = signal[i].x;
      p.g[i] = signal[i].y;
      p.b[i] = signal[i].z;
      p.valid[i] = ind.valid[i] ? -1 : 0;
    }
  });
  return p;
}

// The columns of eight G-buffer pixels x0 … x0 + 7 (upsampledPixelPlain's x-half): the indirect columns ix0, ix1
// as offsets from the block's first (each within eight: else `lanes` is false and the block goes pixel by pixel)
// and the weights (1 − tx, tx).
struct UpsampleBlock {
  bool lanes = false;
  int base = 0;
  int32_t tap[2][8];
  float wx[2][8];
};

std::vector<UpsampleBlock> upsampleBlocks(int indirectWidth, int gbufferWidth) {
  const float sx = static_cast<float>(indirectWidth) / static_cast<float>(gbufferWidth);
  std::vector<UpsampleBlock> blocks((gbufferWidth + 7) / 8);
  for (size_t k = 0; k < blocks.size(); ++k) {
    UpsampleBlock& b = blocks[k];
    for (int l = 0; l < 8; ++l) {  // lanes beyond the row repeat its last column's taps (computed, not stored)
      const int x = std::min(static_cast<int>(k) * 8 + l, gbufferWidth - 1);
      const float fx = static_cast<float>(x) * sx;
      b.tap[0][l] = std::min(static_cast<int>(fx), indirectWidth - 1);
      b.tap[1][l] = std::min(b.tap[0][l] + 1, indirectWidth - 1);
      const float tx = fx - static_cast<float>(b.tap[0][l]);
      b.wx[0][l] = 1.0f - tx;
      b.wx[1][l] = tx;
    }
    b.base = b.tap[0][0];
    b.lanes = true;
    for (int a = 0; a < 2; ++a)
      for (int l = 0; l < 8; ++l) {
        b.tap[a][l] -= b.base;
        b.lanes = b.lanes && b.tap[a][l] >= 0 && b.tap[a][l] < 8;
      }
  }
  return blocks;
}

// upsampledPixelPlain (blur_plain.h) for row y, eight pixels at a time: per lane the same IEEE operations in the
// same order, a skipped tap as a select that keeps the sums, so each lane has the plain bits. A block's taps are
// one eight-float load per plane and indirect row, permuted to the lanes.
__attribute__((target("avx2"))) void upsampleRowAvx2(const IndirectBuffer& ind, const std::vector<glm::vec3>& signal,
                                                     const IndirectPlanes& planes,
                                                     const std::vector<UpsampleBlock>& blocks, const GBuffer& g, int y,
                                                     std::vector<glm::vec3>& out) {
  const int w = ind.width, h = ind.height;
  const float sy = static_cast<float>(h) / static_cast<float>(g.height);
  const float fy = static_cast<float>(y) * sy;
  const int iy0 = std::min(static_cast<int>(fy), h - 1);
  const int iy1 = std::min(iy0 + 1, h - 1);
  const float ty = fy - static_cast<float>(iy0);
  const float wy[2] = {1.0f - ty, ty};
  const size_t rows[2] = {static_cast<size_t>(iy0) * w, static_cast<size_t>(iy1) * w};
  for (size_t k = 0; k < blocks.size(); ++k) {
    const UpsampleBlock& blk = blocks[k];
    const int x0 = static_cast<int>(k) * 8, lanes = std::min(8, g.width - x0);
    if (!blk.lanes) {
      for (int l = 0; l < lanes; ++l) out[g.index(x0 + l, y)] = upsampledPixelPlain(ind, signal, g, x0 + l, y);
      continue;
    }
    __m256 sum0 = _mm256_setzero_ps(), sum1 = sum0, sum2 = sum0, wsum = sum0;
    for (int b = 0; b < 2; ++b) {
      const size_t at = rows[b] + blk.base;
      const __m256 r = _mm256_loadu_ps(&planes.r[at]), gg = _mm256_loadu_ps(&planes.g[at]);
      const __m256 bb = _mm256_loadu_ps(&planes.b[at]);
      const __m256 v = _mm256_castsi256_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(&planes.valid[at])));
      for (int a = 0; a < 2; ++a) {
        const __m256i t = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(blk.tap[a]));
        const __m256 valid = _mm256_permutevar8x32_ps(v, t);
        const __m256 wt = _mm256_mul_ps(_mm256_loadu_ps(blk.wx[a]), _mm256_set1_ps(wy[b]));
        sum0 = _mm256_blendv_ps(sum0, _mm256_add_ps(sum0, _mm256_mul_ps(wt, _mm256_permutevar8x32_ps(r, t))), valid);
        sum1 = _mm256_blendv_ps(sum1, _mm256_add_ps(sum1, _mm256_mul_ps(wt, _mm256_permutevar8x32_ps(gg, t))), valid);
        sum2 = _mm256_blendv_ps(sum2, _mm256_add_ps(sum2, _mm256_mul_ps(wt, _mm256_permutevar8x32_ps(bb, t))), valid);
        wsum = _mm256_blendv_ps(wsum, _mm256_add_ps(wsum, wt), valid);
      }
    }
    const __m256 kept = _mm256_cmp_ps(wsum, _mm256_setzero_ps(), _CMP_GT_OQ);
    alignas(32) float e[3][8];
    _mm256_store_ps(e[0], _mm256_and_ps(_mm256_div_ps(sum0, wsum), kept));
    _mm256_store_ps(e[1], _mm256_and_ps(_mm256_div_ps(sum1, wsum), kept));
    _mm256_store_ps(e[2], _mm256_and_ps(_mm256_div_ps(sum2, wsum), kept));
    for (int l = 0; l < lanes; ++l) {
      const size_t gi = g.index(x0 + l, y);
      out[gi] = g.valid[gi] ? glm::vec3(e[0][l], e[1][l], e[2][l]) : glm::vec3(0.0f);
    }
  }
}

}  // namespace

std::vector<glm::vec3> upsampleIndirect(const IndirectBuffer& ind, const std::vector<glm::vec3>& signal,
                                        const GBuffer& g) {
  std::vector<glm::vec3> out(g.pixelCount());
  const bool lanes = cpuHasAvx2();
  const IndirectPlanes planes = lanes ? indirectPlanes(ind, signal) : IndirectPlanes{};
  const std::vector<UpsampleBlock> blocks = lanes ? upsampleBlocks(ind.width, g.width) : std::vector<UpsampleBlock>{};
  parallelForChunks(g.height, 8, [&](int64_t y0, int64_t y1) {
    for (int y = static_cast<int>(y0); y < y1; ++y) {
      if (lanes) {
        upsampleRowAvx2(ind, signal, planes, blocks, g, y, out);
        continue;
      }
      for (int x = 0; x < g.width; ++x) out[g.index(x, y)] = upsampledPixelPlain(ind, signal, g, x, y);
    }
  });
  return out;
}

namespace {

// The blur's tap weight (post_process.h), over float or a GCC vector of floats, one definition for the separable
// rows and the 2-D filter:
//   w = ((spatial · max(0, 1 − |d_q − d_p| · invTol_p)) · max(0, n_p·n_q)^e) · valid_q
// max(0, v) as a select (NaN → 0); ^e by repeated squaring when e is an integer, else pow per lane.
template <class F>
inline __attribute__((always_inline)) F blurTapWeight(F spatial, F dP, F dQ, F invTolP, F nxP, F nyP, F nzP, F nxQ,
                                                      F nyQ, F nzQ, F validQ, bool integral, int iexp, float exponent) {
  const F zero{};
  const F dd = dQ - dP;
  // |dd| by clearing the sign bit (one operation where the select took three); it differs from the select only
  // for −0 and NaN, whose products with invTol_p give the same factor either way (1 − ±0 = 1; NaN → 0 below).
  F absDd;
  if constexpr (std::is_same_v<F, float>)
    absDd = std::fabs(dd);
  else
    absDd = (F)((decltype(dd < dd))dd & 0x7fffffff);
  const F depthFactor = 1.0f - absDd * invTolP;
  const F wd = spatial * (depthFactor > 0.0f ? depthFactor : zero);
  const F dot = nxP * nxQ + nyP * nyQ + nzP * nzQ;
  F cosine = dot > 0.0f ? dot : zero;
  F wn = zero + 1.0f;
  if (integral) {
    for (int e = iexp; e > 0; e >>= 1) {
      if (e & 1) wn = wn * cosine;
      if (e > 1) cosine = cosine * cosine;
    }
  } else if constexpr (std::is_same_v<F, float>) {
    wn = std::pow(cosine, exponent);
  } else {
    for (size_t l = 0; l < sizeof(F) / sizeof(float); ++l) wn[l] = std::pow(cosine[l], exponent);
  }
  return (wd * wn) * validQ;
}

// The separable blur's rows, kBlurLanes pixels at a time: per pixel the taps in order and per tap the same IEEE
// operations as the formula in post_process.h, so every lane's result is that of a scalar loop over the taps.
constexpr int kBlurLanes = 8;
typedef float BlurF __attribute__((vector_size(4 * kBlurLanes)));
typedef int32_t BlurI __attribute__((vector_size(4 * kBlurLanes)));

struct BlurPlanes {
  const float *depth, *invTol, *nx, *ny, *nz, *valid;  // padded rows: pixel (x, y) at y·stride + radius + x
  int W, H, stride, radius;
  const float* spatial;  // 2·radius + 1 Gaussian weights
  bool integral;
  int iexp;
  float exponent;
};

constexpr int kMaxBlurChannels = 6;  // two signals of three channels

#define RSMREF_BLUR_INLINE inline __attribute__((always_inline))
RSMREF_BLUR_INLINE BlurF blurLoad(const float* p) {
  BlurF v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// kChannels and kExponent fixed at compile time (0 and −1: read from the arguments) keep the accumulators in
// registers and unroll the normal factor's squarings; the operations are the same either way.
template <int kChannels, int kExponent>
RSMREF_BLUR_INLINE void blurRowsBody(const BlurPlanes& b, const float* const* src, float* const* dst, int nchArg,
                                     bool vertical, int y0, int y1) {
  const int nch = kChannels > 0 ? kChannels : nchArg;
  const bool integral = kExponent >= 0 ? true : b.integral;
  const int iexp = kExponent >= 0 ? kExponent : b.iexp;
  BlurF spatial[kMaxBlurSize];  // the Gaussian weights splatted once (0 + w is w: the weights are > 0)
  for (int k = 0; k <= 2 * b.radius; ++k) spatial[k] = BlurF{} + b.spatial[k];
  for (int y = y0; y < y1; ++y) {
    const size_t row = static_cast<size_t>(y) * b.stride + b.radius;
    // The vertical taps that lie inside the image (the others count as nothing, as in the formula).
    const int kLo = vertical ? std::max(-b.radius, -y) : -b.radius;
    const int kHi = vertical ? std::min(b.radius, b.H - 1 - y) : b.radius;
    const ptrdiff_t step = vertical ? static_cast<ptrdiff_t>(b.stride) : 1;
    for (int x = 0; x < b.W; x += kBlurLanes) {
      const size_t p = row + x;
      const BlurF dP = blurLoad(b.depth + p), rP = blurLoad(b.invTol + p);
      const BlurF nxP = blurLoad(b.nx + p), nyP = blurLoad(b.ny + p), nzP = blurLoad(b.nz + p);
      BlurF ws{};
      // Sized by the channels when they are known and zeroed one by one: `= {}` of the 6-vector array compiled to a
      // `rep stos` per pixel block.
      BlurF acc[kChannels > 0 ? kChannels : kMaxBlurChannels];
      for (int ch = 0; ch < nch; ++ch) acc[ch] = BlurF{};
      for (int k = kLo; k <= kHi; ++k) {
        const size_t q = p + static_cast<ptrdiff_t>(k) * step;
        const BlurF wk = blurTapWeight<BlurF>(spatial[k + b.radius], dP, blurLoad(b.depth + q), rP, nxP, nyP, nzP,
                                              blurLoad(b.nx + q), blurLoad(b.ny + q), blurLoad(b.nz + q),
                                              blurLoad(b.valid + q), integral, iexp, b.exponent);
        ws = ws + wk;
        for (int ch = 0; ch < nch; ++ch) acc[ch] = acc[ch] + wk * blurLoad(src[ch] + q);
      }
      const BlurI keep = (blurLoad(b.valid + p) > 0.0f) & (ws > 0.0f);
      const int lanes = std::min(kBlurLanes, b.W - x);  // the row's last vector stores only its own pixels
      for (int ch = 0; ch < nch; ++ch) {
        const BlurF out = keep ? acc[ch] / ws : BlurF{};
        if (lanes == kBlurLanes)
          std::memcpy(dst[ch] + p, &out, sizeof out);
        else
          for (int l = 0; l < lanes; ++l) dst[ch][p + l] = out[l];
      }
    }
  }
}

// nch is 3 or 6 (one or two signals of three channels) and e = 8 the default; other cases take the general body.
template <int kExponent>
RSMREF_BLUR_INLINE void blurRowsOfChannels(const BlurPlanes& b, const float* const* src, float* const* dst, int nch,
                                           bool vertical, int y0, int y1) {
  if (nch == 3)
    blurRowsBody<3, kExponent>(b, src, dst, nch, vertical, y0, y1);
  else if (nch == 6)
    blurRowsBody<6, kExponent>(b, src, dst, nch, vertical, y0, y1);
  else
    blurRowsBody<0, kExponent>(b, src, dst, nch, vertical, y0, y1);
}
RSMREF_BLUR_INLINE void blurRowsAnyCase(const BlurPlanes& b, const float* const* src, float* const* dst, int nch,
                                        bool vertical, int y0, int y1) {
  if (b.integral && b.iexp == 8)
    blurRowsOfChannels<8>(b, src, dst, nch, vertical, y0, y1);
  else
    blurRowsOfChannels<-1>(b, src, dst, nch, vertical, y0, y1);
}

__attribute__((target("avx2"))) void blurRowsAvx2(const BlurPlanes& b, const float* const* src, float* const* dst,
                                                  int nch, bool vertical, int y0, int y1) {
  blurRowsAnyCase(b, src, dst, nch, vertical, y0, y1);
}
void blurRowsBaseline(const BlurPlanes& b, const float* const* src, float* const* dst, int nch, bool vertical, int y0,
                      int y1) {
  blurRowsAnyCase(b, src, dst, nch, vertical, y0, y1);
}
void blurRows(const BlurPlanes& b, const float* const* src, float* const* dst, int nch, bool vertical, int y0, int y1) {
  if (cpuHasAvx2())
    blurRowsAvx2(b, src, dst, nch, vertical, y0, y1);
  else
    blurRowsBaseline(b, src, dst, nch, vertical, y0, y1);
}

// Eight glm::vec3 (24 floats at p) as three planes and back: three loads, two blends and a permute per plane.
__attribute__((target("avx2"))) inline void deinterleave3(const float* p, __m256& x, __m256& y, __m256& z) {
  const __m256 a = _mm256_loadu_ps(p), b = _mm256_loadu_ps(p + 8), c = _mm256_loadu_ps(p + 16);
  x = _mm256_permutevar8x32_ps(_mm256_blend_ps(_mm256_blend_ps(a, b, 0x92), c, 0x24),
                               _mm256_setr_epi32(0, 3, 6, 1, 4, 7, 2, 5));
  y = _mm256_permutevar8x32_ps(_mm256_blend_ps(_mm256_blend_ps(a, b, 0x24), c, 0x49),
                               _mm256_setr_epi32(1, 4, 7, 2, 5, 0, 3, 6));
  z = _mm256_permutevar8x32_ps(_mm256_blend_ps(_mm256_blend_ps(a, b, 0x49), c, 0x92),
                               _mm256_setr_epi32(2, 5, 0, 3, 6, 1, 4, 7));
}
__attribute__((target("avx2"))) inline void interleave3(__m256 x, __m256 y, __m256 z, float* p) {
  const __m256 tx = _mm256_permutevar8x32_ps(x, _mm256_setr_epi32(0, 3, 6, 1, 4, 7, 2, 5));
  const __m256 ty = _mm256_permutevar8x32_ps(y, _mm256_setr_epi32(5, 0, 3, 6, 1, 4, 7, 2));
  const __m256 tz = _mm256_permutevar8x32_ps(z, _mm256_setr_epi32(2, 5, 0, 3, 6, 1, 4, 7));
  _mm256_storeu_ps(p, _mm256_blend_ps(_mm256_blend_ps(tx, ty, 0x92), tz, 0x24));
  _mm256_storeu_ps(p + 8, _mm256_blend_ps(_mm256_blend_ps(tx, ty, 0x24), tz, 0x49));
  _mm256_storeu_ps(p + 16, _mm256_blend_ps(_mm256_blend_ps(tx, ty, 0x49), tz, 0x92));
}

// The blur's planes at their pixels (x, y) → p = y·stride + radius + x, and the G-buffer's row.
struct BlurFill {
  const GBuffer* g;
  float tolerance;
  float *depth, *invTol, *nx, *ny, *nz, *valid;
  float* const* signalPlanes;  // 3 per signal
  const std::vector<glm::vec3>* const* sources;
  size_t signals;
};

// The planes of pixels x0 … x0 + 7 of row y, as the fill's scalar loop writes them (a pixel without a surface: depth 1,
// the rest 0; else the G-buffer's values, invTol = 1 / (τ·d) with the same two operations): selects, no branch.
__attribute__((target("avx2"))) void fillEightAvx2(const BlurFill& f, int x0, int y, size_t p) {
  const GBuffer& g = *f.g;
  const size_t gi = g.index(x0, y);
  uint64_t bytes;
  std::memcpy(&bytes, &g.valid[gi], 8);
  const __m256 m = _mm256_castsi256_ps(_mm256_cmpgt_epi32(
      _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(static_cast<long long>(bytes))), _mm256_setzero_si256()));
  const __m256 one = _mm256_set1_ps(1.0f);
  const __m256 d = _mm256_loadu_ps(&g.depth[gi]);
  _mm256_storeu_ps(f.valid + p, _mm256_and_ps(one, m));
  _mm256_storeu_ps(f.depth + p, _mm256_blendv_ps(one, d, m));
  _mm256_storeu_ps(f.invTol + p, _mm256_and_ps(_mm256_div_ps(one, _mm256_mul_ps(_mm256_set1_ps(f.tolerance), d)), m));
  __m256 x, yy, z;
  deinterleave3(&g.nWorld[gi].x, x, yy, z);
  _mm256_storeu_ps(f.nx + p, _mm256_and_ps(x, m));
  _mm256_storeu_ps(f.ny + p, _mm256_and_ps(yy, m));
  _mm256_storeu_ps(f.nz + p, _mm256_and_ps(z, m));
  for (size_t s = 0; s < f.signals; ++s) {
    deinterleave3(&(*f.sources[s])[gi].x, x, yy, z);
    _mm256_storeu_ps(f.signalPlanes[s * 3] + p, _mm256_and_ps(x, m));
    _mm256_storeu_ps(f.signalPlanes[s * 3 + 1] + p, _mm256_and_ps(yy, m));
    _mm256_storeu_ps(f.signalPlanes[s * 3 + 2] + p, _mm256_and_ps(z, m));
  }
}

// The blurred planes of pixels x0 … x0 + 7 of row y into the destinations (glm::vec3 each).
__attribute__((target("avx2"))) void writeEightAvx2(const float* const* planes, size_t signals,
                                                    const std::vector<std::vector<glm::vec3>*>& destinations, size_t gi,
                                                    size_t p) {
  for (size_t s = 0; s < signals; ++s)
    interleave3(_mm256_loadu_ps(planes[s * 3] + p), _mm256_loadu_ps(planes[s * 3 + 1] + p),
                _mm256_loadu_ps(planes[s * 3 + 2] + p), &(*destinations[s])[gi].x);
}

}  // namespace

std::string blurSizeProblem(int size) {
  if (size >= 1 && size <= kMaxBlurSize && size % 2 == 1) return "";
  return "must be odd and in [1, " + std::to_string(kMaxBlurSize) + "]";
}

namespace {

// The blur of sources[s] written to destinations[s] (resized to the G-buffer; it may be the source itself): the
// source is read once into the planes, so blurring into another vector needs no copy of it first.
void blurInto(const GBuffer& g, const BlurOptions& o, const std::vector<const std::vector<glm::vec3>*>& sources,
              const std::vector<std::vector<glm::vec3>*>& destinations) {
  const size_t n = g.pixelCount();
  if (!o.enabled) {
    for (size_t s = 0; s < sources.size(); ++s)
      if (destinations[s] != sources[s]) *destinations[s] = *sources[s];
    return;
  }
  if (const std::string problem = blurSizeProblem(o.size); !problem.empty()) throw Error("blurSize " + problem);
  if (!(o.depthTolerance > 0.0f)) throw Error("blurDepthTolerance must be a finite number > 0");
  const int radius = o.size / 2;
  const float sigma = std::max(0.5f, static_cast<float>(o.size - 1) / 4.0f);
  std::vector<float> spatial(2 * radius + 1);
  for (int k = -radius; k <= radius; ++k)
    spatial[k + radius] = std::exp(-static_cast<float>(k * k) / (2.0f * sigma * sigma));
  const bool integral =
      std::floor(o.normalExponent) == o.normalExponent && o.normalExponent >= 0.0f && o.normalExponent <= 64.0f;
  const int iexp = integral ? static_cast<int>(o.normalExponent) : 0;
  const int W = g.width, H = g.height;
  const size_t nsig = sources.size();
  const size_t nch = nsig * 3;

  // Structure of arrays with `radius` invalid pixels of padding on each side of every row, so the tap loops
  // run over x without bounds tests (and vectorize): the row stride is W + 2·radius.
  const int stride = W + 2 * radius;
  // kBlurLanes floats of slack after the last row: the last vector of a row may read past it (never written).
  const size_t padded = static_cast<size_t>(stride) * H + kBlurLanes;
  // The planes are allocated uninitialised and every element is written once by the parallel fill below (the
  // image, the padding and the slack), so neither a serial zero-fill nor the first touch of the pages holds up
  // the other threads. Pixels without a surface and the padding: depth 1, normal 0, valid 0, signals 0.
  auto plane = [padded] { return std::unique_ptr<float[]>(new float[padded]); };
  const std::unique_ptr<float[]> depth = plane(), nx = plane(), ny = plane(), nz = plane(), valid = plane(),
                                 invTol = plane();
  std::vector<std::unique_ptr<float[]>> planeA(nch), planeB(nch);
  for (size_t ch = 0; ch < nch; ++ch) {
    planeA[ch] = plane();
    planeB[ch] = plane();
  }
  // The image pixels of planeB are all written by the first pass (or the 2-D filter) before they are read, so
  // only its padding and slack are filled here.
  auto setEmptyGeometry = [&](size_t pi) {
    depth[pi] = 1.0f;
    invTol[pi] = nx[pi] = ny[pi] = nz[pi] = valid[pi] = 0.0f;
  };
  auto setEmpty = [&](size_t pi) {
    setEmptyGeometry(pi);
    for (size_t ch = 0; ch < nch; ++ch) planeA[ch][pi] = planeB[ch][pi] = 0.0f;
  };
  for (size_t pi = static_cast<size_t>(stride) * H; pi < padded; ++pi) setEmpty(pi);
  const bool avx2 = cpuHasAvx2();
  std::vector<float*> planeAPointers(nch);
  for (size_t ch = 0; ch < nch; ++ch) planeAPointers[ch] = planeA[ch].get();
  const BlurFill fill{&g,       o.depthTolerance, depth.get(),           invTol.get(),   nx.get(), ny.get(),
                      nz.get(), valid.get(),      planeAPointers.data(), sources.data(), nsig};
  parallelForChunks(H, 16, [&](int64_t y0, int64_t y1) {
    for (int y = static_cast<int>(y0); y < y1; ++y) {
      const size_t row = static_cast<size_t>(y) * stride;
      for (int i = 0; i < radius; ++i) {
        setEmpty(row + i);
        setEmpty(row + radius + W + i);
      }
      int x = 0;
      if (avx2)  // eight pixels at a time where the row has them, the rest one by one
        for (; x + 8 <= W; x += 8) fillEightAvx2(fill, x, y, row + x + radius);
      for (; x < W; ++x) {
        const size_t gi = g.index(x, y), pi = row + x + radius;
        if (!g.valid[gi]) {
          setEmptyGeometry(pi);
          for (size_t ch = 0; ch < nch; ++ch) planeA[ch][pi] = 0.0f;
          continue;
        }
        valid[pi] = 1.0f;
        depth[pi] = g.depth[gi];
        invTol[pi] = 1.0f / (o.depthTolerance * g.depth[gi]);
        nx[pi] = g.nWorld[gi].x;
        ny[pi] = g.nWorld[gi].y;
        nz[pi] = g.nWorld[gi].z;
        for (size_t s = 0; s < nsig; ++s)
          for (int c = 0; c < 3; ++c) planeA[s * 3 + c][pi] = (*sources[s])[gi][c];
      }
    }
  });

  // One separable pass: dst(p) = Σ_k w(p, p + k·step) src(p + k·step) / Σ_k w, taps k = −r … r in order.
  BlurPlanes planes{depth.get(), invTol.get(), nx.get(), ny.get(),       nz.get(), valid.get(), W,
                    H,           stride,       radius,   spatial.data(), integral, iexp,        o.normalExponent};
  auto pass = [&](const std::vector<std::unique_ptr<float[]>>& src, std::vector<std::unique_ptr<float[]>>& dst,
                  bool vertical) {
    std::vector<const float*> srcPlanes(nch);
    std::vector<float*> dstPlanes(nch);
    for (size_t ch = 0; ch < nch; ++ch) {
      srcPlanes[ch] = src[ch].get();
      dstPlanes[ch] = dst[ch].get();
    }
    parallelForChunks(H, 4, [&](int64_t y0, int64_t y1) {
      for (size_t ch0 = 0; ch0 < nch; ch0 += kMaxBlurChannels)  // more signals: the same weights again per group
        blurRows(planes, srcPlanes.data() + ch0, dstPlanes.data() + ch0,
                 static_cast<int>(std::min<size_t>(kMaxBlurChannels, nch - ch0)), vertical, static_cast<int>(y0),
                 static_cast<int>(y1));
    });
  };

  if (o.separable) {
    pass(planeA, planeB, false);
    pass(planeB, planeA, true);
  } else {
    // The full size × size filter (for comparison): the same weight with the product of the 1-D Gaussians.
    parallelForChunks(H, 4, [&](int64_t y0, int64_t y1) {
      for (int y = static_cast<int>(y0); y < y1; ++y)
        for (int x = 0; x < W; ++x) {
          const size_t pi = static_cast<size_t>(y) * stride + x + radius;
          for (size_t ch = 0; ch < nch; ++ch) planeB[ch][pi] = 0.0f;
          if (valid[pi] == 0.0f) continue;
          std::vector<float> acc(nch, 0.0f);
          float wsum = 0.0f;
          for (int b = -radius; b <= radius; ++b) {
            if (y + b < 0 || y + b >= H) continue;
            for (int a = -radius; a <= radius; ++a) {
              const size_t qi = pi + static_cast<ptrdiff_t>(b) * stride + a;
              const float w =
                  blurTapWeight(spatial[a + radius] * spatial[b + radius], depth[pi], depth[qi], invTol[pi], nx[pi],
                                ny[pi], nz[pi], nx[qi], ny[qi], nz[qi], valid[qi], integral, iexp, o.normalExponent);
              wsum += w;
              for (size_t ch = 0; ch < nch; ++ch) acc[ch] += w * planeA[ch][qi];
            }
          }
          if (wsum > 0.0f)
            for (size_t ch = 0; ch < nch; ++ch) planeB[ch][pi] = acc[ch] / wsum;
        }
    });
    std::swap(planeA, planeB);
  }
  for (std::vector<glm::vec3>* d : destinations) d->resize(n);
  std::vector<const float*> result(nch);
  for (size_t ch = 0; ch < nch; ++ch) result[ch] = planeA[ch].get();
  parallelForChunks(H, 16, [&](int64_t y0, int64_t y1) {
    for (int y = static_cast<int>(y0); y < y1; ++y) {
      int x = 0;
      if (avx2)
        for (; x + 8 <= W; x += 8)
          writeEightAvx2(result.data(), nsig, destinations, g.index(x, y),
                         static_cast<size_t>(y) * stride + x + radius);
      for (; x < W; ++x) {
        const size_t gi = g.index(x, y), pi = static_cast<size_t>(y) * stride + x + radius;
        for (size_t s = 0; s < nsig; ++s)
          (*destinations[s])[gi] = glm::vec3(planeA[s * 3][pi], planeA[s * 3 + 1][pi], planeA[s * 3 + 2][pi]);
      }
    }
  });
}

}  // namespace

void edgeAwareBlur(const GBuffer& g, const BlurOptions& o, std::vector<std::vector<glm::vec3>*> signals) {
  blurInto(g, o, std::vector<const std::vector<glm::vec3>*>(signals.begin(), signals.end()), signals);
}

EstimateFrame postProcess(const IndirectBuffer& ind, const GBuffer& g, const BlurOptions& o, bool withNoVis) {
  if (withNoVis && ind.irradianceNoVis.size() != ind.irradiance.size())
    throw Error(
        "postProcess: the indirect buffer holds no irradiance without visibility (it was estimated with "
        "withNoVis = false); post-process it with withNoVis = false");
  EstimateFrame f;
  f.indirectRaw = upsampleIndirect(ind, ind.irradiance, g);
  if (withNoVis) {
    f.indirectNoVis = upsampleIndirect(ind, ind.irradianceNoVis, g);  // blurred in place
    blurInto(g, o, {&f.indirectRaw, &f.indirectNoVis}, {&f.indirect, &f.indirectNoVis});
  } else {
    blurInto(g, o, {&f.indirectRaw}, {&f.indirect});
    f.indirectNoVis = f.indirect;  // a copy (one memmove) costs less than a second strided write of the planes
  }
  return f;
}

Image composeEstimateImage(const GBuffer& g, const EstimateFrame& frame, const std::vector<glm::vec3>& direct) {
  namespace ch = channels;
  std::vector<std::string> names;
  for (const std::string& base : {ch::kIndirect, ch::kIndirectNoVis, ch::kIndirectRaw, ch::kVisibility,
                                  ch::kRadianceIndirect, ch::kDirect, ch::kRadianceDirect, ch::kFinal})
    for (const std::string& c : ch::rgb(base)) names.push_back(c);
  names.push_back(ch::kMask);
  Image img(g.width, g.height, names);
  const size_t n = g.pixelCount();
  const bool hasDirect = direct.size() == n;
  const int nc = img.channelCount();
  for (size_t i = 0; i < n; ++i) {
    float* px = &img.pixels[i * nc];
    const glm::vec3 e = frame.indirect[i], en = frame.indirectNoVis[i], er = frame.indirectRaw[i];
    const glm::vec3 ed = hasDirect ? direct[i] : glm::vec3(0.0f);
    const LightingChannels l = lightingChannels(g.valid[i] ? g.albedo[i] : glm::vec3(0.0f), e, en, ed);
    const glm::vec3 vals[8] = {e, en, er, l.visibility, l.radianceIndirect, ed, l.radianceDirect, l.final};
    for (int k = 0; k < 8; ++k)
      for (int c = 0; c < 3; ++c) px[k * 3 + c] = vals[k][c];
    px[24] = g.valid[i] ? 1.0f : 0.0f;
  }
  return img;
}

void appendLayers(Image& img, const std::vector<ImageLayer>& layers) {
  std::vector<std::string> names = img.channels;
  for (const ImageLayer& l : layers) {
    if (!l.rgb == !l.scalar) throw Error("layer " + l.name + ": give exactly one of rgb and scalar");
    if (l.rgb)
      for (const std::string& c : channels::rgb(l.name)) names.push_back(c);
    else
      names.push_back(l.name);
  }
  Image out(img.width, img.height, names);
  out.strings = img.strings;
  out.matrices = img.matrices;
  out.encoding = img.encoding;
  const size_t n = static_cast<size_t>(img.width) * img.height, oldC = img.channels.size(), nc = names.size();
  for (size_t p = 0; p < n; ++p) {
    float* px = &out.pixels[p * nc];
    std::memcpy(px, &img.pixels[p * oldC], oldC * sizeof(float));
    size_t c = oldC;
    for (const ImageLayer& l : layers) {
      if (l.scalar) {
        px[c++] = p < l.scalar->size() ? (*l.scalar)[p] : 0.0f;
        continue;
      }
      const glm::vec3 v = p < l.rgb->size() ? (*l.rgb)[p] : glm::vec3(0.0f);
      for (int k = 0; k < 3; ++k) px[c++] = v[k];
    }
  }
  img = std::move(out);
}

void appendLightLayers(Image& img, const GBuffer& g, size_t lightIndex, const EstimateFrame& frame,
                       const std::vector<glm::vec3>& direct) {
  namespace ch = channels;
  const size_t n = g.pixelCount();
  std::vector<glm::vec3> ed(n, glm::vec3(0.0f)), v(n), li(n), ld(n), fin(n);
  for (size_t i = 0; i < n; ++i) {
    if (direct.size() == n) ed[i] = direct[i];
    const LightingChannels l =
        lightingChannels(g.valid[i] ? g.albedo[i] : glm::vec3(0.0f), frame.indirect[i], frame.indirectNoVis[i], ed[i]);
    v[i] = l.visibility;
    li[i] = l.radianceIndirect;
    ld[i] = l.radianceDirect;
    fin[i] = l.final;
  }
  auto layer = [&](const std::string& base, const std::vector<glm::vec3>& v) {
    return ImageLayer{ch::perLight(lightIndex, base), &v, nullptr};
  };
  appendLayers(img, {layer(ch::kIndirect, frame.indirect), layer(ch::kIndirectNoVis, frame.indirectNoVis),
                     layer(ch::kVisibility, v), layer(ch::kDirect, ed), layer(ch::kRadianceIndirect, li),
                     layer(ch::kRadianceDirect, ld), layer(ch::kFinal, fin)});
}

}  // namespace rsmref
