#include "reference/gather/patch_terms.h"

#include <immintrin.h>

#include <algorithm>

#include "common/core/cpu.h"
#include "common/core/vpl_kernel.h"
#include "reference/gather/lane_compaction.h"

namespace rsmref {

void NearPoints::assign(const glm::vec3* p, const glm::vec3* nrm, const uint32_t* index, size_t n) {
  count = n;
  const size_t padded = (n + 7) / 8 * 8;
  for (std::vector<float>* a : {&px, &py, &pz, &nx, &ny, &nz}) a->resize(padded);
  for (size_t k = 0; k < padded; ++k) {
    const uint32_t i = index[k < n ? k : n - 1];
    px[k] = p[i].x, py[k] = p[i].y, pz[k] = p[i].z;
    nx[k] = nrm[i].x, ny[k] = nrm[i].y, nz[k] = nrm[i].z;
  }
}

namespace {

void patchTermsScalar(const NearPoints& s, const PatchLight& light, float* out) {
  for (size_t k = 0; k < s.count; ++k)
    out[k] = texelPatchGeometryTermOf<float>(glm::vec3(s.px[k], s.py[k], s.pz[k]), glm::vec3(s.nx[k], s.ny[k], s.nz[k]),
                                             light.n, light.corners, light.count, light.area);
}

// Eight lanes of a vec3, and glm's operations on them in glm's order (dot: (x·x' + y·y') + z·z'; cross as
// glm::cross), so that each lane rounds as the scalar term does (-ffp-contract=off: no FMA).
struct Vec8 {
  __m256 x, y, z;
};

#define RSMREF_AVX2 __attribute__((target("avx2"), always_inline)) inline

RSMREF_AVX2 Vec8 broadcast(const glm::vec3& v) {
  return {_mm256_set1_ps(v.x), _mm256_set1_ps(v.y), _mm256_set1_ps(v.z)};
}
RSMREF_AVX2 Vec8 sub(const Vec8& a, const Vec8& b) {
  return {_mm256_sub_ps(a.x, b.x), _mm256_sub_ps(a.y, b.y), _mm256_sub_ps(a.z, b.z)};
}
RSMREF_AVX2 __m256 dot(const Vec8& a, const Vec8& b) {
  return _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(a.x, b.x), _mm256_mul_ps(a.y, b.y)), _mm256_mul_ps(a.z, b.z));
}
RSMREF_AVX2 Vec8 cross(const Vec8& a, const Vec8& b) {
  return {_mm256_sub_ps(_mm256_mul_ps(a.y, b.z), _mm256_mul_ps(b.y, a.z)),
          _mm256_sub_ps(_mm256_mul_ps(a.z, b.x), _mm256_mul_ps(b.z, a.x)),
          _mm256_sub_ps(_mm256_mul_ps(a.x, b.y), _mm256_mul_ps(b.x, a.y))};
}
// where ? b : a
RSMREF_AVX2 Vec8 select(const Vec8& a, const Vec8& b, __m256 where) {
  return {_mm256_blendv_ps(a.x, b.x, where), _mm256_blendv_ps(a.y, b.y, where), _mm256_blendv_ps(a.z, b.z, where)};
}

// contourAngle(float y, float x), lane by lane: t = min/max is the scalar's steep ? |x|/y : y/|x| (the same
// operands), one division instead of a branch.
// atanOverT, lane by lane.
RSMREF_AVX2 __m256 atanOverT8(__m256 t2) {
  __m256 poly = _mm256_set1_ps(kContourAngleCoefficients[0]);
  for (int c = 1; c < kContourAngleTerms; ++c)
    poly = _mm256_add_ps(_mm256_mul_ps(poly, t2), _mm256_set1_ps(kContourAngleCoefficients[c]));
  return poly;
}

RSMREF_AVX2 __m256 contourAngle8(__m256 y, __m256 x) {
  const __m256 ax = _mm256_andnot_ps(_mm256_set1_ps(-0.0f), x);
  const __m256 steep = _mm256_cmp_ps(y, ax, _CMP_GT_OQ);
  const __m256 t = _mm256_div_ps(_mm256_min_ps(ax, y), _mm256_max_ps(ax, y));
  __m256 a = _mm256_mul_ps(atanOverT8(_mm256_mul_ps(t, t)), t);
  a = _mm256_blendv_ps(a, _mm256_sub_ps(_mm256_set1_ps(0.5f * kPi), a), steep);
  return _mm256_blendv_ps(a, _mm256_sub_ps(_mm256_set1_ps(kPi), a), _mm256_cmp_ps(x, _mm256_setzero_ps(), _CMP_LT_OQ));
}

