#pragma once
// `rsmref COMMAND --help-json`: the command's option table as JSON, for programs that build rsmref command lines
// (the Dask driver's job parser, tools/rsmref_dask/joblist.py) and must know which flags take a value. Read from
// the CLI11 definitions themselves, so the table cannot drift from the parser.
#include <string>

#include <CLI/CLI.hpp>

namespace rsmref::cli {

// {"command": NAME, "options": [{"names": ["-o", "--output"], "takesValue": true, "repeatable": false}, ...],
//  "positionals": [{"name": "SCENE", "repeatable": false}, ...]}; names in the order CLI11 lists them.
std::string optionTableJson(const CLI::App& command);

// Adds --help-json to every subcommand of app: it prints optionTableJson and exits 0 (like --help, before any
// other option is checked).
void addHelpJson(CLI::App& app);

}  // namespace rsmref::cli
