// The parameter schema (common/contract/params.h) on the command line: every parameter with a flag round-trips
// flag → schema → header JSON → parse; a value out of range is refused naming the flag and the schema's range;
// --help states each parameter's range and default from the schema.
#include <cmath>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/contract/params.h"
#include "common/core/channels.h"
#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref {
namespace {

using nlohmann::json;

const std::string kSmall = " --resolution 16x16";

// A valid value other than the default, as typed on the command line and as the header records it.
struct Changed {
  std::string text;
  json value;
};
Changed changedValue(const ParamSpec& spec) {
  switch (spec.type) {
    case ParamType::Choice:
      for (const std::string& c : spec.choices)
        if (json(c) != spec.defaultValue) return {c, c};
      break;
    case ParamType::Boolean:
      return {"", !spec.defaultValue.get<bool>()};
    case ParamType::Seed:
      return {"4000000000", 4000000000u};
    case ParamType::Integer: {
      int v = spec.defaultValue.get<int>() + (spec.odd ? 2 : 1);
      if (v > spec.hi) v = static_cast<int>(spec.lo);
      return {std::to_string(v), v};
    }
    case ParamType::Real: {
      const float d = spec.defaultValue.get<float>();
      float v = d < 0 ? 0.125f : d + 0.125f;
      if (v > spec.hi) v = d * 0.5f;
      return {std::to_string(v), v};
    }
  }
  return {"", nullptr};
}

// The flag for a value: --blur on|off and --no-disc-term are the two that do not take the value as typed.
std::string flagFor(const ParamSpec& spec, const Changed& c) {
  if (spec.name == "blur") return "--blur " + std::string(c.value.get<bool>() ? "on" : "off");
  if (spec.name == "kernelDiscTerm") return c.value.get<bool>() ? "" : "--no-disc-term";
  return "--" + spec.flag + " " + c.text;
}

TEST(CliParams, EveryFlagRoundTripsThroughTheEstimateHeader) {
  const std::string dir = test::makeTempDir("cliparams");
  std::string args;
  json expected;
  for (const ParamSpec& spec : pipelineParams()) {
    if (spec.flag.empty()) continue;
    const Changed c = changedValue(spec);
    ASSERT_NE(json(c.value), spec.defaultValue) << spec.name;
    ASSERT_EQ(spec.problem(c.value), "") << spec.name;
    args += " " + flagFor(spec, c);
    expected[spec.name] = c.value;
  }
  ASSERT_EQ(expected.size(), 21u);  // every parameter but angleJitter, scaleJitter, blurSeparable
  const auto r = test::runCommand(test::rsmrefBinary() + " estimate" + kSmall + args + " -o " + dir + "/e.exr");
  ASSERT_EQ(r.exitCode, 0) << args << "\n" << r.err;
  const json header = json::parse(readImage(dir + "/e.exr").strings.at(channels::kAttrParams));
  json schemaKeys;
  for (const ParamSpec& spec : pipelineParams()) {
    ASSERT_TRUE(header.contains(spec.name)) << spec.name;  // the header records every parameter by its name
    schemaKeys[spec.name] = header.at(spec.name);
  }
  const json parsed = goldenParamsToJson(goldenParamsFromJson(schemaKeys, "e.exr"));
  for (const auto& [name, value] : expected.items())
    EXPECT_TRUE(differingParams(json{{name, parsed.at(name)}}, json{{name, value}}).empty())
        << name << ": " << parsed.at(name) << " vs " << value;
  EXPECT_FALSE(header.contains("weights"));  // the contract's name, rsmWeights, only
  EXPECT_TRUE(header.at("blur").is_boolean());
}

TEST(CliParams, OutOfRangeFlagsAreRefusedWithTheSchemasRange) {
  int refused = 0;
  for (const ParamSpec& spec : pipelineParams()) {
    if (spec.flag.empty() || (spec.type != ParamType::Integer && spec.type != ParamType::Real)) continue;
    if (!std::isfinite(spec.hi)) continue;
    const std::string bad = spec.type == ParamType::Integer ? std::to_string(static_cast<long long>(spec.hi) + 2)
                                                            : std::to_string(spec.hi * 2 + 1);
    const auto r = test::runCommand(test::rsmrefBinary() + " estimate" + kSmall + " --" + spec.flag + " " + bad +
                                    " -o /nonexistent/e.exr");
    EXPECT_NE(r.exitCode, 0) << spec.flag;
    EXPECT_NE(r.err.find("--" + spec.flag), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("must be " + spec.rangeText()), std::string::npos) << r.err;
    ++refused;
  }
  EXPECT_GE(refused, 8);
}

TEST(CliParams, HelpStatesEachParametersRangeAndDefault) {
  // golden's defaults are the contract's (GoldenParams{}); estimate adds the blur's edge weights.
  const auto golden = test::runCommand(test::rsmrefBinary() + " golden --help");
  const auto estimate = test::runCommand(test::rsmrefBinary() + " estimate --help");
  ASSERT_EQ(golden.exitCode, 0);
  int listed = 0;
  for (const ParamSpec& spec : pipelineParams()) {
    if (spec.flag.empty()) continue;
    const bool edge = spec.name == "blurDepthTolerance" || spec.name == "blurNormalExponent";
    const std::string& help = edge ? estimate.out : golden.out;
    const size_t at = help.find("--" + spec.flag + " ");
    ASSERT_NE(at, std::string::npos) << spec.flag;
    const std::string line = help.substr(at, help.find("\n  -", at + 1) - at);
    if (spec.type != ParamType::Boolean) {
      EXPECT_NE(line.find("(" + spec.rangeText() + ")"), std::string::npos) << line;
      const std::string shown =
          spec.defaultValue.is_string() ? spec.defaultValue.get<std::string>() : spec.defaultValue.dump();
      std::string def = shown;
      if (spec.type == ParamType::Real) {  // CLI11 prints "--paths INT=15", a float as %g would
        char buf[32];
        std::snprintf(buf, sizeof buf, "%g", spec.defaultValue.get<double>());
        def = buf;
      }
      EXPECT_TRUE(line.find("=" + def + " ") != std::string::npos || line.find("=" + def + "\n") != std::string::npos)
          << spec.name << ": " << line;
    }
    ++listed;
  }
  EXPECT_EQ(listed, 21);
}

}  // namespace
}  // namespace rsmref