// The contour sum Σ γ · n·(a × b) / |a × b| over the edges (rel[k], rel[k + 1 mod m]) as the scalar's: an edge below
// π/4 by its one-division form, any other by contourAngle (a group whose lanes differ computes both); edges with
// |a × b| = 0 add nothing (the scalar skips them; here they add +0).
RSMREF_AVX2 __m256 contourSum8(const Vec8* rel, int m, const Vec8& nShade) {
  const __m256 zero = _mm256_setzero_ps();
  __m256 sum = zero;
  for (int k = 0; k < m; ++k) {
    const Vec8 &a = rel[k], &b = rel[k + 1 == m ? 0 : k + 1];
    const Vec8 c = cross(a, b);
    const __m256 cc = dot(c, c), along = dot(a, b), across = dot(nShade, c);
    const __m256 edge = _mm256_cmp_ps(cc, zero, _CMP_GT_OQ);
    const __m256 narrow = _mm256_and_ps(_mm256_cmp_ps(along, zero, _CMP_GT_OQ),
                                        _mm256_cmp_ps(cc, _mm256_mul_ps(along, along), _CMP_LE_OQ));
    const int narrowLanes = _mm256_movemask_ps(_mm256_and_ps(edge, narrow)), edgeLanes = _mm256_movemask_ps(edge);
    __m256 term = zero;
    if (narrowLanes != 0) {
      const __m256 r = _mm256_div_ps(_mm256_set1_ps(1.0f), along);
      term = _mm256_mul_ps(atanOverT8(_mm256_mul_ps(cc, _mm256_mul_ps(r, r))), _mm256_mul_ps(across, r));
    }
    if (narrowLanes != edgeLanes) {
      const __m256 len = _mm256_sqrt_ps(cc);
      const __m256 wide = _mm256_mul_ps(contourAngle8(len, along), _mm256_div_ps(across, len));
      term = _mm256_blendv_ps(wide, term, narrow);
    }
    sum = _mm256_add_ps(sum, _mm256_and_ps(edge, term));
  }
  return sum;
}

// texelPatchGeometryTermOf<float> at eight points up to its clipping (count in [3, 8], area > 0): the polygon
// about x, the lanes whose term is not 0 before it (active), and each corner's height over x's horizon.
struct Lanes {
  Vec8 x, nShade, local[8];
  __m256 h[8], above[8];
  __m256 active, allAbove, anyAbove;
};

// (Only the first corner: most groups of eight end here, at 0.)
RSMREF_AVX2 void setUpActive(const Vec8& pShade, const Vec8& nShade, const PatchLight& light, Lanes& l) {
  const Vec8 origin = pShade, nLight = broadcast(light.n);
  l.x = sub(pShade, origin);
  l.nShade = nShade;
  l.local[0] = sub(broadcast(light.corners[0]), origin);
  const __m256 zero = _mm256_setzero_ps();
  l.active = _mm256_and_ps(
      _mm256_cmp_ps(dot(nLight, sub(l.x, l.local[0])), zero, _CMP_GT_OQ),
      _mm256_cmp_ps(dot(nShade, nLight), _mm256_set1_ps(static_cast<float>(kPatchParallelCos)), _CMP_NGT_UQ));
}

// The other corners about x, and each corner's height over x's horizon (after setUpActive at pShade).
RSMREF_AVX2 void setUpHeights(const Vec8& pShade, const PatchLight& light, Lanes& l) {
  const int count = light.count;
  for (int i = 1; i < count; ++i) l.local[i] = sub(broadcast(light.corners[i]), pShade);
  const __m256 zero = _mm256_setzero_ps();
  const Vec8& nShade = l.nShade;
  l.allAbove = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
  l.anyAbove = zero;
  for (int i = 0; i < count; ++i) {
    l.h[i] = dot(nShade, sub(l.local[i], l.x));
    l.above[i] = _mm256_cmp_ps(l.h[i], zero, _CMP_GE_OQ);
    l.allAbove = _mm256_and_ps(l.allAbove, l.above[i]);
    l.anyAbove = _mm256_or_ps(l.anyAbove, l.above[i]);
  }
}

