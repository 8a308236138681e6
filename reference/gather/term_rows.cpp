// The kernel row's 8-lane vectors are passed between always_inline helpers of this file only: no ABI is involved.
#pragma GCC diagnostic ignored "-Wpsabi"

#include "reference/gather/term_rows.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <immintrin.h>

#include "common/core/cpu.h"
#include "common/core/error.h"
#include "common/core/vpl_kernel_lanes.h"
#include "reference/gather/lane_compaction.h"

namespace rsmref {

namespace {

constexpr size_t kRowEntriesBudget = 16384;  // floats: rows of a 16 × 16 tile in 64 KB
constexpr size_t kMaxRows = 64;

// The bodies below are compiled twice (baseline and AVX2): the same IEEE operations in the same order, so the same
// bits; -ffp-contract=off keeps a * b + c from becoming an FMA.
// Points [first, first + count) into out[0, count).
template <KernelKind kind, bool disc>
__attribute__((always_inline)) inline void kernelRowOf(float minDistance, const SetPointsSoa& s, size_t count,
                                                       const glm::vec3& pVpl, const glm::vec3& nVpl, float area,
                                                       float* out, size_t first = 0) {
  const VplKernel k{kind, disc, minDistance};
  const float *px = s.px.data() + first, *py = s.py.data() + first, *pz = s.pz.data() + first;
  const float *nx = s.nx.data() + first, *ny = s.ny.data() + first, *nz = s.nz.data() + first;
  for (size_t i = 0; i < count; ++i)
    out[i] = vplGeometryTerm(k, glm::vec3(px[i], py[i], pz[i]), glm::vec3(nx[i], ny[i], nz[i]), pVpl, nVpl, area);
}

__attribute__((always_inline)) inline void kernelRowAny(const VplKernel& kernel, const SetPointsSoa& s, size_t count,
                                                        const glm::vec3& pVpl, const glm::vec3& nVpl, float area,
                                                        float* out) {
  // One loop per kernel kind with the kind a constant, so that the kernel's own branch folds away.
  if (kernel.kind == KernelKind::Thesis)
    kernelRowOf<KernelKind::Thesis, true>(kernel.minDistance, s, count, pVpl, nVpl, area, out);
  else if (kernel.discTerm)
    kernelRowOf<KernelKind::Physical, true>(kernel.minDistance, s, count, pVpl, nVpl, area, out);
  else
    kernelRowOf<KernelKind::Physical, false>(kernel.minDistance, s, count, pVpl, nVpl, area, out);
}

// kernelRowOf eight points at a time (vplGeometryTermLanes: the same operations lane by lane), a block whose lanes
// all fail the cosines' or the distance's test stored as +0 without its two divisions (the divisions bound the row's
// time, and a pixel light in the plane of a tile's points has every block so). Returns whether any lane passed.
using Lanes8 = float __attribute__((vector_size(32)));

template <KernelKind kind, bool disc>
__attribute__((target("avx2"), always_inline)) inline bool kernelRowLanes(float minDistance, const SetPointsSoa& s,
                                                                          size_t count, const glm::vec3& pVpl,
                                                                          const glm::vec3& nVpl, float area,
                                                                          float* out) {
  const VplKernel k{kind, disc, minDistance};
  auto load = [](const float* p) {
    Lanes8 v;
    std::memcpy(&v, p, sizeof v);
    return v;
  };
  const Lanes8 zero{}, px = zero + pVpl.x, py = zero + pVpl.y, pz = zero + pVpl.z;
  const Lanes8 nx = zero + nVpl.x, ny = zero + nVpl.y, nz = zero + nVpl.z, a = zero + area;
  int any = 0;
  size_t i = 0;
  for (; i + 8 <= count; i += 8) {
    const VplPairLanes<Lanes8> q = vplPairLanes(load(&s.px[i]), load(&s.py[i]), load(&s.pz[i]), load(&s.nx[i]),
                                                load(&s.ny[i]), load(&s.nz[i]), px, py, pz, nx, ny, nz);
    const Lanes8 pass = reinterpret_cast<Lanes8>((q.d2 > zero) & (q.cosVplTimesD > zero) & (q.cosShadeTimesD > zero));
    const int lanes = _mm256_movemask_ps(reinterpret_cast<__m256>(pass));
    any |= lanes;
    if (lanes == 0) {
      std::memcpy(out + i, &zero, sizeof zero);
    } else {
      const Lanes8 g = vplGeometryTermOfPair(k, q, a);
      std::memcpy(out + i, &g, sizeof g);
    }
  }
  kernelRowOf<kind, disc>(minDistance, s, count - i, pVpl, nVpl, area, out + i, i);
  for (; i < count; ++i) any |= out[i] != 0.0f ? 1 : 0;
  return any != 0;
}

__attribute__((target("avx2"))) bool kernelRowAvx2(const VplKernel& kernel, const SetPointsSoa& s, size_t count,
                                                   const glm::vec3& pVpl, const glm::vec3& nVpl, float area,
                                                   float* out) {
  if (kernel.kind == KernelKind::Thesis)
    return kernelRowLanes<KernelKind::Thesis, true>(kernel.minDistance, s, count, pVpl, nVpl, area, out);
  if (kernel.discTerm)
    return kernelRowLanes<KernelKind::Physical, true>(kernel.minDistance, s, count, pVpl, nVpl, area, out);
  return kernelRowLanes<KernelKind::Physical, false>(kernel.minDistance, s, count, pVpl, nVpl, area, out);
}
void kernelRowBaseline(const VplKernel& kernel, const SetPointsSoa& s, size_t count, const glm::vec3& pVpl,
                       const glm::vec3& nVpl, float area, float* out) {
  kernelRowAny(kernel, s, count, pVpl, nVpl, area, out);
}

// The row's terms over [lo, hi) into both sums, all three channels in one pass over the entries.
__attribute__((always_inline)) inline void addRowOf(const glm::vec3& flux, const float* row, size_t lo, size_t hi,
                                                    SetSums& visible, SetSums& all) {
  double *vx = visible.x.data(), *vy = visible.y.data(), *vz = visible.z.data();
  double *ax = all.x.data(), *ay = all.y.data(), *az = all.z.data();
  const float fx = flux.x, fy = flux.y, fz = flux.z;
  for (size_t i = lo; i < hi; ++i) {
    const float e = row[i];
    const float g = std::fabs(e);
    const bool term = g != 0.0f, seen = term && !std::signbit(e);
    const double cx = static_cast<double>(fx * g), cy = static_cast<double>(fy * g), cz = static_cast<double>(fz * g);
    ax[i] += term ? cx : 0.0;
    ay[i] += term ? cy : 0.0;
    az[i] += term ? cz : 0.0;
    vx[i] += seen ? cx : 0.0;
    vy[i] += seen ? cy : 0.0;
    vz[i] += seen ? cz : 0.0;
  }
}

// Four entries of a row as addRowOf reads them: the term's magnitude g, and as double-lane masks whether it is a
// term (g != 0, true for NaN) and whether it was seen (a term whose sign bit is clear: not occluded).
struct RowBlock {
  __m128 g;
  __m256d term, seen;
};

__attribute__((target("avx2"), always_inline)) inline __m256d wideMask(__m128 mask) {
  return _mm256_castsi256_pd(_mm256_cvtepi32_epi64(_mm_castps_si128(mask)));
}

// inRange: the lanes read (the others as 0).
__attribute__((target("avx2"), always_inline)) inline RowBlock rowBlock(const float* entries, __m128 inRange) {
  const __m128i signBit = _mm_set1_epi32(static_cast<int>(0x80000000u));
  const __m128 e = _mm_and_ps(_mm_loadu_ps(entries), inRange);
  const __m128 g = _mm_andnot_ps(_mm_castsi128_ps(signBit), e);
  const __m128 term = _mm_cmp_ps(g, _mm_setzero_ps(), _CMP_NEQ_UQ);
  const __m128 signSet = _mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(_mm_castps_si128(e), signBit), signBit));
  return {g, wideMask(term), wideMask(_mm_andnot_ps(signSet, term))};
}

