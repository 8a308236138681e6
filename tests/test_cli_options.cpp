// The checks every command's options get (hardenOptions, common/cli/options.cpp): a value option refuses an
// empty value, a number option a non-finite one, and a flag, which takes no value, gets neither. The flag test
// once read get_type_size() == 0, which CLI11 never gives a flag (its expected count is 0, its type size 1), so
// every flag carried the value checks.
#include <algorithm>

#include <gtest/gtest.h>

#include <CLI/CLI.hpp>

#include "common/cli/options.h"

namespace rsmref::cli {
namespace {

bool hasValidator(CLI::Option& o, const std::string& name) {
  try {
    return o.get_validator(name) != nullptr;
  } catch (const CLI::OptionNotFound&) {
    return false;
  }
}

// Parses args (without the program name) into a fresh app built by make; "" when it parsed, else CLI11's message.
template <class Make>
std::string parse(Make make, std::vector<std::string> args) {
  CLI::App app("t");
  make(app);
  hardenOptions(app);
  std::reverse(args.begin(), args.end());  // CLI11 takes the arguments last first
  try {
    app.parse(args);
  } catch (const CLI::ParseError& e) {
    return e.what();
  }
  return "";
}

TEST(CliOptions, ValueOptionsAreCheckedAndFlagsAreLeftAlone) {
  std::string text;
  double number = 0.0;
  bool flag = false;
  auto make = [&](CLI::App& app) {
    app.add_option("--text", text);
    app.add_option("--number", number);
    app.add_flag("--flag", flag);
  };
  CLI::App app("t");
  make(app);
  hardenOptions(app);
  EXPECT_TRUE(hasValidator(*app.get_option("--text"), "NONEMPTY"));
  EXPECT_TRUE(hasValidator(*app.get_option("--number"), "NONEMPTY"));
  EXPECT_TRUE(hasValidator(*app.get_option("--number"), "FINITE"));
  EXPECT_FALSE(hasValidator(*app.get_option("--flag"), "NONEMPTY"));
  EXPECT_FALSE(hasValidator(*app.get_option("--flag"), "FINITE"));

  EXPECT_EQ(parse(make, {"--text", "a", "--number", "2.5", "--flag"}), "");
  EXPECT_EQ(text, "a");
  EXPECT_EQ(number, 2.5);
  EXPECT_TRUE(flag);
  EXPECT_NE(parse(make, {"--text", ""}).find("an empty value"), std::string::npos);
  EXPECT_NE(parse(make, {"--number", "inf"}).find("must be a finite number"), std::string::npos);
  EXPECT_NE(parse(make, {"--number", "1e39"}).find("must be a finite number"), std::string::npos);
}

}  // namespace
}  // namespace rsmref::cli