RSMREF_AVX2 void setUp(const Vec8& pShade, const Vec8& nShade, const PatchLight& light, Lanes& l) {
  setUpActive(pShade, nShade, light, l);
  setUpHeights(pShade, light, l);
}

RSMREF_AVX2 __m256 finish(__m256 sum, __m256 active, const PatchLight& light) {
  const __m256 value = _mm256_div_ps(_mm256_andnot_ps(_mm256_set1_ps(-0.0f), _mm256_mul_ps(_mm256_set1_ps(0.5f), sum)),
                                     _mm256_set1_ps(kPi * light.area));
  return _mm256_and_ps(active, value);
}

// The term where every corner is above x's horizon: the polygon is the corners.
RSMREF_AVX2 __m256 unclippedTerm(const Lanes& l, const PatchLight& light) {
  Vec8 rel[8];
  for (int i = 0; i < light.count; ++i) rel[i] = sub(l.local[i], l.x);
  return finish(contourSum8(rel, light.count, l.nShade), l.active, light);
}

// The term where the horizon may cut the polygon. Slot 2i: corner i where it is above; slot 2i + 1: the crossing of
// edge (i, i + 1) where it has one; a dropped slot takes the next kept slot's vertex (cyclically).
RSMREF_AVX2 __m256 clippedTerm(const Lanes& l, const PatchLight& light) {
  const int count = light.count;
  Vec8 slot[16];
  __m256 kept[16];
  __m256i keptCount = _mm256_setzero_si256();
  for (int i = 0; i < count; ++i) {
    const int j = i + 1 == count ? 0 : i + 1;
    slot[2 * i] = l.local[i];
    kept[2 * i] = l.above[i];
    const __m256 t = _mm256_div_ps(l.h[i], _mm256_sub_ps(l.h[i], l.h[j]));
    const Vec8 edge = sub(l.local[j], l.local[i]);
    slot[2 * i + 1] = {_mm256_add_ps(l.local[i].x, _mm256_mul_ps(t, edge.x)),
                       _mm256_add_ps(l.local[i].y, _mm256_mul_ps(t, edge.y)),
                       _mm256_add_ps(l.local[i].z, _mm256_mul_ps(t, edge.z))};
    kept[2 * i + 1] = _mm256_xor_ps(l.above[i], l.above[j]);
    keptCount = _mm256_sub_epi32(keptCount, _mm256_castps_si256(kept[2 * i]));
    keptCount = _mm256_sub_epi32(keptCount, _mm256_castps_si256(kept[2 * i + 1]));
  }
  const __m256 active =
      _mm256_and_ps(l.active, _mm256_castsi256_ps(_mm256_cmpgt_epi32(keptCount, _mm256_set1_epi32(2))));
  // A slot that no lane keeps repeats its successor in every lane: its zero edge is left out, which changes no sum.
  __m256 anyKept[16];
  int slots = 0;
  for (int k = 0; k < 2 * count; ++k)
    if (_mm256_movemask_ps(_mm256_and_ps(kept[k], active)) != 0) {
      slot[slots] = slot[k];
      anyKept[slots++] = kept[k];
    }
  if (slots == 0) return _mm256_setzero_ps();
  Vec8 next = slot[0];
  for (int k = slots - 1; k >= 0; --k) next = select(next, slot[k], anyKept[k]);
  Vec8 rel[16];
  for (int k = slots - 1; k >= 0; --k) {
    next = select(next, slot[k], anyKept[k]);
    rel[k] = sub(next, l.x);
  }
  return finish(contourSum8(rel, slots, l.nShade), active, light);
}

RSMREF_AVX2 Vec8 load(const float* x, const float* y, const float* z, size_t k) {
  return {_mm256_loadu_ps(x + k), _mm256_loadu_ps(y + k), _mm256_loadu_ps(z + k)};
}