// addRowOf four entries at a time: the same products, conversions and adds, the selects as masks (a false lane adds
// +0.0, as the ternary does).
__attribute__((target("avx2"))) void addRowAvx2(const glm::vec3& flux, const float* row, size_t lo, size_t hi,
                                                SetSums& visible, SetSums& all) {
  double* const vs[3] = {visible.x.data(), visible.y.data(), visible.z.data()};
  double* const as[3] = {all.x.data(), all.y.data(), all.z.data()};
  const __m128 f[3] = {_mm_set1_ps(flux.x), _mm_set1_ps(flux.y), _mm_set1_ps(flux.z)};
  size_t i = lo;
  for (; i + 4 <= hi; i += 4) {
    const RowBlock b = rowBlock(row + i, _mm_castsi128_ps(_mm_set1_epi32(-1)));
    if (_mm256_movemask_pd(b.term) == 0) continue;  // adding +0.0 changes no sum (none is −0.0)
    for (int c = 0; c < 3; ++c) {
      const __m256d value = _mm256_cvtps_pd(_mm_mul_ps(f[c], b.g));
      _mm256_storeu_pd(as[c] + i, _mm256_add_pd(_mm256_loadu_pd(as[c] + i), _mm256_and_pd(b.term, value)));
      _mm256_storeu_pd(vs[c] + i, _mm256_add_pd(_mm256_loadu_pd(vs[c] + i), _mm256_and_pd(b.seen, value)));
    }
  }
  if (i < hi) addRowOf(flux, row, i, hi, visible, all);
}
void addRowBaseline(const glm::vec3& flux, const float* row, size_t lo, size_t hi, SetSums& visible, SetSums& all) {
  addRowOf(flux, row, lo, hi, visible, all);
}

