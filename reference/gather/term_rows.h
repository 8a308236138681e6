#pragma once
// The gather's terms for one set of shading points, queued as rows: a row is one pixel light's term at every point
// of the set (0 where it adds nothing), and rows reach the double-precision sums in the order they were queued,
// which is pixel-light order. A row's entries whose visibility needs a ray wait for its answer (rays go in coherent
// packets of 8, rtcOccluded8, packets spanning rows); an occluded entry gets its sign bit set (−g: a term of the
// sum without visibility only). Rows reach the sums only when every earlier row has and their own rays are
// answered, so each point's sums keep the order, and the bits, of adding its terms one by one; a row's add is one
// loop over the points, which the compiler vectorizes (and cpuHasAvx2() runs an AVX2 build of: the same operations
// lane by lane, so the same bits).
//
// Adding a row: for each point i with a term g = |row[i]| ≠ 0, per channel sum[i] += double(flux · g), the float
// product rounded first, as glm::dvec3(flux * g); the sum with visibility only where the sign bit is clear. Adding 0
// where a point has no term changes no sum (a sum that starts at +0 is never −0); for a finite flux an entry of 0
// gives the same 0 whether or not it was a term.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <embree3/rtcore.h>
#include <glm/vec3.hpp>

#include "common/core/vpl_kernel.h"

namespace rsmref {

// Double-precision sums of a set's points, one array per channel.
struct SetSums {
  std::vector<double> x, y, z;
  explicit SetSums(size_t count) : x(count, 0.0), y(count, 0.0), z(count, 0.0) {}
};

// The shading points of a set as separate arrays (for the vectorized kernel).
struct SetPointsSoa {
  std::vector<float> px, py, pz, nx, ny, nz;
  SetPointsSoa(const glm::vec3* p, const glm::vec3* n, size_t count);
};

// out[i] = vplGeometryTerm(kernel, p_i, n_i, pVpl, nVpl, area) for every point of the set. allowAvx2 = false: the
// baseline build even where the CPU has AVX2 (for the tests: both give the same bits). False only when every entry
// is +0 (true may still have none positive).
bool kernelRow(const VplKernel& kernel, const SetPointsSoa& points, size_t count, const glm::vec3& pVpl,
               const glm::vec3& nVpl, float area, float* out, bool allowAvx2 = true);

// Adds the row's terms over [lo, hi) (see above) to withVisibility (entries whose sign bit is clear) and to
// withoutVisibility (all).
void addRow(const glm::vec3& flux, const float* row, size_t lo, size_t hi, SetSums& withVisibility,
            SetSums& withoutVisibility, bool allowAvx2 = true);

// A row's terms as addRow takes them: its entries are read over [lo, hi).
struct RowTerms {
  glm::vec3 flux{0.0f};
  const float* entries = nullptr;
  size_t lo = 0, hi = 0;
};

// addRow of rows[0], then rows[1], ... rows[n − 1]: the same sums, with AVX2 in one pass over up to kRowsPerPass rows
// (each sum loaded and stored once for them all). Every row's entries must be readable over the union of the ranges
// (entries outside a row's own range are read and taken as 0).
constexpr size_t kRowsPerPass = 4;
void addRows(const RowTerms* rows, size_t n, SetSums& withVisibility, SetSums& withoutVisibility,
             bool allowAvx2 = true);

// Positions i in [0, count) with row[i] > 0, in order, into index (room for count + 8); returns how many. Where
// blockStart is given (room for count / kEntryBlock + 2), blockStart[b] is how many of them lie below b · kEntryBlock,
// for b in [0, ⌈count / kEntryBlock⌉] (the last: all of them): the runs of index within each block, without a search.
constexpr size_t kEntryBlock = 8;
size_t positiveEntries(const float* row, size_t count, uint32_t* index, bool allowAvx2 = true,
                       uint32_t* blockStart = nullptr);
// blockStart as positiveEntries writes it, for the count increasing positions index[0, n) below `limit`.
void entryBlockStarts(const uint32_t* index, size_t n, size_t limit, uint32_t* blockStart);

// Points that share one normal n along a world axis (two components exactly 0, the third ±1), their coordinates along
// it in [lower, upper]. For such points vplGeometryTerm's n·(x_p − x) is exactly ±(x_p[axis] − x[axis]) (the products
// by 0 add ±0, the subtraction's sign is exact), so a pixel light at or behind their plane (behindAxisPlane) gives +0
// at every point: its row needs no kernel. axis −1: not such a set.
struct AxisPlane {
  int axis = -1;
  float sign = 0.0f, lower = 0.0f, upper = 0.0f;
};
AxisPlane axisPlaneOf(const glm::vec3* p, const glm::vec3* n, size_t count);
bool behindAxisPlane(const AxisPlane& plane, const glm::vec3& pLight);
// The same from the light's side: a pixel light whose normal is along a world axis gives +0 at every point of a box
// [lower, upper] that lies at or behind its plane (n_p·(x − x_p) is exactly ±(x[axis] − x_p[axis])).
bool boxBehindAxisLight(const glm::vec3& pLight, const glm::vec3& nLight, const glm::vec3& lower,
                        const glm::vec3& upper);

class TermRows {
 public:
  // count points whose ray ends are rayEnd; capacity rows at least (more where they are few).
  TermRows(RTCScene scene, const glm::vec3* rayEnd, size_t count, int capacity);
  TermRows(const TermRows&) = delete;
  TermRows& operator=(const TermRows&) = delete;