// The points of one kind (patchTermsAvx2), packed in order: their positions in NearPoints and their coordinates,
// with room for a last group of eight.
struct PackedPoints {
  std::vector<uint32_t> index;
  std::vector<float> px, py, pz, nx, ny, nz;
  size_t count = 0;
  void clear(size_t room) {
    for (std::vector<float>* a : {&px, &py, &pz, &nx, &ny, &nz}) a->resize(room + 8);
    index.resize(room + 8);
    count = 0;
  }
  // Appends the lanes of mask of the group of eight points from k (the lanes packed to the front, vpermps).
  RSMREF_AVX2 void append(int mask, size_t k, const Vec8& p, const Vec8& n) {
    if (mask == 0) return;
    const __m256i pack = _mm256_load_si256(reinterpret_cast<const __m256i*>(kLaneCompaction.lane[mask]));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(index.data() + count),
                        _mm256_add_epi32(pack, _mm256_set1_epi32(static_cast<int>(k))));
    _mm256_storeu_ps(px.data() + count, _mm256_permutevar8x32_ps(p.x, pack));
    _mm256_storeu_ps(py.data() + count, _mm256_permutevar8x32_ps(p.y, pack));
    _mm256_storeu_ps(pz.data() + count, _mm256_permutevar8x32_ps(p.z, pack));
    _mm256_storeu_ps(nx.data() + count, _mm256_permutevar8x32_ps(n.x, pack));
    _mm256_storeu_ps(ny.data() + count, _mm256_permutevar8x32_ps(n.y, pack));
    _mm256_storeu_ps(nz.data() + count, _mm256_permutevar8x32_ps(n.z, pack));
    count += static_cast<size_t>(__builtin_popcount(static_cast<unsigned>(mask)));
  }
  // A last partial group repeats its last point (its lanes are computed, not stored).
  void padLastGroup() {
    if (count == 0) return;
    for (std::vector<float>* a : {&px, &py, &pz, &nx, &ny, &nz})
      std::fill(a->begin() + static_cast<std::ptrdiff_t>(count), a->begin() + static_cast<std::ptrdiff_t>(count + 8),
                (*a)[count - 1]);
  }
};

template <bool clipped>
__attribute__((target("avx2"))) void termsOfKind(PackedPoints& s, const PatchLight& light, float* out) {
  const size_t n = s.count;
  s.padLastGroup();
  alignas(32) float value[8];
  for (size_t j = 0; j < n; j += 8) {
    Lanes l;
    setUp(load(s.px.data(), s.py.data(), s.pz.data(), j), load(s.nx.data(), s.ny.data(), s.nz.data(), j), light, l);
    _mm256_store_ps(value, clipped ? clippedTerm(l, light) : unclippedTerm(l, light));
    for (size_t k = 0; k < 8 && j + k < n; ++k) out[s.index[j + k]] = value[k];
  }
}

__attribute__((target("avx2"))) void patchTermsAvx2(const NearPoints& s, const PatchLight& light, float* out) {
  const size_t n = s.count;
  thread_local PackedPoints unclipped, clipped;
  unclipped.clear(n);
  clipped.clear(n);
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (size_t k = 0; k < n; k += 8) {
    Lanes l;
    const Vec8 p = load(s.px.data(), s.py.data(), s.pz.data(), k),
               nShade = load(s.nx.data(), s.ny.data(), s.nz.data(), k);
    setUpActive(p, nShade, light, l);
    const __m256 inRange = _mm256_castsi256_ps(
        _mm256_cmpgt_epi32(_mm256_set1_epi32(static_cast<int>(n - k)), lane));  // the padding's lanes are not points
    const __m256 live = _mm256_and_ps(l.active, inRange);
    if (_mm256_movemask_ps(live) == 0) continue;  // 0 at all eight (most often: points on the light's own plane)
    setUpHeights(p, light, l);
    unclipped.append(_mm256_movemask_ps(_mm256_and_ps(live, l.allAbove)), k, p, nShade);
    clipped.append(_mm256_movemask_ps(_mm256_andnot_ps(l.allAbove, _mm256_and_ps(live, l.anyAbove))), k, p, nShade);
  }
  // The rest is 0: inactive, or every corner below x's horizon (nothing kept).
  std::fill(out, out + n, 0.0f);
  termsOfKind<false>(unclipped, light, out);
  termsOfKind<true>(clipped, light, out);
}

}  // namespace

void patchTermsFloat(const NearPoints& points, const PatchLight& light, float* out, bool allowAvx2) {
  // A light without area, or with a polygon the term does not take, is 0 at every point: the scalar term says so.
  const bool simple = light.area > 0.0f && light.count >= 3 && light.count <= 8;
  if (allowAvx2 && simple && cpuHasAvx2())
    patchTermsAvx2(points, light, out);
  else
    patchTermsScalar(points, light, out);
}

}  // namespace rsmref
