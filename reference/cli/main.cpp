// rsmref: a CPU reference renderer and validator for Reflective Shadow Maps with visibility approximation.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "common/core/error.h"
#include "common/core/version.h"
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

}  // namespace rsmref::cli

int main(int argc, char** argv) {
  using namespace rsmref;
  CLI::App app{
      "rsmref: reference renderer and ground-truth validator for Reflective Shadow Maps\n"
      "with visibility approximation (one-bounce indirect light)."};
  app.set_version_flag("--version", versionString());
  app.require_subcommand(1);
  int exitCode = 0;
  auto registry = cli::commandRegistry();
  std::stable_sort(registry.begin(), registry.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& entry : registry) entry.second(app, exitCode);
  cli::hardenOptions(app);
  cli::addHelpJson(app);
  auto fail = [&exitCode, &app]() {  // inside a handler: the exception being handled
    const cli::Failure f = cli::describeFailure(std::current_exception(), exitCode, &app);
    std::fprintf(stderr, "%s\n", f.message.c_str());
    return f.status;
  };
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version print as CLI11 prints them; an argument error is one line, like every other error.
    return e.get_exit_code() == 0 ? app.exit(e) : fail();
  } catch (const std::exception&) {
    return fail();
  }
  // Output on stdout (info, reference --points without -o) must not be lost silently either (`> /dev/full`).
  std::cout.flush();
  if (!std::cout || std::fflush(stdout) != 0 || std::ferror(stdout)) {
    std::fprintf(stderr, "rsmref: cannot write to standard output\n");
    return exitCode != 0 ? exitCode : 1;
  }
  return exitCode;
}
