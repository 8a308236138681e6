#include "common/raster/raster_setup_lanes.h"

#include <cstddef>

#include <emmintrin.h>
#include <immintrin.h>
#include <xmmintrin.h>

namespace rsmref::raster {
namespace {

inline __m128i min32(__m128i a, __m128i b) {
  const __m128i gt = _mm_cmpgt_epi32(a, b);
  return _mm_or_si128(_mm_and_si128(gt, b), _mm_andnot_si128(gt, a));
}
inline __m128i max32(__m128i a, __m128i b) {
  const __m128i gt = _mm_cmpgt_epi32(a, b);
  return _mm_or_si128(_mm_and_si128(gt, a), _mm_andnot_si128(gt, b));
}

// transformVertex's operations for four vertices, one per SSE lane: the clip coordinates, outcodeOf's finiteness
// test and six plane tests, viewCodeOf's four sides, and snapVertex's results (meaningful in lanes with w > 0).
struct VertexLanes {
  __m128 x, y, z, w;
  __m128 finite;
  __m128 outside[kPlaneCount];  // outcode bit q: near, far, then the guard band's left, right, bottom, top
  __m128 side[4];               // view-code bit q: kViewLeft, kViewRight, kViewBottom, kViewTop
  alignas(16) int32_t fx[4], fy[4];
  alignas(16) double ux[4], uy[4];
  alignas(16) float invW[4], key[4];
};

// snapVertex for lanes 2h and 2h + 1, in double precision.
inline void snapLanePair(VertexLanes& v, int h, const Context& ctx) {
  const __m128d oneD = _mm_set1_pd(1.0), signD = _mm_set1_pd(-0.0);
  const __m128d hw = _mm_set1_pd(ctx.halfWidthFixed), hh = _mm_set1_pd(ctx.halfHeightFixed);
  const __m128 x = v.x, y = v.y, z = v.z, w = v.w;
  const __m128d xd = _mm_cvtps_pd(h ? _mm_movehl_ps(x, x) : x), yd = _mm_cvtps_pd(h ? _mm_movehl_ps(y, y) : y);
  const __m128d zd = _mm_cvtps_pd(h ? _mm_movehl_ps(z, z) : z), wd = _mm_cvtps_pd(h ? _mm_movehl_ps(w, w) : w);
  const __m128d iw = _mm_div_pd(oneD, wd);
  const __m128d u = _mm_mul_pd(_mm_add_pd(_mm_mul_pd(xd, iw), oneD), hw);
  const __m128d vv = _mm_mul_pd(_mm_sub_pd(oneD, _mm_mul_pd(yd, iw)), hh);
  _mm_store_pd(&v.ux[2 * h], u);
  _mm_store_pd(&v.uy[2 * h], vv);
  _mm_storel_epi64(reinterpret_cast<__m128i*>(&v.fx[2 * h]), _mm_cvtpd_epi32(u));
  _mm_storel_epi64(reinterpret_cast<__m128i*>(&v.fy[2 * h]), _mm_cvtpd_epi32(vv));
  _mm_storel_pi(reinterpret_cast<__m64*>(&v.invW[2 * h]), _mm_cvtpd_ps(iw));
  _mm_storel_pi(reinterpret_cast<__m64*>(&v.key[2 * h]),
                _mm_cvtpd_ps(ctx.perspective ? _mm_xor_pd(iw, signD) : _mm_mul_pd(zd, iw)));
}

inline void transformLanes(const glm::vec3* const p[4], const glm::mat4& m, const Context& ctx, VertexLanes& v) {
  const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f), sign = _mm_set1_ps(-0.0f);
  const __m128 px = _mm_setr_ps(p[0]->x, p[1]->x, p[2]->x, p[3]->x);
  const __m128 py = _mm_setr_ps(p[0]->y, p[1]->y, p[2]->y, p[3]->y);
  const __m128 pz = _mm_setr_ps(p[0]->z, p[1]->z, p[2]->z, p[3]->z);
  auto row = [&](int r) {
    return _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(m[0][r]), px), _mm_mul_ps(_mm_set1_ps(m[1][r]), py)),
                      _mm_add_ps(_mm_mul_ps(_mm_set1_ps(m[2][r]), pz), _mm_mul_ps(_mm_set1_ps(m[3][r]), one)));
  };
  const __m128 x = v.x = row(0), y = v.y = row(1), z = v.z = row(2), w = v.w = row(3);
  // outcodeOf: finite (x + y + z + w, left to right), then the six planes.
  const __m128 sum = _mm_add_ps(_mm_add_ps(_mm_add_ps(x, y), z), w);
  v.finite = _mm_cmpeq_ps(_mm_sub_ps(sum, sum), zero);
  const __m128 gxw = _mm_mul_ps(_mm_set1_ps(ctx.guardX), w), gyw = _mm_mul_ps(_mm_set1_ps(ctx.guardY), w);
  v.outside[0] = _mm_cmplt_ps(_mm_add_ps(z, w), zero);
  v.outside[1] = _mm_cmplt_ps(_mm_sub_ps(w, z), zero);
  v.outside[2] = _mm_cmplt_ps(_mm_add_ps(x, gxw), zero);
  v.outside[3] = _mm_cmplt_ps(_mm_sub_ps(gxw, x), zero);
  v.outside[4] = _mm_cmplt_ps(_mm_add_ps(y, gyw), zero);
  v.outside[5] = _mm_cmplt_ps(_mm_sub_ps(gyw, y), zero);
  // viewCodeOf
  const __m128 negW = _mm_xor_ps(w, sign);
  v.side[0] = _mm_cmplt_ps(x, negW);
  v.side[1] = _mm_cmpgt_ps(x, w);
  v.side[2] = _mm_cmplt_ps(y, negW);
  v.side[3] = _mm_cmpgt_ps(y, w);
  snapLanePair(v, 0, ctx);
  snapLanePair(v, 1, ctx);
}

