#pragma once
// The derived lighting channels of every rsmref image (channels.h; docs/conventions.md §10, port contract §11), from
// a pixel's albedo ρ and its E_ind, E_ind_novis and E_dir: the one definition the reference and the estimators use,
// for the summed channels and for each light's layers alike.
//   V_ind = E_ind / E_ind_novis per channel (1 where E_ind_novis = 0: no light to lose)
//   L_ind = ρ/π · E_ind,  L_dir = ρ/π · E_dir,  final = L_dir + L_ind
#include <glm/vec3.hpp>

#include "common/core/vpl_kernel.h"

namespace rsmref {

struct LightingChannels {
  glm::vec3 visibility, radianceIndirect, radianceDirect, final;
};

inline LightingChannels lightingChannels(const glm::vec3& albedo, const glm::vec3& eInd, const glm::vec3& eIndNoVis,
                                         const glm::vec3& eDir) {
  LightingChannels l;
  for (int c = 0; c < 3; ++c) l.visibility[c] = eIndNoVis[c] > 0.0f ? eInd[c] / eIndNoVis[c] : 1.0f;
  const glm::vec3 rhoOverPi = albedo * kInvPi;
  l.radianceIndirect = rhoOverPi * eInd;
  l.radianceDirect = rhoOverPi * eDir;
  l.final = l.radianceDirect + l.radianceIndirect;
  return l;
}

}  // namespace rsmref
