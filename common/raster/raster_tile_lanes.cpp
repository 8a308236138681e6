#include "common/raster/raster_tile_lanes.h"

#include <algorithm>
#include <cstddef>
#include <limits>

#include <emmintrin.h>
#include <immintrin.h>
#include <xmmintrin.h>

namespace rsmref::raster {
namespace {

inline bool fitsInt32(int64_t v) {
  return v >= std::numeric_limits<int32_t>::min() && v <= std::numeric_limits<int32_t>::max();
}

inline __m128i lanesOf(int64_t v, int64_t step) {  // v + k·step modulo 2^32
  const uint32_t v32 = static_cast<uint32_t>(v), s32 = static_cast<uint32_t>(step);
  return _mm_setr_epi32(static_cast<int32_t>(v32), static_cast<int32_t>(v32 + s32),
                        static_cast<int32_t>(v32 + 2u * s32), static_cast<int32_t>(v32 + 3u * s32));
}
inline __m128i splat(int64_t v) { return _mm_set1_epi32(static_cast<int32_t>(static_cast<uint32_t>(v))); }

// The depth test and write of four pixels d[0..3], wn[0..3] where inside: key < old.
inline void depthTest4(__m128i inside, __m128 key, float* d, const SetupTri** wn, __m128i self) {
  const __m128 old = _mm_loadu_ps(d);
  const __m128 update = _mm_and_ps(_mm_cmplt_ps(key, old), _mm_castsi128_ps(inside));
  if (!_mm_movemask_ps(update)) return;
  _mm_storeu_ps(d, _mm_or_ps(_mm_and_ps(update, key), _mm_andnot_ps(update, old)));
  const __m128i u = _mm_castps_si128(update);
  const __m128i lo = _mm_unpacklo_epi32(u, u), hi = _mm_unpackhi_epi32(u, u);
  __m128i* w = reinterpret_cast<__m128i*>(wn);
  const __m128i w0 = _mm_loadu_si128(w), w1 = _mm_loadu_si128(w + 1);
  _mm_storeu_si128(w, _mm_or_si128(_mm_and_si128(lo, self), _mm_andnot_si128(lo, w0)));
  _mm_storeu_si128(w + 1, _mm_or_si128(_mm_and_si128(hi, self), _mm_andnot_si128(hi, w1)));
}

}  // namespace

SpanBounds makeSpanBounds(const int64_t e[3], const int64_t stepX[3], const int64_t stepY[3]) {
  // Edge i is ≥ 0 at box offset (k, dy) where e_i + stepX_i·k + stepY_i·dy ≥ 0, i.e. on the side of
  // k = q0_i + slope_i·dy (q0_i = −e_i / stepX_i, slope_i = −stepY_i / stepX_i) that stepX_i's sign gives: a
  // lower bound where stepX_i > 0, an upper one where it is < 0, none where it is 0 (a horizontal edge: the
  // loop's own test rejects its rows outside).
  SpanBounds s;
  for (int i = 0; i < 3; ++i) {
    s.loQ0[i] = -kNoBound;
    s.hiQ0[i] = kNoBound;
    s.loSlope[i] = s.hiSlope[i] = 0.0;
    if (stepX[i] == 0) continue;
    const double inv = 1.0 / static_cast<double>(stepX[i]);
    const double q0 = -static_cast<double>(e[i]) * inv, slope = -static_cast<double>(stepY[i]) * inv;
    (stepX[i] > 0 ? s.loQ0[i] : s.hiQ0[i]) = q0;
    (stepX[i] > 0 ? s.loSlope[i] : s.hiSlope[i]) = slope;
  }
  return s;
}

bool rowSpan(const SpanBounds& s, int dy, int last, int& k0, int& k1) {
  // |e_i| < 2^31 and |stepX_i| ≥ 256 (the box passed fitsInt32), so |q0_i|, |slope_i·dy| < 2^29 and the double
  // bounds are within 2^-20 of the exact ones: widening each by one pixel makes the span a superset of the row's
  // covered offsets.
  const double d = dy;
  const double lo =
      std::max({s.loQ0[0] + s.loSlope[0] * d, s.loQ0[1] + s.loSlope[1] * d, s.loQ0[2] + s.loSlope[2] * d, 1.0}) - 1.0;
  const double hi = std::min({s.hiQ0[0] + s.hiSlope[0] * d, s.hiQ0[1] + s.hiSlope[1] * d, s.hiQ0[2] + s.hiSlope[2] * d,
                              static_cast<double>(last) - 1.0}) +
                    1.0;
  if (!(lo <= hi)) return false;
  // 0 ≤ lo ≤ hi ≤ last: truncation is floor there; floor(lo) ≤ lo, and every integer ≤ hi is ≤ floor(hi).
  k0 = static_cast<int>(lo);
  k1 = static_cast<int>(hi);
  return true;
}

namespace {

// The edge-function lanes of one box (rasterizeBoxFourWide), and its loop over offsets [k0, k1] of row y (d, wn:
// the row's depth and winner entries at offset 0).
struct BoxLanes {
  __m128i R0, R1, R2;  // the three edge functions at (xs + lane, ys)
  __m128i S0, S1, S2;  // their steps per four pixels
  __m128i B0, B1, B2;  // and per row
  __m128i dx0;         // x − px0 per lane at xs
  __m128 kDx;
  __m128i self;
};

inline void boxRow(const SetupTri& t, const BoxLanes& L, __m128i E0, __m128i E1, __m128i E2, int y, int k0, int k1,
                   float* d, const SetupTri** wn) {
  const __m128i laneIndex = _mm_setr_epi32(0, 1, 2, 3), four = _mm_set1_epi32(4);
  const __m128 kRow = _mm_set1_ps(t.key0 + t.keyDy * static_cast<float>(y - t.py0));
  __m128i dx = _mm_add_epi32(L.dx0, _mm_set1_epi32(k0));
  for (int k = k0; k <= k1; k += 4) {
    const __m128i inside = _mm_andnot_si128(_mm_srai_epi32(_mm_or_si128(_mm_or_si128(E0, E1), E2), 31),
                                            _mm_cmpgt_epi32(_mm_set1_epi32(k1 - k + 1), laneIndex));
    const __m128 key = _mm_add_ps(kRow, _mm_mul_ps(L.kDx, _mm_cvtepi32_ps(dx)));
    depthTest4(inside, key, d + k, wn + k, L.self);
    E0 = _mm_add_epi32(E0, L.S0);
    E1 = _mm_add_epi32(E1, L.S1);
    E2 = _mm_add_epi32(E2, L.S2);
    dx = _mm_add_epi32(dx, four);
  }
}

// A box at most four pixels wide of a compact triangle (SetupTri::compact): one step per row, with no corner
// tests. Its edge functions fit in 32 bits without a check: with n = kCompactSpan, an edge's |A|, |B| < n·256,
// and every lane's pixel (the three past a row's end included) lies within (n + 3)·256 of the edge's vertices in
// x and y (the box holds only centres inside the vertices' span), so |E| < 2·n·(n + 3)·256² < 2^31.
void rasterizeNarrowBox(const SetupTri& t, int xs, int xe, int ys, int ye, float* depth, const SetupTri** winner,
                        int rowStride, int x0, int y0) {
  const int64_t sx = int64_t(xs) * kSubPixel + kHalfPixel, sy = int64_t(ys) * kSubPixel + kHalfPixel;
  const EdgeFunctions f = t.edges();
  BoxLanes L;
  L.R0 = lanesOf(int64_t(f.a[0]) * sx + int64_t(f.b[0]) * sy + f.c[0], int64_t(f.a[0]) * kSubPixel);
  L.R1 = lanesOf(int64_t(f.a[1]) * sx + int64_t(f.b[1]) * sy + f.c[1], int64_t(f.a[1]) * kSubPixel);
  L.R2 = lanesOf(int64_t(f.a[2]) * sx + int64_t(f.b[2]) * sy + f.c[2], int64_t(f.a[2]) * kSubPixel);
  L.B0 = splat(int64_t(f.b[0]) * kSubPixel);
  L.B1 = splat(int64_t(f.b[1]) * kSubPixel);
  L.B2 = splat(int64_t(f.b[2]) * kSubPixel);
  L.dx0 = _mm_add_epi32(_mm_set1_epi32(xs - t.px0), _mm_setr_epi32(0, 1, 2, 3));
  L.kDx = _mm_set1_ps(t.keyDx);
  L.self = _mm_set1_epi64x(static_cast<long long>(reinterpret_cast<intptr_t>(&t)));
  float* d = depth + static_cast<ptrdiff_t>(ys - y0) * rowStride + (xs - x0);
  const SetupTri** wn = winner + static_cast<ptrdiff_t>(ys - y0) * rowStride + (xs - x0);
  for (int y = ys; y <= ye; ++y, d += rowStride, wn += rowStride) {
    boxRow(t, L, L.R0, L.R1, L.R2, y, 0, xe - xs, d, wn);
    L.R0 = _mm_add_epi32(L.R0, L.B0);
    L.R1 = _mm_add_epi32(L.R1, L.B1);
    L.R2 = _mm_add_epi32(L.R2, L.B2);
  }
}

}  // namespace

bool rasterizeBoxFourWide(const SetupTri& t, int xs, int xe, int ys, int ye, float* depth, const SetupTri** winner,
                          int rowStride, int x0, int y0) {
  if (xe - xs < 4 && t.compact()) {
    rasterizeNarrowBox(t, xs, xe, ys, ye, depth, winner, rowStride, x0, y0);
    return true;
  }
  const int64_t sx = int64_t(xs) * kSubPixel + kHalfPixel, sy = int64_t(ys) * kSubPixel + kHalfPixel;
  const int64_t nx = xe - xs, ny = ye - ys;
  const EdgeFunctions f = t.edges();
  int64_t e[3], stepX[3], stepY[3];
  bool fits = true, allInside = true;
  for (int i = 0; i < 3; ++i) {
    e[i] = int64_t(f.a[i]) * sx + int64_t(f.b[i]) * sy + f.c[i];
    stepX[i] = int64_t(f.a[i]) * kSubPixel;
    stepY[i] = int64_t(f.b[i]) * kSubPixel;
    const int64_t corner[4] = {e[i], e[i] + stepX[i] * nx, e[i] + stepY[i] * ny, e[i] + stepX[i] * nx + stepY[i] * ny};
    // An affine function is ≥ 0 over the box where it is at the four corners, and < 0 where it is at all four.
    if (corner[0] < 0 && corner[1] < 0 && corner[2] < 0 && corner[3] < 0) return true;  // no pixel covered
    allInside = allInside && corner[0] >= 0 && corner[1] >= 0 && corner[2] >= 0 && corner[3] >= 0;
    for (int64_t c : corner) fits = fits && fitsInt32(c);
  }
  if (!fits && !allInside) return false;
  if (allInside)  // every pixel covered: zero edge lanes, whose signs pass the coverage test
    for (int i = 0; i < 3; ++i) e[i] = stepX[i] = stepY[i] = 0;
  BoxLanes L;
  L.R0 = lanesOf(e[0], stepX[0]);
  L.R1 = lanesOf(e[1], stepX[1]);
  L.R2 = lanesOf(e[2], stepX[2]);
  L.S0 = splat(stepX[0] * 4);
  L.S1 = splat(stepX[1] * 4);
  L.S2 = splat(stepX[2] * 4);
  L.B0 = splat(stepY[0]);
  L.B1 = splat(stepY[1]);
  L.B2 = splat(stepY[2]);
  L.dx0 = _mm_add_epi32(_mm_set1_epi32(xs - t.px0), _mm_setr_epi32(0, 1, 2, 3));
  L.kDx = _mm_set1_ps(t.keyDx);
  L.self = _mm_set1_epi64x(static_cast<long long>(reinterpret_cast<intptr_t>(&t)));
  float* d = depth + static_cast<ptrdiff_t>(ys - y0) * rowStride + (xs - x0);
  const SetupTri** wn = winner + static_cast<ptrdiff_t>(ys - y0) * rowStride + (xs - x0);
  if (nx + 1 < kMinSpanBoxWidth || allInside) {
    for (int y = ys; y <= ye; ++y, d += rowStride, wn += rowStride) {
      boxRow(t, L, L.R0, L.R1, L.R2, y, 0, static_cast<int>(nx), d, wn);
      L.R0 = _mm_add_epi32(L.R0, L.B0);
      L.R1 = _mm_add_epi32(L.R1, L.B1);
      L.R2 = _mm_add_epi32(L.R2, L.B2);
    }
    return true;
  }
  // A wide box: each row over its span, the lanes moved to the span's start (modulo 2^32, as the steps are).
  const SpanBounds bounds = makeSpanBounds(e, stepX, stepY);
  const uint32_t px0 = static_cast<uint32_t>(stepX[0]), px1 = static_cast<uint32_t>(stepX[1]),
                 px2 = static_cast<uint32_t>(stepX[2]);
  for (int y = ys; y <= ye; ++y, d += rowStride, wn += rowStride) {
    int k0, k1;
    if (rowSpan(bounds, y - ys, static_cast<int>(nx), k0, k1)) {
      const uint32_t k = static_cast<uint32_t>(k0);
      boxRow(t, L, _mm_add_epi32(L.R0, _mm_set1_epi32(static_cast<int32_t>(px0 * k))),
             _mm_add_epi32(L.R1, _mm_set1_epi32(static_cast<int32_t>(px1 * k))),
             _mm_add_epi32(L.R2, _mm_set1_epi32(static_cast<int32_t>(px2 * k))), y, k0, k1, d, wn);
    }
    L.R0 = _mm_add_epi32(L.R0, L.B0);
    L.R1 = _mm_add_epi32(L.R1, L.B1);
    L.R2 = _mm_add_epi32(L.R2, L.B2);
  }
  return true;
}

namespace {

// The edge functions at the centre of pixel (x0, y0) and their steps per pixel in x and y (exact in 64 bits).
struct EdgesAtCentre {
  int64_t e[3], stepX[3], stepY[3];
};
EdgesAtCentre edgesAtCentre(const EdgeFunctions& f, int x0, int y0) {
  const int64_t sx = int64_t(x0) * kSubPixel + kHalfPixel, sy = int64_t(y0) * kSubPixel + kHalfPixel;
  EdgesAtCentre c;
  for (int i = 0; i < 3; ++i) {
    c.e[i] = int64_t(f.a[i]) * sx + int64_t(f.b[i]) * sy + f.c[i];
    c.stepX[i] = int64_t(f.a[i]) * kSubPixel;
    c.stepY[i] = int64_t(f.b[i]) * kSubPixel;
  }
  return c;
}

}  // namespace

bool coversNoCentreCompact(const EdgeFunctions& f, int x0, int x1, int y0, int y1) {
  const EdgesAtCentre c = edgesAtCentre(f, x0, y0);
  const int64_t *e = c.e, *stepX = c.stepX, *stepY = c.stepY;
  const int last = x1 - x0;
  const bool spans = last + 1 >= kMinSpanBoxWidth;  // narrower rows cost fewer steps than their span
  SpanBounds bounds;
  if (spans) bounds = makeSpanBounds(e, stepX, stepY);
  const uint32_t px[3] = {static_cast<uint32_t>(stepX[0]), static_cast<uint32_t>(stepX[1]),
                          static_cast<uint32_t>(stepX[2])};
  __m128i R0 = lanesOf(e[0], stepX[0]), R1 = lanesOf(e[1], stepX[1]), R2 = lanesOf(e[2], stepX[2]);
  const __m128i S0 = splat(stepX[0] * 4), S1 = splat(stepX[1] * 4), S2 = splat(stepX[2] * 4);
  const __m128i B0 = splat(stepY[0]), B1 = splat(stepY[1]), B2 = splat(stepY[2]);
  const __m128i laneIndex = _mm_setr_epi32(0, 1, 2, 3);
  for (int dy = 0; dy <= y1 - y0; ++dy) {
    int k0 = 0, k1 = last;
    if (!spans || rowSpan(bounds, dy, last, k0, k1)) {
      const uint32_t k = static_cast<uint32_t>(k0);
      __m128i E0 = _mm_add_epi32(R0, _mm_set1_epi32(static_cast<int32_t>(px[0] * k)));
      __m128i E1 = _mm_add_epi32(R1, _mm_set1_epi32(static_cast<int32_t>(px[1] * k)));
      __m128i E2 = _mm_add_epi32(R2, _mm_set1_epi32(static_cast<int32_t>(px[2] * k)));
      for (int kk = k0; kk <= k1; kk += 4) {
        const __m128i inside = _mm_andnot_si128(_mm_or_si128(_mm_or_si128(E0, E1), E2),
                                                _mm_cmpgt_epi32(_mm_set1_epi32(k1 - kk + 1), laneIndex));
        if (_mm_movemask_ps(_mm_castsi128_ps(inside))) return false;
        E0 = _mm_add_epi32(E0, S0);
        E1 = _mm_add_epi32(E1, S1);
        E2 = _mm_add_epi32(E2, S2);
      }
    }
    R0 = _mm_add_epi32(R0, B0);
    R1 = _mm_add_epi32(R1, B1);
    R2 = _mm_add_epi32(R2, B2);
  }
  return true;
}

__attribute__((target("avx2"))) bool coversNoCentreCompactAvx2(const EdgeFunctions& f, int x0, int x1, int y0, int y1) {
  const EdgesAtCentre c = edgesAtCentre(f, x0, y0);
  const int64_t *e = c.e, *stepX = c.stepX, *stepY = c.stepY;
  const int last = x1 - x0;
  const bool spans = last + 1 >= kMinSpanBoxWidth;
  SpanBounds bounds;
  if (spans) bounds = makeSpanBounds(e, stepX, stepY);
  const __m256i laneIndex = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  __m256i R[3], S[3], B[3];
  uint32_t px[3];
  for (int i = 0; i < 3; ++i) {  // v + k·step modulo 2^32 in lane k, as lanesOf
    px[i] = static_cast<uint32_t>(stepX[i]);
    R[i] = _mm256_add_epi32(_mm256_set1_epi32(static_cast<int32_t>(static_cast<uint32_t>(e[i]))),
                            _mm256_mullo_epi32(laneIndex, _mm256_set1_epi32(static_cast<int32_t>(px[i]))));
    S[i] = _mm256_set1_epi32(static_cast<int32_t>(px[i] * 8u));
    B[i] = _mm256_set1_epi32(static_cast<int32_t>(static_cast<uint32_t>(stepY[i])));
  }
  for (int dy = 0; dy <= y1 - y0; ++dy) {
    int k0 = 0, k1 = last;
    if (!spans || rowSpan(bounds, dy, last, k0, k1)) {
      const uint32_t k = static_cast<uint32_t>(k0);
      __m256i E0 = _mm256_add_epi32(R[0], _mm256_set1_epi32(static_cast<int32_t>(px[0] * k)));
      __m256i E1 = _mm256_add_epi32(R[1], _mm256_set1_epi32(static_cast<int32_t>(px[1] * k)));
      __m256i E2 = _mm256_add_epi32(R[2], _mm256_set1_epi32(static_cast<int32_t>(px[2] * k)));
      for (int kk = k0; kk <= k1; kk += 8) {
        const __m256i inside = _mm256_andnot_si256(_mm256_or_si256(_mm256_or_si256(E0, E1), E2),
                                                   _mm256_cmpgt_epi32(_mm256_set1_epi32(k1 - kk + 1), laneIndex));
        if (_mm256_movemask_ps(_mm256_castsi256_ps(inside))) return false;
        E0 = _mm256_add_epi32(E0, S[0]);
        E1 = _mm256_add_epi32(E1, S[1]);
        E2 = _mm256_add_epi32(E2, S[2]);
      }
    }
    for (int i = 0; i < 3; ++i) R[i] = _mm256_add_epi32(R[i], B[i]);
  }
  return true;
}

namespace {

// The four records' field at byte offset off (a double, or a float widened exactly), one per lane.
__attribute__((target("avx2"))) inline __m256d gatherDouble(const SetupTri* const t[4], size_t off) {
  auto at = [&](int l) { return *reinterpret_cast<const double*>(reinterpret_cast<const char*>(t[l]) + off); };
  return _mm256_setr_pd(at(0), at(1), at(2), at(3));
}
__attribute__((target("avx2"))) inline __m256d gatherFloat(const SetupTri* const t[4], size_t off) {
  auto at = [&](int l) { return *reinterpret_cast<const float*>(reinterpret_cast<const char*>(t[l]) + off); };
  return _mm256_cvtps_pd(_mm_setr_ps(at(0), at(1), at(2), at(3)));
}

}  // namespace

__attribute__((target("avx2"))) int perspectiveBarycentric4Avx2(const SetupTri* const t[4], int x, int y,
                                                                glm::vec3 out[4]) {
  // perspectiveBarycentric's operations: sx = x·256 + 128 (exact), e_i = (−(uy_q − uy_p))·(sx − ux_p) +
  // (ux_q − ux_p)·(sy − uy_p), w_i = e_i·invW_i, sum = ((0 + w_0) + w_1) + w_2, b_i = float(w_i / sum).
  const __m256d sub = _mm256_set1_pd(static_cast<double>(kSubPixel)), half = _mm256_set1_pd(kHalfPixel);
  const __m256d sx = _mm256_add_pd(
      _mm256_mul_pd(_mm256_cvtepi32_pd(_mm_add_epi32(_mm_set1_epi32(x), _mm_setr_epi32(0, 1, 2, 3))), sub), half);
  const __m256d sy = _mm256_set1_pd(double(y) * kSubPixel + kHalfPixel), sign = _mm256_set1_pd(-0.0);
  __m256d ux[3], uy[3], w[3];
  for (int i = 0; i < 3; ++i) {
    ux[i] = gatherDouble(t, offsetof(SetupTri, ux) + i * sizeof(double));
    uy[i] = gatherDouble(t, offsetof(SetupTri, uy) + i * sizeof(double));
  }
  __m256d sum = _mm256_setzero_pd();
  for (int i = 0; i < 3; ++i) {
    const int p = (i + 1) % 3, q = (i + 2) % 3;
    const __m256d e =
        _mm256_add_pd(_mm256_mul_pd(_mm256_xor_pd(_mm256_sub_pd(uy[q], uy[p]), sign), _mm256_sub_pd(sx, ux[p])),
                      _mm256_mul_pd(_mm256_sub_pd(ux[q], ux[p]), _mm256_sub_pd(sy, uy[p])));
    w[i] = _mm256_mul_pd(e, gatherFloat(t, offsetof(SetupTri, invW) + i * sizeof(float)));
    sum = _mm256_add_pd(sum, w[i]);
  }
  // fabs(sum) > 0 and finite; NaN fails both.
  const __m256d magnitude = _mm256_andnot_pd(sign, sum);
  const __m256d usable =
      _mm256_and_pd(_mm256_cmp_pd(magnitude, _mm256_setzero_pd(), _CMP_GT_OQ),
                    _mm256_cmp_pd(magnitude, _mm256_set1_pd(std::numeric_limits<double>::infinity()), _CMP_LT_OQ));
  int undecided = ~_mm256_movemask_pd(usable) & 15;
  alignas(16) float b[3][4];
  for (int i = 0; i < 3; ++i) _mm_store_ps(b[i], _mm256_cvtpd_ps(_mm256_div_pd(w[i], sum)));
  for (int l = 0; l < 4; ++l) {
    if (t[l]->clipped()) undecided |= 1 << l;
    // order is {0, 1, 2} or {0, 2, 1} (setupTriangle): b[order[i]] = w_i / sum.
    const bool inOrder = !t[l]->swapped();
    out[l] = glm::vec3(b[0][l], inOrder ? b[1][l] : b[2][l], inOrder ? b[2][l] : b[1][l]);
  }
  return undecided;
}

}  // namespace rsmref::raster