inline void snappedLane(const VertexLanes& v, int lane, Snapped& s) {
  s.fx = v.fx[lane];
  s.fy = v.fy[lane];
  s.ux = v.ux[lane];
  s.uy = v.uy[lane];
  s.invW = v.invW[lane];
  s.key = v.key[lane];
}

// pixelBox(...) for four triangles (snapped vertex k of lane l in lane l of fx[k], fy[k]) into box (Batch4::box);
// returns all ones in the lanes whose box holds no pixel centre.
inline __m128i boxes4(const __m128i fx[3], const __m128i fy[3], const Context& ctx, int32_t (&box)[4][4]) {
  const __m128i fx0 = fx[0], fx1 = fx[1], fx2 = fx[2], fy0 = fy[0], fy1 = fy[1], fy2 = fy[2];
  const __m128i half = _mm_set1_epi32(static_cast<int32_t>(kHalfPixel)), zeroI = _mm_setzero_si128();
  const __m128i minX = min32(min32(fx0, fx1), fx2), maxX = max32(max32(fx0, fx1), fx2);
  const __m128i minY = min32(min32(fy0, fy1), fy2), maxY = max32(max32(fy0, fy1), fy2);
  // ceilDiv(a, 256) = −floor(−a / 256) = −((−a) >> 8); floorDiv(a, 256) = a >> 8.
  const __m128i bx0 = max32(zeroI, _mm_sub_epi32(zeroI, _mm_srai_epi32(_mm_sub_epi32(half, minX), kSubPixelBits)));
  const __m128i bx1 = min32(_mm_set1_epi32(ctx.width - 1), _mm_srai_epi32(_mm_sub_epi32(maxX, half), kSubPixelBits));
  const __m128i by0 = max32(zeroI, _mm_sub_epi32(zeroI, _mm_srai_epi32(_mm_sub_epi32(half, minY), kSubPixelBits)));
  const __m128i by1 = min32(_mm_set1_epi32(ctx.height - 1), _mm_srai_epi32(_mm_sub_epi32(maxY, half), kSubPixelBits));
  _mm_store_si128(reinterpret_cast<__m128i*>(box[0]), bx0);
  _mm_store_si128(reinterpret_cast<__m128i*>(box[1]), bx1);
  _mm_store_si128(reinterpret_cast<__m128i*>(box[2]), by0);
  _mm_store_si128(reinterpret_cast<__m128i*>(box[3]), by1);
  return _mm_or_si128(_mm_cmpgt_epi32(bx0, bx1), _mm_cmpgt_epi32(by0, by1));
}

inline __m128 toFloat(__m128i v) { return _mm_cvtepi32_ps(v); }

// Lanes where the snapped area (v1 − v0) × (v2 − v0) is > 0 and == 0, exactly: in double (the coordinates are
// within ±2^24, so each product within ±2^49 and the difference within 53 bits).
inline void areaSigns(const __m128i fx[3], const __m128i fy[3], __m128& positive, __m128& zero) {
  __m128d pos[2], nil[2];
  for (int h = 0; h < 2; ++h) {
    auto half = [h](__m128i v) { return _mm_cvtepi32_pd(h ? _mm_shuffle_epi32(v, _MM_SHUFFLE(1, 0, 3, 2)) : v); };
    const __m128d x0 = half(fx[0]), x1 = half(fx[1]), x2 = half(fx[2]);
    const __m128d y0 = half(fy[0]), y1 = half(fy[1]), y2 = half(fy[2]);
    const __m128d area = _mm_sub_pd(_mm_mul_pd(_mm_sub_pd(x1, x0), _mm_sub_pd(y2, y0)),
                                    _mm_mul_pd(_mm_sub_pd(y1, y0), _mm_sub_pd(x2, x0)));
    pos[h] = _mm_cmpgt_pd(area, _mm_setzero_pd());
    nil[h] = _mm_cmpeq_pd(area, _mm_setzero_pd());
  }
  // Each double lane's all-ones or zero mask: its low 32 bits are the float lane's mask.
  positive = _mm_shuffle_ps(_mm_castpd_ps(pos[0]), _mm_castpd_ps(pos[1]), _MM_SHUFFLE(2, 0, 2, 0));
  zero = _mm_shuffle_ps(_mm_castpd_ps(nil[0]), _mm_castpd_ps(nil[1]), _MM_SHUFFLE(2, 0, 2, 0));
}

