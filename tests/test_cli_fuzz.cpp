// A short, seeded run of fuzz/fuzz_cli.py (the property-based fuzzer of the command-line surface, issue 17):
// 60 generated command lines of hostile values on a tiny scene, each of which must end by itself with a
// documented exit status, one explained failure, no internal error, no input changed and no temporary file left.
// The long runs are `fuzz/fuzz_cli.py --seconds 1800` (docs/hardening.md).
#include <gtest/gtest.h>

#include "tests/support.h"

namespace rsmref {
namespace {

TEST(CliFuzz, SixtySeededCommandLinesHoldEveryProperty) {
  if (test::runCommand("command -v python3").exitCode != 0)
    GTEST_SKIP() << "python3 is not installed: the CLI fuzzer's short run needs it";
  const std::string work = test::makeTempDir("fuzz-cli") + "/work";
  const auto r = test::runCommand("python3 " + test::shellQuote(std::string(RSMREF_SOURCE_DIR) + "/fuzz/fuzz_cli.py") +
                                  " --binary " + test::shellQuote(test::rsmrefBinary()) +
                                  " --cases 60 --seed 11 --timeout 120 --work " + test::shellQuote(work));
  EXPECT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("60 cases"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(", 0 findings"), std::string::npos) << r.out << r.err;
}

}  // namespace
}  // namespace rsmref
