#include "common/raster/rasterizer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include <emmintrin.h>
#include <xmmintrin.h>

#include <glm/geometric.hpp>
#include <glm/vec4.hpp>

#include "common/core/error.h"
#include "common/core/parallel.h"

#include <memory>
#include <mutex>

namespace rsmref {
namespace {

constexpr int kSubPixelBits = 8;
constexpr int64_t kSubPixel = int64_t(1) << kSubPixelBits;
constexpr int64_t kHalfPixel = kSubPixel / 2;
constexpr int kTileSize = 32;
// Pixels beyond each viewport edge that a triangle may reach before it is clipped: with kMaxRasterSize this
// keeps fixed-point coordinates within ±2^23 and edge-function products within ±2^48.
constexpr int kGuardPixels = 8192;
constexpr int64_t kTriangleGrain = 4096;
constexpr int64_t kVertexGrain = 16384;

enum : uint8_t { kNearBit = 1, kFarBit = 2, kInvalidBit = 64 };
constexpr int kPlaneCount = 6;  // near, far, left, right, bottom, top (the last four: guard band)

struct Context {
  int width, height;
  bool perspective;
  bool cull;
  float guardX, guardY;  // guard-band half-extent in NDC units
  double halfWidthFixed, halfHeightFixed;  // W/2 and H/2 in fixed-point units
};

// Signed distance-like value of a clip-space point to clip plane p (inside where ≥ 0).
inline float planeDistance(const glm::vec4& c, int p, const Context& ctx) {
  switch (p) {
    case 0: return c.z + c.w;
    case 1: return c.w - c.z;
    case 2: return c.x + ctx.guardX * c.w;
    case 3: return ctx.guardX * c.w - c.x;
    case 4: return c.y + ctx.guardY * c.w;
    default: return ctx.guardY * c.w - c.y;
  }
}

inline uint8_t outcodeOf(const glm::vec4& c, const Context& ctx) {
  // One test catches NaN and ±inf in any component (inf − inf and NaN propagate).
  if (!std::isfinite(c.x + c.y + c.z + c.w)) return kInvalidBit;
  // planeDistance for p = 0..5, spelled out (the same operations) so that it compiles to straight-line code.
  const float gxw = ctx.guardX * c.w, gyw = ctx.guardY * c.w;
  return static_cast<uint8_t>((c.z + c.w < 0.0f ? 1u : 0u) | (c.w - c.z < 0.0f ? 2u : 0u) |
                              (c.x + gxw < 0.0f ? 4u : 0u) | (gxw - c.x < 0.0f ? 8u : 0u) |
                              (c.y + gyw < 0.0f ? 16u : 0u) | (gyw - c.y < 0.0f ? 32u : 0u));
}

struct Snapped {
  int32_t fx = 0, fy = 0;  // fixed-point pixel coordinates (8 sub-pixel bits), y down
  double ux = 0.0, uy = 0.0;  // the same before rounding (attribute interpolation, perspectiveBarycentric)
  float invW = 1.0f;
  float key = 0.0f;        // depth key: −1/w (perspective) or z_ndc (orthographic)
};

// Round to nearest (ties to even: SSE2 cvtsd2si under the default MXCSR rounding), without a libm call.
inline int32_t roundToInt(double v) { return static_cast<int32_t>(_mm_cvtsd_si64(_mm_set_sd(v))); }

// The one place clip coordinates become fixed-point pixel coordinates, so shared vertices snap identically.
inline bool snapVertex(const glm::vec4& c, const Context& ctx, Snapped& s) {
  if (!(c.w > 0.0f)) return false;
  const double invW = 1.0 / static_cast<double>(c.w);
  s.ux = (static_cast<double>(c.x) * invW + 1.0) * ctx.halfWidthFixed;
  s.uy = (1.0 - static_cast<double>(c.y) * invW) * ctx.halfHeightFixed;
  s.fx = roundToInt(s.ux);
  s.fy = roundToInt(s.uy);
  s.invW = static_cast<float>(invW);
  s.key = ctx.perspective ? static_cast<float>(-invW) : static_cast<float>(static_cast<double>(c.z) * invW);
  return true;
}

// Sides of the viewport itself (not clip planes: nothing is clipped against them). A triangle whose vertices are
// all inside the near/far/guard planes and all beyond one viewport side covers no pixel centre: with w > 0,
// x > w snaps every vertex to fx ≥ W·256, beyond the last centre (W − ½ pixels), and likewise for the other
// sides, so setupTriangle would reject it on its bounding box. Rejecting it before snapping and setup gives
// the same result for less work (most triangles of a large scene lie outside the camera's view).
enum : uint8_t { kViewLeft = 1, kViewRight = 2, kViewBottom = 4, kViewTop = 8 };

inline uint8_t viewCodeOf(const glm::vec4& c) {
  return static_cast<uint8_t>((c.x < -c.w ? kViewLeft : 0) | (c.x > c.w ? kViewRight : 0) |
                              (c.y < -c.w ? kViewBottom : 0) | (c.y > c.w ? kViewTop : 0));
}

struct ClipVertex {
  glm::vec4 clip;
  Snapped snapped;
  uint8_t outcode;
  uint8_t viewCode;
};

// Vertex processing: a pure function of the world position, so a vertex shared by index and a duplicate at the
// same position give the same bits (watertightness does not depend on how the mesh is indexed).
// snap = false leaves cv.snapped for the caller to fill (with snapVertex) once the triangle survives its
// rejection tests.
inline void transformVertex(const glm::vec3& pWorld, const glm::mat4& clipFromWorld, const Context& ctx, ClipVertex& cv,
                            bool snap = true) {
  cv.clip = clipFromWorld * glm::vec4(pWorld, 1.0f);
  cv.outcode = outcodeOf(cv.clip, ctx);
  cv.viewCode = viewCodeOf(cv.clip);
  if (snap && cv.outcode == 0 && !snapVertex(cv.clip, ctx, cv.snapped)) cv.outcode = kInvalidBit;
}

inline int64_t floorDiv(int64_t a, int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
inline int64_t ceilDiv(int64_t a, int64_t b) { return -floorDiv(-a, b); }

// A triangle ready to rasterize: edge functions E_i(p) = A_i·p.x + B_i·p.y + C_i in fixed point (E_i is the
// edge opposite vertex i, positive inside), with the top-left bias folded into C_i.
struct SetupTri {
  int32_t a[3], b[3];
  int64_t c[3];
  int16_t px0, py0, px1, py1;  // pixel bounding box, inclusive, clipped to the viewport
  float invW[3];
  double ux[3], uy[3];       // unsnapped vertex positions, fixed-point units (Snapped::ux, uy)
  float key0, keyDx, keyDy;  // depth key at the centre of pixel (px0, py0) and per-pixel steps
  // Setup vertex i is scene vertex order[i]; a clipped triangle's vertices are instead points of the scene
  // triangle with barycentrics clipBary[0..2] (in Chunk::clipBary; index during setup, pointer after it).
  const glm::vec3* clipBary;
  uint32_t clipBaryIndex;
  uint32_t triangle;
  uint8_t order[3];
  uint8_t backFacing;
  uint8_t alphaMask;
};
constexpr uint32_t kNotClipped = 0xffffffffu;

// Top-left rule: an edge with A > 0 (dy < 0 in y-down pixels: a left edge) or A == 0 and B > 0 (horizontal,
// interior below: a top edge) owns the pixel centres on it; the others do not (bias −1 on integer E).
inline int64_t topLeftBias(int32_t a, int32_t b) { return (a > 0 || (a == 0 && b > 0)) ? 0 : -1; }

// bary: the three vertices' barycentrics in the scene triangle when clipped (appended to clipBary), or null.
void setupTriangle(const Snapped v[3], const glm::vec3* bary, uint32_t triangle, bool doubleSided, bool alphaMask,
                   const Context& ctx, std::vector<SetupTri>& out, std::vector<glm::vec3>& clipBary) {
  // Most triangles of a large scene cover no pixel centre: reject on the bounding box before anything else.
  const int32_t minX = std::min({v[0].fx, v[1].fx, v[2].fx}), maxX = std::max({v[0].fx, v[1].fx, v[2].fx});
  // Pixel centres sit at k·256 + 128; the box holds the centres inside [min, max].
  const int64_t px0 = std::max<int64_t>(0, ceilDiv(minX - kHalfPixel, kSubPixel));
  const int64_t px1 = std::min<int64_t>(ctx.width - 1, floorDiv(maxX - kHalfPixel, kSubPixel));
  if (px0 > px1) return;
  const int32_t minY = std::min({v[0].fy, v[1].fy, v[2].fy}), maxY = std::max({v[0].fy, v[1].fy, v[2].fy});
  const int64_t py0 = std::max<int64_t>(0, ceilDiv(minY - kHalfPixel, kSubPixel));
  const int64_t py1 = std::min<int64_t>(ctx.height - 1, floorDiv(maxY - kHalfPixel, kSubPixel));
  if (py0 > py1) return;
  const int64_t area = (int64_t(v[1].fx) - v[0].fx) * (int64_t(v[2].fy) - v[0].fy) -
                       (int64_t(v[1].fy) - v[0].fy) * (int64_t(v[2].fx) - v[0].fx);
  if (area == 0) return;
  // Positive area in y-down pixels is clockwise in y-up NDC: the back face (glTF front faces are CCW).
  const bool back = area > 0;
  if (back && ctx.cull && !doubleSided) return;
  int order[3] = {0, 1, 2};
  if (area < 0) std::swap(order[1], order[2]);
  const int64_t areaAbs = area < 0 ? -area : area;

  SetupTri t;
  const Snapped* s[3] = {&v[order[0]], &v[order[1]], &v[order[2]]};
  for (int i = 0; i < 3; ++i) {
    const Snapped& p = *s[(i + 1) % 3];
    const Snapped& q = *s[(i + 2) % 3];
    t.a[i] = -(q.fy - p.fy);
    t.b[i] = q.fx - p.fx;
    t.c[i] = -(int64_t(t.a[i]) * p.fx + int64_t(t.b[i]) * p.fy) + topLeftBias(t.a[i], t.b[i]);
    t.invW[i] = s[i]->invW;
    t.ux[i] = s[i]->ux;
    t.uy[i] = s[i]->uy;
    t.order[i] = static_cast<uint8_t>(order[i]);
  }
  t.clipBary = nullptr;
  t.clipBaryIndex = kNotClipped;
  if (bary) {
    t.clipBaryIndex = static_cast<uint32_t>(clipBary.size());
    for (int i = 0; i < 3; ++i) clipBary.push_back(bary[order[i]]);
  }
  t.px0 = static_cast<int16_t>(px0);
  t.py0 = static_cast<int16_t>(py0);
  t.px1 = static_cast<int16_t>(px1);
  t.py1 = static_cast<int16_t>(py1);
  // The depth key is affine in screen space: key(p) = Σ key_i · E_i(p) / area.
  const int64_t sx = px0 * kSubPixel + kHalfPixel, sy = py0 * kSubPixel + kHalfPixel;
  double k0 = 0.0, kdx = 0.0, kdy = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double key = s[i]->key;
    const int64_t e = int64_t(t.a[i]) * sx + int64_t(t.b[i]) * sy + t.c[i] - topLeftBias(t.a[i], t.b[i]);
    k0 += key * static_cast<double>(e);
    kdx += key * static_cast<double>(t.a[i]);
    kdy += key * static_cast<double>(t.b[i]);
  }
  const double inv = 1.0 / static_cast<double>(areaAbs);
  t.key0 = static_cast<float>(k0 * inv);
  t.keyDx = static_cast<float>(kdx * inv * kSubPixel);
  t.keyDy = static_cast<float>(kdy * inv * kSubPixel);
  t.triangle = triangle;
  t.backFacing = back ? 1 : 0;
  t.alphaMask = alphaMask ? 1 : 0;
  out.push_back(t);
}

// Perspective-correct barycentrics for the scene triangle at the centre of pixel (x, y): λ_i/w_i normalised.
glm::vec3 perspectiveBarycentric(const SetupTri& t, int x, int y) {
  // Coverage is decided on the snapped vertices (watertight, top-left rule); the attributes are interpolated at
  // the pixel centre from the unsnapped ones, as a GPU does, so that a texel's position lies on the ray through
  // its centre (snapping moves a vertex by up to 1/512 pixel, which at grazing incidence is millimetres of
  // position: ports/gl/README.md). Pixels covered only because of snapping get barycentrics slightly outside
  // [0, 1], as on a GPU.
  const double sx = double(x) * kSubPixel + kHalfPixel, sy = double(y) * kSubPixel + kHalfPixel;
  double w[3], sum = 0.0;
  for (int i = 0; i < 3; ++i) {
    const int p = (i + 1) % 3, q = (i + 2) % 3;
    const double e = -(t.uy[q] - t.uy[p]) * (sx - t.ux[p]) + (t.ux[q] - t.ux[p]) * (sy - t.uy[p]);
    w[i] = e * static_cast<double>(t.invW[i]);
    sum += w[i];
  }
  if (!(std::fabs(sum) > 0.0) || !std::isfinite(sum)) {
    // A sliver whose unsnapped vertices are collinear (its snapped ones are not, or it would not be set up):
    // the snapped edge functions, which are positive inside, give its barycentrics.
    const int64_t fx = int64_t(x) * kSubPixel + kHalfPixel, fy = int64_t(y) * kSubPixel + kHalfPixel;
    sum = 0.0;
    for (int i = 0; i < 3; ++i) {
      const int64_t e = int64_t(t.a[i]) * fx + int64_t(t.b[i]) * fy + t.c[i] - topLeftBias(t.a[i], t.b[i]);
      w[i] = static_cast<double>(e) * static_cast<double>(t.invW[i]);
      sum += w[i];
    }
  }
  if (!t.clipBary) {
    // order is {0, 1, 2} or {0, 2, 1} (setupTriangle), so b[order[i]] = w_i / sum is a select, not an indexed
    // store (which a following vec3 load could not forward from).
    const float f0 = static_cast<float>(w[0] / sum), f1 = static_cast<float>(w[1] / sum),
                f2 = static_cast<float>(w[2] / sum);
    return t.order[1] == 1 ? glm::vec3(f0, f1, f2) : glm::vec3(f0, f2, f1);
  }
  glm::dvec3 b(0.0);
  for (int i = 0; i < 3; ++i) b += (w[i] / sum) * glm::dvec3(t.clipBary[i]);
  return glm::vec3(b);
}

// Four consecutive triangles (per-triangle vertices) through transformVertex, the trivial tests, snapVertex and
// setupTriangle's bounding-box rejection, one triangle per SSE lane with the same IEEE operations in the same
// order (glm's mat4 × vec4 is (m0·x + m1·y) + (m2·z + m3·1); cvtpd2dq rounds as cvtsd2si does, and the snapped
// coordinates of vertices inside the guard band fit in 32 bits). Lanes with a vertex outside a clip plane,
// non-finite or with w ≤ 0 are left to the scalar path (slow); of the others, those beyond one viewport side or
// with no pixel centre in their snapped bounding box are dropped, as the scalar path drops them.
struct Batch4 {
  Snapped s[4][3];
  int slow = 0;   // lanes for the scalar path
  int setup = 0;  // lanes to set up (the others cover no pixel centre)
};

inline __m128i min32(__m128i a, __m128i b) {
  const __m128i gt = _mm_cmpgt_epi32(a, b);
  return _mm_or_si128(_mm_and_si128(gt, b), _mm_andnot_si128(gt, a));
}
inline __m128i max32(__m128i a, __m128i b) {
  const __m128i gt = _mm_cmpgt_epi32(a, b);
  return _mm_or_si128(_mm_and_si128(gt, a), _mm_andnot_si128(gt, b));
}

// transformVertex's operations for four vertices, one per SSE lane (glm's mat4 × vec4 is (m0·x + m1·y) +
// (m2·z + m3·1); cvtpd2dq rounds as cvtsd2si does): the clip coordinates, outcodeOf's finiteness test and six
// plane tests, viewCodeOf's four sides, and snapVertex's results (meaningful in lanes with w > 0).
struct VertexLanes {
  __m128 x, y, z, w;
  __m128 finite;
  __m128 outside[kPlaneCount];  // outcode bit q: near, far, then the guard band's left, right, bottom, top
  __m128 side[4];               // view-code bit q: kViewLeft, kViewRight, kViewBottom, kViewTop
  alignas(16) int32_t fx[4], fy[4];
  alignas(16) double ux[4], uy[4];
  alignas(16) float invW[4], key[4];
};

inline void transformLanes(const glm::vec3* const p[4], const glm::mat4& m, const Context& ctx, VertexLanes& v) {
  const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f), sign = _mm_set1_ps(-0.0f);
  const __m128d oneD = _mm_set1_pd(1.0), signD = _mm_set1_pd(-0.0);
  const __m128d hw = _mm_set1_pd(ctx.halfWidthFixed), hh = _mm_set1_pd(ctx.halfHeightFixed);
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
  // snapVertex, two lanes at a time in double precision.
  for (int h = 0; h < 2; ++h) {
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
}

inline void snappedLane(const VertexLanes& v, int lane, Snapped& s) {
  s.fx = v.fx[lane];
  s.fy = v.fy[lane];
  s.ux = v.ux[lane];
  s.uy = v.uy[lane];
  s.invW = v.invW[lane];
  s.key = v.key[lane];
}

// setupTriangle's bounding-box test for four triangles (snapped vertex k of lane l at fx[k][l], fy[k][l], each
// fx[k] and fy[k] 16-byte aligned): all
// ones in the lanes whose box holds no pixel centre (centres k·256 + 128 inside [min, max]).
inline __m128i emptyBoxes4(const int32_t* const fx[3], const int32_t* const fy[3], const Context& ctx) {
  const __m128i fx0 = _mm_load_si128(reinterpret_cast<const __m128i*>(fx[0]));
  const __m128i fx1 = _mm_load_si128(reinterpret_cast<const __m128i*>(fx[1]));
  const __m128i fx2 = _mm_load_si128(reinterpret_cast<const __m128i*>(fx[2]));
  const __m128i fy0 = _mm_load_si128(reinterpret_cast<const __m128i*>(fy[0]));
  const __m128i fy1 = _mm_load_si128(reinterpret_cast<const __m128i*>(fy[1]));
  const __m128i fy2 = _mm_load_si128(reinterpret_cast<const __m128i*>(fy[2]));
  const __m128i half = _mm_set1_epi32(static_cast<int32_t>(kHalfPixel)), zeroI = _mm_setzero_si128();
  const __m128i minX = min32(min32(fx0, fx1), fx2), maxX = max32(max32(fx0, fx1), fx2);
  const __m128i minY = min32(min32(fy0, fy1), fy2), maxY = max32(max32(fy0, fy1), fy2);
  // ceilDiv(a, 256) = −floor(−a / 256) = −((−a) >> 8); floorDiv(a, 256) = a >> 8.
  const __m128i bx0 = max32(zeroI, _mm_sub_epi32(zeroI, _mm_srai_epi32(_mm_sub_epi32(half, minX), kSubPixelBits)));
  const __m128i bx1 = min32(_mm_set1_epi32(ctx.width - 1), _mm_srai_epi32(_mm_sub_epi32(maxX, half), kSubPixelBits));
  const __m128i by0 = max32(zeroI, _mm_sub_epi32(zeroI, _mm_srai_epi32(_mm_sub_epi32(half, minY), kSubPixelBits)));
  const __m128i by1 = min32(_mm_set1_epi32(ctx.height - 1), _mm_srai_epi32(_mm_sub_epi32(maxY, half), kSubPixelBits));
  return _mm_or_si128(_mm_cmpgt_epi32(bx0, bx1), _mm_cmpgt_epi32(by0, by1));
}

void prefilter4(const Scene& scene, int64_t tri, const glm::mat4& m, const Context& ctx, Batch4& out) {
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
  const int32_t* fx[3] = {v[0].fx, v[1].fx, v[2].fx};
  const int32_t* fy[3] = {v[0].fy, v[1].fy, v[2].fy};
  const __m128 empty = _mm_castsi128_ps(emptyBoxes4(fx, fy, ctx));
  out.slow = _mm_movemask_ps(_mm_xor_ps(inside, allOnes));
  out.setup = _mm_movemask_ps(_mm_andnot_ps(_mm_or_ps(viewSide, empty), inside));
  for (int lane = 0; lane < 4; ++lane)
    if (out.setup & (1 << lane))
      for (int k = 0; k < 3; ++k) snappedLane(v[k], lane, out.s[lane][k]);
}

// transformVertex (snap = true) for four consecutive vertices: the same clip coordinates, outcodes, view codes
// and snapped positions.
void transformVertices4(const glm::vec3* p, const glm::mat4& m, const Context& ctx, ClipVertex* out) {
  const glm::vec3* lanes[4] = {&p[0], &p[1], &p[2], &p[3]};
  VertexLanes v;
  transformLanes(lanes, m, ctx, v);
  const int finite = _mm_movemask_ps(v.finite), positiveW = _mm_movemask_ps(_mm_cmpgt_ps(v.w, _mm_setzero_ps()));
  int outside[kPlaneCount], side[4];
  for (int q = 0; q < kPlaneCount; ++q) outside[q] = _mm_movemask_ps(v.outside[q]);
  for (int q = 0; q < 4; ++q) side[q] = _mm_movemask_ps(v.side[q]);
  alignas(16) float clip[4][4];
  _mm_store_ps(clip[0], v.x);
  _mm_store_ps(clip[1], v.y);
  _mm_store_ps(clip[2], v.z);
  _mm_store_ps(clip[3], v.w);
  for (int l = 0; l < 4; ++l) {
    ClipVertex& cv = out[l];
    cv.clip = glm::vec4(clip[0][l], clip[1][l], clip[2][l], clip[3][l]);
    uint8_t code = kInvalidBit;
    if (finite & (1 << l)) {
      code = 0;
      for (int q = 0; q < kPlaneCount; ++q) code |= static_cast<uint8_t>(((outside[q] >> l) & 1) << q);
    }
    uint8_t viewCode = 0;
    for (int q = 0; q < 4; ++q) viewCode |= static_cast<uint8_t>(((side[q] >> l) & 1) << q);
    cv.viewCode = viewCode;
    if (code == 0) {
      if (!(positiveW & (1 << l))) code = kInvalidBit;  // snapVertex refuses w ≤ 0
      else snappedLane(v, l, cv.snapped);
    }
    cv.outcode = code;
  }
}

inline bool fitsInt32(int64_t v) {
  return v >= std::numeric_limits<int32_t>::min() && v <= std::numeric_limits<int32_t>::max();
}

// A triangle's edge loop over its box [xs, xe] × [ys, ye] inside one tile, four pixels at a time: coverage
// (E_i ≥ 0 for all three edges), the depth key keyRow + keyDx · (x − px0) in float and the strict '<' depth
// test, as in the scalar loop (pixels of one triangle are distinct, so the lanes are independent). The edge
// functions are affine, so if they fit in 32 bits at the box's corners they do at every pixel of it, and 32-bit
// lanes (stepped modulo 2^32) give the same signs; lanes past a row's end are masked and their depth and winner
// entries rewritten with their own values. Returns false, doing nothing, where the corners do not fit.
// depth and winner are the tile's, indexed by (y − y0) · rowStride + (x − x0).
inline bool rasterizeBoxFourWide(const SetupTri& t, int xs, int xe, int ys, int ye, float* depth,
                                 const SetupTri** winner, int rowStride, int x0, int y0) {
  const int64_t sx = int64_t(xs) * kSubPixel + kHalfPixel, sy = int64_t(ys) * kSubPixel + kHalfPixel;
  const int64_t nx = xe - xs, ny = ye - ys;
  int64_t e[3], stepX[3], stepY[3];
  for (int i = 0; i < 3; ++i) {
    e[i] = int64_t(t.a[i]) * sx + int64_t(t.b[i]) * sy + t.c[i];
    stepX[i] = int64_t(t.a[i]) * kSubPixel;
    stepY[i] = int64_t(t.b[i]) * kSubPixel;
    const int64_t right = e[i] + stepX[i] * nx;
    if (!fitsInt32(e[i]) || !fitsInt32(right) || !fitsInt32(e[i] + stepY[i] * ny) ||
        !fitsInt32(right + stepY[i] * ny))
      return false;
  }
  auto lanes = [](int64_t v, int64_t step) {  // v + k·step modulo 2^32
    const uint32_t v32 = static_cast<uint32_t>(v), s32 = static_cast<uint32_t>(step);
    return _mm_setr_epi32(static_cast<int32_t>(v32), static_cast<int32_t>(v32 + s32),
                          static_cast<int32_t>(v32 + 2u * s32), static_cast<int32_t>(v32 + 3u * s32));
  };
  auto splat = [](int64_t v) { return _mm_set1_epi32(static_cast<int32_t>(static_cast<uint32_t>(v))); };
  __m128i R0 = lanes(e[0], stepX[0]), R1 = lanes(e[1], stepX[1]), R2 = lanes(e[2], stepX[2]);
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
      const __m128 old = _mm_loadu_ps(d + (x - x0));
      const __m128 update = _mm_and_ps(_mm_cmplt_ps(key, old), _mm_castsi128_ps(inside));
      if (_mm_movemask_ps(update)) {
        _mm_storeu_ps(d + (x - x0), _mm_or_ps(_mm_and_ps(update, key), _mm_andnot_ps(update, old)));
        const __m128i u = _mm_castps_si128(update);
        const __m128i lo = _mm_unpacklo_epi32(u, u), hi = _mm_unpackhi_epi32(u, u);
        __m128i* w = reinterpret_cast<__m128i*>(wn + (x - x0));
        const __m128i w0 = _mm_loadu_si128(w), w1 = _mm_loadu_si128(w + 1);
        _mm_storeu_si128(w, _mm_or_si128(_mm_and_si128(lo, self), _mm_andnot_si128(lo, w0)));
        _mm_storeu_si128(w + 1, _mm_or_si128(_mm_and_si128(hi, self), _mm_andnot_si128(hi, w1)));
      }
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

struct PolyVertex {
  glm::vec4 clip;
  glm::vec3 bary;
};

// Sutherland–Hodgman in homogeneous clip space against the planes the triangle's vertices violate. An edge is
// always cut from its inside end, so the two triangles sharing an edge compute the same new vertex.
int clipPolygon(const ClipVertex* v[3], uint8_t planes, const Context& ctx, PolyVertex* result) {
  PolyVertex buffers[2][16];
  PolyVertex* in = buffers[0];
  PolyVertex* outp = buffers[1];
  int n = 3;
  for (int i = 0; i < 3; ++i) {
    in[i].clip = v[i]->clip;
    in[i].bary = glm::vec3(0.0f);
    in[i].bary[i] = 1.0f;
  }
  for (int p = 0; p < kPlaneCount; ++p) {
    if (!(planes & (1u << p))) continue;
    int m = 0;
    for (int i = 0; i < n; ++i) {
      const PolyVertex& cur = in[i];
      const PolyVertex& next = in[(i + 1) % n];
      const float dc = planeDistance(cur.clip, p, ctx), dn = planeDistance(next.clip, p, ctx);
      const bool curIn = dc >= 0.0f, nextIn = dn >= 0.0f;
      if (curIn) outp[m++] = cur;
      if (curIn != nextIn) {
        const PolyVertex& inside = curIn ? cur : next;
        const PolyVertex& outside = curIn ? next : cur;
        const float di = curIn ? dc : dn, dout = curIn ? dn : dc;
        const float s = di / (di - dout);
        outp[m].clip = inside.clip + s * (outside.clip - inside.clip);
        outp[m].bary = inside.bary + s * (outside.bary - inside.bary);
        ++m;
      }
    }
    n = m;
    if (n < 3) return 0;
    std::swap(in, outp);
  }
  std::copy(in, in + n, result);
  return n;
}

struct Chunk {
  std::vector<SetupTri> tris;
  std::vector<glm::vec3> clipBary;
  std::vector<uint32_t> binStart;  // per tile, into binEntries (size tiles + 1)
  std::vector<uint32_t> binEntries;
};

// Per-call working memory, pooled so that repeated renders reuse their pages (fresh multi-megabyte buffers
// cost a page fault per 4 KiB). A pool rather than thread_local: a rasterize call may run inside a TBB task.
struct Scratch {
  std::vector<ClipVertex> vertices;
  std::vector<Chunk> chunks;
};
std::mutex scratchMutex;
std::vector<std::unique_ptr<Scratch>> scratchPool;

std::unique_ptr<Scratch> acquireScratch() {
  std::lock_guard<std::mutex> lock(scratchMutex);
  if (scratchPool.empty()) return std::make_unique<Scratch>();
  std::unique_ptr<Scratch> s = std::move(scratchPool.back());
  scratchPool.pop_back();
  return s;
}
void releaseScratch(std::unique_ptr<Scratch> s) {
  std::lock_guard<std::mutex> lock(scratchMutex);
  if (scratchPool.size() < 4) scratchPool.push_back(std::move(s));
}

void rasterizeImpl(const Scene& scene, const RasterView& view, PixelSink& sink, std::vector<uint32_t>* coverage) {
  if (view.width < 1 || view.height < 1 || view.width > kMaxRasterSize || view.height > kMaxRasterSize)
    throw Error("raster size " + std::to_string(view.width) + "x" + std::to_string(view.height) +
                " is outside 1.." + std::to_string(kMaxRasterSize));
  Context ctx;
  ctx.width = view.width;
  ctx.height = view.height;
  ctx.perspective = view.projection == Projection::Perspective;
  ctx.cull = view.cullBackFaces;
  ctx.guardX = 1.0f + 2.0f * kGuardPixels / view.width;
  ctx.guardY = 1.0f + 2.0f * kGuardPixels / view.height;
  ctx.halfWidthFixed = 0.5 * view.width * kSubPixel;
  ctx.halfHeightFixed = 0.5 * view.height * kSubPixel;

  std::unique_ptr<Scratch> scratchOwner = acquireScratch();
  Scratch& scratch = *scratchOwner;

  // 1. Vertices. Meshes that do not share vertices (≥ 2 per triangle) are transformed per triangle instead, which
  // saves a round trip of the vertex array through memory; the results are the same bits either way.
  const int64_t vertexCount = static_cast<int64_t>(scene.positions.size());
  const int64_t triangleCount = static_cast<int64_t>(scene.triangleCount());
  const bool perTriangleVertices = vertexCount >= 2 * triangleCount;
  std::vector<ClipVertex>& vertices = scratch.vertices;
  if (!perTriangleVertices) {
    vertices.resize(static_cast<size_t>(vertexCount));
    parallelForChunks(vertexCount, kVertexGrain, [&](int64_t begin, int64_t end) {
      int64_t i = begin;
      for (; i + 4 <= end; i += 4) transformVertices4(&scene.positions[i], view.clipFromWorld, ctx, &vertices[i]);
      for (; i < end; ++i) transformVertex(scene.positions[i], view.clipFromWorld, ctx, vertices[i]);
    });
  }

  // 2. Triangle setup and binning, per fixed chunk of triangles.
  const int64_t chunkCount = (triangleCount + kTriangleGrain - 1) / kTriangleGrain;
  const int tilesX = (view.width + kTileSize - 1) / kTileSize;
  const int tiles = tileCount(view.width, view.height, kTileSize);
  std::vector<Chunk>& chunks = scratch.chunks;
  chunks.resize(static_cast<size_t>(chunkCount));
  // One task per chunk of kTriangleGrain triangles (chunk boundaries must not depend on how TBB splits).
  parallelForChunks(chunkCount, 1, [&](int64_t chunkBegin, int64_t chunkEnd) {
   for (int64_t chunkIndex = chunkBegin; chunkIndex < chunkEnd; ++chunkIndex) {
    Chunk& chunk = chunks[static_cast<size_t>(chunkIndex)];
    const int64_t begin = chunkIndex * kTriangleGrain, end = std::min(triangleCount, begin + kTriangleGrain);
    chunk.tris.clear();
    chunk.clipBary.clear();
    auto setupUnclipped = [&](const Snapped* s, int64_t tri) {  // a triangle inside every clip plane
      const Material& material = scene.materials[scene.triangleMaterial[tri]];
      const bool mask = view.alphaTest && material.alphaMode == AlphaMode::Mask;
      setupTriangle(s, nullptr, static_cast<uint32_t>(tri), material.doubleSided, mask, ctx, chunk.tris, chunk.clipBary);
    };
    auto processTriangle = [&](int64_t tri) {
      const uint32_t* idx = &scene.indices[static_cast<size_t>(tri) * 3];
      ClipVertex local[3];
      const ClipVertex* v[3];
      if (perTriangleVertices) {
        for (int k = 0; k < 3; ++k) {
          transformVertex(scene.positions[idx[k]], view.clipFromWorld, ctx, local[k], false);
          v[k] = &local[k];
        }
      } else {
        for (int k = 0; k < 3; ++k) v[k] = &vertices[idx[k]];
      }
      const uint8_t all = v[0]->outcode & v[1]->outcode & v[2]->outcode;
      uint8_t any = v[0]->outcode | v[1]->outcode | v[2]->outcode;
      if (all != 0 || (any & kInvalidBit)) return;
      if (any == 0 && (v[0]->viewCode & v[1]->viewCode & v[2]->viewCode) != 0) return;
      if (perTriangleVertices) {
        // The snapping transformVertex deferred (the same function of the same clip coordinates, so the same
        // vertices end up invalid as in the shared-vertex path).
        for (int k = 0; k < 3; ++k)
          if (local[k].outcode == 0 && !snapVertex(local[k].clip, ctx, local[k].snapped)) local[k].outcode = kInvalidBit;
        any = local[0].outcode | local[1].outcode | local[2].outcode;
        if (any & kInvalidBit) return;
      }
      if (any == 0) {
        const Snapped s[3] = {v[0]->snapped, v[1]->snapped, v[2]->snapped};
        setupUnclipped(s, tri);
        return;
      }
      const Material& material = scene.materials[scene.triangleMaterial[tri]];
      const bool mask = view.alphaTest && material.alphaMode == AlphaMode::Mask;
      PolyVertex poly[16];
      const int n = clipPolygon(v, any, ctx, poly);
      if (n < 3) return;
      Snapped snapped[16];
      bool ok = true;
      for (int i = 0; i < n && ok; ++i) ok = snapVertex(poly[i].clip, ctx, snapped[i]);
      if (!ok) return;
      for (int i = 1; i + 1 < n; ++i) {
        const Snapped s[3] = {snapped[0], snapped[i], snapped[i + 1]};
        const glm::vec3 b[3] = {poly[0].bary, poly[i].bary, poly[i + 1].bary};
        setupTriangle(s, b, static_cast<uint32_t>(tri), material.doubleSided, mask, ctx, chunk.tris, chunk.clipBary);
      }
    };
    int64_t tri = begin;
    if (perTriangleVertices) {
      // Four triangles at a time through the common case (all vertices inside the clip planes): transform, view-side
      // and bounding-box rejection in SSE, the same operations as transformVertex/snapVertex/setupTriangle per lane.
      // Every other triangle takes the scalar path, in triangle order.
      Batch4 batch;  // once per chunk: its Snapped members are value-initialized
      for (; tri + 4 <= end; tri += 4) {
        prefilter4(scene, tri, view.clipFromWorld, ctx, batch);
        for (int lane = 0; lane < 4; ++lane) {
          if (batch.slow & (1 << lane)) {
            processTriangle(tri + lane);
          } else if (batch.setup & (1 << lane)) {
            setupUnclipped(batch.s[lane], tri + lane);
          }
        }
      }
    }
    if (!perTriangleVertices) {
      // Shared vertices, four triangles at a time: processTriangle's trivial tests on the transformed vertices, and
      // setupTriangle's bounding-box rejection in SSE for the triangles inside every clip plane; triangles to clip
      // take processTriangle itself, in triangle order.
      for (; tri + 4 <= end; tri += 4) {
        const uint32_t* idx = &scene.indices[static_cast<size_t>(tri) * 3];
        const ClipVertex* v[4][3];
        alignas(16) int32_t fx[3][4], fy[3][4];
        int inside = 0, slow = 0;
        for (int l = 0; l < 4; ++l) {
          for (int k = 0; k < 3; ++k) v[l][k] = &vertices[idx[3 * l + k]];
          const uint8_t any = v[l][0]->outcode | v[l][1]->outcode | v[l][2]->outcode;
          for (int k = 0; k < 3; ++k) {  // snapped only where the outcode is 0; the box test ignores other lanes
            fx[k][l] = any == 0 ? v[l][k]->snapped.fx : 0;
            fy[k][l] = any == 0 ? v[l][k]->snapped.fy : 0;
          }
          if (any != 0) slow |= 1 << l;
          else if ((v[l][0]->viewCode & v[l][1]->viewCode & v[l][2]->viewCode) == 0) inside |= 1 << l;
        }
        const int32_t* fxs[3] = {fx[0], fx[1], fx[2]};
        const int32_t* fys[3] = {fy[0], fy[1], fy[2]};
        const int setup = inside & ~_mm_movemask_ps(_mm_castsi128_ps(emptyBoxes4(fxs, fys, ctx)));
        for (int l = 0; l < 4; ++l) {
          if (slow & (1 << l)) {
            processTriangle(tri + l);
          } else if (setup & (1 << l)) {
            const Snapped sv[3] = {v[l][0]->snapped, v[l][1]->snapped, v[l][2]->snapped};
            setupUnclipped(sv, tri + l);
          }
        }
      }
    }
    for (; tri < end; ++tri) processTriangle(tri);
    for (SetupTri& t : chunk.tris)
      if (t.clipBaryIndex != kNotClipped) t.clipBary = &chunk.clipBary[t.clipBaryIndex];
    // Bin in triangle order: counts, offsets, fill.
    chunk.binStart.assign(static_cast<size_t>(tiles) + 1, 0);
    for (const SetupTri& t : chunk.tris)
      for (int ty = t.py0 / kTileSize; ty <= t.py1 / kTileSize; ++ty)
        for (int tx = t.px0 / kTileSize; tx <= t.px1 / kTileSize; ++tx) ++chunk.binStart[ty * tilesX + tx + 1];
    for (int i = 0; i < tiles; ++i) chunk.binStart[i + 1] += chunk.binStart[i];
    chunk.binEntries.resize(chunk.binStart[tiles]);
    std::vector<uint32_t> fill(chunk.binStart.begin(), chunk.binStart.end() - 1);
    for (uint32_t k = 0; k < chunk.tris.size(); ++k) {
      const SetupTri& t = chunk.tris[k];
      for (int ty = t.py0 / kTileSize; ty <= t.py1 / kTileSize; ++ty)
        for (int tx = t.px0 / kTileSize; tx <= t.px1 / kTileSize; ++tx) chunk.binEntries[fill[ty * tilesX + tx]++] = k;
    }
   }
  });

  // 3 + 4. Rasterize each tile in triangle order, then resolve its pixels.
  parallelForTiles(view.width, view.height, kTileSize, [&](const Tile& tile) {
    const int tw = tile.x1 - tile.x0;
    // Padded: the four-wide row loop reads and writes back (unchanged) up to three entries past a row's end.
    std::array<float, kTileSize * kTileSize + 4> depth;
    std::array<const SetupTri*, kTileSize * kTileSize + 4> winner;
    depth.fill(std::numeric_limits<float>::infinity());
    winner.fill(nullptr);
    for (const Chunk& chunk : chunks) {
      const uint32_t binEnd = chunk.binStart[tile.index + 1];
      for (uint32_t e = chunk.binStart[tile.index]; e < binEnd; ++e) {
        const SetupTri& t = chunk.tris[chunk.binEntries[e]];
        if (e + 4 < binEnd) {  // the edge loop's fields of a triangle a few entries ahead
          const char* ahead = reinterpret_cast<const char*>(&chunk.tris[chunk.binEntries[e + 4]]);
          _mm_prefetch(ahead, _MM_HINT_T0);
          _mm_prefetch(ahead + 64, _MM_HINT_T0);
        }
        const int xs = std::max<int>(t.px0, tile.x0), xe = std::min<int>(t.px1, tile.x1 - 1);
        const int ys = std::max<int>(t.py0, tile.y0), ye = std::min<int>(t.py1, tile.y1 - 1);
        const int64_t sx = int64_t(xs) * kSubPixel + kHalfPixel;
        const int64_t step0 = int64_t(t.a[0]) * kSubPixel, step1 = int64_t(t.a[1]) * kSubPixel,
                      step2 = int64_t(t.a[2]) * kSubPixel;
        if (!t.alphaMask && !coverage &&
            rasterizeBoxFourWide(t, xs, xe, ys, ye, depth.data(), winner.data(), tw, tile.x0, tile.y0))
          continue;
        for (int y = ys; y <= ye; ++y) {
          const int64_t sy = int64_t(y) * kSubPixel + kHalfPixel;
          int64_t e0 = int64_t(t.a[0]) * sx + int64_t(t.b[0]) * sy + t.c[0];
          int64_t e1 = int64_t(t.a[1]) * sx + int64_t(t.b[1]) * sy + t.c[1];
          int64_t e2 = int64_t(t.a[2]) * sx + int64_t(t.b[2]) * sy + t.c[2];
          const float keyRow = t.key0 + t.keyDy * static_cast<float>(y - t.py0);
          const int row = (y - tile.y0) * tw - tile.x0;
          for (int x = xs; x <= xe; ++x, e0 += step0, e1 += step1, e2 += step2) {
            if ((e0 | e1 | e2) < 0) continue;
            if (t.alphaMask) {
              const glm::vec3 b = perspectiveBarycentric(t, x, y);
              const SurfacePoint sp = interpolateSurface(scene, t.triangle, b);
              const Material& m = scene.materials[scene.triangleMaterial[t.triangle]];
              if (scene.baseColor(t.triangle, sp.uv).a < m.alphaCutoff) continue;
            }
            if (coverage) ++(*coverage)[static_cast<size_t>(y) * view.width + x];
            const float key = keyRow + t.keyDx * static_cast<float>(x - t.px0);
            if (key < depth[row + x]) {
              depth[row + x] = key;
              winner[row + x] = &t;
            }
          }
        }
      }
    }
    // The resolve reads each winner's cold fields (unsnapped positions, 1/w, order) and its scene vertices, which
    // the edge loop did not touch: fetch them for all of the tile's winners first, so that the misses overlap
    // instead of stalling one pixel at a time (prefetches only: the results are the same).
    const int tilePixels = tw * (tile.y1 - tile.y0);
    const SetupTri* last = nullptr;
    for (int k = 0; k < tilePixels; ++k) {
      const SetupTri* t = winner[k];
      if (t == last || !t) continue;
      last = t;
      const char* line = reinterpret_cast<const char*>(t);
      _mm_prefetch(line + 64, _MM_HINT_T0);
      _mm_prefetch(line + sizeof(SetupTri) - 1, _MM_HINT_T0);
      _mm_prefetch(reinterpret_cast<const char*>(&scene.indices[static_cast<size_t>(t->triangle) * 3]), _MM_HINT_T0);
      _mm_prefetch(reinterpret_cast<const char*>(&scene.triangleMaterial[t->triangle]), _MM_HINT_T0);
    }
    last = nullptr;
    for (int k = 0; k < tilePixels; ++k) {
      const SetupTri* t = winner[k];
      if (t == last || !t) continue;
      last = t;
      const uint32_t* idx = &scene.indices[static_cast<size_t>(t->triangle) * 3];
      for (int i = 0; i < 3; ++i) {
        _mm_prefetch(reinterpret_cast<const char*>(&scene.positions[idx[i]]), _MM_HINT_T0);
        if (!scene.normals.empty()) _mm_prefetch(reinterpret_cast<const char*>(&scene.normals[idx[i]]), _MM_HINT_T0);
        if (!scene.texcoords.empty())
          _mm_prefetch(reinterpret_cast<const char*>(&scene.texcoords[idx[i]]), _MM_HINT_T0);
      }
    }
    uint32_t rowTriangle[kTileSize];
    glm::vec3 rowBarycentric[kTileSize];
    uint8_t rowBackFacing[kTileSize];
    for (int y = tile.y0; y < tile.y1; ++y) {
      for (int x = tile.x0; x < tile.x1; ++x) {
        const SetupTri* t = winner[(y - tile.y0) * tw + (x - tile.x0)];
        const int k = x - tile.x0;
        rowTriangle[k] = t ? t->triangle : kNoTriangle;
        rowBarycentric[k] = t ? perspectiveBarycentric(*t, x, y) : glm::vec3(0.0f);
        rowBackFacing[k] = t ? t->backFacing : 0;
      }
      sink.row(PixelRow{y, tile.x0, tw, rowTriangle, rowBarycentric, rowBackFacing});
    }
  });
  releaseScratch(std::move(scratchOwner));
}

}  // namespace

void rasterize(const Scene& scene, const RasterView& view, PixelSink& sink) { rasterizeImpl(scene, view, sink, nullptr); }

VisibilityBuffer rasterize(const Scene& scene, const RasterView& view) {
  VisibilityBuffer vb;
  vb.width = view.width;
  vb.height = view.height;
  const size_t pixels = static_cast<size_t>(std::max(0, view.width)) * static_cast<size_t>(std::max(0, view.height));
  if (view.width >= 1 && view.height >= 1 && view.width <= kMaxRasterSize && view.height <= kMaxRasterSize) {
    vb.triangle.resize(pixels);
    vb.barycentric.resize(pixels);
    vb.backFacing.resize(pixels);
    if (view.countCoverage) vb.coverage.assign(pixels, 0);
  }
  struct Writer : PixelSink {
    VisibilityBuffer& vb;
    explicit Writer(VisibilityBuffer& v) : vb(v) {}
    void pixel(int x, int y, uint32_t triangle, const glm::vec3& b, bool backFacing) override {
      const size_t i = vb.index(x, y);
      vb.triangle[i] = triangle;
      vb.barycentric[i] = b;
      vb.backFacing[i] = backFacing ? 1 : 0;
    }
  } writer(vb);
  rasterizeImpl(scene, view, writer, view.countCoverage ? &vb.coverage : nullptr);
  return vb;
}

SurfacePoint interpolateSurface(const Scene& scene, uint32_t triangle, const glm::vec3& b) {
  const uint32_t* idx = &scene.indices[static_cast<size_t>(triangle) * 3];
  SurfacePoint sp;
  sp.pWorld = b.x * scene.positions[idx[0]] + b.y * scene.positions[idx[1]] + b.z * scene.positions[idx[2]];
  float len = 0.0f;
  if (!scene.normals.empty()) {
    const glm::vec3 n = b.x * scene.normals[idx[0]] + b.y * scene.normals[idx[1]] + b.z * scene.normals[idx[2]];
    len = glm::length(n);
    if (len > 0.0f) sp.nWorld = n / len;
  }
  if (!(len > 0.0f)) {  // no usable shading normal: the geometric one (CCW front)
    const glm::vec3 g = glm::cross(scene.positions[idx[1]] - scene.positions[idx[0]],
                                   scene.positions[idx[2]] - scene.positions[idx[0]]);
    const float glen = glm::length(g);
    if (glen > 0.0f) sp.nWorld = g / glen;
  }
  if (!scene.texcoords.empty())
    sp.uv = b.x * scene.texcoords[idx[0]] + b.y * scene.texcoords[idx[1]] + b.z * scene.texcoords[idx[2]];
  return sp;
}

}  // namespace rsmref
