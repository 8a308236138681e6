#include "reference/gather/term_rows.h"

#include <algorithm>

#include "common/core/cpu.h"
#include "common/core/error.h"

namespace rsmref {

namespace {

constexpr int kPacket = 16;
constexpr size_t kRowEntriesBudget = 16384;  // floats: rows of a 16 × 16 tile in 64 KB
constexpr size_t kMaxRows = 64;

// The bodies below are compiled twice (baseline and AVX2): the same IEEE operations in the same order, so the same
// bits; -ffp-contract=off keeps a * b + c from becoming an FMA.
template <KernelKind kind, bool disc>
__attribute__((always_inline)) inline void kernelRowOf(float minDistance, const SetPointsSoa& s, size_t count,
                                                       const glm::vec3& pVpl, const glm::vec3& nVpl, float area,
                                                       float* out) {
  const VplKernel k{kind, disc, minDistance};
  const float *px = s.px.data(), *py = s.py.data(), *pz = s.pz.data();
  const float *nx = s.nx.data(), *ny = s.ny.data(), *nz = s.nz.data();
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

__attribute__((target("avx2"))) void kernelRowAvx2(const VplKernel& kernel, const SetPointsSoa& s, size_t count,
                                                   const glm::vec3& pVpl, const glm::vec3& nVpl, float area,
                                                   float* out) {
  kernelRowAny(kernel, s, count, pVpl, nVpl, area, out);
}
void kernelRowBaseline(const VplKernel& kernel, const SetPointsSoa& s, size_t count, const glm::vec3& pVpl,
                       const glm::vec3& nVpl, float area, float* out) {
  kernelRowAny(kernel, s, count, pVpl, nVpl, area, out);
}

__attribute__((always_inline)) inline void addChannel(float flux, const float* row, size_t lo, size_t hi, double* sum) {
  for (size_t i = lo; i < hi; ++i) {
    const float e = row[i];
    const double c = static_cast<double>(flux * e);
    sum[i] += e != 0.0f ? c : 0.0;
  }
}

__attribute__((target("avx2"))) void addRowAvx2(const glm::vec3& flux, const float* row, size_t lo, size_t hi,
                                                SetSums& sums) {
  addChannel(flux.x, row, lo, hi, sums.x.data());
  addChannel(flux.y, row, lo, hi, sums.y.data());
  addChannel(flux.z, row, lo, hi, sums.z.data());
}
void addRowBaseline(const glm::vec3& flux, const float* row, size_t lo, size_t hi, SetSums& sums) {
  addChannel(flux.x, row, lo, hi, sums.x.data());
  addChannel(flux.y, row, lo, hi, sums.y.data());
  addChannel(flux.z, row, lo, hi, sums.z.data());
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

void kernelRow(const VplKernel& kernel, const SetPointsSoa& points, size_t count, const glm::vec3& pVpl,
               const glm::vec3& nVpl, float area, float* out, bool allowAvx2) {
  if (allowAvx2 && cpuHasAvx2())
    kernelRowAvx2(kernel, points, count, pVpl, nVpl, area, out);
  else
    kernelRowBaseline(kernel, points, count, pVpl, nVpl, area, out);
}

void addRow(const glm::vec3& flux, const float* row, size_t lo, size_t hi, SetSums& sums, bool allowAvx2) {
  if (allowAvx2 && cpuHasAvx2())
    addRowAvx2(flux, row, lo, hi, sums);
  else
    addRowBaseline(flux, row, lo, hi, sums);
}

size_t positiveEntries(const float* row, size_t count, uint32_t* index) {
  size_t n = 0;
  for (size_t i = 0; i < count; ++i) {
    index[n] = static_cast<uint32_t>(i);
    n += row[i] > 0.0f;
  }
  return n;
}

TermRows::TermRows(RTCScene scene, const glm::vec3* rayEnd, size_t count, int capacity)
    : scene_(scene),
      rayEnd_(rayEnd),
      count_(count),
      capacity_(roundUpToPowerOfTwo(std::max(static_cast<size_t>(std::max(capacity, 1)),
                                             std::min(kMaxRows, kRowEntriesBudget / std::max<size_t>(count, 1))))),
      entries_(capacity_ * count),
      info_(capacity_),
      sums_(count) {
  rtcInitIntersectContext(&context_);
  context_.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  // Lanes a packet never fills are invalid but must still hold numbers: Debian's Embree asserts on garbage there
  // (seen when a tile's only packet is partly filled, which the estimator's window makes common).
  RTCRay16& r = packet_.rays;
  for (int k = 0; k < kPacket; ++k) {
    r.org_x[k] = r.org_y[k] = r.org_z[k] = 0.0f;
    r.dir_x[k] = r.dir_y[k] = r.dir_z[k] = 0.0f;
    r.tfar[k] = r.tnear[k] = r.time[k] = 0.0f;
    r.mask[k] = 0xFFFFFFFFu;
    r.id[k] = static_cast<unsigned>(k);
    r.flags[k] = 0;
    packet_.valid[k] = 0;
    packet_.entry[k] = nullptr;
  }
}

size_t TermRows::reserve(int n) {
  if (n < 1 || static_cast<size_t>(n) > capacity_) throw Error("gather: a term group larger than the row queue");
  if (tail_ != committed_) throw Error("gather: rows reserved before the last ones were committed");
  if (tail_ - head_ + static_cast<size_t>(n) > capacity_) {
    castPacket();
    addReadyRows();
  }
  const size_t first = tail_;
  tail_ += static_cast<size_t>(n);
  return first;
}

void TermRows::ray(size_t r, size_t i, const glm::vec3& origin) {
  const int k = packet_.count;
  const glm::vec3 dir = rayEnd_[i] - origin;
  RTCRay16& rays = packet_.rays;
  rays.org_x[k] = origin.x;
  rays.org_y[k] = origin.y;
  rays.org_z[k] = origin.z;
  rays.dir_x[k] = dir.x;
  rays.dir_y[k] = dir.y;
  rays.dir_z[k] = dir.z;
  rays.tfar[k] = 1.0f;  // the segment ends at the lifted receiver point
  packet_.valid[k] = -1;
  packet_.entry[k] = row(r) + i;
  ++queued_;
  if (++packet_.count == kPacket) castPacket();
}

void TermRows::castPacket() {
  if (packet_.count == 0) return;
  for (int k = packet_.count; k < kPacket; ++k) packet_.valid[k] = 0;
  rtcOccluded16(packet_.valid, scene_, &context_, &packet_.rays);
  for (int k = 0; k < packet_.count; ++k)
    if (packet_.rays.tfar[k] < 0.0f) {  // Embree sets tfar = −inf on a hit
      *packet_.entry[k] = 0.0f;
      ++occluded_;
    }
  cast_ += static_cast<uint64_t>(packet_.count);
  answered_ = queued_;
  packet_.count = 0;
}

void TermRows::commit(size_t r, const glm::vec3& flux, size_t lo, size_t hi) {
  if (r != committed_) throw Error("gather: rows committed out of order");
  RowInfo& info = info_[r & (capacity_ - 1)];
  info.lastRay = queued_;  // its own rays and every earlier row's
  info.flux = flux;
  info.lo = lo;
  info.hi = hi;
  ++committed_;
  addReadyRows();
}

void TermRows::addReadyRows() {
  for (; head_ < committed_; ++head_) {
    const RowInfo& info = info_[head_ & (capacity_ - 1)];
    if (info.lastRay > answered_) break;
    addRow(info.flux, row(head_), info.lo, info.hi, sums_);
  }
}

void TermRows::finish() {
  castPacket();
  addReadyRows();
}

}  // namespace rsmref
