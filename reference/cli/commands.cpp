// The command registry and the one-line failure message, shared by the rsmref executable (main.cpp) and the
// Python module (python/), which runs the same commands in process.
#include <algorithm>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "common/core/error.h"
#include "reference/cli/commands.h"
#include "reference/cli/help_json.h"
#include "common/cli/options.h"

namespace rsmref::cli {
std::vector<std::pair<int, CommandFactory>>& commandRegistry() {
  static std::vector<std::pair<int, CommandFactory>> registry;
  return registry;
}

namespace {
// CLI11 2.1.2 words unexpected arguments in reverse order ("x --setup" for "--setup x"): they are listed as given,
// and sweep says where an option of `rsmref estimate` goes.
std::string unexpectedArgumentsMessage(const CLI::App& app) {
  std::string words;
  for (const std::string& w : app.remaining(true)) words += (words.empty() ? "" : " ") + w;
  const CLI::App* sub = app.get_subcommands().empty() ? nullptr : app.get_subcommands().front();
  std::string m = "rsmref: " + (sub ? sub->get_name() + ": " : std::string()) + "unexpected argument" +
                  (words.find(' ') != std::string::npos ? "s" : "") + " '" + words + "'";
  if (sub && sub->get_name() == "sweep")
    return m +
           ": sweep passes options of `rsmref estimate` to every run through --estimate-args, e.g. "
           "--estimate-args \"" +
           words + "\"";
  return m + " (rsmref " + (sub ? sub->get_name() : std::string("COMMAND")) + " --help lists its options)";
}
}  // namespace

Failure describeFailure(std::exception_ptr error, int commandExitCode, const CLI::App* app) {
  const int status = commandExitCode != 0 ? commandExitCode : 1;
  try {
    std::rethrow_exception(error);
  } catch (const CLI::ExtrasError& e) {
    if (app) return {unexpectedArgumentsMessage(*app), e.get_exit_code()};
    return {std::string("rsmref: ") + e.what(), e.get_exit_code()};
  } catch (const CLI::ParseError& e) {
    return {
        std::string("rsmref: ") + e.what() + " (rsmref --help lists the commands, rsmref COMMAND --help their options)",
        e.get_exit_code()};
  } catch (const Error& e) {
    return {std::string("rsmref: ") + e.what(), status};
  } catch (const std::bad_alloc&) {
    return {"rsmref: out of memory", 1};
  } catch (const std::exception& e) {
    return {std::string("rsmref: internal error: ") + e.what(), 1};
  }
}

void addCommands(CLI::App& app, int& exitCode) {
  auto registry = commandRegistry();
  std::stable_sort(registry.begin(), registry.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& entry : registry) entry.second(app, exitCode);
  hardenOptions(app);
  addHelpJson(app);
}

}  // namespace rsmref::cli