// Batch4::dropped for four lanes (snapped vertex k at fx[k], fy[k]; box as in Batch4). The coverage test is
// setupTriangle's (coversNoCentre): edge i of the triangle wound positive inside is ±(a'·(x − p_x) + b'·(y − p_y))
// for the edge p → q of the vertices in their given order (a' = p_y − q_y, b' = q_x − p_x), the sign that of the
// area (setupTriangle swaps two vertices where the area is negative, which reverses every edge); the centre is
// covered where each such E > 0, or E = 0 on a top-left edge (A > 0, or A = 0 and B > 0: topLeftBias). In a box of
// at most 2 × 2 pixels whose vertices span under 4 pixels each way (the box, clamped to the viewport, lies inside
// the vertices' span) every term is an integer under 2^20 in magnitude and the float arithmetic is exact. Lanes
// with larger boxes or spans (a long sliver whose clamped box is small) are not decided here: tested gets the
// lanes that were, and setupTriangle's own 64-bit test decides the others.
inline int dropsAtSetup4(const __m128i fx[3], const __m128i fy[3], const int32_t (&box)[4][4], int doubleSided,
                         const Context& ctx, int& tested) {
  __m128 positive, zeroArea;
  areaSigns(fx, fy, positive, zeroArea);
  const __m128 signMask = _mm_andnot_ps(positive, _mm_set1_ps(-0.0f));  // −0 where the edges are reversed
  const __m128 zero = _mm_setzero_ps();
  const __m128i bx0 = _mm_load_si128(reinterpret_cast<const __m128i*>(box[0]));
  const __m128i bx1 = _mm_load_si128(reinterpret_cast<const __m128i*>(box[1]));
  const __m128i by0 = _mm_load_si128(reinterpret_cast<const __m128i*>(box[2]));
  const __m128i by1 = _mm_load_si128(reinterpret_cast<const __m128i*>(box[3]));
  const __m128i one = _mm_set1_epi32(1);
  const __m128i small = _mm_andnot_si128(
      _mm_or_si128(_mm_cmpgt_epi32(_mm_sub_epi32(bx1, bx0), one), _mm_cmpgt_epi32(_mm_sub_epi32(by1, by0), one)),
      _mm_set1_epi32(-1));
  const __m128i spanLimit = _mm_set1_epi32(4 * kSubPixel);
  const __m128i spanX = _mm_sub_epi32(max32(max32(fx[0], fx[1]), fx[2]), min32(min32(fx[0], fx[1]), fx[2]));
  const __m128i spanY = _mm_sub_epi32(max32(max32(fy[0], fy[1]), fy[2]), min32(min32(fy[0], fy[1]), fy[2]));
  const __m128i decided =
      _mm_and_si128(small, _mm_and_si128(_mm_cmplt_epi32(spanX, spanLimit), _mm_cmplt_epi32(spanY, spanLimit)));
  auto centre = [](__m128i k) {  // k·256 + 128
    return _mm_add_epi32(_mm_slli_epi32(k, kSubPixelBits), _mm_set1_epi32(static_cast<int32_t>(kHalfPixel)));
  };
  const __m128i cx[2] = {centre(bx0), centre(bx1)}, cy[2] = {centre(by0), centre(by1)};
  __m128 covered[4];  // per corner (x index + 2·y index): every edge passes
  for (__m128& c : covered) c = _mm_castsi128_ps(_mm_set1_epi32(-1));
  for (int i = 0; i < 3; ++i) {
    const int p = (i + 1) % 3, q = (i + 2) % 3;
    const __m128 a = _mm_xor_ps(toFloat(_mm_sub_epi32(fy[p], fy[q])), signMask);
    const __m128 b = _mm_xor_ps(toFloat(_mm_sub_epi32(fx[q], fx[p])), signMask);
    const __m128 topLeft = _mm_or_ps(_mm_cmpgt_ps(a, zero), _mm_and_ps(_mm_cmpeq_ps(a, zero), _mm_cmpgt_ps(b, zero)));
    for (int cyi = 0; cyi < 2; ++cyi) {
      const __m128 dy = toFloat(_mm_sub_epi32(cy[cyi], fy[p]));
      for (int cxi = 0; cxi < 2; ++cxi) {
        const __m128 dx = toFloat(_mm_sub_epi32(cx[cxi], fx[p]));
        const __m128 e = _mm_add_ps(_mm_mul_ps(a, dx), _mm_mul_ps(b, dy));
        const __m128 pass = _mm_or_ps(_mm_cmpgt_ps(e, zero), _mm_and_ps(_mm_cmpeq_ps(e, zero), topLeft));
        covered[cxi + 2 * cyi] = _mm_and_ps(covered[cxi + 2 * cyi], pass);
      }
    }
  }
  const __m128 anyCovered = _mm_or_ps(_mm_or_ps(covered[0], covered[1]), _mm_or_ps(covered[2], covered[3]));
  const int uncovered = _mm_movemask_ps(_mm_andnot_ps(anyCovered, _mm_castsi128_ps(decided)));
  tested = _mm_movemask_ps(_mm_castsi128_ps(decided));
  const int back = _mm_movemask_ps(positive);
  return _mm_movemask_ps(zeroArea) | (ctx.cull ? back & ~doubleSided : 0) |
         (ctx.lanes ? uncovered & ~_mm_movemask_ps(zeroArea) : 0);
}

inline __m128i load4(const int32_t* p) { return _mm_load_si128(reinterpret_cast<const __m128i*>(p)); }

}  // namespace

