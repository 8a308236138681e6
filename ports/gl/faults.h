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
  const char* name;    // --fault NAME, as in the contract's catalogue (faultCatalogue(): what the bug is)
  const char* define;  // the shaders' #ifdef
};

inline const std::vector<PortFault>& portFaults() {
  static const std::vector<PortFault> faults = {
      {"rsm-rows-flipped", "RSMREF_FAULT_RSM_ROWS_FLIPPED"},
      {"shadow-bias-ignored", "RSMREF_FAULT_SHADOW_BIAS_IGNORED"},
      {"normalized-gbuffer-lookup", "RSMREF_FAULT_NORMALIZED_GBUFFER_LOOKUP"},
      {"half-texel-offset", "RSMREF_FAULT_HALF_TEXEL_OFFSET"},
      {"hash-swapped", "RSMREF_FAULT_HASH_SWAPPED"},
      {"missing-inv-pi", "RSMREF_FAULT_MISSING_INV_PI"},
      {"world-elevation", "RSMREF_FAULT_WORLD_ELEVATION"},
      {"light-eye-skipped", "RSMREF_FAULT_LIGHT_EYE_SKIPPED"},
      {"slot-off-by-one", "RSMREF_FAULT_SLOT_OFF_BY_ONE"},
      {"algorithm-2", "RSMREF_FAULT_ALGORITHM_2"},
      {"buffer-per-pixel", "RSMREF_FAULT_BUFFER_PER_PIXEL"},
      {"upsample-weights-swapped", "RSMREF_FAULT_UPSAMPLE_WEIGHTS_SWAPPED"},
      {"blur-unnormalized", "RSMREF_FAULT_BLUR_UNNORMALIZED"},
      {"direct-twice", "RSMREF_FAULT_DIRECT_TWICE"},
      {"fp16-truncation", "RSMREF_FAULT_FP16_TRUNCATION"},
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
