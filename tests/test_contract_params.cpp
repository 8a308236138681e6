// The parameter schema (common/contract/params.h) and the enum name tables (common/contract/names.h,
// kLightTypeNames): every value of every table round-trips through the JSON form, an unknown spelling is refused
// naming the file and the key, and the schema's defaults are GoldenParams'.
#include <algorithm>
#include <cmath>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/contract/params.h"
#include "common/contract/pipeline.h"
#include "common/scene/scene_json.h"
#include "common/scene/setup.h"
#include "tests/support.h"

namespace rsmref {
namespace {

using nlohmann::json;

// Each value of `table` written by goldenParamsToJson under `key` and read back by goldenParamsFromJson; an
// unknown spelling is refused with the table's list.
template <class T, class Get>
void expectRoundTrips(const std::string& key, const EnumTable<T>& table, Get get) {
  SCOPED_TRACE(key);
  ASSERT_GE(table.size(), 2u);
  for (const auto& [name, value] : table) {
    const GoldenParams read = goldenParamsFromJson(json{{key, name}}, "p.json");
    EXPECT_TRUE(get(read) == value) << name;
    EXPECT_EQ(goldenParamsToJson(read)[key], name);
    EXPECT_EQ(enumFromName(table, name), value);
  }
  EXPECT_EQ(test::errorOf([&] {
              goldenParamsFromJson(json{{key, "bogus"}}, "p.json");
            }),
            "p.json: parameter '" + key + "' must be " + enumNameList(table) + ", not 'bogus'");
  EXPECT_EQ(test::errorOf([&] {
              goldenParamsFromJson(json{{key, 3}}, "p.json");
            }),
            "p.json: parameter '" + key + "' must be a string");
}

TEST(ContractParams, EveryEnumTableRoundTripsAndRefusesUnknownSpellings) {
  expectRoundTrips("method", kEstimateMethodNames, [](const GoldenParams& p) { return p.estimate.method; });
  expectRoundTrips("mlbVariant", kMlbVariantNames, [](const GoldenParams& p) { return p.estimate.variant; });
  expectRoundTrips("rsmWeights", kRsmWeightsNames, [](const GoldenParams& p) { return p.estimate.weights; });
  expectRoundTrips("kernel", kKernelKindNames, [](const GoldenParams& p) { return p.estimate.kernel.kind; });
  expectRoundTrips("precision", kPrecisionNames, [](const GoldenParams& p) { return p.fp16; });
  // Every stage reads its precision from the same parameter, through the pipeline's one mapping
  // (common/contract/pipeline.h): fp16 is kept in GoldenParams::fp16 only.
  const GoldenParams half = goldenParamsFromJson(json{{"precision", "fp16"}}, "p.json");
  EXPECT_TRUE(estimateOptionsOf(half).fp16);
  EXPECT_TRUE(rsmOptionsOf(half).fp16);
  EXPECT_TRUE(gbufferOptionsOf(half).fp16);
  EXPECT_FALSE(estimateOptionsOf(GoldenParams{}).fp16);
}

TEST(ContractParams, TablesListEachValueOnce) {
  auto distinct = [](const auto& table) {
    for (size_t i = 0; i < table.size(); ++i)
      for (size_t j = i + 1; j < table.size(); ++j)
        if (table[i].first == table[j].first || table[i].second == table[j].second) return false;
    return true;
  };
  EXPECT_TRUE(distinct(kEstimateMethodNames));
  EXPECT_TRUE(distinct(kMlbVariantNames));
  EXPECT_TRUE(distinct(kRsmWeightsNames));
  EXPECT_TRUE(distinct(kKernelKindNames));
  EXPECT_TRUE(distinct(kPrecisionNames));
  EXPECT_TRUE(distinct(kLightTypeNames));
  EXPECT_EQ(kEstimateMethodNames.size(), 3u);
  EXPECT_EQ(kMlbVariantNames.size(), 3u);
}

TEST(ContractParams, TheLightTypeTableServesSetupFilesAndManifests) {
  for (const auto& [name, type] : kLightTypeNames) {
    SCOPED_TRACE(name);
    const SetupOverrides o = parseSetupJson(R"({"light": {"type": ")" + name + R"("}})", "s.json");
    ASSERT_TRUE(o.light.type);
    EXPECT_EQ(*o.light.type, type);
    Camera camera;
    Light light;
    light.type = type;
    const json setup = setupToJson(camera, light);
    EXPECT_EQ(setup["light"]["type"], name);
    Camera c2;
    Light l2;
    setupFromJson(setup, "m.json", c2, l2);
    EXPECT_EQ(l2.type, type);
  }
  EXPECT_EQ(test::errorOf([] { parseSetupJson(R"({"light": {"type": "area"}})", "s.json"); }),
            "s.json: 'light.type' must be \"spot\" or \"directional\" or \"point\", got \"area\"");
  json setup = setupToJson(Camera{}, Light{});
  setup["light"]["type"] = "area";
  Camera c;
  Light l;
  EXPECT_EQ(test::errorOf([&] { setupFromJson(setup, "m.json", c, l); }),
            "m.json: parameter 'light.type' must be spot|directional|point, not 'area'");
}

TEST(ContractParams, EveryParameterRoundTripsWithItsValue) {
  GoldenParams p;
  p.rsmSize = 32;
  p.fp16 = true;
  p.estimate.fp16 = true;
  p.shadowKernel = 2;
  p.shadowBias = 0.125f;
  p.estimate.method = EstimateMethod::Radial;
  p.estimate.kernel.kind = KernelKind::Thesis;
  p.estimate.kernel.discTerm = false;
  p.estimate.kernel.minDistance = 0.5f;
  p.estimate.paths = 7;
  p.estimate.samplesPerPath = 3;
  p.estimate.slots = 9;
  p.estimate.variant = MlbVariant::Basic;
  p.estimate.angleJitter = 0.25f;
  p.estimate.scaleJitter = 0.75f;
  p.estimate.rsmSamples = 100;
  p.estimate.weights = RsmWeights::Unbiased;
  p.estimate.rmax = 0.5f;
  p.estimate.seed = 4000000000u;
  p.estimate.indirectScale = 1.0f;
  p.blur.enabled = false;
  p.blur.size = 5;
  p.blur.depthTolerance = 0.5f;
  p.blur.normalExponent = 2.0f;
  p.blur.separable = false;
  const json j = goldenParamsToJson(p);
  EXPECT_EQ(j.size(), 24u);
  const json back = goldenParamsToJson(goldenParamsFromJson(j, "p.json"));
  EXPECT_EQ(back, j);
  EXPECT_TRUE(differingParams(back, j).empty());
  // Every value above differs from the default: the comparison sees each key.
  EXPECT_EQ(differingParams(j, goldenParamsToJson(GoldenParams{})).size(), 24u);
}

TEST(ContractParams, RefusalsNameTheFileAndTheKey) {
  auto err = [](const json& j) { return test::errorOf([&] { goldenParamsFromJson(j, "p.json"); }); };
  EXPECT_EQ(err(json{{"rsmSize", 0}}), "p.json: parameter 'rsmSize' must be in [1, 16384]");
  EXPECT_EQ(err(json{{"blurSize", 4}}), "p.json: parameter 'blurSize' must be odd and in [1, 129]");
  EXPECT_EQ(err(json{{"seed", -1}}), "p.json: parameter 'seed' must be an integer in [0, 2^32)");
  EXPECT_EQ(err(json{{"paths", "15"}}), "p.json: parameter 'paths' must be a number");
  EXPECT_EQ(err(json{{"blur", 1}}), "p.json: parameter 'blur' must be true or false");
  EXPECT_EQ(err(json{{"pathz", 1}}), "p.json: unknown parameter 'pathz'");
  EXPECT_EQ(err(json::array()), "p.json: parameters must be a JSON object");
}

TEST(ContractParams, CompletionListsTheDefaultedKeys) {
  std::vector<std::string> defaulted;
  const json full = completeGoldenParams(json{{"rsmSize", 32}, {"method", "radial"}}, "p.json", defaulted);
  EXPECT_EQ(full["rsmSize"], 32);
  EXPECT_EQ(full["method"], "radial");
  EXPECT_EQ(full["mlbVariant"], enumName(kMlbVariantNames, GoldenParams{}.estimate.variant));
  EXPECT_FALSE(full.contains("shadowBias"));  // the scene's default, resolved by the pipeline only
  EXPECT_EQ(defaulted.size(), 22u);
  EXPECT_EQ(std::count(defaulted.begin(), defaulted.end(), "rsmSize"), 0);
}

// The schema names each parameter of GoldenParams once, in the JSON's order, with GoldenParams{}'s value as its
// default, and every command-line flag once.
TEST(ContractParams, TheSchemaDeclaresEveryParameterOnce) {
  const json defaults = goldenParamsToJson(GoldenParams{});
  ASSERT_EQ(pipelineParams().size(), defaults.size());
  std::set<std::string> flags;
  for (const ParamSpec& spec : pipelineParams()) {
    ASSERT_TRUE(defaults.contains(spec.name)) << spec.name;
    EXPECT_EQ(spec.defaultValue, defaults.at(spec.name)) << spec.name;
    EXPECT_EQ(spec.problem(spec.defaultValue), "") << spec.name;  // every default is in its own range
    EXPECT_FALSE(spec.doc.empty()) << spec.name;
    if (!spec.flag.empty()) {
      EXPECT_TRUE(flags.insert(spec.flag).second) << spec.flag;
    }
    EXPECT_EQ(findParam(spec.name), &spec);
  }
  EXPECT_EQ(findParam("weights"), nullptr);  // the flag's spelling is not a parameter name
  EXPECT_EQ(findParam("rsmWeights")->flag, "weights");
  EXPECT_EQ(findParam("precision")->choices, (std::vector<std::string>{"fp32", "fp16"}));
}

// Just outside each bounded range: refused by the JSON reader and by checkGoldenParams, in the parameter's name
// and with the schema's range; the bound itself (a closed end) is accepted.
TEST(ContractParams, OutOfRangeValuesAreRefusedByTheParametersName) {
  int bounded = 0;
  for (const ParamSpec& spec : pipelineParams()) {
    if (spec.type != ParamType::Integer && spec.type != ParamType::Real) continue;
    std::vector<double> outside;
    if (std::isfinite(spec.lo)) outside.push_back(spec.loOpen ? spec.lo : spec.lo - 1);
    if (std::isfinite(spec.hi)) outside.push_back(spec.hi + (spec.odd ? 2 : 1));
    if (spec.odd) outside.push_back(spec.lo + 1);
    for (double v : outside) {
      ++bounded;
      const json value = spec.type == ParamType::Integer ? json(static_cast<long long>(v)) : json(v);
      const json j = {{spec.name, value}};
      EXPECT_EQ(test::errorOf([&] { goldenParamsFromJson(j, "p.json"); }),
                "p.json: parameter '" + spec.name + "' must be " + spec.rangeText())
          << v;
      EXPECT_EQ(test::errorOf([&] { checkParam(spec.name, value); }), spec.name + " must be " + spec.rangeText());
    }
    if (std::isfinite(spec.hi)) {
      const json top = spec.type == ParamType::Integer ? json(static_cast<long long>(spec.hi)) : json(spec.hi);
      EXPECT_NO_THROW(goldenParamsFromJson(json{{spec.name, top}}, "p.json")) << spec.name;
    }
  }
  EXPECT_GE(bounded, 20);
  EXPECT_EQ(findParam("rmax")->rangeText(), "in (0, 4]");
  EXPECT_EQ(findParam("blurSize")->rangeText(), "odd and in [1, 129]");
  EXPECT_EQ(findParam("method")->rangeText(), "one of rsm|radial|mlb");
  EXPECT_EQ(findParam("blurDepthTolerance")->rangeText(), "a finite number > 0");
  GoldenParams p;
  p.estimate.paths = 0;
  EXPECT_EQ(test::errorOf([&] { checkGoldenParams(p); }), "paths must be in [1, 4096]");
  EXPECT_NO_THROW(checkGoldenParams(GoldenParams{}));
}

}  // namespace
}  // namespace rsmref
