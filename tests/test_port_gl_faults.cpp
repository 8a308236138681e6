// The fault catalogue (docs/port-contract.md §20): every bug of ports/gl/faults.h, planted one at a time into the
// GL port (`rsmref-gl --fault NAME`), rendered with every shipped golden set's arguments (data/golden/sets.txt)
// and validated against that committed golden (`rsmref validate --golden`). Each fault must FAIL (exit 2) on at
// least one golden, and wherever it fails the first failing stage must be the stage where the bug lives; the
// faithful port must PASS every golden (exit 0: its few pixels that differ from a golden through its own
// rasterization are upstream, §17's replay). The contract's table is this test's measurement: each row is compared
// with the line of docs/port-contract.md for that fault (on llvmpipe, where the counts are reproducible), and
// scripts/fault-table rewrites the table from a run (RSMREF_FAULT_ROWS=DIR makes each test write its row).
#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <ostream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/contract/fault_suggest.h"
#include "tests/gl_port_support.h"
#include "tests/support.h"

namespace rsmref::test {
namespace {

using nlohmann::json;

struct GoldenSet {
  std::string name, scene, args;
};

std::vector<GoldenSet> goldenSets() {
  std::vector<GoldenSet> sets;
  std::istringstream in(readFileBytes(dataDir() + "/golden/sets.txt"));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    GoldenSet s;
    words >> s.name >> s.scene;
    std::getline(words, s.args);
    sets.push_back(s);
  }
  return sets;
}

// The contract's catalogue (common/contract/fault_suggest.cpp: the names rsmref-gl plants, and the stage each bug
// lives in, this test's assertion), by name: gtest prints a parameter in the test's listing.
std::vector<std::string> faultNames() {
  std::vector<std::string> names;
  for (const CatalogedFault& f : faultCatalogue()) names.push_back(f.name);
  return names;
}

struct Outcome {
  int exitCode = -1;
  std::string blamed;  // first failing stage, "" when none
  std::string metric;  // the blamed stage's metric with the most failing pixels
  int64_t failPixels = 0, pixels = 0;
  std::string renderer;
  std::string cell() const {
    if (exitCode == 0) return "pass";
    if (exitCode == 1) return "warn";
    if (exitCode != 2) return "exit " + std::to_string(exitCode);
    return "**" + blamed + "** " + metric + " " + std::to_string(failPixels) + "/" + std::to_string(pixels);
  }
};

// Renders the golden's configuration with the port (and the fault) and validates it against the committed set.
Outcome runOne(const GoldenSet& set, const std::string& fault) {
  Outcome o;
  const std::string dir = makeTempDir("fault-" + (fault.empty() ? std::string("none") : fault) + "-" + set.name);
  const CommandResult port = runCommand(kGl + " " + dataDir() + "/../" + set.scene + " " + set.args + " --dump " + dir +
                                        (fault.empty() ? "" : " --fault " + fault));
  if (port.exitCode != 0) {
    ADD_FAILURE() << set.name << " " << fault << ": rsmref-gl failed: " << port.err;
    return o;
  }
  const CommandResult v = runCommand(rsmrefBinary() + " validate --no-maps --port " + dir + " --golden " + dataDir() +
                                     "/golden/" + set.name + " -o " + dir + "/v");
  o.exitCode = v.exitCode;
  std::ifstream f(dir + "/v/validate.json");
  if (!f) {
    ADD_FAILURE() << set.name << " " << fault << ": no validate.json (exit " << v.exitCode << "): " << v.out << v.err;
    return o;
  }
  const json report = json::parse(f);
  const json manifest = json::parse(std::ifstream(dir + "/manifest.json"));
  o.renderer = manifest.at("port").at("renderer").get<std::string>();
  if (report.at("firstFailingStage").is_string()) o.blamed = report.at("firstFailingStage").get<std::string>();
  for (const json& s : report.at("stages"))
    if (s.at("stage") == o.blamed && s.contains("metrics"))
      for (const json& m : s.at("metrics"))
        if (m.at("verdict") == "FAIL" && m.at("failPixels").get<int64_t>() > o.failPixels) {
          o.metric = m.at("metric").get<std::string>() + (m.value("against", "golden") == "replay" ? " vs replay" : "");
          o.failPixels = m.at("failPixels").get<int64_t>();
          o.pixels = m.at("pixels").get<int64_t>();
        }
  return o;
}

std::string rowFor(const std::string& fault, const std::string& stage, const std::vector<Outcome>& outcomes) {
  std::string row = "| `" + (fault.empty() ? std::string("(none: the faithful port)") : fault) + "` | " +
                    (stage.empty() ? std::string("—") : stage) + " |";
  for (const Outcome& o : outcomes) row += " " + o.cell() + " |";
  return row;
}

// The committed row of the contract's table for this fault ("" when absent).
std::string documentedRow(const std::string& rowStart) {
  std::istringstream in(readFileBytes(dataDir() + "/../docs/port-contract.md"));
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(rowStart, 0) == 0) return line;
  return "";
}

