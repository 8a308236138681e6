#include "common/contract/stages.h"

#include <algorithm>
#include <limits>

#include "common/core/channels.h"

namespace rsmref {

using namespace analysis;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::vector<std::string> xyz(const std::string& b) {
  const auto a = channels::xyz(b);
  return {a[0], a[1], a[2]};
}
std::vector<std::string> rgb(const std::string& b) {
  const auto a = channels::rgb(b);
  return {a[0], a[1], a[2]};
}

ContractStage stage(StageId id, const char* name, std::vector<MetricSpec> metrics) {
  ContractStage s;
  s.id = id;
  s.name = name;
  s.metrics = std::move(metrics);
  return s;
}

Thresholds th(double warn, double fail, double failPercent, double hardFail = kInf) {
  Thresholds t;
  t.warn = warn;
  t.fail = fail;
  t.failPercent = failPercent;
  t.hardFail = hardFail;
  return t;
}

// The defaults of docs/port-contract.md, "Tolerances": each is the expected difference of a correct port
// (fp16 storage, another operation order, fast math) with a margin; the reasons are given there.
std::vector<ContractStage> makeContractStages() {
  const std::string m = channels::kMask;
  const MetricSpec coverage{"coverage", MetricKind::Coverage, {m}, "mask", th(0.5, 0.5, 1.0)};
  auto position = [](double w, double f, double pct) {
    return MetricSpec{"position", MetricKind::Euclid, xyz(channels::kPosition), "m", th(w, f, pct)};
  };
  auto depth = [](double w, double f, double pct) {
    return MetricSpec{"depth", MetricKind::Abs, {channels::kDepth}, "m", th(w, f, pct)};
  };
  const MetricSpec normal{"normal", MetricKind::Angle, xyz(channels::kNormal), "deg", th(0.05, 0.5, 1.0)};
  const MetricSpec normalLength{"normal_length", MetricKind::Length, xyz(channels::kNormal), "abs",
                                th(2e-3, 1e-2, 1.0)};
  const MetricSpec albedo{"albedo", MetricKind::Abs, rgb(channels::kAlbedo), "abs", th(1e-3, 1e-2, 1.0)};
  std::vector<ContractStage> s;
  s.push_back(stage(StageId::Rsm, "rsm",
                    {coverage,
                     position(1e-4, 5e-3, 1.0),
                     depth(1e-4, 5e-3, 1.0),
                     normal,
                     normalLength,
                     {"flux", MetricKind::Relative, rgb(channels::kFlux), "rel", th(1e-4, 1e-2, 1.0)},
                     albedo,
                     {"area", MetricKind::Relative, {channels::kArea}, "rel", th(1e-4, 1e-2, 1.0)},
                     {"solid_angle", MetricKind::Relative, {channels::kSolidAngle}, "rel", th(1e-4, 1e-2, 1.0)}}));
  s.push_back(stage(StageId::GBuffer, "gbuffer",
                    {coverage,
                     position(1e-4, 5e-3, 1.0),
                     depth(1e-4, 5e-3, 1.0),
                     normal,
                     normalLength,
                     albedo,
                     {"shadow", MetricKind::Abs, {channels::kShadowDensity}, "abs", th(1e-3, 0.1, 2.0)}}));
  // indirect_raw: with the contract's random numbers every sample position, texel and visibility decision is
  // exact (§8), so the sums E_ind_novis (which texels, which kernel values) and E_ind (which decisions) match to
  // float rounding; a pixel differs beyond kDecisionRounding only where a sample sits within rounding of a texel
  // edge or slot boundary, which the small allowance covers (§17 gives the measured rates).
  auto decision = [](const char* name, const std::string& base) {
    Thresholds t = th(kDecisionRounding, kDecisionRounding, kDecisionFailPercent);
    t.allowFailures = kDecisionAllowFailures;
    return MetricSpec{name, MetricKind::Relative, rgb(base), "rel", t, Judgement::Decisions};
  };
  s.push_back(stage(
      StageId::IndirectRaw, "indirect_raw",
      {coverage,
       {"irradiance", MetricKind::Relative, rgb(channels::kIndirect), "rel", th(1e-3, 0.05, 5.0), Judgement::Allowance},
       decision("samples", channels::kIndirectNoVis),
       decision("decisions", channels::kIndirect),
       depth(1e-4, 5e-3, 1.0)}));
  s.push_back(stage(StageId::Indirect, "indirect",
                    {coverage,
                     {"irradiance", MetricKind::Relative, rgb(channels::kIndirect), "rel", th(1e-3, 0.02, 5.0)},
                     {"flip", MetricKind::Flip, rgb(channels::kIndirect), "FLIP", th(0.01, 0.1, 1.0)}}));
  s.push_back(stage(StageId::Final, "final",
                    {coverage,
                     {"radiance", MetricKind::Relative, rgb(channels::kFinal), "rel", th(1e-3, 0.02, 5.0)},
                     {"flip", MetricKind::Flip, rgb(channels::kFinal), "FLIP", th(0.01, 0.1, 1.0)}}));
  return s;
}

}  // namespace

std::vector<std::string> ContractStage::comparedChannels() const {
  std::vector<std::string> out;
  for (const MetricSpec& m : metrics)
    for (const std::string& c : m.channels)
      if (std::find(out.begin(), out.end(), c) == out.end()) out.push_back(c);
  return out;
}

bool ContractStage::atCameraResolution() const {
  return id == StageId::GBuffer || id == StageId::Indirect || id == StageId::Final;
}

const std::vector<ContractStage>& contractStages() {
  static const std::vector<ContractStage> stages = makeContractStages();
  return stages;
}

const ContractStage& contractStage(StageId id) {
  for (const ContractStage& s : contractStages())
    if (s.id == id) return s;
  return contractStages().back();  // unreachable: every id has a stage
}

const ContractStage* findStage(const std::string& name) {
  for (const ContractStage& s : contractStages())
    if (s.name == name) return &s;
  return nullptr;
}

}  // namespace rsmref
