// The committed golden sets (data/golden/<scene>/) regenerated from their manifests: the pixel data must be equal
// bit for bit and the manifest's scene hash, setup, parameters and checksums equal, so that any change to the
// pipeline shows up here. data/golden/README.md says how to re-bless after an intended change.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/error.h"
#include "common/core/image.h"
#include "common/contract/checksum.h"
#include "common/contract/golden_set.h"
#include "common/contract/manifest.h"
#include "common/contract/replay.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/scene_hash.h"
#include "common/scene/setup.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const char* const kRebless = "if the change is intended, re-bless with scripts/bless-golden (data/golden/README.md)";

bool sameBits(float a, float b) {
  uint32_t x, y;
  std::memcpy(&x, &a, 4);
  std::memcpy(&y, &b, 4);
  return x == y;
}

// data/golden/sets.txt: NAME SCENE-FOLDER ARGUMENTS per line (scripts/bless-golden).
std::vector<std::pair<std::string, std::string>> goldenSets() {
  std::vector<std::pair<std::string, std::string>> sets;
  std::istringstream in(test::readFileBytes(test::dataDir() + "/golden/sets.txt"));
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string name, scene;
    words >> name >> scene;
    sets.emplace_back(name, scene);
  }
  return sets;
}

void checkGoldenSet(const std::string& sceneName, const std::string& sceneDir) {
  const std::string dir = test::dataDir() + "/golden/" + sceneName;
  const std::string manifestPath = dir + "/manifest.json";
  std::ifstream f(manifestPath);
  ASSERT_TRUE(f) << manifestPath << " is missing";
  const json committed = json::parse(f);
  const std::string scenePath =
      test::dataDir() + "/../" + sceneDir + "/" + committed["scene"]["file"].get<std::string>();
  ASSERT_EQ(sceneHash(scenePath), committed["scene"]["hash"]) << "the scene files changed; " << kRebless;

  const GoldenParams params = goldenParamsFromJson(committed["params"], manifestPath);
  Camera camera;
  Light light;
  setupFromJson(committed["setup"], manifestPath, camera, light);
  const Scene scene = loadGltf(scenePath);
  const GoldenStages stages = renderGoldenStages(scene, camera, light, params);
  const json now = goldenManifest(stages, params, scenePath, camera, light);
  EXPECT_EQ(now["params"], committed["params"]) << kRebless;
  EXPECT_EQ(now["setup"], committed["setup"]) << kRebless;

  for (const ContractStage& stage : contractStages()) {
    const std::string name = stage.file();
    SCOPED_TRACE(sceneName + "/" + name);
    const Image stored = readImage(dir + "/" + name);
    const Image& regenerated = stages.stage(stage.id);
    ASSERT_EQ(stored.width, regenerated.width);
    ASSERT_EQ(stored.height, regenerated.height);
    ASSERT_EQ(stored.channelCount(), regenerated.channelCount());
    EXPECT_EQ(pixelChecksum(stored), committed["files"][name]["checksum"])
        << "the stored file does not match its manifest";
    EXPECT_EQ(pixelChecksum(regenerated), committed["files"][name]["checksum"]) << kRebless;
    int64_t differing = 0;
    std::string first;
    for (const std::string& c : regenerated.channels) {
      const int cs = stored.requireChannel(c), cr = regenerated.requireChannel(c);
      for (int y = 0; y < stored.height; ++y)
        for (int x = 0; x < stored.width; ++x)
          if (!sameBits(stored.at(x, y, cs), regenerated.at(x, y, cr))) {
            if (differing++ == 0)
              first = c + " at (" + std::to_string(x) + "," + std::to_string(y) + "): stored " +
                      std::to_string(stored.at(x, y, cs)) + ", now " + std::to_string(regenerated.at(x, y, cr));
          }
    }
    EXPECT_EQ(differing, 0) << "first difference: " << first << "; " << kRebless;
  }
}

TEST(GoldenSet, EveryShippedSetRegeneratesBitExact) {
  const auto sets = goldenSets();
  ASSERT_GE(sets.size(), 6u) << "data/golden/sets.txt";
  for (const auto& [name, scene] : sets) checkGoldenSet(name, scene);
}

