#pragma once
// Thesis 3.3 and 4.4, Algorithms 2, 3 and 6: the micro linear buffer (Fig. 3.3), the plain definition (its
// lane forms: micro_linear_buffer_lanes.h). Per sampling path, M slots that record in which ranges of elevation
// angle a pixel light has already been sampled; a later (farther) pixel light whose angle falls in an occupied
// range is taken as occluded.
//
// Elevation angle (thesis 3.3): in the light's EYE space, with its xy-plane as the horizontal plane,
//   Δ = pLightView_p − pLightView_x,   φ = atan2(Δz, sqrt(Δx² + Δy²)) ∈ [−π/2, π/2],
// mapped uniformly to M slots: idx = min(M − 1, floor((φ + π/2)/π · M)).
//
// Exact float recipe (docs/port-contract.md, "Slot mapping"): atan2 and sqrt are not correctly rounded on GPUs,
// so the slot is computed without them, from the equivalent comparisons against the slot boundaries
// φ_k = π (k/M − 1/2), k = 1..M−1:  φ ≥ φ_k ⇔ Δz ≥ h tan φ_k ⇔ Δz|Δz| ≥ h² · tan φ_k |tan φ_k|
// (a ↦ a|a| is strictly increasing). With c_k = float(tan φ_k · |tan φ_k|) evaluated in double precision and
// rounded once,
//   h2  = Δx·Δx + Δy·Δy            (float, in this order, no FMA)
//   s   = Δz·|Δz|                   (float)
//   idx = #{k ∈ 1..M−1 : s ≥ h2 · c_k}
// Only IEEE multiplications, one addition and comparisons: a port that forbids contraction reproduces it bit for
// bit. It equals the atan2 formula except for angles within float rounding of a boundary. Boundary cases:
// φ = −π/2 (h = 0, Δz < 0) → 0; φ = 0 (Δz = 0, h > 0) → floor(M/2) (for even M the upper slot, as floor does);
// φ = π/2 (h = 0, Δz > 0) → M − 1; Δ = 0 (the pixel light at the shading point itself) → M − 1.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>
#include <glm/gtc/constants.hpp>

namespace rsmref {

enum class MlbVariant {
  Basic,       // Algorithm 2
  Improved,    // Algorithm 3: visibility propagates when idx = idx₋₁
  Branchless,  // Algorithms 5 + 6: real-valued slots, decrement, clamp(ν, 0, 1) multiplies the contribution
};

class MlbSlotMap {
 public:
  explicit MlbSlotMap(int slots) : slots_(std::max(1, slots)) {
    thresholds_.reserve(slots_ - 1);
    for (int k = 1; k < slots_; ++k) {
      const double t = std::tan(glm::pi<double>() * (static_cast<double>(k) / slots_ - 0.5));
      thresholds_.push_back(static_cast<float>(t * std::fabs(t)));
    }
  }
  int slots() const { return slots_; }
  const std::vector<float>& signedSquaredTangents() const { return thresholds_; }  // c_k, k = 1..M−1

  // Slot of a pixel light displaced by Δ (light eye space) from the shading point.
  int slot(float dx, float dy, float dz) const {
    const float h2 = dx * dx + dy * dy;
    const float s = dz * std::fabs(dz);
    const int n = slots_ - 1;
    const float* c = thresholds_.data();
    if (n <= 16) {  // the count, without a data-dependent branch
      int idx = 0;
      for (int k = 0; k < n; ++k) idx += (s >= h2 * c[k]) ? 1 : 0;
      return idx;
    }
    // h2·c_k is non-decreasing in k (h2 ≥ 0, c_k increasing, rounding monotone): the predicate s ≥ h2·c_k holds
    // for a prefix of k, so a binary search gives the same count.
    int lo = 0, hi = n;  // answer in [lo, hi]
    while (lo < hi) {
      const int mid = (lo + hi) / 2;
      if (s >= h2 * c[mid])
        lo = mid + 1;
      else
        hi = mid;
    }
    return lo;
  }