void prefilter4(const Scene& scene, int64_t tri, const glm::mat4& m, const Context& ctx, int doubleSided, Batch4& out) {
  const uint32_t* idx = &scene.indices[static_cast<size_t>(tri) * 3];
  const __m128 zero = _mm_setzero_ps(), allOnes = _mm_castsi128_ps(_mm_set1_epi32(-1));
  __m128 inside = allOnes, left = allOnes, right = allOnes, bottom = allOnes, top = allOnes;
  VertexLanes v[3];
  for (int k = 0; k < 3; ++k) {
    const glm::vec3* p[4] = {&scene.positions[idx[k]], &scene.positions[idx[3 + k]], &scene.positions[idx[6 + k]],
                             &scene.positions[idx[9 + k]]};
    transformLanes(p, m, ctx, v[k]);
    const __m128* o = v[k].outside;
    const __m128 outside = _mm_or_ps(_mm_or_ps(_mm_or_ps(o[0], o[1]), _mm_or_ps(o[2], o[3])), _mm_or_ps(o[4], o[5]));
    inside = _mm_and_ps(inside, _mm_andnot_ps(outside, _mm_and_ps(v[k].finite, _mm_cmpgt_ps(v[k].w, zero))));
    left = _mm_and_ps(left, v[k].side[0]);
    right = _mm_and_ps(right, v[k].side[1]);
    bottom = _mm_and_ps(bottom, v[k].side[2]);
    top = _mm_and_ps(top, v[k].side[3]);
  }
  const __m128 viewSide = _mm_or_ps(_mm_or_ps(left, right), _mm_or_ps(bottom, top));
  const __m128i fxs[3] = {load4(v[0].fx), load4(v[1].fx), load4(v[2].fx)};
  const __m128i fys[3] = {load4(v[0].fy), load4(v[1].fy), load4(v[2].fy)};
  const __m128 empty = _mm_castsi128_ps(boxes4(fxs, fys, ctx, out.box));
  out.slow = _mm_movemask_ps(_mm_xor_ps(inside, allOnes));
  out.setup = _mm_movemask_ps(_mm_andnot_ps(_mm_or_ps(viewSide, empty), inside));
  out.centresTested = 0;
  out.dropped = out.setup ? out.setup & dropsAtSetup4(fxs, fys, out.box, doubleSided, ctx, out.centresTested) : 0;
  for (int lane = 0; lane < 4; ++lane)
    if (out.setup & (1 << lane))
      for (int k = 0; k < 3; ++k) snappedLane(v[k], lane, out.s[lane][k]);
}

// A ClipVertex's first 16 bytes as four 32-bit lanes: outcode | viewCode << 8 (and padding), padding, fx, fy.
static_assert(offsetof(ClipVertex, outcode) == 0 && offsetof(ClipVertex, viewCode) == 1);
static_assert(offsetof(ClipVertex, snapped) + offsetof(Snapped, fx) == 8 &&
              offsetof(ClipVertex, snapped) + offsetof(Snapped, fy) == 12);
inline __m128 clipVertexHead(const ClipVertex* v) { return _mm_loadu_ps(reinterpret_cast<const float*>(v)); }

void prefilterShared4(const Scene& scene, int64_t tri, const ClipVertex* vertices, const Context& ctx, int doubleSided,
                      Batch4& out) {
  const uint32_t* idx = &scene.indices[static_cast<size_t>(tri) * 3];
  const ClipVertex* v[4][3];
  for (int l = 0; l < 4; ++l)
    for (int k = 0; k < 3; ++k) v[l][k] = &vertices[idx[3 * l + k]];
  // Vertex k of the four triangles, transposed from their records' heads into lanes: codes, fx, fy per lane,
  // built in registers (scalar stores re-read as vectors would stall on store forwarding).
  __m128i codes[3], fx[3], fy[3];
  for (int k = 0; k < 3; ++k) {
    __m128 r0 = clipVertexHead(v[0][k]), r1 = clipVertexHead(v[1][k]), r2 = clipVertexHead(v[2][k]),
           r3 = clipVertexHead(v[3][k]);
    _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
    codes[k] = _mm_castps_si128(r0);
    fx[k] = _mm_castps_si128(r2);
    fy[k] = _mm_castps_si128(r3);
  }
  const __m128i zeroI = _mm_setzero_si128();
  const __m128i anyOut = _mm_and_si128(_mm_or_si128(_mm_or_si128(codes[0], codes[1]), codes[2]), _mm_set1_epi32(0xff));
  const __m128i allSide =
      _mm_and_si128(_mm_and_si128(_mm_and_si128(codes[0], codes[1]), codes[2]), _mm_set1_epi32(0xff00));
  const __m128i slowLanes = _mm_xor_si128(_mm_cmpeq_epi32(anyOut, zeroI), _mm_set1_epi32(-1));
  const int slow = _mm_movemask_ps(_mm_castsi128_ps(slowLanes));
  // fx, fy are meaningful only where every outcode is 0; the box test ignores the other lanes.
  for (int k = 0; k < 3; ++k) {
    fx[k] = _mm_andnot_si128(slowLanes, fx[k]);
    fy[k] = _mm_andnot_si128(slowLanes, fy[k]);
  }
  const int inside = ~slow & _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(allSide, zeroI))) & 15;
  out.slow = slow;
  out.setup = inside & ~_mm_movemask_ps(_mm_castsi128_ps(boxes4(fx, fy, ctx, out.box)));
  out.centresTested = 0;
  out.dropped = out.setup ? out.setup & dropsAtSetup4(fx, fy, out.box, doubleSided, ctx, out.centresTested) : 0;
  for (int l = 0; l < 4; ++l)
    if (out.setup & (1 << l))
      for (int k = 0; k < 3; ++k) out.s[l][k] = v[l][k]->snapped;
}

