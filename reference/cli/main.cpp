// rsmref: a CPU reference renderer and validator for Reflective Shadow Maps with visibility approximation.
#include <cstdio>
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "common/core/error.h"
#include "common/core/version.h"
#include "reference/cli/commands.h"

int main(int argc, char** argv) {
  using namespace rsmref;
  CLI::App app{
      "rsmref: reference renderer and ground-truth validator for Reflective Shadow Maps\n"
      "with visibility approximation (one-bounce indirect light)."};
  app.set_version_flag("--version", versionString());
  app.require_subcommand(1);
  int exitCode = 0;
  cli::addCommands(app, exitCode);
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