// addRowAvx2 of rows[0, n) (n ≤ kRowsPerPass) over the union of their ranges, in one pass: per point the same adds in
// the same order (a row's lanes outside its range, or without a term, add +0.0, which changes no sum), the sums
// loaded and stored once per block of four for all n rows.
// sameRange: every row's range is the union (no lane needs its range tested).
template <size_t n, bool sameRange>
__attribute__((target("avx2"))) void addRowsAvx2(const RowTerms* rows, SetSums& visible, SetSums& all) {
  double* const vs[3] = {visible.x.data(), visible.y.data(), visible.z.data()};
  double* const as[3] = {all.x.data(), all.y.data(), all.z.data()};
  __m128 f[n][3];
  __m128i lo[n], hi[n];
  size_t first = rows[0].lo, last = rows[0].hi;
  for (size_t r = 0; r < n; ++r) {
    f[r][0] = _mm_set1_ps(rows[r].flux.x), f[r][1] = _mm_set1_ps(rows[r].flux.y), f[r][2] = _mm_set1_ps(rows[r].flux.z);
    lo[r] = _mm_set1_epi32(static_cast<int>(rows[r].lo) - 1);
    hi[r] = _mm_set1_epi32(static_cast<int>(rows[r].hi));
    first = std::min(first, rows[r].lo);
    last = std::max(last, rows[r].hi);
  }
  size_t i = first;
  for (; i + 4 <= last; i += 4) {
    const __m128i lane = _mm_add_epi32(_mm_set1_epi32(static_cast<int>(i)), _mm_setr_epi32(0, 1, 2, 3));
    RowBlock b[n];
    int any = 0;
    for (size_t r = 0; r < n; ++r) {
      const __m128 inRange =
          sameRange ? _mm_castsi128_ps(_mm_set1_epi32(-1))
                    : _mm_castsi128_ps(_mm_and_si128(_mm_cmpgt_epi32(lane, lo[r]), _mm_cmpgt_epi32(hi[r], lane)));
      b[r] = rowBlock(rows[r].entries + i, inRange);
      any |= _mm256_movemask_pd(b[r].term);
    }
    if (any == 0) continue;  // adding +0.0 changes no sum (none is −0.0)
    for (int c = 0; c < 3; ++c) {
      __m256d sumAll = _mm256_loadu_pd(as[c] + i), sumSeen = _mm256_loadu_pd(vs[c] + i);
      for (size_t r = 0; r < n; ++r) {
        const __m256d value = _mm256_cvtps_pd(_mm_mul_ps(f[r][c], b[r].g));
        sumAll = _mm256_add_pd(sumAll, _mm256_and_pd(b[r].term, value));
        sumSeen = _mm256_add_pd(sumSeen, _mm256_and_pd(b[r].seen, value));
      }
      _mm256_storeu_pd(as[c] + i, sumAll);
      _mm256_storeu_pd(vs[c] + i, sumSeen);
    }
  }
  for (; i < last; ++i)
    for (size_t r = 0; r < n; ++r)
      if (i >= rows[r].lo && i < rows[r].hi) addRowOf(rows[r].flux, rows[r].entries, i, i + 1, visible, all);
}

