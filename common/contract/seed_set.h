#pragma once
// The golden side of `validate --statistical` (docs/port-contract.md §18), shared by `rsmref golden --seeds K`
// (which stores it) and `rsmref validate --statistical SCENE` (which renders it): K seeds of rsmref's own pipeline,
// reduced to indirect_raw's per-pixel mean and variance (analysis::seedStatisticsImage) and the image means of
// the blurred and composed stages (analysis::StageMean).
#include <cstdint>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/contract/params.h"
#include "common/contract/stages.h"
#include "common/contract/statistical.h"
#include "common/scene/scene.h"

namespace rsmref {

struct GoldenSeedSet {
  std::vector<uint32_t> seeds;
  Image stats;                        // indirect_raw_seeds.exr
  std::vector<double> indirectMeans;  // per seed: meanLuminance(indirect.exr, E_ind)
  std::vector<double> finalMeans;     // per seed: meanLuminance(final.exr, final)
};

// Runs the pipeline (renderGoldenStages) once per seed goldenSeeds(seed, count).
GoldenSeedSet renderGoldenSeedSet(const Scene& scene, const Camera& camera, const Light& light,
                                  const GoldenParams& params, uint32_t seed, int count);

// The manifest's "seeds" object: count, seeds, rule, imageMeans {indirect, final}.
nlohmann::json seedSetJson(const GoldenSeedSet& s);
// The stage means of a port against the seed set's (those of the stages the port dumped; none when the manifest's
// "seeds" has no imageMeans). port: the port's stage images.
std::vector<analysis::StageMean> stageMeans(const nlohmann::json& seedsJson, const std::map<StageId, Image>& port);

}  // namespace rsmref
