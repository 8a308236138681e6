#include "common/estimate/radial_sampling.h"

#include <algorithm>

namespace rsmref {
namespace {

// The slot of pixel light T for the shading point at pLightView (Algorithms 2, 3, 6 lines 1-2).
struct ContractSlots {
  const MlbSlotMap& map;
  int operator()(const PackedTexel& T, const glm::vec3& pLightView) const {
    return map.slot(T.lx - pLightView.x, T.ly - pLightView.y, T.lz - pLightView.z);
  }
};
struct OtherSlots {
  const SlotMapping& mapping;
  int slots;
  int operator()(const PackedTexel& T, const glm::vec3& pLightView) const {
    return std::clamp(mapping(T.lx - pLightView.x, T.ly - pLightView.y, T.lz - pLightView.z), 0, slots - 1);
  }
};

// Algorithm 1 / 5 (radial_sampling.h), line by line; mlb null: no visibility (every ν is "visible").
template <class SlotOf>
RadialSums gather(const RadialSampling& su, const ShadingPoint& x, const SlotOf* slotOf, MicroLinearBuffer* mlb,
                  EstimatorStats& stats, std::vector<SampleRecord>* trace) {
  const RadialPatternParams& pattern = su.pattern;
  const PreparedRsm& rsm = *su.rsm;
  const float rotation = radialRotation(pattern, x.px, x.py);
  const float rScaled = radialPixelScale(pattern, x.px, x.py);
  RadialSums sums;                                                                  // line 1
  for (int j = 0; j < pattern.paths; ++j) {                                         // line 2
    const RadialPath path = radialPath(pattern, x.px, x.py, j, rotation, rScaled);  // line 4
    if (mlb) mlb->beginPath();
    for (int k = 0; k < pattern.samplesPerPath; ++k) {             // line 3
      const RadialSample sample = radialSample(pattern, path, k);  // line 5
      if (!(sample.r <= pattern.rmaxTexels)) {
        ++stats.samplesBeyondRmax;
        continue;
      }
      int tx, ty;  // lines 6-9
      if (!texelOf(x.projection.s + sample.r * path.cosTheta, x.projection.t + sample.r * path.sinTheta, rsm.width,
                   rsm.height, tx, ty)) {
        ++stats.samplesOutside;
        continue;
      }
      const PackedTexel& T = rsm.texels[static_cast<size_t>(ty) * rsm.width + tx];  // line 10
      if (T.valid == 0.0f) {
        ++stats.samplesInvalid;
        continue;
      }
      ++stats.samplesRetrieved;
      const float g = vplGeometryTerm(su.kernel, x.pWorld, x.nWorld, glm::vec3(T.px, T.py, T.pz),
                                      glm::vec3(T.nx, T.ny, T.nz), T.area);
      const glm::vec3 contribution = (sample.w * g) * glm::vec3(T.fr, T.fg, T.fb);  // w · E_p (Eq. 3.2)
      sums.irradianceNoVis += contribution;
      int slot = -1;
      float nu = 1.0f;
      if (mlb) {
        slot = (*slotOf)(T, x.projection.pLightView);
        nu = mlb->visibility(slot);  // line 11: exactly 1 or 0 (Algorithm 6: clamp(ν, 0, 1))
        if (nu == 0.0f) ++stats.samplesOccluded;
        if (mlb->variant() == MlbVariant::Branchless)
          sums.irradiance += nu * contribution;  // Algorithm 5 line 12
        else if (nu != 0.0f)
          sums.irradiance += contribution;  // Algorithm 1 lines 12-15
      }
      if (trace) trace->push_back({j, k, tx, ty, sample.w, g, slot, nu});
    }
  }
  if (!mlb) sums.irradiance = sums.irradianceNoVis;
  return sums;  // line 20
}

}  // namespace

RadialSums radialSampling(const RadialSampling& setup, const ShadingPoint& x, EstimatorStats& stats,
                          std::vector<SampleRecord>* trace) {
  return gather<ContractSlots>(setup, x, nullptr, nullptr, stats, trace);
}

RadialSums radialSampling(const RadialSampling& setup, const ShadingPoint& x, const MlbSlotMap& slotMap,
                          MicroLinearBuffer& mlb, EstimatorStats& stats, std::vector<SampleRecord>* trace) {
  const ContractSlots slots{slotMap};
  return gather(setup, x, &slots, &mlb, stats, trace);
}

RadialSums radialSampling(const RadialSampling& setup, const ShadingPoint& x, const SlotMapping& slotMapping, int slots,
                          MicroLinearBuffer& mlb, EstimatorStats& stats, std::vector<SampleRecord>* trace) {
  const OtherSlots other{slotMapping, std::max(1, slots)};
  return gather(setup, x, &other, &mlb, stats, trace);
}

}  // namespace rsmref