// prefilterShared4's operations for eight triangles in AVX2 lanes (prefilterShared8Avx2): the same integer and
// float operations per lane (AVX2's min/max of 32-bit integers are the SSE2 code's compare-and-select).
#define RSMREF_AVX2 __attribute__((target("avx2")))

namespace {

struct Boxes8 {
  __m256i x0, x1, y0, y1;
};

RSMREF_AVX2 inline Boxes8 boxes8(const __m256i fx[3], const __m256i fy[3], const Context& ctx, __m256i& empty) {
  const __m256i half = _mm256_set1_epi32(static_cast<int32_t>(kHalfPixel)), zeroI = _mm256_setzero_si256();
  const __m256i minX = _mm256_min_epi32(_mm256_min_epi32(fx[0], fx[1]), fx[2]);
  const __m256i maxX = _mm256_max_epi32(_mm256_max_epi32(fx[0], fx[1]), fx[2]);
  const __m256i minY = _mm256_min_epi32(_mm256_min_epi32(fy[0], fy[1]), fy[2]);
  const __m256i maxY = _mm256_max_epi32(_mm256_max_epi32(fy[0], fy[1]), fy[2]);
  Boxes8 b;
  b.x0 =
      _mm256_max_epi32(zeroI, _mm256_sub_epi32(zeroI, _mm256_srai_epi32(_mm256_sub_epi32(half, minX), kSubPixelBits)));
  b.x1 = _mm256_min_epi32(_mm256_set1_epi32(ctx.width - 1),
                          _mm256_srai_epi32(_mm256_sub_epi32(maxX, half), kSubPixelBits));
  b.y0 =
      _mm256_max_epi32(zeroI, _mm256_sub_epi32(zeroI, _mm256_srai_epi32(_mm256_sub_epi32(half, minY), kSubPixelBits)));
  b.y1 = _mm256_min_epi32(_mm256_set1_epi32(ctx.height - 1),
                          _mm256_srai_epi32(_mm256_sub_epi32(maxY, half), kSubPixelBits));
  empty = _mm256_or_si256(_mm256_cmpgt_epi32(b.x0, b.x1), _mm256_cmpgt_epi32(b.y0, b.y1));
  return b;
}

// areaSigns for eight lanes: the snapped area in double, four lanes per register.
RSMREF_AVX2 inline void areaSigns8(const __m256i fx[3], const __m256i fy[3], __m256& positive, __m256& zero) {
  __m256i pos[2], nil[2];
  const __m256i lowDwords = _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6);
  for (int h = 0; h < 2; ++h) {
    __m256d x[3], y[3];
    for (int k = 0; k < 3; ++k) {
      x[k] = _mm256_cvtepi32_pd(h ? _mm256_extracti128_si256(fx[k], 1) : _mm256_castsi256_si128(fx[k]));
      y[k] = _mm256_cvtepi32_pd(h ? _mm256_extracti128_si256(fy[k], 1) : _mm256_castsi256_si128(fy[k]));
    }
    const __m256d x0 = x[0], x1 = x[1], x2 = x[2], y0 = y[0], y1 = y[1], y2 = y[2];
    const __m256d area = _mm256_sub_pd(_mm256_mul_pd(_mm256_sub_pd(x1, x0), _mm256_sub_pd(y2, y0)),
                                       _mm256_mul_pd(_mm256_sub_pd(y1, y0), _mm256_sub_pd(x2, x0)));
    // Each double lane's mask, its low 32 bits gathered into the low half.
    pos[h] = _mm256_permutevar8x32_epi32(_mm256_castpd_si256(_mm256_cmp_pd(area, _mm256_setzero_pd(), _CMP_GT_OS)),
                                         lowDwords);
    nil[h] = _mm256_permutevar8x32_epi32(_mm256_castpd_si256(_mm256_cmp_pd(area, _mm256_setzero_pd(), _CMP_EQ_OQ)),
                                         lowDwords);
  }
  positive = _mm256_castsi256_ps(_mm256_permute2x128_si256(pos[0], pos[1], 0x20));
  zero = _mm256_castsi256_ps(_mm256_permute2x128_si256(nil[0], nil[1], 0x20));
}