size_t positiveEntriesBaseline(const float* row, size_t count, uint32_t* index, uint32_t* blockStart) {
  size_t n = 0;
  for (size_t i = 0; i < count; ++i) {
    if (blockStart && i % kEntryBlock == 0) blockStart[i / kEntryBlock] = static_cast<uint32_t>(n);
    index[n] = static_cast<uint32_t>(i);
    n += row[i] > 0.0f;
  }
  if (blockStart) blockStart[(count + kEntryBlock - 1) / kEntryBlock] = static_cast<uint32_t>(n);
  return n;
}

__attribute__((target("avx2"))) size_t positiveEntriesAvx2(const float* row, size_t count, uint32_t* index,
                                                           uint32_t* blockStart) {
  static_assert(kEntryBlock == 8, "one block per eight-lane compaction");
  size_t n = 0, i = 0;
  const __m256 zero = _mm256_setzero_ps();
  for (; i + 8 <= count; i += 8) {
    if (blockStart) blockStart[i / kEntryBlock] = static_cast<uint32_t>(n);
    const int mask = _mm256_movemask_ps(_mm256_cmp_ps(_mm256_loadu_ps(row + i), zero, _CMP_GT_OQ));
    const __m256i lanes = _mm256_load_si256(reinterpret_cast<const __m256i*>(kLaneCompaction.lane[mask]));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(index + n),
                        _mm256_add_epi32(lanes, _mm256_set1_epi32(static_cast<int>(i))));
    n += static_cast<size_t>(__builtin_popcount(static_cast<unsigned>(mask)));
  }
  if (blockStart && i < count) blockStart[i / kEntryBlock] = static_cast<uint32_t>(n);
  for (; i < count; ++i) {
    index[n] = static_cast<uint32_t>(i);
    n += row[i] > 0.0f;
  }
  if (blockStart) blockStart[(count + kEntryBlock - 1) / kEntryBlock] = static_cast<uint32_t>(n);
  return n;
}

size_t roundUpToPowerOfTwo(size_t n) {
  size_t p = 1;
  while (p < n) p *= 2;
  return p;
}

}  // namespace

SetPointsSoa::SetPointsSoa(const glm::vec3* p, const glm::vec3* n, size_t count)
    : px(count), py(count), pz(count), nx(count), ny(count), nz(count) {
  for (size_t i = 0; i < count; ++i) {
    px[i] = p[i].x;
    py[i] = p[i].y;
    pz[i] = p[i].z;
    nx[i] = n[i].x;
    ny[i] = n[i].y;
    nz[i] = n[i].z;
  }
}

// The world axis n lies along (two components exactly 0, the third ±1), else −1.
int worldAxisOf(const glm::vec3& n) {
  for (int k = 0; k < 3; ++k)
    if (n[(k + 1) % 3] == 0.0f && n[(k + 2) % 3] == 0.0f && (n[k] == 1.0f || n[k] == -1.0f)) return k;
  return -1;
}

