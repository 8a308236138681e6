// The stage table (common/contract/stages.h) is the one that golden writing, the thresholds and validatePort use:
// a golden set written and read back lists exactly the table's stages, the default thresholds are keyed by them,
// and validatePort reports them in the table's order.
#include <filesystem>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/contract/checksum.h"
#include "common/contract/golden_set.h"
#include "common/contract/manifest.h"
#include "common/contract/stages.h"
#include "common/contract/thresholds.h"
#include "common/contract/validate_port.h"
#include "common/core/image.h"
#include "common/scene/gltf_loader.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

TEST(ContractStages, OneEntryPerStageInPipelineOrder) {
  const std::vector<StageId> order = {StageId::Rsm, StageId::GBuffer, StageId::IndirectRaw, StageId::Indirect,
                                      StageId::Final};
  const auto& stages = contractStages();
  ASSERT_EQ(stages.size(), order.size());
  std::set<std::string> names;
  for (size_t i = 0; i < stages.size(); ++i) {
    EXPECT_EQ(stages[i].id, order[i]);
    EXPECT_EQ(&contractStage(order[i]), &stages[i]);
    EXPECT_EQ(findStage(stages[i].name), &stages[i]);
    EXPECT_EQ(stages[i].file(), stages[i].name + ".exr");
    EXPECT_FALSE(stages[i].metrics.empty());
    names.insert(stages[i].name);
  }
  EXPECT_EQ(names, (std::set<std::string>{"rsm", "gbuffer", "indirect_raw", "indirect", "final"}));
  EXPECT_EQ(findStage("indirect_rawx"), nullptr);
  // Every stage compares coverage through its mask.
  for (const ContractStage& s : stages) {
    const auto c = s.comparedChannels();
    EXPECT_NE(std::find(c.begin(), c.end(), "mask"), c.end()) << s.name;
  }
}

TEST(ContractStages, TheDefaultThresholdsAreKeyedByTheTable) {
  const ThresholdTable t = thresholdTable();
  ASSERT_EQ(t.size(), contractStages().size());
  for (const ContractStage& s : contractStages()) {
    ASSERT_TRUE(t.count(s.name)) << s.name;
    EXPECT_EQ(t.at(s.name).size(), s.metrics.size()) << s.name;
    for (const analysis::MetricSpec& m : s.metrics) EXPECT_EQ(t.at(s.name).at(m.name).fail, m.defaults.fail);
  }
}

TEST(ContractStages, ThresholdFlagsAndFilesSetTheNamedMetric) {
  ThresholdTable t = thresholdTable();
  applyThresholdFlag(t, "fail", {"rsm.flux=0.5", "gbuffer=0.25"});
  EXPECT_EQ(t["rsm"]["flux"].fail, 0.5);
  EXPECT_EQ(t["rsm"]["area"].fail, thresholdTable()["rsm"]["area"].fail);
  for (const auto& [metric, th] : t["gbuffer"]) EXPECT_EQ(th.fail, 0.25) << metric;
  EXPECT_EQ(test::errorOf([&] { applyThresholdFlag(t, "warn", {"rsmx=1"}); }), "--warn rsmx=1: unknown stage 'rsmx'");
  EXPECT_EQ(test::errorOf([&] { applyThresholdFlag(t, "warn", {"rsm.x=1"}); }),
            "--warn rsm.x=1: stage 'rsm' has no metric 'x'");
  applyThresholdOverrides(t, json::parse(R"({"final": {"flip": {"allowfailures": 7}}})"), "t.json");
  EXPECT_EQ(t["final"]["flip"].allowFailures, 7);
  const json bad = json::parse(R"({"final": {"flip": {"warn": "x"}}})");
  EXPECT_EQ(test::errorOf([&] { applyThresholdOverrides(t, bad, "t.json"); }),
            "t.json: 'final.flip.warn' must be a number (or \"inf\")");
  EXPECT_EQ(thresholdKeys().size(), 6u);
}

// A small golden set of the bundled Cornell box, written to a temporary folder.
struct WrittenSet {
  std::string dir;
  json manifest;
};
const WrittenSet& writtenSet() {
  static const WrittenSet set = [] {
    const std::string scenePath = test::dataDir() + "/cornell-box/cornell-box.gltf";
    const Scene scene = loadGltf(scenePath);
    Camera camera = scene.cameras.at(0);
    camera.width = camera.height = 32;
    GoldenParams params;
    params.rsmSize = 32;
    WrittenSet w;
    w.dir = test::makeTempDir("contract-stages") + "/golden";
    const GoldenStages stages = renderGoldenStages(scene, camera, scene.lights.at(0), params);
    w.manifest = writeGoldenSet(w.dir, stages, params, scenePath, camera, scene.lights.at(0));
    return w;
  }();
  return set;
}

TEST(ContractStages, AGoldenSetWrittenAndReadBackListsExactlyTheTablesStages) {
  const WrittenSet& w = writtenSet();
  std::set<std::string> listed, onDisk, table;
  for (const auto& [file, entry] : w.manifest["files"].items()) listed.insert(file);
  for (const auto& e : fs::directory_iterator(w.dir))
    if (e.path().extension() == ".exr") onDisk.insert(e.path().filename().string());
  for (const ContractStage& s : contractStages()) table.insert(s.file());
  EXPECT_EQ(listed, table);
  EXPECT_EQ(onDisk, table);
  const json reread = json::parse(test::readFileBytes(w.dir + "/" + kGoldenManifestName));
  EXPECT_EQ(reread, w.manifest);
  for (const ContractStage& s : contractStages()) {
    const Image image = readImage(w.dir + "/" + s.file());
    EXPECT_EQ(goldenChecksumProblem(reread, s.file(), image), "") << s.name;
    EXPECT_EQ(pixelChecksum(image), reread["files"][s.file()]["checksum"]) << s.name;
  }
}

TEST(ContractStages, ValidatePortReportsTheTablesStagesInOrder) {
  const WrittenSet& w = writtenSet();
  ValidateRequest r;
  r.port = w.dir;
  r.golden = w.dir;
  r.outDir = test::makeTempDir("contract-validate");
  const ValidateReport rep = validatePort(r);
  ASSERT_EQ(rep.stages.size(), contractStages().size());
  for (size_t i = 0; i < rep.stages.size(); ++i) {
    EXPECT_EQ(rep.stages[i].name, contractStages()[i].name);
    EXPECT_EQ(rep.stages[i].verdict, analysis::Verdict::Pass) << rep.stages[i].name;
  }
  EXPECT_EQ(rep.exitCode, 0);
  EXPECT_EQ(rep.firstFailingStage, "");
  EXPECT_EQ(validateReportJson(rep)["verdict"], "PASS");
  // A port that lacks every stage file is unreadable (exit 4), before any comparison.
  ValidateRequest empty = r;
  empty.port = test::makeTempDir("contract-empty-port");
  try {
    validatePort(empty);
    FAIL() << "no ValidateError";
  } catch (const ValidateError& e) {
    EXPECT_EQ(e.exitCode(), kExitUnreadable);
  }
}

}  // namespace
}  // namespace rsmref