 private:
  int slots_;
  std::vector<float> thresholds_;
};

// One lookup of a pixel light with slot idx in a micro linear buffer of slot values `value` (1 = empty), with the
// predecessor's slot and visibility (idxPrev = −1 at the start of a path). Returns the factor the contribution
// is multiplied by: exactly 1.0f or 0.0f. The one definition of Algorithms 2, 3 and 6 (MicroLinearBuffer and the
// sampler's register-resident buffer both call it).
template <MlbVariant V>
inline float mlbLookup(float* value, int idx, int& idxPrev, float& nuPrev) {
  if constexpr (V == MlbVariant::Basic) {  // Algorithm 2: visible iff the slot is empty; then mark it
    const float nu = value[idx];
    value[idx] = 0.0f;
    return nu;
  } else if constexpr (V == MlbVariant::Improved) {  // Algorithm 3 (selects instead of branches)
    const bool same = idx == idxPrev;
    const float lookup = value[idx];
    const float nu = same ? nuPrev : lookup;
    value[idx] = same ? lookup : 0.0f;  // a propagated sample leaves the slot as it is
    idxPrev = idx;
    nuPrev = nu;
    return nu;
  } else {  // Algorithm 6: ν = 1 at a slot's first lookup, then 0, −1, …; Algorithm 5 multiplies by clamp(ν, 0, 1)
    const bool same = idx == idxPrev;
    const float lookup = value[idx];
    const float nu = same ? nuPrev : lookup;
    value[idx] = same ? lookup : lookup - 1.0f;
    idxPrev = idx;
    nuPrev = nu;
    return std::clamp(nu, 0.0f, 1.0f);
  }
}

// One micro linear buffer, reset at the start of every sampling path (the buffer belongs to one line through
// the shading point's projection: thesis 3.2, occluders lie on that line). visibility(idx) is called once per
// retrieved pixel light, near to far, and returns the factor its contribution is multiplied by: exactly 1.0f or
// 0.0f in every variant.
class MicroLinearBuffer {
 public:
  MicroLinearBuffer(int slots, MlbVariant variant) : variant_(variant), value_(std::max(1, slots), 1.0f) {}

  void beginPath() {
    if (value_.size() > kTouchedResetSlots) {  // huge M (tests): undo only the slots this path touched
      for (int idx : touched_) value_[idx] = 1.0f;
    } else {
      std::fill(value_.begin(), value_.end(), 1.0f);
    }
    touched_.clear();
    idxPrev_ = -1;  // no predecessor: the first sample of a path never propagates
    nuPrev_ = 1.0f;
  }

  MlbVariant variant() const { return variant_; }

  // The same as visibility(idx) with the variant fixed at compile time.
  template <MlbVariant V>
  float visibilityAs(int idx) {
    if (value_.size() > kTouchedResetSlots) touched_.push_back(idx);
    return mlbLookup<V>(value_.data(), idx, idxPrev_, nuPrev_);
  }

  float visibility(int idx) {
    if (value_.size() > kTouchedResetSlots) touched_.push_back(idx);
    switch (variant_) {
      case MlbVariant::Basic:
        return mlbLookup<MlbVariant::Basic>(value_.data(), idx, idxPrev_, nuPrev_);
      case MlbVariant::Improved:
        return mlbLookup<MlbVariant::Improved>(value_.data(), idx, idxPrev_, nuPrev_);
      case MlbVariant::Branchless:
      default:
        return mlbLookup<MlbVariant::Branchless>(value_.data(), idx, idxPrev_, nuPrev_);
    }
  }

 private:
  static constexpr size_t kTouchedResetSlots = 64;
  MlbVariant variant_;
  std::vector<float> value_;
  std::vector<int> touched_;
  int idxPrev_ = -1;
  float nuPrev_ = 1.0f;
};

}  // namespace rsmref