AxisPlane axisPlaneOf(const glm::vec3* p, const glm::vec3* n, size_t count) {
  AxisPlane plane;
  if (count == 0) return plane;
  const glm::vec3 n0 = n[0];
  for (size_t i = 1; i < count; ++i)
    if (!(n[i] == n0)) return plane;
  plane.axis = worldAxisOf(n0);
  if (plane.axis < 0) return plane;
  plane.sign = n0[plane.axis];
  plane.lower = plane.upper = p[0][plane.axis];
  for (size_t i = 1; i < count; ++i) {
    plane.lower = std::min(plane.lower, p[i][plane.axis]);
    plane.upper = std::max(plane.upper, p[i][plane.axis]);
  }
  // A NaN coordinate: no claim.
  if (!(plane.lower <= plane.upper)) plane.axis = -1;
  return plane;
}

bool behindAxisPlane(const AxisPlane& plane, const glm::vec3& pLight) {
  if (plane.axis < 0) return false;
  // −n·(x − x_p) > 0 needs x[axis] < x_p[axis] where n[axis] = +1 (> where −1).
  const float c = pLight[plane.axis];
  return plane.sign > 0.0f ? plane.lower >= c : plane.upper <= c;
}

bool boxBehindAxisLight(const glm::vec3& pLight, const glm::vec3& nLight, const glm::vec3& lower,
                        const glm::vec3& upper) {
  const int k = worldAxisOf(nLight);
  if (k < 0) return false;
  // n_p·(x − x_p) > 0 needs x[k] > x_p[k] where n_p[k] = +1 (< where −1).
  return nLight[k] > 0.0f ? upper[k] <= pLight[k] : lower[k] >= pLight[k];
}

bool kernelRow(const VplKernel& kernel, const SetPointsSoa& points, size_t count, const glm::vec3& pVpl,
               const glm::vec3& nVpl, float area, float* out, bool allowAvx2) {
  if (allowAvx2 && cpuHasAvx2()) return kernelRowAvx2(kernel, points, count, pVpl, nVpl, area, out);
  kernelRowBaseline(kernel, points, count, pVpl, nVpl, area, out);
  return true;
}

void addRow(const glm::vec3& flux, const float* row, size_t lo, size_t hi, SetSums& withVisibility,
            SetSums& withoutVisibility, bool allowAvx2) {
  if (allowAvx2 && cpuHasAvx2())
    addRowAvx2(flux, row, lo, hi, withVisibility, withoutVisibility);
  else
    addRowBaseline(flux, row, lo, hi, withVisibility, withoutVisibility);
}

void addRows(const RowTerms* rows, size_t n, SetSums& withVisibility, SetSums& withoutVisibility, bool allowAvx2) {
  if (!(allowAvx2 && cpuHasAvx2())) {
    for (size_t r = 0; r < n; ++r)
      addRow(rows[r].flux, rows[r].entries, rows[r].lo, rows[r].hi, withVisibility, withoutVisibility, false);
    return;
  }
  for (size_t r = 0; r < n; r += kRowsPerPass) {
    static_assert(kRowsPerPass == 4, "one pass per count below");
    const size_t m = std::min(kRowsPerPass, n - r);
    bool same = true;
    for (size_t k = 1; k < m; ++k) same = same && rows[r + k].lo == rows[r].lo && rows[r + k].hi == rows[r].hi;
    switch (m * 2 + (same ? 1 : 0)) {
      case 2:
      case 3:
        addRowAvx2(rows[r].flux, rows[r].entries, rows[r].lo, rows[r].hi, withVisibility, withoutVisibility);
        break;
      case 4:
        addRowsAvx2<2, false>(rows + r, withVisibility, withoutVisibility);
        break;
      case 5:
        addRowsAvx2<2, true>(rows + r, withVisibility, withoutVisibility);
        break;
      case 6:
        addRowsAvx2<3, false>(rows + r, withVisibility, withoutVisibility);
        break;
      case 7:
        addRowsAvx2<3, true>(rows + r, withVisibility, withoutVisibility);
        break;
      case 8:
        addRowsAvx2<4, false>(rows + r, withVisibility, withoutVisibility);
        break;
      default:
        addRowsAvx2<4, true>(rows + r, withVisibility, withoutVisibility);
        break;
    }
  }
}