  // Reserves n consecutive rows (their entries are not cleared) and returns the first's number; rows are then
  // filled, given rays and committed in order. May add every committed row to the sums first (to make room).
  size_t reserve(int n);
  // Gives back the last n reserved rows (that turned out to have no term).
  void unreserve(int n) { tail_ -= static_cast<size_t>(n); }
  float* row(size_t r) { return &entries_[(r & (capacity_ - 1)) * count_]; }
  // Entry i of row r waits for the segment from origin to point i's ray end; −entry if it is occluded.
  void ray(size_t r, size_t i, const glm::vec3& origin) {
    const int k = packet_.count;
    RTCRay8& p = packet_.rays;
    p.org_x[k] = origin.x, p.org_y[k] = origin.y, p.org_z[k] = origin.z;
    p.dir_x[k] = endX_[i] - origin.x, p.dir_y[k] = endY_[i] - origin.y, p.dir_z[k] = endZ_[i] - origin.z;
    packet_.entry[k] = entryOffset(r, i);
    ++queued_;
    if (++packet_.count == kPacketRays) castPacket();
  }
  // ray(r, index[k], origin) for k < n (index increasing), in that order: the same rays and packets, with no per-ray
  // bookkeeping.
  void rays(size_t r, const uint32_t* index, size_t n, const glm::vec3& origin);
  // Row r is complete: it adds flux · entries over [lo, hi) (entries outside are taken as 0).
  void commit(size_t r, const glm::vec3& flux, size_t lo, size_t hi);
  // Casts what is queued and adds every row.
  void finish();

  SetSums& withVisibility() { return visible_; }
  SetSums& withoutVisibility() { return all_; }
  uint64_t raysCast() const { return cast_; }
  uint64_t raysOccluded() const { return occluded_; }

 private:
  // Eight rays a packet: without AVX-512 Embree has no 16-wide kernel, and runs rtcOccluded16 as two 8-wide packets
  // through its ray-stream filter, copying each (bench_gather: raw rtcOccluded8 on the same rays took 0.82 of the CPU
  // time of rtcOccluded16). Each ray's answer is its own, whatever packet it is in: the same answers.
  static constexpr int kPacketRays = 8;
  struct alignas(64) Packet {
    RTCRay8 rays;
    int valid[kPacketRays];
    uint32_t entry[kPacketRays];  // the waiting entries, offsets into entries_
    int count = 0;
  };
  struct RowInfo {
    glm::vec3 flux{0.0f};
    size_t lo = 0, hi = 0;
    uint64_t lastRay = 0;  // the rays queued when it was committed: it is ready when they are answered
  };
  uint32_t entryOffset(size_t r, size_t i) const { return static_cast<uint32_t>((r & (capacity_ - 1)) * count_ + i); }
  void castPacket();
  // Adds the committed rows whose rays are answered, in order, kRowsPerPass at a time (addRows); wholePasses: the
  // last ones short of a whole pass wait.
  void addReadyRows(bool wholePasses);

  RTCScene scene_;
  RTCIntersectContext context_;
  std::vector<float> endX_, endY_, endZ_;  // the points' ray ends
  size_t count_, capacity_;                // capacity_: a power of two
  std::vector<float> entries_;
  std::vector<RowInfo> info_;
  size_t head_ = 0, committed_ = 0, tail_ = 0;  // rows [head, committed) wait for their sum, [committed, tail) fill
  uint64_t queued_ = 0, answered_ = 0;          // rays queued and rays answered so far
  uint64_t cast_ = 0, occluded_ = 0;
  Packet packet_;
  SetSums visible_, all_;
};

}  // namespace rsmref
