// Every malformed input ends in a one-line error naming the file, or a correct load: never a crash or a hang.
// data/bad/ (ours, listed with the expected outcome in data/bad/expected.json) runs everywhere; ../shared/bad-inputs
// (tinygltf's regression files) where ../shared exists.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;

constexpr auto quote = &test::shellQuote;

test::CommandResult info(const std::string& file) {
  // timeout: a hang is a failure too.
  return test::runCommand("timeout 60 " + quote(test::rsmrefBinary()) + " info --json " + quote(file));
}

// expect: "ok" (loads, exit 0), "" (any clean error), or a substring of the error.
void check(const std::string& file, const std::string& expect, const test::CommandResult& r) {
  SCOPED_TRACE(file);
  EXPECT_LT(r.exitCode, 124) << "crashed or hung: " << r.err;
  if (expect == "ok") {
    EXPECT_EQ(r.exitCode, 0) << r.err;
    EXPECT_TRUE(r.err.empty()) << r.err;
    if (r.exitCode == 0) {
      EXPECT_NO_THROW(nlohmann::json::parse(r.out));
    }
    return;
  }
  EXPECT_NE(r.exitCode, 0) << "expected an error, got a load:\n" << r.out;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "not one line: " << r.err;
  EXPECT_NE(r.err.find(file), std::string::npos) << "does not name the file: " << r.err;
  EXPECT_NE(r.err.find(expect), std::string::npos) << "expected '" << expect << "' in: " << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

// Runs `rsmref info` on every file, a few at a time (each run is mostly process start-up).
std::vector<test::CommandResult> infoAll(const std::vector<std::string>& files) {
  std::vector<test::CommandResult> results(files.size());
  const size_t batch = 4;
  for (size_t i = 0; i < files.size(); i += batch) {
    std::vector<std::future<test::CommandResult>> running;
    for (size_t k = i; k < std::min(files.size(), i + batch); ++k)
      running.push_back(std::async(std::launch::async, [&files, k] { return info(files[k]); }));
    for (size_t k = 0; k < running.size(); ++k) results[i + k] = running[k].get();
  }
  return results;
}

TEST(CliBadInputs, OurMalformedCasesGiveTheirExpectedOutcome) {
  const std::string dir = test::dataDir() + "/bad";
  std::ifstream f(dir + "/expected.json");
  ASSERT_TRUE(f) << dir << "/expected.json is missing (python3 data/bad/make_bad.py writes it)";
  const nlohmann::json expected = nlohmann::json::parse(f);
  ASSERT_GT(expected.size(), 30u);
  std::vector<std::string> files, expects;
  for (const auto& [name, expect] : expected.items()) {
    files.push_back(dir + "/" + name);
    expects.push_back(expect.get<std::string>());
  }
  const std::vector<test::CommandResult> results = infoAll(files);
  for (size_t i = 0; i < files.size(); ++i) check(files[i], expects[i], results[i]);
  // Every glTF in the folder is listed, so a new case cannot go unchecked.
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".gltf" || ext == ".glb") {
      EXPECT_TRUE(expected.contains(e.path().filename().string())) << e.path();
    }
  }
}

TEST(CliBadInputs, SharedBadInputsGiveAOneLineErrorOrACorrectLoad) {
  RSMREF_REQUIRE_SHARED();
  const std::string root = test::sharedDir() + "/bad-inputs";
  if (!fs::is_directory(root)) GTEST_SKIP() << root << " is absent";
  // Decided per file from ../shared/bad-inputs/tinygltf/README.md (and what the files hold): the four
  // BoundsChecking files are broken; the others are valid glTF that must load. Anything else under bad-inputs
  // (README, LICENSE, .bin, .png) is no glTF and must be a clean one-line error.
  const std::map<std::string, std::pair<std::string, int>> known = {
      {"BoundsChecking/integer-out-of-bounds.gltf", {"byteLength", -1}},
      {"BoundsChecking/invalid-buffer-index.gltf", {"buffer", -1}},
      {"BoundsChecking/invalid-buffer-view-index.gltf", {"buffer", -1}},
      {"BoundsChecking/invalid-primitive-indices.gltf", {"buffer", -1}},
      {"CubeImageUriSpaces/CubeImageUriSpaces.gltf", {"ok", 12}},
      {"CubeImageUriSpaces/CubeImageUriMultipleSpaces.gltf", {"ok", 12}},
      {"Extensions-issue97/test.gltf", {"ok", 1}},
      {"SparseMorphTargets-issue280/singleBlendshapeCube_sparse.glb", {"ok", 12}},
      {"regression/unassigned-skeleton.gltf", {"ok", 8}},
      {"regression/zero-sized-bin-chunk-issue-440.glb", {"ok", 1}},
      {"tests/issue-492.glb", {"ok", 0}},
  };
  std::vector<std::string> files, keys;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (!e.is_regular_file()) continue;
    const std::string path = e.path().string();
    std::string key;
    for (const auto& [k, v] : known)
      if (path.size() >= k.size() && path.compare(path.size() - k.size(), k.size(), k) == 0) key = k;
    files.push_back(path);
    keys.push_back(key);
  }
  const std::vector<test::CommandResult> results = infoAll(files);
  int seen = 0;
  for (size_t i = 0; i < files.size(); ++i) {
    const std::string& path = files[i];
    const test::CommandResult& r = results[i];
    if (keys[i].empty()) {
      check(path, "", r);
      continue;
    }
    ++seen;
    const auto& [expect, triangles] = known.at(keys[i]);
    check(path, expect, r);
    if (expect == "ok" && r.exitCode == 0) {
      const nlohmann::json j = nlohmann::json::parse(r.out);
      EXPECT_EQ(j["triangles"].get<int>(), triangles) << path;
      if (keys[i].rfind("CubeImageUriSpaces", 0) == 0) {  // the image behind a URI with spaces is found and decoded
        ASSERT_EQ(j["textures"].size(), 1u) << path;
        EXPECT_EQ(j["textures"][0]["width"], 2);
        EXPECT_EQ(j["textures"][0]["wrapS"], "clamp");
      }
    }
  }
  EXPECT_EQ(seen, static_cast<int>(known.size()));
}

}  // namespace
}  // namespace rsmref