size_t positiveEntries(const float* row, size_t count, uint32_t* index, bool allowAvx2, uint32_t* blockStart) {
  return allowAvx2 && cpuHasAvx2() ? positiveEntriesAvx2(row, count, index, blockStart)
                                   : positiveEntriesBaseline(row, count, index, blockStart);
}

void entryBlockStarts(const uint32_t* index, size_t n, size_t limit, uint32_t* blockStart) {
  const size_t blocks = (limit + kEntryBlock - 1) / kEntryBlock;
  size_t k = 0;
  for (size_t b = 0; b <= blocks; ++b) {
    const size_t below = std::min(b * kEntryBlock, limit);
    while (k < n && index[k] < below) ++k;
    blockStart[b] = static_cast<uint32_t>(b == blocks ? n : k);
  }
}

TermRows::TermRows(RTCScene scene, const glm::vec3* rayEnd, size_t count, int capacity)
    : scene_(scene),
      endX_(count),
      endY_(count),
      endZ_(count),
      count_(count),
      capacity_(roundUpToPowerOfTwo(std::max(static_cast<size_t>(std::max(capacity, 1)),
                                             std::min(kMaxRows, kRowEntriesBudget / std::max<size_t>(count, 1))))),
      entries_(capacity_ * count),
      info_(capacity_),
      visible_(count),
      all_(count) {
  // A waiting ray names its entry by a 32-bit offset (sets are at most 1024 points, 64 rows).
  if (entries_.size() > UINT32_MAX) throw Error("gather: a set too large for its term rows");
  for (size_t i = 0; i < count; ++i) endX_[i] = rayEnd[i].x, endY_[i] = rayEnd[i].y, endZ_[i] = rayEnd[i].z;
  rtcInitIntersectContext(&context_);
  context_.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  // Lanes a packet never fills are invalid but must still hold numbers: Debian's Embree asserts on garbage there
  // (seen when a tile's only packet is partly filled, which the estimator's window makes common).
  RTCRay8& r = packet_.rays;
  for (int k = 0; k < kPacketRays; ++k) {
    r.org_x[k] = r.org_y[k] = r.org_z[k] = 0.0f;
    r.dir_x[k] = r.dir_y[k] = r.dir_z[k] = 0.0f;
    r.tnear[k] = r.time[k] = 0.0f;
    r.tfar[k] = 1.0f;  // the segment ends at the lifted receiver point
    r.mask[k] = 0xFFFFFFFFu;
    r.id[k] = static_cast<unsigned>(k);
    r.flags[k] = 0;
    packet_.valid[k] = 0;
    packet_.entry[k] = 0;
  }
}

size_t TermRows::reserve(int n) {
  if (n < 1 || static_cast<size_t>(n) > capacity_) throw Error("gather: a term group larger than the row queue");
  if (tail_ != committed_) throw Error("gather: rows reserved before the last ones were committed");
  if (tail_ - head_ + static_cast<size_t>(n) > capacity_) {
    castPacket();
    addReadyRows(false);
  }
  const size_t first = tail_;
  tail_ += static_cast<size_t>(n);
  return first;
}

void TermRows::castPacket() {
  const int n = packet_.count;
  if (n == 0) return;
  RTCRay8& r = packet_.rays;
  for (int k = 0; k < kPacketRays; ++k) packet_.valid[k] = k < n ? -1 : 0;
  rtcOccluded8(packet_.valid, scene_, &context_, &r);
  uint32_t hit = 0;  // Embree sets tfar = −inf on a hit
  for (int k = 0; k < kPacketRays; k += 4) {
    const __m128 tfar = _mm_load_ps(r.tfar + k);
    hit |= static_cast<uint32_t>(_mm_movemask_ps(_mm_cmplt_ps(tfar, _mm_setzero_ps()))) << k;
    _mm_store_ps(r.tfar + k, _mm_set1_ps(1.0f));  // the segment ends at the lifted receiver point
  }
  hit &= (1u << n) - 1u;
  for (uint32_t m = hit; m != 0; m &= m - 1) {
    float& e = entries_[packet_.entry[__builtin_ctz(m)]];
    e = -e;
    ++occluded_;
  }
  cast_ += static_cast<uint64_t>(n);
  answered_ = queued_;
  packet_.count = 0;
}