// dropsAtSetup4 for eight lanes.
RSMREF_AVX2 inline int dropsAtSetup8(const __m256i fx[3], const __m256i fy[3], const Boxes8& box, int doubleSided,
                                     const Context& ctx, int& tested) {
  __m256 positive, zeroArea;
  areaSigns8(fx, fy, positive, zeroArea);
  const __m256 signMask = _mm256_andnot_ps(positive, _mm256_set1_ps(-0.0f));
  const __m256 zero = _mm256_setzero_ps();
  const __m256i one = _mm256_set1_epi32(1);
  const __m256i small = _mm256_andnot_si256(_mm256_or_si256(_mm256_cmpgt_epi32(_mm256_sub_epi32(box.x1, box.x0), one),
                                                            _mm256_cmpgt_epi32(_mm256_sub_epi32(box.y1, box.y0), one)),
                                            _mm256_set1_epi32(-1));
  const __m256i spanLimit = _mm256_set1_epi32(4 * kSubPixel);
  const __m256i spanX = _mm256_sub_epi32(_mm256_max_epi32(_mm256_max_epi32(fx[0], fx[1]), fx[2]),
                                         _mm256_min_epi32(_mm256_min_epi32(fx[0], fx[1]), fx[2]));
  const __m256i spanY = _mm256_sub_epi32(_mm256_max_epi32(_mm256_max_epi32(fy[0], fy[1]), fy[2]),
                                         _mm256_min_epi32(_mm256_min_epi32(fy[0], fy[1]), fy[2]));
  const __m256i decided = _mm256_and_si256(
      small, _mm256_and_si256(_mm256_cmpgt_epi32(spanLimit, spanX), _mm256_cmpgt_epi32(spanLimit, spanY)));
  const __m256i halfPixel = _mm256_set1_epi32(static_cast<int32_t>(kHalfPixel));  // centres k·256 + 128
  const __m256i cx[2] = {_mm256_add_epi32(_mm256_slli_epi32(box.x0, kSubPixelBits), halfPixel),
                         _mm256_add_epi32(_mm256_slli_epi32(box.x1, kSubPixelBits), halfPixel)};
  const __m256i cy[2] = {_mm256_add_epi32(_mm256_slli_epi32(box.y0, kSubPixelBits), halfPixel),
                         _mm256_add_epi32(_mm256_slli_epi32(box.y1, kSubPixelBits), halfPixel)};
  __m256 covered[4];
  for (__m256& c : covered) c = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
  for (int i = 0; i < 3; ++i) {
    const int p = (i + 1) % 3, q = (i + 2) % 3;
    const __m256 a = _mm256_xor_ps(_mm256_cvtepi32_ps(_mm256_sub_epi32(fy[p], fy[q])), signMask);
    const __m256 b = _mm256_xor_ps(_mm256_cvtepi32_ps(_mm256_sub_epi32(fx[q], fx[p])), signMask);
    const __m256 topLeft =
        _mm256_or_ps(_mm256_cmp_ps(a, zero, _CMP_GT_OS),
                     _mm256_and_ps(_mm256_cmp_ps(a, zero, _CMP_EQ_OQ), _mm256_cmp_ps(b, zero, _CMP_GT_OS)));
    for (int cyi = 0; cyi < 2; ++cyi) {
      const __m256 dy = _mm256_cvtepi32_ps(_mm256_sub_epi32(cy[cyi], fy[p]));
      for (int cxi = 0; cxi < 2; ++cxi) {
        const __m256 dx = _mm256_cvtepi32_ps(_mm256_sub_epi32(cx[cxi], fx[p]));
        const __m256 e = _mm256_add_ps(_mm256_mul_ps(a, dx), _mm256_mul_ps(b, dy));
        const __m256 pass = _mm256_or_ps(_mm256_cmp_ps(e, zero, _CMP_GT_OS),
                                         _mm256_and_ps(_mm256_cmp_ps(e, zero, _CMP_EQ_OQ), topLeft));
        covered[cxi + 2 * cyi] = _mm256_and_ps(covered[cxi + 2 * cyi], pass);
      }
    }
  }
  const __m256 anyCovered = _mm256_or_ps(_mm256_or_ps(covered[0], covered[1]), _mm256_or_ps(covered[2], covered[3]));
  const int uncovered = _mm256_movemask_ps(_mm256_andnot_ps(anyCovered, _mm256_castsi256_ps(decided)));
  tested = _mm256_movemask_ps(_mm256_castsi256_ps(decided));
  const int back = _mm256_movemask_ps(positive);
  const int zeroLanes = _mm256_movemask_ps(zeroArea);
  return zeroLanes | (ctx.cull ? back & ~doubleSided : 0) | (ctx.lanes ? uncovered & ~zeroLanes : 0);
}

}  // namespace

