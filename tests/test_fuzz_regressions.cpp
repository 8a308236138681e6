// Replays every saved fuzz input (tests/fuzz-regressions/<target>/) through the fuzz targets' own entry points
// (fuzz/entry_points.h): each must be refused with an rsmref::Error, or load when its name starts with "ok-";
// any other exception fails the test, and a crash, leak or overflow fails it under ./scripts/test --sanitize.
// docs/hardening.md lists what each file found.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include "fuzz/entry_points.h"
#include "tests/support.h"

namespace fs = std::filesystem;
using rsmref::fuzz::Outcome;

namespace {

std::vector<fs::path> corpus(const std::string& target) {
  const fs::path dir = fs::path(RSMREF_SOURCE_DIR) / "tests" / "fuzz-regressions" / target;
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  return files;
}

void replay(const std::string& target, Outcome (*entry)(const uint8_t*, size_t)) {
  const std::vector<fs::path> files = corpus(target);
  ASSERT_FALSE(files.empty()) << "tests/fuzz-regressions/" << target << " holds no inputs";
  for (const fs::path& f : files) {
    std::ifstream in(f, std::ios::binary);
    const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const bool expectAccepted = f.filename().string().rfind("ok-", 0) == 0;
    Outcome outcome = Outcome::Refused;
    try {
      outcome = entry(bytes.data(), bytes.size());
    } catch (const std::exception& e) {
      ADD_FAILURE() << f << ": escaped as " << typeid(e).name() << ": " << e.what();
      continue;
    }
    EXPECT_EQ(outcome, expectAccepted ? Outcome::Accepted : Outcome::Refused) << f;
  }
}

}  // namespace

TEST(FuzzRegressions, GltfInputsAreRefusedCleanly) { replay("gltf", &rsmref::fuzz::loadGltfBytes); }
TEST(FuzzRegressions, SetupInputsAreRefusedCleanly) { replay("setup", &rsmref::fuzz::parseSetupBytes); }
TEST(FuzzRegressions, ExrDumpInputsAreRefusedCleanly) { replay("exr", &rsmref::fuzz::readDumpBytes); }
TEST(FuzzRegressions, CompareImageInputsAreRefusedCleanly) { replay("image", &rsmref::fuzz::readComparisonBytes); }
