#pragma once
// A pipeline parameter's command-line option, generated from its schema entry (common/contract/params.h): the
// flag, the help (the doc and the range), the range check, the default (the bound field's value, shown by
// --help). Only here do parameter names meet flags.
#include <cstdint>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/contract/params.h"

namespace rsmref::cli {

// The schema entry of `name`; throws std::logic_error for a name the schema lacks (a programming error).
const ParamSpec& paramSpec(const std::string& name);
// "--rsm-size" for "rsmSize".
std::string paramFlag(const std::string& name);
// The help line of a parameter: its doc and "(in [1, 4096])".
std::string paramHelp(const std::string& name);

// --flag bound to field, checked against the parameter's range. A Choice parameter binds a string (its spelling).
CLI::Option* addParamOption(CLI::App& cmd, const std::string& name, int& field, const std::string& group);
CLI::Option* addParamOption(CLI::App& cmd, const std::string& name, float& field, const std::string& group);
CLI::Option* addParamOption(CLI::App& cmd, const std::string& name, uint32_t& field, const std::string& group);
CLI::Option* addParamOption(CLI::App& cmd, const std::string& name, std::string& field, const std::string& group);

// The parameter groups the commands register (each command's --help groups them the same way).
inline const std::vector<std::string> kRasterParams = {"rsmSize", "precision", "shadowKernel", "shadowBias"};
inline const std::vector<std::string> kMethodParams = {"method", "mlbVariant", "rsmSamples", "rsmWeights"};
inline const std::vector<std::string> kKernelParams = {"kernel", "kernelMinDistance", "kernelDiscTerm"};
inline const std::vector<std::string> kSamplingParams = {"paths", "samplesPerPath", "slots",
                                                         "rmax",  "seed",           "indirectScale"};
inline const std::vector<std::string> kBlurParams = {"blur", "blurSize"};
inline const std::vector<std::string> kBlurEdgeParams = {"blurDepthTolerance", "blurNormalExponent"};

// The flags of the named parameters (in that order), bound to p's fields, every one from its schema entry: a
// number as above; a choice (an enum, or precision's bool) by its name table's spellings, checked against them
// and stored as the enum (CLI11 converts nothing else); a boolean as "--flag on|off" with "--no-flag" after it
// (the later wins: --blur on --no-blur is off), except a flag spelled "no-..." (--no-disc-term), a switch that
// sets false. The defaults shown by --help are p's values at the call.
void addParamOptions(CLI::App& cmd, GoldenParams& p, const std::vector<std::string>& names, const std::string& group);

// The inverse for one value: the command-line words that set parameter `name` to `value` (its JSON form, as
// goldenParamsToJson writes it) in a command that registered it with addParamOptions: {"--rsm-size", "64"},
// {"--precision", "fp16"}, {"--blur", "off"}, {"--no-disc-term"} for kernelDiscTerm false, {} for true. For a
// caller that runs a command in process (the Python module). Throws Error("paths must be in [1, 4096], got 0")
// for a value the schema refuses, and for a parameter without a flag.
std::vector<std::string> paramArguments(const std::string& name, const nlohmann::json& value);

}  // namespace rsmref::cli
