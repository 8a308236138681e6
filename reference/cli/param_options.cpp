#include "reference/cli/param_options.h"

#include <stdexcept>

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

}  // namespace rsmref::cli
