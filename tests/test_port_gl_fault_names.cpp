// validate names the fault (docs/port-contract.md §20, "Which fault it looks like"; common/contract/fault_suggest.h):
// every bug the GL port can plant (`rsmref-gl --list-faults`) is rendered on a small shipped golden's configuration
// and validated against it; the first "looks like" suggestion of validate.json (and of the printed report) must be
// the planted fault, and the faithful port must get none. spot-tilted is the golden every fault but
// fp16-truncation fails (§20's table; its light is not straight down, so a world-space slot mapping differs from
// the light's); fp16-truncation only exists in an fp16 port, so it is planted on the fp16 golden.
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/gl_port_support.h"
#include "tests/support.h"

namespace rsmref::test {
namespace {

using nlohmann::json;

std::string goldenArgs(const std::string& name) {
  std::istringstream in(readFileBytes(dataDir() + "/golden/sets.txt"));
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string set, scene, args;
    words >> set >> scene;
    std::getline(words, args);
    if (set == name) return dataDir() + "/../" + scene + args;
  }
  ADD_FAILURE() << "data/golden/sets.txt has no set " << name;
  return "";
}

struct Named {
  int exitCode = -1;
  std::vector<std::string> looksLike;  // validate.json's suggestions, best first
  std::string printed;                 // validate's stdout
};

Named validateWithFault(const std::string& golden, const std::string& fault) {
  Named n;
  const std::string dir = makeTempDir("names-" + (fault.empty() ? std::string("none") : fault));
  const CommandResult port =
      runCommand(kGl + " " + goldenArgs(golden) + " --dump " + dir + (fault.empty() ? "" : " --fault " + fault));
  if (port.exitCode != 0) {
    ADD_FAILURE() << fault << ": rsmref-gl failed: " << port.err;
    return n;
  }
  const CommandResult v = runCommand(rsmrefBinary() + " validate --no-maps --port " + dir + " --golden " + dataDir() +
                                     "/golden/" + golden + " -o " + dir + "/v");
  n.exitCode = v.exitCode;
  n.printed = v.out;
  std::ifstream f(dir + "/v/validate.json");
  if (!f) {
    ADD_FAILURE() << fault << ": no validate.json (exit " << v.exitCode << "): " << v.err;
    return n;
  }
  const json report = json::parse(f);
  for (const json& s : report.at("looksLike")) n.looksLike.push_back(s.at("fault").get<std::string>());
  return n;
}

std::vector<std::string> plantableFaults() {
  const CommandResult r = runCommand(kGl + " --list-faults");
  std::vector<std::string> names;
  std::istringstream in(r.out);
  std::string line;
  while (std::getline(in, line))
    if (!line.empty()) names.push_back(line.substr(0, line.find(' ')));
  return names;
}

TEST(PortFaultNames, EveryPlantedFaultIsTheTopSuggestion) {
  RSMREF_REQUIRE_GL_PORT();
  const std::vector<std::string> faults = plantableFaults();
  ASSERT_GE(faults.size(), 15u);
  for (const std::string& fault : faults) {
    const Named n = validateWithFault(fault == "fp16-truncation" ? "fp16" : "spot-tilted", fault);
    EXPECT_EQ(n.exitCode, 2) << fault << " must fail here (§20's table)";
    if (n.looksLike.empty()) {
      ADD_FAILURE() << fault << ": no suggestion\n" << n.printed;
      continue;
    }
    EXPECT_EQ(n.looksLike.front(), fault) << n.printed;
    EXPECT_LE(n.looksLike.size(), 2u);
    EXPECT_NE(n.printed.find("looks like: " + fault + " (§"), std::string::npos) << n.printed;
  }
}

TEST(PortFaultNames, TheFaithfulPortGetsNoSuggestion) {
  RSMREF_REQUIRE_GL_PORT();
  for (const std::string golden : {"spot-tilted", "fp16"}) {
    const Named n = validateWithFault(golden, "");
    EXPECT_EQ(n.exitCode, 0) << golden << "\n" << n.printed;
    EXPECT_TRUE(n.looksLike.empty()) << golden << ": " << n.looksLike.front();
    EXPECT_EQ(n.printed.find("looks like"), std::string::npos) << n.printed;
  }
}

}  // namespace
}  // namespace rsmref::test
