// rsmref: a CPU reference renderer and validator for Reflective Shadow Maps with visibility approximation.
#include <algorithm>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "common/core/error.h"
#include "common/core/version.h"
#include "reference/cli/commands.h"
#include "reference/cli/options.h"

namespace rsmref::cli {
std::vector<std::pair<int, CommandFactory>>& commandRegistry() {
  static std::vector<std::pair<int, CommandFactory>> registry;
  return registry;
}
}  // namespace rsmref::cli

int main(int argc, char** argv) {
  using namespace rsmref;
  CLI::App app{"rsmref: reference renderer and ground-truth validator for Reflective Shadow Maps\n"
               "with visibility approximation (one-bounce indirect light)."};
  app.set_version_flag("--version", versionString());
  app.require_subcommand(1);
  int exitCode = 0;
  auto registry = cli::commandRegistry();
  std::stable_sort(registry.begin(), registry.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& entry : registry) entry.second(app, exitCode);
  cli::hardenOptions(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version print as CLI11 prints them; an argument error is one line, like every other error.
    if (e.get_exit_code() == 0) return app.exit(e);
    std::fprintf(stderr, "rsmref: %s (rsmref --help lists the commands, rsmref COMMAND --help their options)\n",
                 e.what());
    return e.get_exit_code();
  } catch (const Error& e) {
    std::fprintf(stderr, "rsmref: %s\n", e.what());
    return exitCode != 0 ? exitCode : 1;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "rsmref: out of memory\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rsmref: internal error: %s\n", e.what());
    return 1;
  }
  return exitCode;
}