RSMREF_AVX2 void prefilterShared8Avx2(const Scene& scene, int64_t tri, const ClipVertex* vertices, const Context& ctx,
                                      int doubleSided, Batch4 out[2]) {
  const uint32_t* idx = &scene.indices[static_cast<size_t>(tri) * 3];
  const ClipVertex* v[8][3];
  for (int l = 0; l < 8; ++l)
    for (int k = 0; k < 3; ++k) v[l][k] = &vertices[idx[3 * l + k]];
  __m256i codes[3], fx[3], fy[3];
  for (int k = 0; k < 3; ++k) {
    __m128i c[2], x[2], y[2];
    for (int h = 0; h < 2; ++h) {
      __m128 r0 = clipVertexHead(v[4 * h][k]), r1 = clipVertexHead(v[4 * h + 1][k]),
             r2 = clipVertexHead(v[4 * h + 2][k]), r3 = clipVertexHead(v[4 * h + 3][k]);
      _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
      c[h] = _mm_castps_si128(r0);
      x[h] = _mm_castps_si128(r2);
      y[h] = _mm_castps_si128(r3);
    }
    codes[k] = _mm256_set_m128i(c[1], c[0]);
    fx[k] = _mm256_set_m128i(x[1], x[0]);
    fy[k] = _mm256_set_m128i(y[1], y[0]);
  }
  const __m256i zeroI = _mm256_setzero_si256();
  const __m256i anyOut =
      _mm256_and_si256(_mm256_or_si256(_mm256_or_si256(codes[0], codes[1]), codes[2]), _mm256_set1_epi32(0xff));
  const __m256i allSide =
      _mm256_and_si256(_mm256_and_si256(_mm256_and_si256(codes[0], codes[1]), codes[2]), _mm256_set1_epi32(0xff00));
  const __m256i slowLanes = _mm256_xor_si256(_mm256_cmpeq_epi32(anyOut, zeroI), _mm256_set1_epi32(-1));
  const int slow = _mm256_movemask_ps(_mm256_castsi256_ps(slowLanes));
  for (int k = 0; k < 3; ++k) {
    fx[k] = _mm256_andnot_si256(slowLanes, fx[k]);
    fy[k] = _mm256_andnot_si256(slowLanes, fy[k]);
  }
  const int inside = ~slow & _mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(allSide, zeroI))) & 255;
  __m256i empty;
  const Boxes8 box = boxes8(fx, fy, ctx, empty);
  const int setup = inside & ~_mm256_movemask_ps(_mm256_castsi256_ps(empty));
  int tested = 0;
  const int dropped = setup ? setup & dropsAtSetup8(fx, fy, box, doubleSided, ctx, tested) : 0;
  const __m256i rows[4] = {box.x0, box.x1, box.y0, box.y1};
  for (int h = 0; h < 2; ++h) {
    Batch4& b = out[h];
    for (int r = 0; r < 4; ++r)
      _mm_store_si128(reinterpret_cast<__m128i*>(b.box[r]),
                      h ? _mm256_extracti128_si256(rows[r], 1) : _mm256_castsi256_si128(rows[r]));
    b.slow = (slow >> (4 * h)) & 15;
    b.setup = (setup >> (4 * h)) & 15;
    b.dropped = (dropped >> (4 * h)) & 15;
    b.centresTested = b.setup ? (tested >> (4 * h)) & 15 : 0;  // as prefilterShared4 leaves it
    for (int l = 0; l < 4; ++l)
      if (b.setup & (1 << l))
        for (int k = 0; k < 3; ++k) b.s[l][k] = v[4 * h + l][k]->snapped;
  }
}

void transformVertices4(const glm::vec3* p, const glm::mat4& m, const Context& ctx, ClipVertex* out) {
  const glm::vec3* lanes[4] = {&p[0], &p[1], &p[2], &p[3]};
  VertexLanes v;
  transformLanes(lanes, m, ctx, v);
  const int finite = _mm_movemask_ps(v.finite), positiveW = _mm_movemask_ps(_mm_cmpgt_ps(v.w, _mm_setzero_ps()));
  int outside[kPlaneCount], side[4];
  for (int q = 0; q < kPlaneCount; ++q) outside[q] = _mm_movemask_ps(v.outside[q]);
  for (int q = 0; q < 4; ++q) side[q] = _mm_movemask_ps(v.side[q]);
  for (int l = 0; l < 4; ++l) {
    ClipVertex& cv = out[l];
    uint8_t code = kInvalidBit;
    if (finite & (1 << l)) {
      code = 0;
      for (int q = 0; q < kPlaneCount; ++q) code |= static_cast<uint8_t>(((outside[q] >> l) & 1) << q);
    }
    uint8_t viewCode = 0;
    for (int q = 0; q < 4; ++q) viewCode |= static_cast<uint8_t>(((side[q] >> l) & 1) << q);
    cv.viewCode = viewCode;
    if (code == 0) {
      if (!(positiveW & (1 << l)))
        code = kInvalidBit;  // snapVertex refuses w ≤ 0
      else
        snappedLane(v, l, cv.snapped);
    }
    cv.outcode = code;
  }
}