void TermRows::rays(size_t r, const uint32_t* index, size_t n, const glm::vec3& origin) {
  RTCRay8& p = packet_.rays;
  const float* __restrict ex = endX_.data(), * __restrict ey = endY_.data(), * __restrict ez = endZ_.data();
  float* __restrict dx = p.dir_x, * __restrict dy = p.dir_y, * __restrict dz = p.dir_z;
  uint32_t* __restrict entry = packet_.entry;
  const uint32_t base = entryOffset(r, 0);
  int k = packet_.count;
  for (size_t j = 0; j < n;) {
    const size_t m = std::min(static_cast<size_t>(kPacketRays - k), n - j);
    // The origin in the lanes this run fills: a whole packet's in one loop that vectorizes.
    if (m == kPacketRays)
      for (int l = 0; l < kPacketRays; ++l) p.org_x[l] = origin.x, p.org_y[l] = origin.y, p.org_z[l] = origin.z;
    else
      for (int l = k; l < k + static_cast<int>(m); ++l)
        p.org_x[l] = origin.x, p.org_y[l] = origin.y, p.org_z[l] = origin.z;
    const uint32_t* in = index + j;
    float *x = dx + k, *y = dy + k, *z = dz + k;
    uint32_t* e = entry + k;
    size_t q = 0;
    // Four consecutive points (most runs of survivors; the index increases, so its ends tell): consecutive ray ends,
    // the same subtractions four at a time (SSE, the baseline's).
    const __m128 ox = _mm_set1_ps(origin.x), oy = _mm_set1_ps(origin.y), oz = _mm_set1_ps(origin.z);
    for (; q + 4 <= m && in[q + 3] - in[q] == 3; q += 4) {
      const uint32_t i0 = in[q];
      _mm_storeu_ps(x + q, _mm_sub_ps(_mm_loadu_ps(ex + i0), ox));
      _mm_storeu_ps(y + q, _mm_sub_ps(_mm_loadu_ps(ey + i0), oy));
      _mm_storeu_ps(z + q, _mm_sub_ps(_mm_loadu_ps(ez + i0), oz));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(e + q),
                       _mm_add_epi32(_mm_set1_epi32(static_cast<int>(base + i0)), _mm_setr_epi32(0, 1, 2, 3)));
    }
    for (; q < m; ++q) {
      const uint32_t i = in[q];
      x[q] = ex[i] - origin.x;
      y[q] = ey[i] - origin.y;
      z[q] = ez[i] - origin.z;
      e[q] = base + i;
    }
    k += static_cast<int>(m);
    j += m;
    queued_ += m;
    if (k == kPacketRays) {
      packet_.count = k;
      castPacket();
      k = 0;
    }
  }
  packet_.count = k;
}

void TermRows::commit(size_t r, const glm::vec3& flux, size_t lo, size_t hi) {
  if (r != committed_) throw Error("gather: rows committed out of order");
  RowInfo& info = info_[r & (capacity_ - 1)];
  info.lastRay = queued_;  // its own rays and every earlier row's
  info.flux = flux;
  info.lo = lo;
  info.hi = hi;
  ++committed_;
  addReadyRows(true);
}

void TermRows::addReadyRows(bool wholePasses) {
  RowTerms ready[kRowsPerPass];
  while (head_ < committed_) {
    size_t n = 0;
    while (n < kRowsPerPass && head_ + n < committed_) {
      const RowInfo& info = info_[(head_ + n) & (capacity_ - 1)];
      if (info.lastRay > answered_) break;  // the rows after it were committed later: not ready either
      ready[n] = {info.flux, row(head_ + n), info.lo, info.hi};
      ++n;
    }
    if (n == 0 || (wholePasses && n < kRowsPerPass)) break;  // ready rows wait for the next, to be added with them
    addRows(ready, n, visible_, all_);
    head_ += n;
  }
}

void TermRows::finish() {
  castPacket();
  addReadyRows(false);
}

}  // namespace rsmref
