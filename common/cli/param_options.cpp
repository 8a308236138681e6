#include "common/cli/param_options.h"

#include <cstdio>
#include <stdexcept>
#include <type_traits>

#include "common/core/error.h"

namespace rsmref::cli {

const ParamSpec& paramSpec(const std::string& name) {
  const ParamSpec* spec = findParam(name);
  if (!spec || spec->flag.empty()) throw std::logic_error("no command-line parameter '" + name + "'");
  return *spec;
}

std::string paramFlag(const std::string& name) { return "--" + paramSpec(name).flag; }

std::string paramHelp(const std::string& name) {
  const ParamSpec& spec = paramSpec(name);
  return spec.doc + " (" + spec.rangeText() + ")";
}

namespace {

// The schema's check of a number as typed; text that is no number is left to CLI11's conversion, which names it.
CLI::Validator rangeValidator(const ParamSpec& spec) {
  return CLI::Validator(
      [&spec](std::string& text) -> std::string {
        double d = 0;
        try {
          size_t used = 0;
          d = std::stod(text, &used);
          if (used != text.size()) return "";
        } catch (const std::exception&) {
          return "";
        }
        const std::string problem = spec.problem(nlohmann::json(d));
        return problem.empty() ? "" : problem + ", not " + text;
      },
      "");
}

template <class T>
CLI::Option* addNumber(CLI::App& cmd, const std::string& name, T& field, const std::string& group) {
  const ParamSpec& spec = paramSpec(name);
  return cmd.add_option("--" + spec.flag, field, paramHelp(name))
      ->check(rangeValidator(spec))
      ->capture_default_str()
      ->group(group);
}

}  // namespace

CLI::Option* addParamOption(CLI::App& cmd, const std::string& name, int& field, const std::string& group) {
  return addNumber(cmd, name, field, group);
}
CLI::Option* addParamOption(CLI::App& cmd, const std::string& name, float& field, const std::string& group) {
  return addNumber(cmd, name, field, group);
}
CLI::Option* addParamOption(CLI::App& cmd, const std::string& name, uint32_t& field, const std::string& group) {
  return addNumber(cmd, name, field, group);
}
CLI::Option* addParamOption(CLI::App& cmd, const std::string& name, std::string& field, const std::string& group) {
  const ParamSpec& spec = paramSpec(name);
  return cmd.add_option("--" + spec.flag, field, paramHelp(name))
      ->check(CLI::IsMember(spec.choices))
      ->capture_default_str()
      ->group(group);
}

namespace {

template <class T>
CLI::Option* addChoice(CLI::App& cmd, const ParamSpec& spec, T& field, const EnumTable<T>& names,
                       const std::string& group) {
  return cmd
      .add_option_function<std::string>(
          "--" + spec.flag, [&field, &names](const std::string& v) { field = *enumFromName(names, v); },
          paramHelp(spec.name))
      ->check(CLI::IsMember(spec.choices))
      ->default_str(enumName(names, field))
      ->group(group);
}

void addBoolean(CLI::App& cmd, const ParamSpec& spec, bool& field, const std::string& group) {
  if (spec.flag.rfind("no-", 0) == 0) {
    cmd.add_flag_callback(
           "--" + spec.flag, [&field]() { field = false; }, spec.doc)
        ->group(group);
    return;
  }
  cmd.add_option_function<std::string>(
         "--" + spec.flag, [&field](const std::string& v) { field = v == "on"; }, spec.doc)
      ->check(CLI::IsMember({"on", "off"}))
      ->default_str(field ? "on" : "off")
      ->group(group);
  cmd.add_flag_callback(
         "--no-" + spec.flag, [&field]() { field = false; }, "The same as --" + spec.flag + " off")
      ->group(group);
}

}  // namespace

void addParamOptions(CLI::App& cmd, GoldenParams& p, const std::vector<std::string>& names, const std::string& group) {
  for (const std::string& name : names) {
    const ParamSpec& spec = paramSpec(name);
    bool bound = false;
    visitParams(p, [&](const char* key, auto& field, const auto&... table) {
      if (name != key) return;
      bound = true;
      using T = std::decay_t<decltype(field)>;
      if constexpr (sizeof...(table) > 0)
        addChoice(cmd, spec, field, table..., group);
      else if constexpr (std::is_same_v<T, bool>)
        addBoolean(cmd, spec, field, group);
      else
        addParamOption(cmd, name, field, group);
    });
    if (!bound) throw std::logic_error("parameter '" + name + "' has no field");
  }
}

std::vector<std::string> paramArguments(const std::string& name, const nlohmann::json& value) {
  const ParamSpec* spec = findParam(name);
  if (!spec) throw Error("'" + name + "' is no pipeline parameter");
  if (spec->flag.empty()) throw Error(name + " has no command-line flag (only a parameter file sets it)");
  if (const std::string problem = spec->problem(value); !problem.empty())
    throw Error(name + " " + problem + ", got " + value.dump());
  const std::string flag = "--" + spec->flag;
  if (value.is_boolean() && spec->flag.rfind("no-", 0) == 0)
    return value.get<bool>() ? std::vector<std::string>{} : std::vector<std::string>{flag};
  if (value.is_boolean()) return {flag, value.get<bool>() ? "on" : "off"};
  if (value.is_string()) return {flag, value.get<std::string>()};
  if (value.is_number_integer()) return {flag, std::to_string(value.get<int64_t>())};
  char text[32];  // the shortest-round-trip spelling is not needed: 17 digits read back as the same double
  std::snprintf(text, sizeof text, "%.17g", value.get<double>());
  return {flag, text};
}

}  // namespace rsmref::cli