TEST(GoldenSet, ContractSlotMappingThroughTheHookReproducesTheEstimator) {
  // The hook's path (Estimator::estimate with a slot mapping: the plain gather, the fault-injection path of the
  // validator's tests) must equal Estimator::estimate bit for bit when given the contract's own mapping, or a
  // planted fault would be measured against a shifted baseline.
  const std::string scenePath = test::dataDir() + "/cornell-box/cornell-box.gltf";
  const Scene scene = loadGltf(scenePath);
  const ResolvedSetup setup = resolveSetup(scene, SetupOverrides{});
  Camera camera = setup.camera;
  camera.width = camera.height = 48;
  GoldenParams params;
  for (MlbVariant variant : {MlbVariant::Basic, MlbVariant::Improved, MlbVariant::Branchless}) {
    params.estimate.variant = variant;
    const GoldenStages plain = renderGoldenStages(scene, camera, setup.onlyLight(), params);
    const MlbSlotMap map(params.estimate.slots);
    GoldenHooks hooks;
    hooks.slotMapping = [&map](float dx, float dy, float dz) { return map.slot(dx, dy, dz); };
    const GoldenStages hooked = renderGoldenStages(scene, camera, setup.onlyLight(), params, hooks);
    EXPECT_EQ(pixelChecksum(plain.indirectRaw), pixelChecksum(hooked.indirectRaw)) << static_cast<int>(variant);
    // And a wrong mapping changes it (the hook is not a no-op).
    hooks.slotMapping = [](float, float, float) { return 0; };
    const GoldenStages allOne = renderGoldenStages(scene, camera, setup.onlyLight(), params, hooks);
    EXPECT_NE(pixelChecksum(plain.indirectRaw), pixelChecksum(allOne.indirectRaw));
  }
}

// The replay (contract/replay.h) fed a golden's own RSM, G-buffer and earlier stages must give the golden's later
// stages bit for bit: the buffers read back from the files (fp16 ones widened) are the pipeline's, and the
// replay runs the pipeline's stage functions. Else validate would attribute differences to a port that only
// its own replay has.
TEST(GoldenSet, TheReplayOfEveryShippedSetIsTheSet) {
  for (const auto& [name, scene] : goldenSets()) {
    SCOPED_TRACE(name);
    const std::string dir = test::dataDir() + "/golden/" + name;
    const json manifest = json::parse(test::readFileBytes(dir + "/manifest.json"));
    Camera camera;
    Light light;
    setupFromJson(manifest["setup"], dir, camera, light);
    const GoldenParams params = goldenParamsFromJson(manifest["params"], dir);
    std::map<StageId, Image> stages;
    for (const ContractStage& stage : contractStages()) stages[stage.id] = readImage(dir + "/" + stage.file());
    ReplaySources s;
    s.rsm = s.lightView = &stages[StageId::Rsm];
    s.gbuffer = s.cameraView = &stages[StageId::GBuffer];
    s.indirectRaw = &stages[StageId::IndirectRaw];
    s.indirect = &stages[StageId::Indirect];
    const std::map<StageId, Image> replay = replayStages(s, light, params);
    ASSERT_EQ(replay.size(), 3u);
    for (const auto& [id, image] : replay)
      EXPECT_EQ(pixelChecksum(image), manifest["files"][contractStage(id).file()]["checksum"])
          << contractStage(id).name;
    // Without the earlier stages there is nothing to replay from.
    EXPECT_TRUE(replayStages(ReplaySources{}, light, params).empty());
  }
}

TEST(GoldenSet, ParamsRoundTripAndMismatchesAreNamed) {
  GoldenParams p;
  p.estimate.slots = 7;
  p.blur.size = 9;
  p.fp16 = true;
  const json j = goldenParamsToJson(p);
  EXPECT_EQ(goldenParamsToJson(goldenParamsFromJson(j, "x")), j);
  json k = j;
  k["slots"] = 5;
  k["blurDepthTolerance"] = 0.05;  // as a port writes it: equal at float precision
  const auto d = differingParams(j, k);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].rfind("slots", 0), 0u) << d[0];
  EXPECT_THROW(goldenParamsFromJson(json{{"slotz", 5}}, "m.json"), InputError);
  EXPECT_THROW(goldenParamsFromJson(json{{"mlbVariant", "fast"}}, "m.json"), InputError);
}

}  // namespace
}  // namespace rsmref