// transformVertices4 for eight vertices in AVX2 lanes (the same float products and sums, snapVertex's doubles four
// per register, cvtpd2dq rounding as cvtsd2si does), the records written per lane as transformVertices4 writes
// them.
RSMREF_AVX2 void transformVertices8Avx2(const glm::vec3* p, const glm::mat4& m, const Context& ctx, ClipVertex* out) {
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f), sign = _mm256_set1_ps(-0.0f);
  const __m256 px = _mm256_setr_ps(p[0].x, p[1].x, p[2].x, p[3].x, p[4].x, p[5].x, p[6].x, p[7].x);
  const __m256 py = _mm256_setr_ps(p[0].y, p[1].y, p[2].y, p[3].y, p[4].y, p[5].y, p[6].y, p[7].y);
  const __m256 pz = _mm256_setr_ps(p[0].z, p[1].z, p[2].z, p[3].z, p[4].z, p[5].z, p[6].z, p[7].z);
  __m256 c[4];
  for (int r = 0; r < 4; ++r)
    c[r] = _mm256_add_ps(
        _mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(m[0][r]), px), _mm256_mul_ps(_mm256_set1_ps(m[1][r]), py)),
        _mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(m[2][r]), pz), _mm256_mul_ps(_mm256_set1_ps(m[3][r]), one)));
  const __m256 x = c[0], y = c[1], z = c[2], w = c[3];
  const __m256 sum = _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(x, y), z), w);
  const int finite = _mm256_movemask_ps(_mm256_cmp_ps(_mm256_sub_ps(sum, sum), zero, _CMP_EQ_OQ));
  const int positiveW = _mm256_movemask_ps(_mm256_cmp_ps(w, zero, _CMP_GT_OS));
  const __m256 gxw = _mm256_mul_ps(_mm256_set1_ps(ctx.guardX), w), gyw = _mm256_mul_ps(_mm256_set1_ps(ctx.guardY), w);
  const __m256 negW = _mm256_xor_ps(w, sign);
  // outcodeOf's six plane bits and viewCodeOf's four side bits, per lane as integers.
  const __m256 outside[kPlaneCount] = {
      _mm256_cmp_ps(_mm256_add_ps(z, w), zero, _CMP_LT_OS),   _mm256_cmp_ps(_mm256_sub_ps(w, z), zero, _CMP_LT_OS),
      _mm256_cmp_ps(_mm256_add_ps(x, gxw), zero, _CMP_LT_OS), _mm256_cmp_ps(_mm256_sub_ps(gxw, x), zero, _CMP_LT_OS),
      _mm256_cmp_ps(_mm256_add_ps(y, gyw), zero, _CMP_LT_OS), _mm256_cmp_ps(_mm256_sub_ps(gyw, y), zero, _CMP_LT_OS)};
  const __m256 side[4] = {_mm256_cmp_ps(x, negW, _CMP_LT_OS), _mm256_cmp_ps(x, w, _CMP_GT_OS),
                          _mm256_cmp_ps(y, negW, _CMP_LT_OS), _mm256_cmp_ps(y, w, _CMP_GT_OS)};
  __m256i codeLanes = _mm256_setzero_si256(), viewLanes = _mm256_setzero_si256();
  for (int q = 0; q < kPlaneCount; ++q)
    codeLanes =
        _mm256_or_si256(codeLanes, _mm256_and_si256(_mm256_castps_si256(outside[q]), _mm256_set1_epi32(1 << q)));
  for (int q = 0; q < 4; ++q)
    viewLanes = _mm256_or_si256(viewLanes, _mm256_and_si256(_mm256_castps_si256(side[q]), _mm256_set1_epi32(1 << q)));
  // snapVertex, four lanes per double register.
  alignas(32) int32_t fx[8], fy[8], codes[8], views[8];
  alignas(32) double ux[8], uy[8];
  alignas(32) float invW[8], key[8];
  const __m256d oneD = _mm256_set1_pd(1.0), signD = _mm256_set1_pd(-0.0);
  const __m256d hw = _mm256_set1_pd(ctx.halfWidthFixed), hh = _mm256_set1_pd(ctx.halfHeightFixed);
  for (int h = 0; h < 2; ++h) {
    const __m256d xd = _mm256_cvtps_pd(h ? _mm256_extractf128_ps(x, 1) : _mm256_castps256_ps128(x));
    const __m256d yd = _mm256_cvtps_pd(h ? _mm256_extractf128_ps(y, 1) : _mm256_castps256_ps128(y));
    const __m256d zd = _mm256_cvtps_pd(h ? _mm256_extractf128_ps(z, 1) : _mm256_castps256_ps128(z));
    const __m256d wd = _mm256_cvtps_pd(h ? _mm256_extractf128_ps(w, 1) : _mm256_castps256_ps128(w));
    const __m256d iw = _mm256_div_pd(oneD, wd);
    const __m256d u = _mm256_mul_pd(_mm256_add_pd(_mm256_mul_pd(xd, iw), oneD), hw);
    const __m256d vv = _mm256_mul_pd(_mm256_sub_pd(oneD, _mm256_mul_pd(yd, iw)), hh);
    _mm256_store_pd(&ux[4 * h], u);
    _mm256_store_pd(&uy[4 * h], vv);
    _mm_store_si128(reinterpret_cast<__m128i*>(&fx[4 * h]), _mm256_cvtpd_epi32(u));
    _mm_store_si128(reinterpret_cast<__m128i*>(&fy[4 * h]), _mm256_cvtpd_epi32(vv));
    _mm_store_ps(&invW[4 * h], _mm256_cvtpd_ps(iw));
    _mm_store_ps(&key[4 * h], _mm256_cvtpd_ps(ctx.perspective ? _mm256_xor_pd(iw, signD) : _mm256_mul_pd(zd, iw)));
  }
  _mm256_store_si256(reinterpret_cast<__m256i*>(codes), codeLanes);
  _mm256_store_si256(reinterpret_cast<__m256i*>(views), viewLanes);
  for (int l = 0; l < 8; ++l) {
    ClipVertex& cv = out[l];
    uint8_t code = (finite & (1 << l)) ? static_cast<uint8_t>(codes[l]) : static_cast<uint8_t>(kInvalidBit);
    cv.viewCode = static_cast<uint8_t>(views[l]);
    if (code == 0) {
      if (!(positiveW & (1 << l)))
        code = kInvalidBit;  // snapVertex refuses w ≤ 0
      else
        cv.snapped = Snapped{fx[l], fy[l], ux[l], uy[l], invW[l], key[l]};
    }
    cv.outcode = code;
  }
}

}  // namespace rsmref::raster
