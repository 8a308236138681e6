#include "common/contract/seed_set.h"

#include "common/contract/golden_set.h"

#include "common/contract/golden_seeds.h"
#include "common/core/channels.h"

namespace rsmref {

GoldenSeedSet renderGoldenSeedSet(const Scene& scene, const Camera& camera, const Light& light,
                                  const GoldenParams& params, uint32_t seed, int count) {
  GoldenSeedSet s;
  s.seeds = goldenSeeds(seed, count);
  std::vector<Image> raws;
  for (uint32_t k : s.seeds) {
    GoldenParams p = params;
    p.estimate.seed = k;
    GoldenStages stages = renderGoldenStages(scene, camera, light, p);
    s.indirectMeans.push_back(analysis::meanLuminance(stages.indirect, channels::kIndirect));
    s.finalMeans.push_back(analysis::meanLuminance(stages.final, channels::kFinal));
    raws.push_back(std::move(stages.indirectRaw));
  }
  s.stats = analysis::seedStatisticsImage(raws, s.seeds);
  return s;
}

nlohmann::json seedSetJson(const GoldenSeedSet& s) {
  return {{"count", s.seeds.size()},
          {"seeds", s.seeds},
          {"rule", "(seed XOR 0x9E3779B9) + k, k = 0 .. count-1"},
          {"imageMeans", {{"indirect", s.indirectMeans}, {"final", s.finalMeans}}}};
}

std::vector<analysis::StageMean> stageMeans(const nlohmann::json& seedsJson, const std::map<StageId, Image>& port) {
  std::vector<analysis::StageMean> out;
  if (!seedsJson.is_object() || !seedsJson.contains("imageMeans") || !seedsJson["imageMeans"].is_object()) return out;
  const nlohmann::json& means = seedsJson["imageMeans"];
  const std::pair<StageId, const std::string*> stages[] = {{StageId::Indirect, &channels::kIndirect},
                                                           {StageId::Final, &channels::kFinal}};
  for (const auto& [id, base] : stages) {
    const std::string& name = contractStage(id).name;
    auto it = port.find(id);
    if (it == port.end() || !means.contains(name) || !means[name].is_array() || means[name].size() < 2) continue;
    analysis::StageMean m;
    m.stage = name;
    for (const auto& v : means[name])
      if (v.is_number()) m.seeds.push_back(v.get<double>());
    if (m.seeds.size() < 2 || !it->second.hasChannel(channels::rgb(*base)[0])) continue;
    m.port = analysis::meanLuminance(it->second, *base);
    out.push_back(m);
  }
  return out;
}

}  // namespace rsmref
