#include "common/estimate/radial_sampling_fast.h"

#include <algorithm>
#include <vector>

#include <emmintrin.h>
#include <xmmintrin.h>

#include "common/core/vpl_kernel_lanes.h"
#include "common/estimate/micro_linear_buffer_lanes.h"

namespace rsmref {
namespace {

// Scratch of one group of samples: up to kGroup on the stack, a longer path (tests, sweeps) on the heap.
struct GroupScratch {
  static constexpr int kGroup = 256;
  int32_t texelIndexLocal[kGroup];
  float weightLocal[kGroup];
  // Per retrieved sample of a group: its index in the group, kernel value and slot (+3 lanes of padding).
  alignas(16) int32_t orderLocal[kGroup + 4], slotLocal[kGroup + 4];
  alignas(16) float geometryLocal[kGroup + 4];
  std::vector<int32_t> texelIndexHeap, orderHeap, slotHeap;
  std::vector<float> weightHeap, geometryHeap;
  int32_t *texelIndex = texelIndexLocal, *order = orderLocal, *slotOf = slotLocal;
  float *weight = weightLocal, *geometry = geometryLocal;

  explicit GroupScratch(int samplesPerPath) {
    if (samplesPerPath <= kGroup) return;
    texelIndexHeap.resize(samplesPerPath);
    weightHeap.resize(samplesPerPath);
    orderHeap.resize(samplesPerPath + 4);
    slotHeap.resize(samplesPerPath + 4);
    geometryHeap.resize(samplesPerPath + 4);
    texelIndex = texelIndexHeap.data();
    weight = weightHeap.data();
    order = orderHeap.data();
    slotOf = slotHeap.data();
    geometry = geometryHeap.data();
  }
};

template <EstimateMethod M, MlbVariant V>
RadialSums sampleFast(const RadialSampling& su, const ShadingPoint& x, const MlbSlotMap& slotMap,
                      MicroLinearBuffer& mlb, EstimatorStats& stats) {
  constexpr bool kVisibility = M == EstimateMethod::Mlb;
  const RadialPatternParams& pattern = su.pattern;
  const int S = pattern.samplesPerPath, W = su.rsm->width, H = su.rsm->height;
  GroupScratch scratch(S);
  int32_t* texelIndex = scratch.texelIndex;
  float* weight = scratch.weight;
  int32_t* order = scratch.order;
  int32_t* slotOf = scratch.slotOf;
  float* geometry = scratch.geometry;
  const int pathsPerGroup = std::max(1, GroupScratch::kGroup / S);
  const float invS = radialInvS(pattern);
  constexpr int kSmallSlots = 16;
  const int slots = slotMap.slots();
  const bool smallMlb = slots <= kSmallSlots;
  const bool fourWideSlots = slots <= kMaxFourWideSlots;
  float localSlots[kSmallSlots];
  int idxPrev = -1;
  float nuPrev = 1.0f;
  const float rotation = radialRotation(pattern, x.px, x.py);
  const float rScaled = radialPixelScale(pattern, x.px, x.py);
  const float R = pattern.rmaxTexels;
  const VplKernel kernel = su.kernel;
  const glm::vec3 pLightView = x.projection.pLightView;
  const PackedTexel* __restrict texels = su.rsm->texels.data();
  uint64_t retrieved = 0, outside = 0, invalid = 0, beyond = 0, occluded = 0;
  glm::vec3 E(0.0f), Enovis(0.0f);
  for (int j0 = 0; j0 < pattern.paths; j0 += pathsPerGroup) {
    const int j1 = std::min(pattern.paths, j0 + pathsPerGroup);
    for (int j = j0; j < j1; ++j) {
      const RadialPath path = radialPath(pattern, x.px, x.py, j, rotation, rScaled);
      const float weightScale = radialWeightScale(pattern, path);
      for (int k = 0; k < S; ++k) {
        const int c = (j - j0) * S + k;
        const RadialSample smp = radialSample(path, k, invS, weightScale);
        weight[c] = smp.w;
        int tx, ty;
        if (!(smp.r <= R)) {
          texelIndex[c] = -1;
        } else if (!texelOf(x.projection.s + smp.r * path.cosTheta, x.projection.t + smp.r * path.sinTheta, W, H, tx,
                            ty)) {
          texelIndex[c] = -2;
        } else {
          texelIndex[c] = ty * W + tx;
          __builtin_prefetch(&texels[texelIndex[c]]);
        }
      }
    }
    // The retrieved samples of the group, in path order (near to far within a path).
    const int groupSamples = (j1 - j0) * S;
    int m = 0;
    for (int c = 0; c < groupSamples; ++c) {
      const int32_t ti = texelIndex[c];
      if (ti < 0) {
        if (ti == -1)
          ++beyond;
        else
          ++outside;
        continue;
      }
      if (texels[ti].valid == 0.0f) {
        ++invalid;
        continue;
      }
      order[m++] = c;
    }
    // The kernel (and the slot) of four pixel lights at a time: lane by lane the scalar definitions.
    for (int q = 0; q < m; q += 4) {
      const PackedTexel* t4[4];
      for (int l = 0; l < 4; ++l) t4[l] = &texels[texelIndex[order[std::min(q + l, m - 1)]]];
      __m128 p0 = _mm_loadu_ps(&t4[0]->px), p1 = _mm_loadu_ps(&t4[1]->px), p2 = _mm_loadu_ps(&t4[2]->px),
             p3 = _mm_loadu_ps(&t4[3]->px);
      _MM_TRANSPOSE4_PS(p0, p1, p2, p3);  // px, py, pz, area
      __m128 n0 = _mm_loadu_ps(&t4[0]->nx), n1 = _mm_loadu_ps(&t4[1]->nx), n2 = _mm_loadu_ps(&t4[2]->nx),
             n3 = _mm_loadu_ps(&t4[3]->nx);
      _MM_TRANSPOSE4_PS(n0, n1, n2, n3);  // nx, ny, nz, valid
      _mm_storeu_ps(&geometry[q], vplGeometryTerm4(kernel, x.pWorld, x.nWorld, p0, p1, p2, n0, n1, n2, p3));
      if constexpr (kVisibility) {
        if (fourWideSlots) {
          __m128 l0 = _mm_loadu_ps(&t4[0]->lx), l1 = _mm_loadu_ps(&t4[1]->lx), l2 = _mm_loadu_ps(&t4[2]->lx),
                 l3 = _mm_loadu_ps(&t4[3]->lx);
          _MM_TRANSPOSE4_PS(l0, l1, l2, l3);  // lx, ly, lz, pad
          const __m128i idx =
              mlbSlot4(slotMap, _mm_sub_ps(l0, _mm_set1_ps(pLightView.x)), _mm_sub_ps(l1, _mm_set1_ps(pLightView.y)),
                       _mm_sub_ps(l2, _mm_set1_ps(pLightView.z)));
          _mm_storeu_si128(reinterpret_cast<__m128i*>(&slotOf[q]), idx);
        } else {
          for (int l = 0; l < 4 && q + l < m; ++l)
            slotOf[q + l] = slotMap.slot(t4[l]->lx - pLightView.x, t4[l]->ly - pLightView.y, t4[l]->lz - pLightView.z);
        }
      }
    }
    int currentPath = -1;
    for (int q = 0; q < m; ++q) {
      const int c = order[q];
      const int j = j0 + c / S;
      const PackedTexel& T = texels[texelIndex[c]];
      if constexpr (kVisibility) {
        if (j != currentPath) {  // a new path: a new micro linear buffer
          currentPath = j;
          if (smallMlb) {
            for (int s2 = 0; s2 < slots; ++s2) localSlots[s2] = 1.0f;
            idxPrev = -1;
            nuPrev = 1.0f;
          } else {
            mlb.beginPath();
          }
        }
      }
      ++retrieved;
      const glm::vec3 contribution = (weight[c] * geometry[q]) * glm::vec3(T.fr, T.fg, T.fb);
      Enovis += contribution;
      if constexpr (kVisibility) {
        const int slot = slotOf[q];
        const float nu = smallMlb ? mlbLookup<V>(localSlots, slot, idxPrev, nuPrev) : mlb.visibilityAs<V>(slot);
        occluded += (nu == 0.0f) ? 1 : 0;
        if constexpr (V == MlbVariant::Branchless) {
          E += nu * contribution;
        } else {
          E += (nu != 0.0f) ? contribution : glm::vec3(0.0f);  // a select: adding +0 leaves E's bits as they are
        }
      }
    }
  }
  stats.samplesRetrieved += retrieved;
  stats.samplesOutside += outside;
  stats.samplesInvalid += invalid;
  stats.samplesBeyondRmax += beyond;
  stats.samplesOccluded += occluded;
  RadialSums sums;
  sums.irradiance = kVisibility ? E : Enovis;
  sums.irradianceNoVis = Enovis;
  return sums;
}

}  // namespace

RadialSums radialSamplingFast(const RadialSampling& setup, const ShadingPoint& x, EstimateMethod method,
                              const MlbSlotMap& slotMap, MlbVariant variant, MicroLinearBuffer& mlb,
                              EstimatorStats& stats) {
  return withEstimator(method, variant, [&](auto m, auto v) {
    if constexpr (decltype(m)::value == EstimateMethod::Rsm)
      return RadialSums{};  // rsm is rsmGather's
    else
      return sampleFast<decltype(m)::value, decltype(v)::value>(setup, x, slotMap, mlb, stats);
  });
}

}  // namespace rsmref
