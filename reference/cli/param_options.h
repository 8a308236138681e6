#pragma once
// A pipeline parameter's command-line option, generated from its schema entry (common/contract/params.h): the
// flag, the help (the doc and the range), the range check, the default (the bound field's value, shown by
// --help). Only here do parameter names meet flags.
#include <cstdint>
#include <string>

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

}  // namespace rsmref::cli