// Writes the row for scripts/fault-table when RSMREF_FAULT_ROWS names a folder; else compares it with the doc.
void recordRow(const std::string& key, const std::string& row, const std::vector<Outcome>& outcomes) {
  if (const char* dir = std::getenv("RSMREF_FAULT_ROWS")) {
    std::ofstream(std::string(dir) + "/" + key + ".md") << row << "\n";
    return;
  }
  for (const Outcome& o : outcomes)
    if (o.renderer.find("llvmpipe") == std::string::npos) {
      std::printf("not comparing with docs/port-contract.md: the table was measured on llvmpipe, this is %s\n",
                  o.renderer.c_str());
      return;
    }
  const std::string start = row.substr(0, row.find(" |") + 2);
  EXPECT_EQ(documentedRow(start), row)
      << "docs/port-contract.md §20 does not hold what this run measured; if the change is intended, run "
         "scripts/fault-table";
}

TEST(PortFaults, TheCatalogueIsThePortsList) {
  RSMREF_REQUIRE_GL_PORT();
  const CommandResult r = runCommand(kGl + " --list-faults");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::istringstream in(r.out);
  std::vector<std::string> listed;
  std::string line;
  while (std::getline(in, line)) listed.push_back(line.substr(0, line.find(' ')));
  ASSERT_EQ(listed, faultNames()) << r.out;
  EXPECT_GE(listed.size(), 12u);
}

TEST(PortFaults, FaithfulPortPassesEveryGolden) {
  RSMREF_REQUIRE_GL_PORT();
  std::vector<Outcome> outcomes;
  for (const GoldenSet& set : goldenSets()) {
    outcomes.push_back(runOne(set, ""));
    EXPECT_EQ(outcomes.back().exitCode, 0) << set.name << ": " << outcomes.back().cell();
    EXPECT_EQ(outcomes.back().blamed, "") << set.name;
  }
  recordRow("00-none", rowFor("", "", outcomes), outcomes);
}

class PortFault : public ::testing::TestWithParam<std::string> {};

TEST_P(PortFault, FailsAtItsStageOnTheShippedGoldens) {
  RSMREF_REQUIRE_GL_PORT();
  const CatalogedFault e = *findCatalogedFault(GetParam());
  std::vector<Outcome> outcomes;
  int caught = 0;
  for (const GoldenSet& set : goldenSets()) {
    const Outcome o = runOne(set, e.name);
    outcomes.push_back(o);
    EXPECT_NE(o.exitCode, 3) << set.name << ": the faulty port's dump must still be comparable";
    if (o.exitCode == 2) {
      // Wherever it fails, the blame is on the stage where the bug is.
      EXPECT_EQ(o.blamed, e.stage) << e.name << " on " << set.name;
      if (o.blamed == e.stage) ++caught;
    }
  }
  EXPECT_GE(caught, 1) << e.name << " passes every shipped golden: " << rowFor(e.name, e.stage, outcomes);
  const std::vector<std::string> names = faultNames();
  char key[16];  // "%02d-" of any int
  std::snprintf(key, sizeof key, "%02d-", int(std::find(names.begin(), names.end(), e.name) - names.begin()) + 1);
  recordRow(key + std::string(e.name), rowFor(e.name, e.stage, outcomes), outcomes);
}

INSTANTIATE_TEST_SUITE_P(Catalogue, PortFault, ::testing::ValuesIn(faultNames()), [](const auto& info) {
  std::string n = info.param;
  for (char& c : n)
    if (c == '-') c = '_';
  return n;
});

}  // namespace
}  // namespace rsmref::test
