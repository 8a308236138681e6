#include "common/contract/params.h"

#include <cmath>
#include <set>

#include "common/core/error.h"
#include "common/core/json_reader.h"
#include "common/core/json_text.h"
#include "common/scene/scene_json.h"

namespace rsmref {

using nlohmann::json;

namespace {

// The schema: every key of docs/port-contract.md §16 with the field it names, once. f(key, field) or, for an
// enum, f(key, field, its name table).
template <class F>
void forEachParam(GoldenParams& p, F&& f) {
  EstimateOptions& e = p.estimate;
  f("rsmSize", p.rsmSize);
  f("precision", p.fp16, kPrecisionNames);
  f("shadowKernel", p.shadowKernel);
  f("shadowBias", p.shadowBias);
  f("method", e.method, kEstimateMethodNames);
  f("kernel", e.kernel.kind, kKernelKindNames);
  f("kernelDiscTerm", e.kernel.discTerm);
  f("kernelMinDistance", e.kernel.minDistance);
  f("paths", e.paths);
  f("samplesPerPath", e.samplesPerPath);
  f("slots", e.slots);
  f("mlbVariant", e.variant, kMlbVariantNames);
  f("angleJitter", e.angleJitter);
  f("scaleJitter", e.scaleJitter);
  f("rsmSamples", e.rsmSamples);
  f("rsmWeights", e.weights, kRsmWeightsNames);
  f("rmax", e.rmax);
  f("seed", e.seed);
  f("indirectScale", e.indirectScale);
  f("blur", p.blur.enabled);
  f("blurSize", p.blur.size);
  f("blurDepthTolerance", p.blur.depthTolerance);
  f("blurNormalExponent", p.blur.normalExponent);
  f("blurSeparable", p.blur.separable);
}

template <class T>
json fieldJson(const T& field) {
  return field;
}
template <class T>
json fieldJson(const T& field, const EnumTable<T>& names) {
  return enumName(names, field);
}

void readField(const JsonReader& r, const json& v, const std::string& key, int& field) { field = r.integer(v, key); }
void readField(const JsonReader& r, const json& v, const std::string& key, bool& field) { field = r.boolean(v, key); }
void readField(const JsonReader& r, const json& v, const std::string& key, float& field) {
  field = static_cast<float>(r.number(v, key));
}
void readField(const JsonReader& r, const json& v, const std::string& key, uint32_t& field) {
  const double d = r.number(v, key);
  if (d < 0 || d > 4294967295.0 || d != std::floor(d)) r.fail(key, "must be an integer in [0, 2^32)");
  field = static_cast<uint32_t>(d);
}
template <class T>
void readField(const JsonReader& r, const json& v, const std::string& key, T& field, const EnumTable<T>& names) {
  field = r.enumeration(v, key, names);
}

}  // namespace

json goldenParamsToJson(const GoldenParams& params) {
  GoldenParams p = params;
  json j;
  forEachParam(p, [&](const char* key, auto& field, const auto&... names) { j[key] = fieldJson(field, names...); });
  return j;
}

GoldenParams goldenParamsFromJson(const json& j, const std::string& file) {
  if (!j.is_object()) throw InputError(file, "parameters must be a JSON object");
  const JsonReader reader(file, JsonReader::Wording::Parameter);
  GoldenParams p;
  for (const auto& item : j.items()) {
    // Not a structured binding: C++17 lambdas cannot capture those (clang 14 of the fuzz build refuses).
    const std::string& key = item.key();
    const json& v = item.value();
    bool known = false;
    forEachParam(p, [&](const char* name, auto& field, const auto&... names) {
      if (key != name) return;
      known = true;
      readField(reader, v, key, field, names...);
    });
    if (!known) throw InputError(file, "unknown parameter '" + key + "'");
  }
  if (p.rsmSize < 1 || p.rsmSize > 8192) reader.fail("rsmSize", "must be in [1, 8192]");
  if (const std::string problem = blurSizeProblem(p.blur.size); !problem.empty()) reader.fail("blurSize", problem);
  p.estimate.fp16 = p.fp16;
  return p;
}

json completeGoldenParams(const json& params, const std::string& file, std::vector<std::string>& defaulted) {
  json full = goldenParamsToJson(goldenParamsFromJson(params, file));
  const json defaults = goldenParamsToJson(GoldenParams{});
  for (const auto& [key, v] : defaults.items())
    if (!params.contains(key)) {
      defaulted.push_back(key);
      if (key == "shadowBias") full.erase(key);  // the scene's default: resolved by the pipeline only
    }
  return full;
}

namespace {
void collectDifferences(const json& va, const json& vb, const std::string& name, std::vector<std::string>& out) {
  if (va.is_object() && vb.is_object()) {
    std::set<std::string> keys;
    for (const auto& [k, v] : va.items()) keys.insert(k);
    for (const auto& [k, v] : vb.items()) keys.insert(k);
    for (const std::string& k : keys)
      collectDifferences(va.contains(k) ? va.at(k) : json("(absent)"), vb.contains(k) ? vb.at(k) : json("(absent)"),
                         name.empty() ? k : name + "." + k, out);
    return;
  }
  if (va.is_array() && vb.is_array() && va.size() == vb.size()) {
    for (size_t i = 0; i < va.size(); ++i) {
      std::vector<std::string> sub;
      collectDifferences(va[i], vb[i], name, sub);
      if (!sub.empty()) {
        out.push_back(name + " (" + jsonText(va) + " vs " + jsonText(vb) + ")");
        break;
      }
    }
    return;
  }
  // Numbers compare at float precision: a port writes 0.05 where the golden holds float(0.05) widened.
  const bool same = (va.is_number() && vb.is_number())
                        ? static_cast<float>(va.get<double>()) == static_cast<float>(vb.get<double>())
                        : va == vb;
  if (!same) out.push_back(name + " (" + jsonText(va) + " vs " + jsonText(vb) + ")");
}
}  // namespace

std::vector<std::string> differingParams(const json& a, const json& b, const std::vector<std::string>& ignore) {
  json ca = a, cb = b;
  for (const std::string& k : ignore) {
    if (ca.is_object()) ca.erase(k);
    if (cb.is_object()) cb.erase(k);
  }
  std::vector<std::string> out;
  collectDifferences(ca, cb, "", out);
  return out;
}

json setupToJson(const Camera& c, const Light& l) {
  json j;
  j["camera"] = cameraToJson(c);
  j["light"] = lightToJson(l);
  return j;
}

namespace {
// A manifest's setup: every key required ("setup has no 'camera.eye'"), numbers named by their key.
struct SetupReader {
  JsonReader reader;
  const json& member(const json& j, const char* key, const std::string& where) const {
    return reader.member(j, key, where + key, "setup");
  }
  float number(const json& j, const char* key, const std::string& where) const {
    return static_cast<float>(reader.number(member(j, key, where), where + key));
  }
  int integer(const json& j, const char* key, const std::string& where) const {
    return reader.integer(member(j, key, where), where + key);
  }
  glm::vec3 vec3(const json& j, const char* key, const std::string& where) const {
    const json& v = member(j, key, where);
    if (!v.is_array() || v.size() != 3)
      throw InputError(reader.file(), "setup '" + where + key + "' must be [x, y, z]");
    return glm::vec3(static_cast<float>(reader.number(v[0], where + key)),
                     static_cast<float>(reader.number(v[1], where + key)),
                     static_cast<float>(reader.number(v[2], where + key)));
  }
};
}  // namespace

void setupFromJson(const json& setup, const std::string& file, Camera& c, Light& l) {
  const SetupReader r{JsonReader(file, JsonReader::Wording::Parameter)};
  const json& cj = r.member(setup, "camera", "");
  for (const auto& [key, field] : {std::pair{"eye", &Camera::eye}, {"target", &Camera::target}, {"up", &Camera::up}})
    c.*field = r.vec3(cj, key, "camera.");
  c.yfov = r.number(cj, "yfov", "camera.");
  c.width = r.integer(cj, "width", "camera.");
  c.height = r.integer(cj, "height", "camera.");
  for (const auto& [key, field] : {std::pair{"znear", &Camera::znear}, {"zfar", &Camera::zfar}})
    c.*field = r.number(cj, key, "camera.");
  if (c.width < 1 || c.height < 1 || c.width > 16384 || c.height > 16384)
    throw InputError(file, "setup camera size must be in [1, 16384]");
  const json& lj = r.member(setup, "light", "");
  l.type = r.reader.enumeration(r.member(lj, "type", "light."), "light.type", kLightTypeNames);
  for (const auto& [key, field] :
       {std::pair{"position", &Light::position}, {"direction", &Light::direction}, {"color", &Light::color}})
    l.*field = r.vec3(lj, key, "light.");
  for (const auto& [key, field] : {std::pair{"intensity", &Light::intensity},
                                   {"innerConeAngle", &Light::innerConeAngle},
                                   {"outerConeAngle", &Light::outerConeAngle},
                                   {"orthoHalfExtent", &Light::orthoHalfExtent}})
    l.*field = r.number(lj, key, "light.");
}

}  // namespace rsmref
