// The command-line flags that name an enum value accept exactly the spellings of its one name table
// (common/contract/names.h, kLightTypeNames): a bad value is refused with the table's list.
#include <string>

#include <gtest/gtest.h>

#include "common/contract/names.h"
#include "common/scene/scene_json.h"
#include "tests/support.h"

namespace rsmref {
namespace {

template <class T>
void expectFlagListsTable(const std::string& flag, const EnumTable<T>& table) {
  SCOPED_TRACE(flag);
  const std::string out = test::makeTempDir("enum-flags") + "/golden";
  const test::CommandResult r = test::runCommand(test::shellQuote(test::rsmrefBinary()) + " golden " + flag +
                                                 " bogus -o " + test::shellQuote(out));
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.err.find(flag), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("bogus"), std::string::npos) << r.err;
  for (const auto& [name, value] : table) EXPECT_NE(r.err.find(name), std::string::npos) << name << ": " << r.err;
}

TEST(CliEnumNames, EachFlagRefusesABadValueWithItsTablesSpellings) {
  expectFlagListsTable("--method", kEstimateMethodNames);
  expectFlagListsTable("--mlb-variant", kMlbVariantNames);
  expectFlagListsTable("--weights", kRsmWeightsNames);
  expectFlagListsTable("--kernel", kKernelKindNames);
  expectFlagListsTable("--precision", kPrecisionNames);
  expectFlagListsTable("--light-type", kLightTypeNames);
}

}  // namespace
}  // namespace rsmref
