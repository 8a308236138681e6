#include "reference/cli/help_json.h"

#include <iostream>

#include <nlohmann/json.hpp>

namespace rsmref::cli {

namespace {

// More than one value, or the option given more than once, is kept (a vector option such as --light).
bool repeatable(const CLI::Option& option) {
  return option.get_items_expected_max() > 1 || option.get_multi_option_policy() == CLI::MultiOptionPolicy::TakeAll;
}

}  // namespace

std::string optionTableJson(const CLI::App& command) {
  nlohmann::json options = nlohmann::json::array(), positionals = nlohmann::json::array();
  for (const CLI::Option* option : command.get_options()) {
    if (!option->nonpositional()) {  // SCENE, PARTS: no -x or --name
      positionals.push_back({{"name", option->get_name()}, {"repeatable", repeatable(*option)}});
      continue;
    }
    nlohmann::json names = nlohmann::json::array();
    for (const std::string& s : option->get_snames()) names.push_back("-" + s);
    for (const std::string& l : option->get_lnames()) names.push_back("--" + l);
    // A flag expects no value (CLI11 gives it a type size of 1 all the same, for --flag=value).
    options.push_back(
        {{"names", names}, {"takesValue", option->get_expected_min() > 0}, {"repeatable", repeatable(*option)}});
  }
  return nlohmann::json{{"command", command.get_name()}, {"options", options}, {"positionals", positionals}}.dump(1) +
         "\n";
}

void addHelpJson(CLI::App& app) {
  for (CLI::App* sub : app.get_subcommands({})) {
    sub->add_flag_callback(
           "--help-json",
           [sub]() {
             std::cout << optionTableJson(*sub) << std::flush;
             throw CLI::Success();
           },
           "Print this command's options as JSON (names, whether each takes a value) and exit")
        ->trigger_on_parse();
  }
}

}  // namespace rsmref::cli
