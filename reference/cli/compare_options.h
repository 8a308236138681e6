#pragma once
// The comparison options `rsmref compare` and `rsmref sweep` share (sweep compares every run as compare does),
// registered once so that both accept the same names, defaults and help: --channels, --mask-channel,
// --threshold, --flip, --ppd, --map-range.
#include <string>

#include <CLI/CLI.hpp>

#include "common/analysis/compare.h"

namespace rsmref::cli {

// The values as typed where the library parses them (analysis::parseFlipMode, parseMapRange).
struct ComparisonFlags {
  std::string flip = "auto", mapRange = "p99";
};

// Adds the six options into options and flags; returns --mask-channel (its count() says whether it was given:
// CompareOptions::maskChannelRequired).
CLI::Option* addComparisonOptions(CLI::App& cmd, analysis::CompareOptions& options, ComparisonFlags& flags);

// The typed flags into options (--flip, --map-range) and the check of --ppd; throws Error naming the flag.
void applyComparisonFlags(const ComparisonFlags& flags, analysis::CompareOptions& options);

}  // namespace rsmref::cli
