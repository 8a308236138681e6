#include "common/contract/params.h"

#include <cmath>
#include <limits>
#include <set>
#include <sstream>

#include "common/core/error.h"
#include "common/core/json_reader.h"
#include "common/core/json_text.h"
#include "common/raster/rasterizer.h"
#include "common/raster/shadow_density.h"
#include "common/scene/camera_size.h"
#include "common/scene/scene_json.h"

namespace rsmref {

using nlohmann::json;

namespace {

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

constexpr double kInf = std::numeric_limits<double>::infinity();

// What the schema adds to forEachParam's key and field: the flag, the range and the doc. One row per parameter,
// in forEachParam's order (pipelineParams() refuses a table that does not match it).
struct ParamRow {
  const char* name;
  const char* flag;
  double lo, hi;
  bool loOpen;
  bool odd;
  const char* doc;
};
const ParamRow kRows[] = {
    {"rsmSize", "rsm-size", 1, kMaxRasterSize, false, false,
     "RSM width = height, texels (the number of pixel lights is its square)"},
    {"precision", "precision", 0, 0, false, false,
     "fp32, or fp16 (every buffer channel quantized to half, the thesis's RGBA16F)"},
    {"shadowKernel", "shadow-kernel", 1, kMaxShadowKernel, false, false,
     "Algorithm 4 kernel size k (k × k RSM depth samples)"},
    {"shadowBias", "shadow-bias", -kInf, kInf, false, false,
     "Algorithm 4 z-bias, scene units: RSM depths count this much farther (< 0: 2% of the scene's bounding-box "
     "diagonal)"},
    {"method", "method", 0, 0, false, false,
     "rsm (Dachsbacher & Stamminger), radial (Algorithm 1) or mlb (radial + micro linear buffer)"},
    {"kernel", "kernel", 0, 0, false, false,
     "VPL kernel (common/core/vpl_kernel.h): physical (Lambertian emitter with the disc term) or thesis (Eq. 3.2 "
     "as printed)"},
    {"kernelDiscTerm", "no-disc-term", 0, 0, false, false,
     "physical kernel: the +A_p/pi term (the flag --no-disc-term drops it: a pure point-light sum)"},
    {"kernelMinDistance", "thesis-min-distance", 0, kInf, false, false,
     "thesis kernel: clamp the distance below at this (scene units; 0 = no clamp)"},
    {"paths", "paths", 1, kMaxPaths, false, false, "Sampling paths P (thesis 4.4: 15)"},
    {"samplesPerPath", "samples-per-path", 1, kMaxSamplesPerPath, false, false, "Samples per path S (thesis 4.4: 10)"},
    {"slots", "slots", 1, kMaxSlots, false, false, "Micro linear buffer slots M (thesis 4.4: 5)"},
    {"mlbVariant", "mlb-variant", 0, 0, false, false,
     "basic (Algorithm 2), improved (Algorithm 3) or branchless (Algorithms 5+6; identical to improved)"},
    {"angleJitter", "", -kInf, kInf, false, false,
     "per-path angle jitter a, in units of the sector 2π/P (common/estimate/radial_pattern.h)"},
    {"scaleJitter", "", -kInf, kInf, false, false, "per-path radius jitter (common/estimate/radial_pattern.h)"},
    {"rsmSamples", "rsm-samples", 1, kMaxRsmSamples, false, false, "--method rsm: samples N (the paper's 400)"},
    {"rsmWeights", "weights", 0, 0, false, false,
     "--method rsm: paper (ξ1², normalised to the disc area) or unbiased (inverse pattern density)"},
    {"rmax", "rmax", 0, kMaxRmax, true, false,
     "Sampling radius r_max as a fraction of the RSM width (0.25 = 128 texels of 512; ≥ 1.42 covers the whole "
     "RSM). Light from beyond it is lost: on the bundled Cornell box (128², RSM 128²) 0.25 gathers 37 % of the "
     "reference's indirect energy, 60 points of the 63 missing being this truncation; 1.42 gathers 104 %. `rsmref "
     "reference --window-of` and `compare --window` measure it (docs/compare.md)"},
    {"seed", "seed", 0, 4294967295.0, false, false, "Seed of the per-pixel hash (docs/port-contract.md §1)"},
    {"indirectScale", "indirect-scale", 0, 1, true, false,
     "Indirect buffer size per axis relative to the G-buffer (thesis: 256² for 512²)"},
    {"blur", "blur", 0, 0, false, false, "Edge-aware blur (thesis 4.5): on or off"},
    {"blurSize", "blur-size", 1, kMaxBlurSize, false, true, "Blur taps per axis (thesis 4.5: 17)"},
    {"blurDepthTolerance", "blur-depth-tolerance", 0, kInf, true, false,
     "Blur depth tolerance τ_d, a fraction of the centre's depth"},
    {"blurNormalExponent", "blur-normal-exponent", 0, kInf, false, false, "Blur normal weight exponent e"},
    {"blurSeparable", "", 0, 0, false, false, "the blur as two 1-D passes (true) or one 2-D pass"},
};

template <class T>
ParamType typeOf() {
  if constexpr (std::is_same_v<T, bool>) return ParamType::Boolean;
  if constexpr (std::is_same_v<T, int>) return ParamType::Integer;
  if constexpr (std::is_same_v<T, uint32_t>) return ParamType::Seed;
  return ParamType::Real;
}

std::string number(double v) {
  if (std::isinf(v)) return v < 0 ? "-inf" : "inf";
  std::ostringstream o;
  o << v;
  return o.str();
}

std::vector<ParamSpec> makeSchema() {
  std::vector<ParamSpec> specs;
  GoldenParams defaults;
  const json defaultJson = goldenParamsToJson(defaults);
  visitParams(defaults, [&](const char* key, auto& field, const auto&... names) {
    using T = std::decay_t<decltype(field)>;
    ParamSpec s;
    s.name = key;
    s.type = typeOf<T>();
    if constexpr (sizeof...(names) > 0) {
      s.type = ParamType::Choice;
      s.choices = enumNames(names...);
    }
    s.defaultValue = defaultJson.at(key);
    specs.push_back(s);
  });
  if (specs.size() != std::size(kRows)) throw std::logic_error("the parameter schema's rows do not match its fields");
  for (size_t i = 0; i < specs.size(); ++i) {
    const ParamRow& r = kRows[i];
    if (specs[i].name != r.name)
      throw std::logic_error("parameter schema row '" + std::string(r.name) + "' is out of order");
    specs[i].flag = r.flag;
    specs[i].lo = r.lo;
    specs[i].hi = r.hi;
    specs[i].loOpen = r.loOpen;
    specs[i].odd = r.odd;
    specs[i].doc = r.doc;
  }
  return specs;
}

}  // namespace

std::string ParamSpec::rangeText() const {
  switch (type) {
    case ParamType::Boolean:
      return "true or false";
    case ParamType::Choice: {
      std::string out = "one of ";
      for (size_t i = 0; i < choices.size(); ++i) out += (i ? "|" : "") + choices[i];
      return out;
    }
    case ParamType::Seed:
      return "an integer in [0, 2^32)";
    case ParamType::Integer:
    case ParamType::Real:
      break;
  }
  if (std::isinf(lo) && std::isinf(hi)) return "a finite number";
  if (std::isinf(hi)) return std::string("a finite number ") + (loOpen ? "> " : ">= ") + number(lo);
  const std::string range = (loOpen ? "(" : "[") + number(lo) + ", " + number(hi) + "]";
  return (odd ? "odd and in " : "in ") + range;
}

std::string ParamSpec::problem(const json& v) const {
  const std::string must = "must be " + rangeText();
  switch (type) {
    case ParamType::Boolean:
      return v.is_boolean() ? "" : must;
    case ParamType::Choice:
      return v.is_string() && std::find(choices.begin(), choices.end(), v.get<std::string>()) != choices.end() ? ""
                                                                                                               : must;
    case ParamType::Seed:
    case ParamType::Integer:
    case ParamType::Real:
      break;
  }
  if (!v.is_number()) return "must be a number";
  const double d = v.get<double>();
  if (!std::isfinite(d)) return std::isinf(hi) ? must : "must be a finite number " + rangeText();
  const bool integral = d == std::floor(d);
  if (type != ParamType::Real && !integral) return must;
  const bool inRange = (loOpen ? d > lo : d >= lo) && d <= hi && (!odd || std::fmod(d, 2.0) != 0.0);
  return inRange ? "" : must;
}

const std::vector<ParamSpec>& pipelineParams() {
  static const std::vector<ParamSpec> schema = makeSchema();
  return schema;
}

const ParamSpec* findParam(const std::string& name) {
  for (const ParamSpec& s : pipelineParams())
    if (s.name == name) return &s;
  return nullptr;
}

void checkParam(const std::string& name, const json& value) {
  const ParamSpec* spec = findParam(name);
  if (!spec) throw Error("unknown parameter '" + name + "'");
  if (const std::string problem = spec->problem(value); !problem.empty()) throw Error(name + " " + problem);
}

void checkGoldenParams(const GoldenParams& p) {
  const json values = goldenParamsToJson(p);
  for (const auto& [key, value] : values.items()) checkParam(key, value);
}

json goldenParamsToJson(const GoldenParams& params) {
  GoldenParams p = params;
  json j;
  visitParams(p, [&](const char* key, auto& field, const auto&... names) { j[key] = fieldJson(field, names...); });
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
    visitParams(p, [&](const char* name, auto& field, const auto&... names) {
      if (key != name) return;
      known = true;
      readField(reader, v, key, field, names...);
    });
    if (!known) throw InputError(file, "unknown parameter '" + key + "'");
  }
  const json values = goldenParamsToJson(p);  // not a temporary: items() does not keep it alive
  for (const auto& item : values.items())
    if (const std::string problem = findParam(item.key())->problem(item.value()); !problem.empty())
      reader.fail(item.key(), problem);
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
  if (c.width < 1 || c.height < 1 || c.width > kMaxCameraSize || c.height > kMaxCameraSize)
    throw InputError(file, "setup camera size must be in [1, " + std::to_string(kMaxCameraSize) + "]");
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
