#include "common/contract/thresholds.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "common/contract/stages.h"
#include "common/core/error.h"
#include "common/core/json_reader.h"

namespace rsmref {

using nlohmann::json;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

const ThresholdKey* findKey(const std::string& name) {
  for (const ThresholdKey& k : thresholdKeys())
    if (name == k.name) return &k;
  return nullptr;
}

// A flag's value: a number, or "inf".
double flagValue(const std::string& flag, const std::string& spec, const std::string& value) {
  double v;
  try {
    size_t used = 0;
    v = value == "inf" ? kInf : std::stod(value, &used);
    if (value != "inf" && used != value.size()) throw std::invalid_argument(value);
  } catch (const std::exception&) {
    throw Error(flag + " " + spec + ": '" + value + "' is not a number");
  }
  if (!(v >= 0)) throw Error(flag + " " + spec + ": must be >= 0");
  return v;
}
}  // namespace

ThresholdTable thresholdTable() {
  ThresholdTable t;
  for (const ContractStage& s : contractStages())
    for (const analysis::MetricSpec& m : s.metrics) t[s.name][m.name] = m.defaults;
  return t;
}

const std::vector<ThresholdKey>& thresholdKeys() {
  static const std::vector<ThresholdKey> keys = {
      {"warn", [](Thresholds& t, double v) { t.warn = v; }},
      {"fail", [](Thresholds& t, double v) { t.fail = v; }},
      {"hardfail", [](Thresholds& t, double v) { t.hardFail = v; }},
      {"failpercent", [](Thresholds& t, double v) { t.failPercent = v; }},
      {"warnpercent", [](Thresholds& t, double v) { t.warnPercent = v; }},
      {"allowfailures", [](Thresholds& t, double v) { t.allowFailures = static_cast<int64_t>(std::min(v, 9e18)); }}};
  return keys;
}

void applyThresholdOverrides(ThresholdTable& table, const json& j, const std::string& file) {
  if (!j.is_object()) throw InputError(file, "thresholds must be a JSON object {stage: {metric: {key: value}}}");
  const JsonReader reader(file);
  for (const auto& [stage, metrics] : j.items()) {
    if (stage == "statistical") continue;  // statisticalOverrides
    if (!table.count(stage)) throw InputError(file, "unknown stage '" + stage + "'");
    reader.object(metrics, stage, " {metric: {...}}");
    for (const auto& [metric, values] : metrics.items()) {
      auto it = table[stage].find(metric);
      if (it == table[stage].end()) throw InputError(file, "stage '" + stage + "' has no metric '" + metric + "'");
      reader.object(values, stage + "." + metric);
      for (const auto& [key, v] : values.items()) {
        const std::string where = stage + "." + metric + "." + key;
        if (!v.is_number() && !(v.is_string() && v.get<std::string>() == "inf"))
          reader.fail(where, "must be a number (or \"inf\")");
        const double d = v.is_number() ? v.get<double>() : kInf;
        if (std::isnan(d) || d < 0) reader.fail(where, "must be >= 0");
        const ThresholdKey* k = findKey(key);
        if (!k)
          throw InputError(
              file, "unknown key '" + where + "' (warn, fail, failpercent, warnpercent, hardfail, allowfailures)");
        k->set(it->second, d);
      }
    }
  }
}

StatisticalOverrides statisticalOverrides(const json& j) {
  StatisticalOverrides o;
  if (!j.is_object() || !j.contains("statistical") || !j["statistical"].is_object()) return o;
  const json& st = j["statistical"];
  if (st.contains("alpha") && st["alpha"].is_number()) o.alpha = st["alpha"].get<double>();
  if (st.contains("tileSize") && st["tileSize"].is_number_integer()) o.tileSize = st["tileSize"].get<int>();
  return o;
}

void applyThresholdFlag(ThresholdTable& table, const std::string& key, const std::vector<std::string>& specs) {
  const std::string flag = "--" + key;
  const ThresholdKey* k = findKey(key);
  if (!k) throw Error(flag + ": not a threshold");
  for (const std::string& spec : specs) {
    const size_t eq = spec.find('=');
    const std::string target = eq == std::string::npos ? "" : spec.substr(0, eq);
    const double v = flagValue(flag, spec, eq == std::string::npos ? spec : spec.substr(eq + 1));
    const size_t dot = target.find('.');
    const std::string stage = target.substr(0, dot), metric = dot == std::string::npos ? "" : target.substr(dot + 1);
    if (!stage.empty() && !table.count(stage)) throw Error(flag + " " + spec + ": unknown stage '" + stage + "'");
    bool any = false;
    for (auto& [sname, metrics] : table)
      for (auto& [mname, t] : metrics)
        if ((stage.empty() || sname == stage) && (metric.empty() || mname == metric)) {
          k->set(t, v);
          any = true;
        }
    if (!any) throw Error(flag + " " + spec + ": stage '" + stage + "' has no metric '" + metric + "'");
  }
}

}  // namespace rsmref
