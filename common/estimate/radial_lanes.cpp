// The 8-lane vectors are passed between always_inline helpers of this file only: no ABI is involved.
#pragma GCC diagnostic ignored "-Wpsabi"

#include "common/estimate/radial_lanes.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>

#include "common/core/cpu.h"
#include "common/core/vpl_kernel_lanes.h"
#include "common/estimate/hash.h"
#include "common/estimate/micro_linear_buffer_lanes.h"

namespace rsmref {

namespace {

// GCC vectors: with AVX2 one register per value, on the SSE2 baseline two. Their operators are IEEE lane by lane
// (and -ffp-contract=off keeps a*b + c from becoming an FMA), comparisons give −1 / 0 per lane, and `m ? a : b`
// selects per lane.
typedef float LaneF __attribute__((vector_size(4 * kRadialLanes)));
typedef int32_t LaneI __attribute__((vector_size(4 * kRadialLanes)));
typedef uint32_t LaneU __attribute__((vector_size(4 * kRadialLanes)));
static_assert(kRadialLanes == 8, "the record transpose below is written for eight lanes");

#define RSMREF_LANES_INLINE inline __attribute__((always_inline))

RSMREF_LANES_INLINE LaneF splat(float v) { return LaneF{v, v, v, v, v, v, v, v}; }
RSMREF_LANES_INLINE LaneF load(const float* p) {
  LaneF v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
RSMREF_LANES_INLINE LaneU load(const uint32_t* p) {
  LaneU v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
RSMREF_LANES_INLINE void store(float* p, LaneF v) { std::memcpy(p, &v, sizeof v); }
RSMREF_LANES_INLINE LaneF masked(LaneF v, LaneI mask) { return (LaneF)((LaneI)v & mask); }  // +0 where not set
RSMREF_LANES_INLINE uint64_t laneSum(LaneI counts) {
  uint64_t n = 0;
  for (int l = 0; l < kRadialLanes; ++l) n += static_cast<uint32_t>(counts[l]);
  return n;
}

// hash.h's unitFloat, lane by lane.
RSMREF_LANES_INLINE LaneF unitFloatLanes(LaneU h) {
  return __builtin_convertvector((LaneI)(h >> 8u), LaneF) * (1.0f / 16777216.0f);  // exact, as unitFloat
}

// The eight floats at half + off[l] (a 32-byte half of lane l's 64-byte record) of eight records, transposed:
// f[i] = lane l's float i. One 32-byte load per record and an 8 × 8 transpose (unpack, shuffle, 128-bit halves),
// half the loads of four 16-byte ones; an output that is not used is not computed.
RSMREF_LANES_INLINE void loadTransposed8(const char* half, const uint32_t* off, LaneF (&f)[8]) {
  LaneF r[kRadialLanes];
#pragma GCC unroll 8
  for (int l = 0; l < kRadialLanes; ++l) std::memcpy(&r[l], half + off[l], sizeof(LaneF));
  LaneF t[8], u[8];
#pragma GCC unroll 4
  for (int p = 0; p < 4; ++p) {  // records 2p, 2p + 1 interleaved: floats 0, 1 | 4, 5 and 2, 3 | 6, 7
    t[2 * p] = __builtin_shufflevector(r[2 * p], r[2 * p + 1], 0, 8, 1, 9, 4, 12, 5, 13);
    t[2 * p + 1] = __builtin_shufflevector(r[2 * p], r[2 * p + 1], 2, 10, 3, 11, 6, 14, 7, 15);
  }
#pragma GCC unroll 2
  for (int q = 0; q < 2; ++q) {  // records 4q … 4q + 3: u[4q + i] holds float i in its low half, i + 4 in its high
    u[4 * q] = __builtin_shufflevector(t[4 * q], t[4 * q + 2], 0, 1, 8, 9, 4, 5, 12, 13);
    u[4 * q + 1] = __builtin_shufflevector(t[4 * q], t[4 * q + 2], 2, 3, 10, 11, 6, 7, 14, 15);
    u[4 * q + 2] = __builtin_shufflevector(t[4 * q + 1], t[4 * q + 3], 0, 1, 8, 9, 4, 5, 12, 13);
    u[4 * q + 3] = __builtin_shufflevector(t[4 * q + 1], t[4 * q + 3], 2, 3, 10, 11, 6, 7, 14, 15);
  }
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i) {
    f[i] = __builtin_shufflevector(u[i], u[4 + i], 0, 1, 2, 3, 8, 9, 10, 11);
    f[i + 4] = __builtin_shufflevector(u[i], u[4 + i], 4, 5, 6, 7, 12, 13, 14, 15);
  }
}

// pathCosSin of radial_pattern.h, lane by lane (floor as truncation corrected by one where it rounded up).
RSMREF_LANES_INLINE void pathCosSinLanes(LaneF theta, LaneF& cosTheta, LaneF& sinTheta) {
  const LaneF x = theta * path_direction::kTwoOverPi + 0.5f;
  LaneF q = __builtin_convertvector(__builtin_convertvector(x, LaneI), LaneF);
  q = q > x ? q - 1.0f : q;
  LaneF cosR, sinR;
  pathCosSinReduced(theta, q, cosR, sinR);
  const LaneI quadrant = __builtin_convertvector(q, LaneI) & 3;
  const LaneI swap = (quadrant & 1) != 0;  // quadrants 1, 3: cos ↔ sin
  const LaneI negateCos = (quadrant == 1) | (quadrant == 2), negateSin = quadrant >= 2;
  const LaneF c = swap ? sinR : cosR, s = swap ? cosR : sinR;
  cosTheta = negateCos ? -c : c;
  sinTheta = negateSin ? -s : s;
}

// M = Rsm: the original RSM's pattern (rsm_pattern.h: one offset and weight per sample, shared by all pixels, no
// paths and no visibility) in place of the radial pattern; M = Mlb: with the micro linear buffer of variant V, and
// with kNoVis also the sums without visibility (out.Enovis; rsm and radial always: they are E). kPhysicalDisc: the
// kernel is known to be the default one (physical, with the disc term), so its tests leave the loop at compile time.
template <EstimateMethod M, MlbVariant V, bool kNoVis, bool kPhysicalDisc>
RSMREF_LANES_INLINE void sampleLanes(const RadialLanesSetup& su, const RadialLanesInput& in, RadialLanesOutput& out,
                                     EstimatorStats& stats) {
  constexpr bool kRsmPattern = M == EstimateMethod::Rsm, kVisibility = M == EstimateMethod::Mlb;
  static_assert(kNoVis || kVisibility, "without visibility the sums are E's");
  // Basic and Improved without the sums N: a contribution is masked once, by act & visible, when it is added to E
  // (the same bits: masking by act, then by visible, is one AND by both). Branchless multiplies by clamp(ν, 0, 1),
  // so its contributions are masked by act first, as the plain definition's are +0 there.
  constexpr bool kMaskByAct = kNoVis || V == MlbVariant::Branchless;
  const RadialPatternParams& pattern = *su.pattern;
  const int P = pattern.paths, S = pattern.samplesPerPath;
  constexpr int kGroup = 256;  // samples per lane and group of paths
  constexpr int kGroupPaths = 32;
  constexpr int kLead = 8;  // samples placed (and their records requested) ahead of the retrieval
  const int pathsPerGroup = std::max(1, std::min(kGroupPaths, kGroup / S));
  const float invS = radialInvS(pattern);
  const float R = su.rmaxTexels;
  const int W = su.width;
  constexpr int kRecordShift = 6;
  static_assert(sizeof(PackedTexel) == 1 << kRecordShift, "records are addressed as texel << kRecordShift");
  static_assert(offsetof(PackedTexel, nx) == 4 * sizeof(float) && offsetof(PackedTexel, fr) == 8 * sizeof(float) &&
                    offsetof(PackedTexel, lx) == 12 * sizeof(float),
                "loadTransposed8 reads the record as its two halves in this order");
  const LaneF widthF = splat(static_cast<float>(su.width)), heightF = splat(static_cast<float>(su.height));
  // Records by byte offset (texel · 64, in 32 bits: radialLanesAddressable), so that a lane's address is the base
  // plus a zero-extended load.
  const char* __restrict records = reinterpret_cast<const char*>(su.texels);
  // The records' second halves as a base of their own: a lane's two loads then address base + offset each, with
  // no pointer formed per lane.
  const char* __restrict secondHalves = records + 8 * sizeof(float);
  // A local copy: its tests leave the loop (at compile time for the default kernel, whose minDistance is unused).
  const VplKernel kernel = kPhysicalDisc ? VplKernel{KernelKind::Physical, true, 0.0f} : su.kernel;

  LaneI active;
  for (int l = 0; l < kRadialLanes; ++l) active[l] = in.active[l] ? -1 : 0;
  const LaneF s = load(in.s), t = load(in.t);
  const LaneF sx = load(in.pWorld[0]), sy = load(in.pWorld[1]), sz = load(in.pWorld[2]);
  const LaneF snx = load(in.nWorld[0]), sny = load(in.nWorld[1]), snz = load(in.nWorld[2]);
  const LaneF lvx = load(in.pLightView[0]), lvy = load(in.pLightView[1]), lvz = load(in.pLightView[2]);
  // hash4(x, y, seed, i) = pcg(i + base), base = pcg(seed + pcg(y + pcg(x))) (hash.h)
  const LaneU base = pcgHashOf(pattern.seed + pcgHashOf(load(in.py) + pcgHashOf(load(in.px))));
  const LaneF rotation = unitFloatLanes(pcgHashOf(0u + base));  // radialRotation
  const LaneF rScaled = radialPixelScaleOf(pattern, unitFloatLanes(pcgHashOf(1u + base)));
  const LaneF weightScale = radialWeightScaleOf(pattern, rScaled);

  alignas(32) LaneU offsetOf[kGroup];
  alignas(32) LaneI retrievable[kGroup];
  alignas(32) LaneF weightOf[kGroup];
  alignas(32) LaneF pathCos[kGroupPaths], pathSin[kGroupPaths], pathU[kGroupPaths];
  constexpr int kChunk = 32;  // samples whose contributions are computed before they are summed
  alignas(32) LaneF chunkC0[kChunk], chunkC1[kChunk], chunkC2[kChunk];
  alignas(32) LaneI chunkAct[kChunk], chunkSlot[kChunk];
  // Every active sample is beyond r_max, outside the RSM, on a texel without a surface or retrieved: per sample
  // the active ones within r_max and, of those, the ones inside the RSM are counted (nWithin, nInside), the rest
  // follows from the samples placed. Of the retrieved ones, those seen (visible) are counted and the occluded
  // ones are the rest.
  LaneI nWithin{}, nInside{}, nRetrieved{}, nSeen{};
  int placed = 0;  // samples placed per lane: P · S ≤ 4096 · 256 (radialLanesSupported), or the rsm pattern's count
  LaneF E0{}, E1{}, E2{}, N0{}, N1{}, N2{};
  // The micro linear buffer. Basic: bit k of `used` set once slot k has been looked up. Improved and Branchless:
  // `earlier` holds the bits of the slots of the runs before the current one (a run: consecutive lookups of one
  // slot), `prevBit` the current run's slot bit (0 before the first lookup of a path).
  LaneI used{}, earlier{}, prevBit{};
  // The slot boundaries c_k splatted once and padded by NaN to a multiple of four, at least four
  // (mlbSlotLanesPadded: the same products and comparisons as the scalar slot, four per step).
  LaneF thresholds[paddedSlotBoundaries(kMaxRadialLaneSlots - 1)];
  const int slotBoundaries = kVisibility ? su.slotMap->slots() - 1 : 0;
  const int paddedBoundaries = kVisibility ? paddedSlotBoundaries(slotBoundaries) : 0;
  for (int k = 0; k < paddedBoundaries; ++k)
    thresholds[k] = splat(k < slotBoundaries ? su.slotMap->signedSquaredTangents()[k] : std::nanf(""));

  const int rsmSamples = kRsmPattern ? static_cast<int>(su.rsmPattern->du.size()) : 0;
  // Groups of whole paths (radial, mlb) or of kGroup pattern samples (rsm).
  const int groupCount = kRsmPattern ? (rsmSamples + kGroup - 1) / kGroup : (P + pathsPerGroup - 1) / pathsPerGroup;
  for (int group = 0; group < groupCount; ++group) {
    const int j0 = group * pathsPerGroup, j1 = std::min(P, j0 + pathsPerGroup);
    const int i0 = group * kGroup;  // rsm: the group's first pattern sample
    // The group's paths (radialPath of radial_pattern.h).
    for (int j = j0; j < j1 && !kRsmPattern; ++j) {
      const LaneF xiTheta = unitFloatLanes(pcgHashOf((2u + 2u * static_cast<uint32_t>(j)) + base));
      pathU[j - j0] = unitFloatLanes(pcgHashOf((3u + 2u * static_cast<uint32_t>(j)) + base));
      pathCosSinLanes(radialPathAngle(pattern, j, rotation, xiTheta), pathCos[j - j0], pathSin[j - j0]);
    }
    // Placing a sample: its texel (radialSample of radial_pattern.h, texelOf of prepared_rsm.h) and a prefetch of
    // its record. Samples are placed kLead ahead of their retrieval, so the reads overlap the arithmetic.
    int placePath = 0, placeK = 0, placeC = 0;  // placeC = placePath · S + placeK (rsm: placeK)
    auto placeNext = [&]() __attribute__((always_inline)) {
      const int c = placeC++;
      LaneI within;
      LaneF sampleS, sampleT;
      if constexpr (kRsmPattern) {  // rsmGather: (s + du_i, t + dv_i), weight w_i
        const int i = i0 + placeK;
        weightOf[c] = splat(su.rsmPattern->weight[i]);
        within = LaneI{} - 1;
        sampleS = s + su.rsmPattern->du[i];
        sampleT = t + su.rsmPattern->dv[i];
      } else {
        LaneF r;
        radialSampleOf(pathU[placePath], rScaled, weightScale, placeK, invS, r, weightOf[c]);
        within = r <= R;
        sampleS = s + r * pathCos[placePath];
        sampleT = t + r * pathSin[placePath];
      }
      const LaneI inside = (sampleS >= 0.0f) & (sampleT >= 0.0f) & (sampleS < widthF) & (sampleT < heightF);
      const LaneU texel = (LaneU) __builtin_convertvector(sampleT, LaneI) * static_cast<uint32_t>(W) +
                          (LaneU) __builtin_convertvector(sampleS, LaneI);
      const LaneI activeWithin = active & within, ok = activeWithin & inside;
      offsetOf[c] = (texel << kRecordShift) & (LaneU)ok;  // texel 0 where not retrievable: a harmless read, masked out
      retrievable[c] = ok;
      nWithin -= activeWithin;
      nInside -= ok;
      const uint32_t* off = reinterpret_cast<const uint32_t*>(&offsetOf[c]);
      for (int l = 0; l < kRadialLanes; ++l) __builtin_prefetch(records + off[l]);
      if (++placeK == S && !kRsmPattern) {  // rsm: one run of the group's samples
        placeK = 0;
        ++placePath;
      }
    };
    // rsm: the group is one "path" of its pattern samples (placeK counts them; no visibility, no resets)
    const int groupSamples = kRsmPattern ? std::min(kGroup, rsmSamples - i0) : (j1 - j0) * S;
    const int pathLength = kRsmPattern ? groupSamples : S;
    placed += groupSamples;
    for (int c = 0; c < std::min(kLead, groupSamples); ++c) placeNext();
    // The retrievals in sample order, path by path, near to far (Algorithm 1 / 5), in chunks of up to kChunk
    // samples (as many whole paths as fit, else parts of one): first each sample's contribution and slot (no state
    // carried from sample to sample), then the sums and the micro linear buffer in sample order (all of their state
    // fits the registers), a new buffer where a path begins. The same operations in the same order as one loop doing
    // both, so the same bits; whole paths per chunk leave the loops a third as often in the thesis's 10 per path.
    const int chunkSamples = pathLength <= kChunk ? kChunk / pathLength * pathLength : kChunk;
    for (int chunkStart = 0; chunkStart < groupSamples; chunkStart += chunkSamples) {
      const int chunk = std::min(chunkSamples, groupSamples - chunkStart);
      for (int i = 0; i < chunk; ++i) {
        const int c = chunkStart + i;
        if (c + kLead < groupSamples) placeNext();
        const uint32_t* off = reinterpret_cast<const uint32_t*>(&offsetOf[c]);
        // The record's first half (px, py, pz, area, nx, ny, nz, valid) and its kernel, then the second half (fr,
        // fg, fb, pad0, lx, ly, lz, pad1) and the slot: fewer values live at once.
        LaneF geometry[8], light[8];
        loadTransposed8(records, off, geometry);
        const LaneI hasSurface = geometry[7] != 0.0f;
        const LaneI act = retrievable[c] & hasSurface;
        if constexpr (!kVisibility) nRetrieved -= act;  // mlb: in the buffer's loop, whose registers are free
        chunkAct[i] = act;
        const LaneF g = vplGeometryTermLanes<LaneF>(kernel, sx, sy, sz, snx, sny, snz, geometry[0], geometry[1],
                                                    geometry[2], geometry[4], geometry[5], geometry[6], geometry[3]);
        loadTransposed8(secondHalves, off, light);
        if constexpr (kVisibility) {
          chunkSlot[i] =
              mlbSlotLanesPadded<LaneF>(thresholds, paddedBoundaries, light[4] - lvx, light[5] - lvy, light[6] - lvz);
        }
        const LaneF fr = light[0], fg = light[1], fb = light[2];
        const LaneF wg = weightOf[c] * g;
        if constexpr (kMaskByAct) {
          chunkC0[i] = masked(wg * fr, act);
          chunkC1[i] = masked(wg * fg, act);
          chunkC2[i] = masked(wg * fb, act);
        } else {
          chunkC0[i] = wg * fr;
          chunkC1[i] = wg * fg;
          chunkC2[i] = wg * fb;
        }
      }
      for (int i = 0, runEnd = 0; i < chunk; ++i) {
        if (i == runEnd) {  // where the chunk or a path begins: the samples up to the path's end
          const int k = (chunkStart + i) % pathLength;
          runEnd = i + std::min(chunk - i, pathLength - k);
          if constexpr (kVisibility) {
            if (k == 0) {  // a new path: a new micro linear buffer (Algorithm 5 line 3)
              used = LaneI{};
              earlier = LaneI{};
              prevBit = LaneI{};
            }
          }
        }
        const LaneF c0 = chunkC0[i], c1 = chunkC1[i], c2 = chunkC2[i];
        if constexpr (kNoVis) {
          N0 += c0;
          N1 += c1;
          N2 += c2;
        }
        if constexpr (kVisibility) {
          const LaneI act = chunkAct[i], slot = chunkSlot[i];
          // mlbLookup<V> of micro_linear_buffer.h, lane by lane, with the buffer as a bit mask of used slots: a
          // slot's value is 1 until its first lookup that is not propagated from the predecessor, and ≤ 0 after
          // it (Algorithm 2 sets 0, Algorithm 6 decrements from 1), so ν = 1 exactly while its bit is clear.
          const LaneI bitOfSlot = (LaneI{} + 1) << slot;  // slot ∈ [0, M − 1] in every lane, retrieved or not
          LaneI visible;
          if constexpr (V == MlbVariant::Basic) {
            visible = (used & bitOfSlot) == 0;
            used |= bitOfSlot & act;
          } else {
            // Algorithm 3 by runs: a lookup of the current run's slot propagates the run's first visibility, and
            // a run's first lookup is visible iff its slot is in no earlier run. So ν = 1 iff the slot's bit is
            // clear in `earlier` (the slots of the runs before the current one, which no lookup of the current
            // run changes): one test for both cases, where mlbLookup selects between the predecessor's ν and the
            // slot's value. A lookup of another slot ends the run: its slot joins `earlier` (prevBit & ~bit is
            // prevBit then, 0 for the same slot). A sample not retrieved (no lookup) takes the run's bit, so it
            // changes nothing; its contribution is +0 and act masks its count.
            const LaneI bit = act < 0 ? bitOfSlot : prevBit;  // act is −1 or 0: `< 0` selects on its sign bit
            earlier |= prevBit & ~bit;
            visible = (earlier & bit) == 0;
            prevBit = bit;
          }
          nRetrieved -= act;
          const LaneI seen = act & visible;
          nSeen -= seen;
          if constexpr (V == MlbVariant::Branchless) {  // clamp(ν, 0, 1) is exactly 1.0f or +0.0f
            const LaneF clamped = masked(splat(1.0f), visible);
            E0 += clamped * c0;
            E1 += clamped * c1;
            E2 += clamped * c2;
          } else {
            const LaneI keep = kMaskByAct ? visible : seen;
            E0 += masked(c0, keep);
            E1 += masked(c1, keep);
            E2 += masked(c2, keep);
          }
        }
      }
    }
  }
  if constexpr (!kVisibility) {
    E0 = N0;
    E1 = N1;
    E2 = N2;
  }
  store(out.E[0], E0);
  store(out.E[1], E1);
  store(out.E[2], E2);
  if constexpr (kNoVis) {
    store(out.Enovis[0], N0);
    store(out.Enovis[1], N1);
    store(out.Enovis[2], N2);
  }
  stats.samplesRetrieved += laneSum(nRetrieved);
  const LaneI nBeyond = (active & placed) - nWithin, nOutside = nWithin - nInside, nInvalid = nInside - nRetrieved;
  stats.samplesOutside += laneSum(nOutside);
  stats.samplesInvalid += laneSum(nInvalid);
  stats.samplesBeyondRmax += laneSum(nBeyond);
  if constexpr (kVisibility) stats.samplesOccluded += laneSum(nRetrieved - nSeen);
}

}  // namespace

bool radialLanesSupported(const RadialPatternParams& pattern, int slots) {
  return pattern.samplesPerPath >= 1 && pattern.samplesPerPath <= 256 && slots >= 1 && slots <= kMaxRadialLaneSlots;
}

namespace {

RSMREF_LANES_INLINE void sampleLanesAnyVariant(const RadialLanesSetup& setup, const RadialLanesInput& in,
                                               RadialLanesOutput& out, EstimatorStats& stats) {
  withEstimator(
      setup.method, setup.variant, [&](auto m, auto v) __attribute__((always_inline)) {
        constexpr EstimateMethod kMethod = decltype(m)::value;
        constexpr MlbVariant kVariant = decltype(v)::value;
        const bool physicalDisc = setup.kernel.kind == KernelKind::Physical && setup.kernel.discTerm;
        if constexpr (kMethod == EstimateMethod::Mlb) {
          if (!setup.withNoVis) {
            if (physicalDisc) return sampleLanes<kMethod, kVariant, false, true>(setup, in, out, stats);
            return sampleLanes<kMethod, kVariant, false, false>(setup, in, out, stats);
          }
        }
        if (physicalDisc) return sampleLanes<kMethod, kVariant, true, true>(setup, in, out, stats);
        sampleLanes<kMethod, kVariant, true, false>(setup, in, out, stats);
      });
}

// The same body compiled twice: the same operations either way, so the same bits (test EstimateLanes.*).
__attribute__((target("avx2"))) void sampleLanesAvx2(const RadialLanesSetup& setup, const RadialLanesInput& in,
                                                     RadialLanesOutput& out, EstimatorStats& stats) {
  sampleLanesAnyVariant(setup, in, out, stats);
}
void sampleLanesBaseline(const RadialLanesSetup& setup, const RadialLanesInput& in, RadialLanesOutput& out,
                         EstimatorStats& stats) {
  sampleLanesAnyVariant(setup, in, out, stats);
}

}  // namespace

void radialPixelsLanes(const RadialLanesSetup& setup, const RadialLanesInput& in, RadialLanesOutput& out,
                       EstimatorStats& stats, LanesIsa isa) {
  if (isa == LanesIsa::Best && cpuHasAvx2())
    sampleLanesAvx2(setup, in, out, stats);
  else
    sampleLanesBaseline(setup, in, out, stats);
}

}  // namespace rsmref
