// runReference (reference/gather/run_reference.h) is the reference's pipeline: called as a library it gives, bit
// for bit, what `rsmref reference` writes (every channel, every pixel, every rsmref header string but the
// version and the stats' times) for one light, for three lights with their layers, and for --pixel-samples' frames; and
// what the stages give when they are called one by one in the order issue 31 left in the command (an independent
// assembly, so that a change of order in the library fails here). Its hooks: frames reported in order, a stop
// from the progress hook or the cancel flag ends it cleanly (ReferenceInterrupted; the finished tiles in the
// checkpoint, from which a rerun resumes to the uninterrupted bits).
#include <algorithm>
#include <atomic>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/cli/options.h"
#include "common/contract/pipeline.h"
#include "common/core/channels.h"
#include "common/core/image.h"
#include "common/core/json_text.h"
#include "common/raster/direct.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/light_rsms.h"
#include "reference/gather/embree_scene.h"
#include "reference/gather/gather_set.h"
#include "reference/gather/reference_image.h"
#include "reference/gather/run_reference.h"
#include "reference/gather/traced_direct.h"
#include "tests/support.h"

namespace rsmref {
namespace {

// Every rsmref header string the same but rsmref:stats (times, rates), which a second run changes, and
// rsmref:version (the test and the rsmref executable may be linked at different commits while one is rebuilt);
// the file's other strings, such as DateTime, are the EXR writer's.
void expectSameHeader(const Image& a, const Image& b, const std::string& what) {
  for (const auto& [key, value] : b.strings) {
    if (key.rfind("rsmref:", 0) != 0 || key == channels::kAttrStats || key == channels::kAttrVersion) continue;
    ASSERT_TRUE(a.strings.count(key)) << what << ": " << key;
    EXPECT_EQ(a.strings.at(key), value) << what << ": " << key;
  }
  for (const auto& [key, value] : a.strings) EXPECT_TRUE(b.strings.count(key)) << what << ": " << key;
  EXPECT_EQ(a.matrices.size(), b.matrices.size()) << what;
}

cli::LoadedScene loadSmall(const std::string& scene, const std::string& resolution) {
  cli::SceneOptions o;
  o.scene = test::dataDir() + "/" + scene;
  o.resolution = resolution;
  return cli::loadScene(o);
}

ReferenceParams smallParams(const cli::LoadedScene& loaded, int rsmSize, int tileSize) {
  ReferenceParams p;
  p.raster.rsmSize = rsmSize;
  p.gather.tileSize = tileSize;
  p.lightIndices = usedLightIndices(loaded.lightCandidates);
  p.scenePath = loaded.scenePath;
  return p;
}

struct Case {
  std::string scene, flags;
  bool perLightLayers;
  int pixelSamples;
};

TEST(CliRunReference, RunReferenceIsWhatTheCommandWritesBitForBit) {
  const std::string dir = test::makeTempDir("run-reference");
  for (const Case& c : {Case{"cornell-box", "", false, 1}, Case{"several-lights", " --per-light-layers", true, 1},
                        Case{"cornell-box", " --pixel-samples 4", false, 4}}) {
    const std::string what = c.scene + c.flags, out = dir + "/ref.exr";
    const auto r = test::runCommand(test::rsmrefBinary() + " reference " + test::dataDir() + "/" + c.scene +
                                    " --rsm-size 16 --resolution 24x16 --tile-size 8 -q" + c.flags + " -o " + out);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const cli::LoadedScene loaded = loadSmall(c.scene, "24x16");
    ReferenceParams p = smallParams(loaded, 16, 8);
    p.perLightLayers = c.perLightLayers;
    p.pixelSamples = c.pixelSamples;
    const ReferenceResult mine = runReference(loaded.scene, loaded.camera, loaded.lights, p);
    const Image written = readImage(out);
    test::expectSameBits(mine.image, written, what);
    expectSameHeader(mine.image, written, what);
    EXPECT_TRUE(mine.gather.complete) << what;
  }
}

// The order the command ran before runReference existed, one light, one frame: RSM, G-buffer, E_dir, the gather,
// the traced E_dir, the image. Written out here so that the library's order is checked against an independent one.
TEST(CliRunReference, RunReferenceIsTheStagesInTheirOrder) {
  const cli::LoadedScene loaded = loadSmall("cornell-box", "20x12");
  const ReferenceParams p = smallParams(loaded, 16, 4);
  const std::vector<LightRsms> lights = renderLightRsms(loaded.scene, loaded.lights, rsmOptionsOf(p.raster));
  ASSERT_EQ(lights.size(), 1u);
  ASSERT_EQ(lights[0].rsms.size(), 1u);
  const Rsm& rsm = lights[0].rsms[0];
  const EmbreeScene embree(loaded.scene);
  const GBufferOptions go = gbufferOptionsOf(p.raster);
  const GBuffer gbuffer = renderGBuffer(loaded.scene, loaded.camera, lights[0], go);
  const auto eDir =
      directIrradiancePerLight(gbuffer, lights, go.shadowKernel, resolveShadowBias(loaded.scene, go), go.fp16);
  const float epsilon = resolvedRayEpsilon(p.gather.rayEpsilon, embree.sceneScale());
  const std::string paramsJson = jsonText(referenceParamsJson(loaded.scene, loaded.camera, loaded.lights, p, epsilon));
  const GatherResult g = gatherReference(GatherSet(embree, lights, gbuffer, p.gather));
  ReferenceHeader header;
  header.paramsJson = paramsJson;
  header.scenePath = loaded.scenePath;
  header.inputsHash = hashGatherInputs(paramsJson, loaded.scene, rsm, gbuffer);
  header.tileSize = p.gather.tileSize;
  const Image byHand = makeReferenceImage(g, gbuffer, &rsm, eDir[0], header, nullptr,
                                          tracedDirectIrradiance(embree, gbuffer, lights[0].light, epsilon));

  const ReferenceResult mine = runReference(loaded.scene, loaded.camera, loaded.lights, p);
  test::expectSameBits(mine.image, byHand, "by hand");
  expectSameHeader(mine.image, byHand, "by hand");
  EXPECT_EQ(mine.inputsHash, header.inputsHash);
  // The sums are real: light reaches the box's walls, with and without visibility, and occlusion removes some.
  const std::vector<float> e = mine.image.plane("E_ind.R"), en = mine.image.plane("E_ind_novis.R");
  double sum = 0, sumNoVis = 0;
  for (size_t i = 0; i < e.size(); ++i) sum += e[i], sumNoVis += en[i];
  EXPECT_GT(sum, 0.0);
  EXPECT_LT(sum, sumNoVis);
}

TEST(CliRunReference, FramesAreReportedInOrderWithThePlansPairs) {
  const cli::LoadedScene loaded = loadSmall("cornell-box", "16x16");
  ReferenceParams p = smallParams(loaded, 16, 8);
  p.pixelSamples = 4;
  const nlohmann::json plan = planReference(loaded.scene, loaded.camera, loaded.lights, p);
  std::vector<int> frames;
  uint64_t pairs = 0;
  int ended = 0, updates = 0;
  ReferenceHooks hooks;
  hooks.frameStarted = [&](const ReferenceFrame& f) {
    EXPECT_EQ(f.count, 4);
    EXPECT_EQ(f.checkpoint, nullptr);
    frames.push_back(f.index);
    pairs += f.pairs;
  };
  hooks.progress = [&](const GatherProgress&) {
    ++updates;
    return false;
  };
  hooks.frameEnded = [&] { ++ended; };
  runReference(loaded.scene, loaded.camera, loaded.lights, p, hooks);
  EXPECT_EQ(frames, (std::vector<int>{0, 1, 2, 3}));
  EXPECT_EQ(ended, 4);
  EXPECT_EQ(plan.at("frames"), 4);
  EXPECT_EQ(plan.at("tiles"), 4);
  EXPECT_EQ(plan.at("pairs").get<uint64_t>(), pairs);
  EXPECT_GT(pairs, 0u);
  EXPECT_EQ(updates, 4 * (4 + 1));  // each frame: once at the start, then after each of its 2 x 2 tiles
}

TEST(CliRunReference, AStopFromTheProgressHookEndsCleanlyAndTheCheckpointResumes) {
  const std::string dir = test::makeTempDir("run-reference-stop");
  const cli::LoadedScene loaded = loadSmall("cornell-box", "32x32");
  ReferenceParams p = smallParams(loaded, 16, 4);  // 64 tiles
  const ReferenceResult whole = runReference(loaded.scene, loaded.camera, loaded.lights, p);

  p.checkpoint = dir + "/ref.ck";
  ReferenceHooks hooks;
  hooks.progress = [](const GatherProgress& g) { return g.tilesDone >= 3; };
  size_t done = 0;
  try {
    runReference(loaded.scene, loaded.camera, loaded.lights, p, hooks);
    FAIL() << "a stop from the progress hook must end the run";
  } catch (const ReferenceInterrupted& e) {
    EXPECT_EQ(e.tilesTotal, 64u);
    EXPECT_GE(e.tilesDone, 3u);
    EXPECT_LT(e.tilesDone, 64u);
    EXPECT_EQ(e.checkpoint, p.checkpoint);
    EXPECT_NE(std::string(e.what()).find("they are saved in " + p.checkpoint), std::string::npos) << e.what();
    done = e.tilesDone;
  }
  size_t resumedFrom = 0;
  ReferenceHooks report;
  report.frameStarted = [&](const ReferenceFrame& f) {
    ASSERT_NE(f.checkpoint, nullptr);
    resumedFrom = f.checkpoint->completed().size();
  };
  const ReferenceResult resumed = runReference(loaded.scene, loaded.camera, loaded.lights, p, report);
  EXPECT_EQ(resumedFrom, done);
  EXPECT_EQ(resumed.gather.tilesLoaded, static_cast<int>(done));
  test::expectSameBits(resumed.image, whole.image, "resumed");
  EXPECT_EQ(resumed.image.strings.at(kAttrInputsHash), whole.image.strings.at(kAttrInputsHash));
}

TEST(CliRunReference, ACancelFlagSetBeforeTheRunStopsItBeforeAnyWork) {
  const std::string dir = test::makeTempDir("run-reference-cancel");
  const cli::LoadedScene loaded = loadSmall("cornell-box", "16x16");
  ReferenceParams p = smallParams(loaded, 16, 4);
  p.checkpoint = dir + "/never.ck";
  std::atomic<bool> cancel{true};
  ReferenceHooks hooks;
  hooks.cancel = &cancel;
  bool started = false;
  hooks.frameStarted = [&](const ReferenceFrame&) { started = true; };
  try {
    runReference(loaded.scene, loaded.camera, loaded.lights, p, hooks);
    FAIL() << "a set cancel flag must stop the run";
  } catch (const ReferenceInterrupted& e) {
    EXPECT_EQ(e.tilesTotal, 0u);
    EXPECT_EQ(e.tilesDone, 0u);
  }
  EXPECT_FALSE(started);
  EXPECT_FALSE(std::filesystem::exists(p.checkpoint));  // nothing opened, nothing half-written
}

}  // namespace
}  // namespace rsmref
