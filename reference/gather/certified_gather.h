#pragma once
// The certified reference (`rsmref reference --tolerance ε`): per pixel x a cut of the light trees (light_tree.h) of
// every RSM of the gather, refined Lightcuts-style (Walter et al. 2005, largest bound first) until
//
//   ½ Σ_{C unrefined} B_C(x) ≤ ε · R(x)   per channel,
//
// B_C the bound of cluster C's contribution (its flux × the kernel's bound over its box and normal cone, V ≤ 1) and
// R(x) the exact sum of the lights refined so far (each summed as the exact gather sums it: point form, near-field
// patch or refined texel, with its own shadow ray). Every unrefined cluster adds between 0 and B_C, so with
//
//   E_ind(x) = R(x) + ½ ΣB_C,   E_ind_bound(x) = ½ ΣB_C + the outputs' float rounding,
//
// |E_ind − exact| ≤ E_ind_bound ≤ ε · R ≤ ε · exact (and the same for E_ind_novis): the pixel's total error is
// provably within ε of its value. A pixel whose R stays 0 (all its light occluded) is refined down to every light:
// its value is then exact. The sums' order follows the cut, not the RSM: the bits differ from the exact gather's.
#include "reference/gather/gather_set.h"

namespace rsmref {

// When a tile's cut is tested against its budget (options().exactWhenCheaper: the tile is summed exactly once the cut's
// steps so far, extrapolated to the tile's pixels, cost more than its pairs). EveryStep (the mode's): after each step,
// so that an abandoned cut stops within a step of its budget; AfterEachPixel (the plain definition, for the tests):
// after each pixel's whole cut. The steps only grow, so both abandon the same tiles, and give the same bits.
enum class CutBudgetCheck { EveryStep, AfterEachPixel };

// One tile of the certified mode (options().tolerance > 0), with TileResult::eIndBound and, for several lights,
// each light's values (R_l + ½ΣB_C over its clusters).
TileResult renderCertifiedTile(const GatherSet& set, int index, CutBudgetCheck check = CutBudgetCheck::EveryStep);

}  // namespace rsmref
