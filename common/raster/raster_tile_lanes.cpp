#include "common/raster/raster_tile_lanes.h"

#include <cstddef>
#include <limits>

#include <emmintrin.h>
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

bool rasterizeBoxFourWide(const SetupTri& t, int xs, int xe, int ys, int ye, float* depth, const SetupTri** winner,
                          int rowStride, int x0, int y0) {
  const int64_t sx = int64_t(xs) * kSubPixel + kHalfPixel, sy = int64_t(ys) * kSubPixel + kHalfPixel;
  const int64_t nx = xe - xs, ny = ye - ys;
  int64_t e[3], stepX[3], stepY[3];
  for (int i = 0; i < 3; ++i) {
    e[i] = int64_t(t.a[i]) * sx + int64_t(t.b[i]) * sy + t.c[i];
    stepX[i] = int64_t(t.a[i]) * kSubPixel;
    stepY[i] = int64_t(t.b[i]) * kSubPixel;
    const int64_t right = e[i] + stepX[i] * nx;
    if (!fitsInt32(e[i]) || !fitsInt32(right) || !fitsInt32(e[i] + stepY[i] * ny) || !fitsInt32(right + stepY[i] * ny))
      return false;
  }
  __m128i R0 = lanesOf(e[0], stepX[0]), R1 = lanesOf(e[1], stepX[1]), R2 = lanesOf(e[2], stepX[2]);
  const __m128i S0 = splat(stepX[0] * 4), S1 = splat(stepX[1] * 4), S2 = splat(stepX[2] * 4);
  const __m128i B0 = splat(stepY[0]), B1 = splat(stepY[1]), B2 = splat(stepY[2]);
  const __m128i laneIndex = _mm_setr_epi32(0, 1, 2, 3), four = _mm_set1_epi32(4);
  const __m128i dx0 = _mm_add_epi32(_mm_set1_epi32(xs - t.px0), laneIndex);
  const __m128 kDx = _mm_set1_ps(t.keyDx);
  const __m128i self = _mm_set1_epi64x(static_cast<long long>(reinterpret_cast<intptr_t>(&t)));
  for (int y = ys; y <= ye; ++y) {
    const __m128 kRow = _mm_set1_ps(t.key0 + t.keyDy * static_cast<float>(y - t.py0));
    float* d = depth + static_cast<ptrdiff_t>(y - y0) * rowStride;
    const SetupTri** wn = winner + static_cast<ptrdiff_t>(y - y0) * rowStride;
    __m128i E0 = R0, E1 = R1, E2 = R2, dx = dx0;
    for (int x = xs; x <= xe; x += 4) {
      const __m128i inside = _mm_andnot_si128(_mm_srai_epi32(_mm_or_si128(_mm_or_si128(E0, E1), E2), 31),
                                              _mm_cmpgt_epi32(_mm_set1_epi32(xe - x + 1), laneIndex));
      const __m128 key = _mm_add_ps(kRow, _mm_mul_ps(kDx, _mm_cvtepi32_ps(dx)));
      depthTest4(inside, key, d + (x - x0), wn + (x - x0), self);
      E0 = _mm_add_epi32(E0, S0);
      E1 = _mm_add_epi32(E1, S1);
      E2 = _mm_add_epi32(E2, S2);
      dx = _mm_add_epi32(dx, four);
    }
    R0 = _mm_add_epi32(R0, B0);
    R1 = _mm_add_epi32(R1, B1);
    R2 = _mm_add_epi32(R2, B2);
  }
  return true;
}

}  // namespace rsmref::raster
