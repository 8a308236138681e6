#pragma once
// The ground truth over several RSMs: every light's pixel lights (several lights, a point light's six cube faces),
//
//   E_ind(x) = Σ_lights Σ_faces Σ_p Φ_p · G · V        (the same for E_ind_novis)
//
// each (light, face) its own Gather (gather.h) with its own fixed double-precision order; a light's value is the float
// sum of its faces' in face order, the total the float sum of the lights' in light order. So the reference of lights
// {a, b} is bit for bit the float sum of the references of {a} and of {b}, and one light of one RSM gives exactly
// the bits of a plain Gather.
#include <memory>
#include <vector>

#include "common/raster/light_rsms.h"
#include "reference/gather/gather.h"

namespace rsmref {

class GatherSet {
 public:
  // One group of RSMs per light (LightRsms::rsms); keeps references to the RSMs and the G-buffer.
  GatherSet(const EmbreeScene& scene, const std::vector<LightRsms>& lights, const GBuffer& gbuffer,
            const GatherOptions& options);
  // One RSM, one light.
  GatherSet(const EmbreeScene& scene, const Rsm& rsm, const GBuffer& gbuffer, const GatherOptions& options);

  size_t lightCount() const { return gathers_.size(); }
  const Gather& first() const { return *gathers_.front().front(); }
  int tileCount() const { return first().tileCount(); }
  Tile tile(int index) const { return first().tile(index); }
  const GatherOptions& options() const { return first().options(); }
  float rayEpsilon() const { return first().rayEpsilon(); }
  size_t vplCount() const;
  int splitTexels() const;
  int subsampledTexels() const;
  uint64_t tilePairs(int index) const;
  // Per light, per RSM (face) its gather.
  const std::vector<std::vector<std::unique_ptr<Gather>>>& gathers() const { return gathers_; }

  // The tile's sums; with several lights also each light's (TileResult::lightInd, lightIndNoVis). With a
  // tolerance the certified mode's (certified_gather.h), else renderExactTile's.
  TileResult renderTile(int index) const;
  // The exact sum over every light, whatever the tolerance.
  TileResult renderExactTile(int index) const;
  // Gather::gatherPoints over every RSM: per point the sum in double precision over lights and faces in order.
  void gatherPoints(const std::vector<glm::vec3>& pShade, const std::vector<glm::vec3>& nShade,
                    std::vector<glm::dvec3>& eInd, std::vector<glm::dvec3>& eIndNoVis, GatherCounters& counters) const;

 private:
  std::vector<std::vector<std::unique_ptr<Gather>>> gathers_;  // per light, per RSM
};

// Renders the tiles of run (all by default) over every light of set and assembles the images (per light too when
// there are several: GatherResult::lightInd, lightIndNoVis).
GatherResult gatherReference(const GatherSet& set, const GatherRun& run = {});

}  // namespace rsmref
