#pragma once
// Each subcommand lives in its own cmd_*.cpp and registers itself with a static CommandRegistrar, so adding a
// command is adding a file. A command's callback sets exitCode (0 by default) and throws rsmref::Error on
// failure; main prints the one-line message and exits 1.
#include <exception>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

namespace rsmref::cli {

using CommandFactory = void (*)(CLI::App& app, int& exitCode);

// order sorts the subcommands in --help in pipeline order (info 10, buffers 20, reference 30, merge 35,
// estimate 40, compare 50, sweep 60, golden 70, validate 80).
std::vector<std::pair<int, CommandFactory>>& commandRegistry();

// The one line main prints for an exception from parsing or running a command ("rsmref: ..."), and the exit
// status: a parse error's own, else the command's exitCode where it set one, else 1. `rsmref sweep` writes the same
// line into a run's log. (A ParseError with exit code 0 is --help or --version: CLI11 prints those.) With the parsed
// app, unexpected arguments are listed in the order given (CLI11 2.1.2 reverses them), with sweep's hint.
struct Failure {
  std::string message;
  int status;
};
Failure describeFailure(std::exception_ptr error, int commandExitCode, const CLI::App* app = nullptr);

// Every registered command as a subcommand of app, in order, with the rules every option follows (hardenOptions)
// and --help-json: the rsmref executable's command line, and the Python module's (python/), which runs commands in
// process. exitCode is the one the commands set.
void addCommands(CLI::App& app, int& exitCode);

struct CommandRegistrar {
  CommandRegistrar(int order, CommandFactory factory) { commandRegistry().emplace_back(order, factory); }
};

}  // namespace rsmref::cli
