#pragma once
// The validator's thresholds (docs/port-contract.md, "Tolerances"): the contract's defaults per stage and metric
// (contract/stages.h), overridden by a thresholds file and by validate's flags, with idiff's keys.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/contract/validate.h"

namespace rsmref {

using analysis::Thresholds;

using analysis::ThresholdTable;
ThresholdTable thresholdTable();  // the defaults, keyed by stage and metric

// The keys of a threshold (idiff's flags: warn, fail, hardfail, failpercent, warnpercent, allowfailures, the
// order validate applies its flags in) and how
// each sets a Thresholds.
struct ThresholdKey {
  const char* name;
  void (*set)(Thresholds&, double);
};
const std::vector<ThresholdKey>& thresholdKeys();

// A thresholds file's overrides: {"rsm": {"flux": {"warn": 1e-4, "fail": 0.01, "failpercent": 0, "warnpercent": 0,
// "hardfail": 1, "allowfailures": 3}}}. Unknown stage, metric or key, or a value that is not a number >= 0 (or "inf"):
// throws InputError(file, ...). Its "statistical" object is read by statisticalOverrides.
void applyThresholdOverrides(ThresholdTable& table, const nlohmann::json& j, const std::string& file);
// The thresholds file's "statistical": {alpha, tileSize}, each when it is a number (an integer for tileSize).
struct StatisticalOverrides {
  std::optional<double> alpha;
  std::optional<int> tileSize;
};
StatisticalOverrides statisticalOverrides(const nlohmann::json& j);

// validate's flag --KEY (key one of thresholdKeys()): each spec "V" applies to every metric, "STAGE=V" to every
// metric of a stage, "STAGE.METRIC=V" to one. Throws Error("--KEY SPEC: ...") for a bad value, stage or metric.
void applyThresholdFlag(ThresholdTable& table, const std::string& key, const std::vector<std::string>& specs);

}  // namespace rsmref
