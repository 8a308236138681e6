#pragma once
// Planted faults: bugs that real ports of the thesis's pipeline make, each one a switch of this port
// (`rsmref-gl --fault NAME`, test-only), so that the validator's test can plant them one at a time and check that
// `rsmref validate` fails each at the stage where it was made (tests/test_port_gl_faults.cpp,
// docs/port-contract.md §20). A fault is a preprocessor symbol prepended to every shader; the shaders hold each
// bug next to the line it replaces. No fault changes what the port computes when it is not named.
#include <string>
#include <vector>

namespace rsmref::gl {

struct PortFault {
  const char* name;    // --fault NAME
  const char* define;  // the shaders' #ifdef
  const char* what;    // the bug, as a port author would make it
};

inline const std::vector<PortFault>& portFaults() {
  static const std::vector<PortFault> faults = {
      {"rsm-rows-flipped", "RSMREF_FAULT_RSM_ROWS_FLIPPED",
       "the RSM is rendered with GL's bottom-up rows (no clip-space y flip), read as top-down (§14)"},
      {"shadow-bias-ignored", "RSMREF_FAULT_SHADOW_BIAS_IGNORED",
       "Algorithm 4 compares RSM depths without the shadow bias (shadow acne)"},
      {"normalized-gbuffer-lookup", "RSMREF_FAULT_NORMALIZED_GBUFFER_LOOKUP",
       "the sampling pass reads the G-buffer at the indirect pixel's normalised centre instead of texelFetch (§2)"},
      {"half-texel-offset", "RSMREF_FAULT_HALF_TEXEL_OFFSET",
       "the projection into the RSM subtracts half a texel (texel centres taken as integers, §3)"},
      {"hash-swapped", "RSMREF_FAULT_HASH_SWAPPED", "hash4(y, x, …) instead of hash4(x, y, …) (§1)"},
      {"missing-inv-pi", "RSMREF_FAULT_MISSING_INV_PI",
       "the VPL kernel without its 1/π (thesis Eq. 3.2 as printed, conventions.md §9)"},
      {"world-elevation", "RSMREF_FAULT_WORLD_ELEVATION",
       "the elevation angle of the slot mapping from world y-up coordinates, not the light's eye space (§6)"},
      {"light-eye-skipped", "RSMREF_FAULT_LIGHT_EYE_SKIPPED",
       "the light-eye transform skipped: world xyz used as if they were light-eye xyz (§6)"},
      {"slot-off-by-one", "RSMREF_FAULT_SLOT_OFF_BY_ONE", "slot index one too high, clamped to M − 1 (§6)"},
      {"algorithm-2", "RSMREF_FAULT_ALGORITHM_2",
       "Algorithm 2 (no propagation to the same slot) instead of Algorithm 3 / 5 + 6 (§7)"},
      {"buffer-per-pixel", "RSMREF_FAULT_BUFFER_PER_PIXEL",
       "the micro linear buffer reset once per pixel instead of once per sampling path (§7)"},
      {"upsample-weights-swapped", "RSMREF_FAULT_UPSAMPLE_WEIGHTS_SWAPPED",
       "bilinear upsampling with the weights of the two neighbours swapped (1 − f and f exchanged, §9)"},
      {"blur-unnormalized", "RSMREF_FAULT_BLUR_UNNORMALIZED", "the edge-aware blur's taps not divided by Σ w (§10)"},
      {"direct-twice", "RSMREF_FAULT_DIRECT_TWICE", "the direct light added twice in the composition (§11)"},
      {"fp16-truncation", "RSMREF_FAULT_FP16_TRUNCATION",
       "half-float stores truncated toward zero instead of rounded to nearest even (§12)"},
  };
  return faults;
}

// nullptr when no fault has this name.
inline const PortFault* findPortFault(const std::string& name) {
  for (const PortFault& f : portFaults())
    if (name == f.name) return &f;
  return nullptr;
}

}  // namespace rsmref::gl
