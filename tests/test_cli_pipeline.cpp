// runPipeline (common/contract/pipeline.h) is the pipeline of the commands: its stages, called as a library with
// the schema's values, are bit for bit what `rsmref estimate` and `rsmref golden` write for the same scene and
// flags (every channel, every pixel, the parameters in the header), and, ended at the direct light, what
// `rsmref buffers` writes; its hooks report the contract's stages in
// order and cancel before a stage.
#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/contract/buffers_io.h"
#include "common/contract/pipeline.h"
#include "common/contract/stages.h"
#include "common/core/channels.h"
#include "common/core/image.h"
#include "common/raster/direct.h"
#include "reference/cli/estimate_command.h"
#include "common/cli/options.h"
#include "tests/support.h"

namespace rsmref {
namespace {

cli::LoadedScene loadSmall(const std::string& scene, const std::string& resolution) {
  cli::SceneOptions o;
  o.scene = test::dataDir() + "/" + scene;
  o.resolution = resolution;
  return cli::loadScene(o);
}

struct EstimateCase {
  std::string scene, method;
  bool perLightLayers;
};

TEST(CliPipeline, RunPipelineIsWhatEstimateWritesBitForBit) {
  const std::string dir = test::makeTempDir("cli-pipeline");
  // One light (mlb, the thesis's method), and three lights with a point light's cube (rsm) and their layers.
  for (const EstimateCase& c : {EstimateCase{"cornell-box", "mlb", false}, {"several-lights", "rsm", true}}) {
    const std::string out = dir + "/" + c.scene + ".exr";
    const auto r = test::runCommand(test::rsmrefBinary() + " estimate " + test::dataDir() + "/" + c.scene +
                                    " --rsm-size 32 --resolution 32x24 --seed 11 --method " + c.method +
                                    (c.perLightLayers ? " --per-light-layers" : "") + " -o " + out);
    ASSERT_EQ(r.exitCode, 0) << r.err;

    const cli::LoadedScene loaded = loadSmall(c.scene, "32x24");
    GoldenParams p = cli::estimateDefaults();
    p.rsmSize = 32;
    p.estimate.seed = 11;
    p.estimate.method = *enumFromName(kEstimateMethodNames, c.method);
    const PipelineStages s = runPipeline(loaded.scene, loaded.camera, loaded.lights, p);
    ASSERT_EQ(s.lights.size(), loaded.lights.size());
    ASSERT_EQ(s.indirectPerLight.size(), loaded.lights.size());
    Image library = s.final;
    if (c.perLightLayers) appendPerLightLayers(library, s, p, usedLightIndices(loaded.lightCandidates));

    const Image written = readImage(out);
    test::expectSameBits(library, written, c.scene);
    // The header's parameters are the schema's values, the bias as the pipeline resolved it.
    const auto header = nlohmann::json::parse(written.strings.at(channels::kAttrParams));
    nlohmann::json expected = goldenParamsToJson(p);
    expected["shadowBias"] = s.shadowBias;
    for (const auto& [key, value] : expected.items()) EXPECT_EQ(header.at(key), value) << c.scene << ": " << key;
    EXPECT_EQ(header.at("indirectWidth"), s.indirectRaw.width);
  }
}

TEST(CliPipeline, GoldenStagesOfRunPipelineAreWhatGoldenWrites) {
  const std::string dir = test::makeTempDir("cli-pipeline-golden") + "/g";
  const auto r = test::runCommand(test::rsmrefBinary() + " golden " + test::dataDir() +
                                  "/cornell-box --rsm-size 32 --resolution 32x32 --precision fp16 --slots 3 -o " + dir);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const cli::LoadedScene loaded = loadSmall("cornell-box", "32x32");
  GoldenParams p;
  p.rsmSize = 32;
  p.fp16 = true;
  p.estimate.slots = 3;
  const GoldenStages stages = goldenStagesOf(runPipeline(loaded.scene, loaded.camera, {loaded.lights.at(0)}, p), p);
  for (const ContractStage& c : contractStages()) {
    const Image written = readImage(dir + "/" + c.file());
    test::expectSameBits(stages.stage(c.id), written, c.name);
    EXPECT_EQ(stages.stage(c.id).strings.at(channels::kAttrParams), written.strings.at(channels::kAttrParams))
        << c.name;
  }
}

TEST(CliPipeline, RunPipelineEndedAtTheDirectLightIsWhatBuffersWrites) {
  const std::string dir = test::makeTempDir("cli-pipeline-buffers");
  // One spot light (rsm.exr), and three lights with a point light's cube (rsm-<i>[-<face>].exr).
  for (const std::string scene : {"cornell-box", "several-lights"}) {
    const std::string out = dir + "/" + scene;
    const auto r = test::runCommand(test::rsmrefBinary() + " buffers " + test::dataDir() + "/" + scene +
                                    " --rsm-size 32 --resolution 32x24 -q -o " + out);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const cli::LoadedScene loaded = loadSmall(scene, "32x24");
    GoldenParams p;
    p.rsmSize = 32;
    std::vector<std::string> reported;
    PipelineHooks hooks;
    hooks.progress = [&](const std::string& stage, double) { reported.push_back(stage); };
    const PipelineStages s = runPipeline(loaded.scene, loaded.camera, loaded.lights, p, hooks, PipelineEnd::Direct);
    EXPECT_EQ(reported, (std::vector<std::string>{"rsm", "gbuffer", "direct"})) << scene;
    EXPECT_TRUE(s.indirectPerLight.empty()) << scene;  // no sampling ran
    EXPECT_TRUE(s.final.pixels.empty()) << scene;
    ASSERT_EQ(s.directPerLight.size(), loaded.lights.size()) << scene;

    const bool single = loaded.lights.size() == 1 && s.lights[0].rsms.size() == 1;
    const Image rsmWritten = readImage(out + (single ? "/rsm.exr" : "/rsm-0.exr"));
    test::expectSameBits(rsmToImage(s.lights[0].rsms[0]), rsmWritten, scene + " rsm");
    test::expectSameBits(gbufferToImage(s.gbuffer), readImage(out + "/gbuffer.exr"), scene + " gbuffer");
    const std::vector<glm::vec3> eDir = sumLayers(s.directPerLight);
    test::expectSameBits(directToImage(s.gbuffer, eDir, directRadiance(s.gbuffer, eDir)),
                         readImage(out + "/direct.exr"), scene + " direct");
  }
}

TEST(CliPipeline, HooksReportTheContractsStagesInOrderAndCancelBeforeAStage) {
  const cli::LoadedScene loaded = loadSmall("cornell-box", "16x16");
  GoldenParams p;
  p.rsmSize = 16;
  std::vector<std::string> reported;
  PipelineHooks hooks;
  hooks.progress = [&](const std::string& stage, double seconds) {
    reported.push_back(stage);
    EXPECT_GE(seconds, 0.0) << stage;
  };
  const PipelineStages full = runPipeline(loaded.scene, loaded.camera, loaded.lights, p, hooks);
  std::vector<std::string> contract;
  for (const ContractStage& c : contractStages()) contract.push_back(c.name);
  EXPECT_EQ(reported, contract);

  // Cancelled once the G-buffer is done: the sampling never starts.
  reported.clear();
  hooks.cancelled = [&]() { return reported.size() == 2; };
  EXPECT_THROW(runPipeline(loaded.scene, loaded.camera, loaded.lights, p, hooks), PipelineCancelled);
  EXPECT_EQ(reported, (std::vector<std::string>{"rsm", "gbuffer"}));

  // A value out of the schema's range is refused in the parameter's name before any stage runs.
  reported.clear();
  p.estimate.paths = 0;
  hooks.cancelled = nullptr;
  const std::string error = test::errorOf([&] { runPipeline(loaded.scene, loaded.camera, loaded.lights, p, hooks); });
  EXPECT_NE(error.find("paths must be in [1, "), std::string::npos) << error;
  EXPECT_TRUE(reported.empty());
  EXPECT_FALSE(full.final.pixels.empty());
}

}  // namespace
}  // namespace rsmref
