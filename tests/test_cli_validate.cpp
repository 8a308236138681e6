// rsmref validate on planted faults: each fault is a port built by running the library's pipeline with one bug
// (GoldenHooks, or other parameters while the manifest claims the golden's), and must be caught and blamed on the
// stage where the bug lives. Also: the golden against itself, fp16 storage, exit codes 3 and 4, --statistical.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <glm/gtc/constants.hpp>

#include "common/contract/golden.h"
#include "common/contract/golden_set.h"
#include "common/contract/manifest.h"
#include "common/core/channels.h"
#include "common/core/image.h"
#include "common/estimate/micro_linear_buffer.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Fixture {
  Scene scene;
  Camera camera;
  Light light;
  std::string scenePath;
  GoldenParams params;
  std::string goldenDir;
};

Fixture& fixture() {
  static std::unique_ptr<Fixture> f;
  if (!f) {
    f = std::make_unique<Fixture>();
    f->scenePath = test::dataDir() + "/cornell-box/cornell-box.gltf";
    f->scene = loadGltf(f->scenePath);
    const ResolvedSetup setup = resolveSetup(f->scene, SetupOverrides{});
    f->camera = setup.camera;
    f->camera.width = f->camera.height = 64;
    f->light = setup.onlyLight();
    f->goldenDir = test::makeTempDir("validate-golden");
    writeGoldenSet(f->goldenDir, renderGoldenStages(f->scene, f->camera, f->light, f->params), f->params, f->scenePath,
                   f->camera, f->light);
  }
  return *f;
}

// A port's dump folder: the stages of a (possibly faulty) run, with the manifest claiming `claimed` parameters.
std::string writePort(const std::string& tag, const GoldenStages& stages, const GoldenParams& claimed) {
  Fixture& f = fixture();
  const std::string dir = test::makeTempDir(tag);
  writeGoldenSet(dir, stages, claimed, f.scenePath, f.camera, f.light);
  return dir;
}

struct Outcome {
  int exitCode = -1;
  json report;
  std::string out, err;
  std::string verdict(const std::string& stage) const {
    for (const json& s : report["stages"])
      if (s["stage"] == stage) return s["verdict"];
    return "?";
  }
  std::string metricVerdict(const std::string& stage, const std::string& metric) const {
    for (const json& s : report["stages"])
      if (s["stage"] == stage && s.contains("metrics"))
        for (const json& m : s["metrics"])
          if (m["metric"] == metric) return m["verdict"];
    return "?";
  }
  std::string blamed() const {
    return report.contains("firstFailingStage") && report["firstFailingStage"].is_string()
               ? report["firstFailingStage"].get<std::string>()
               : "";
  }
};

Outcome validate(const std::string& port, const std::string& extra) {
  const std::string out = test::makeTempDir("validate-out");
  const test::CommandResult r =
      test::runCommand(test::rsmrefBinary() + " validate --port " + port + " -o " + out + " " + extra);
  Outcome o;
  o.exitCode = r.exitCode;
  o.out = r.out;
  o.err = r.err;
  std::ifstream f(out + "/validate.json");
  if (f) o.report = json::parse(f);
  return o;
}

Outcome validateAgainstGolden(const std::string& port, const std::string& extra = "") {
  return validate(port, "--golden " + fixture().goldenDir + " " + extra);
}

int64_t metricField(const Outcome& o, const std::string& stage, const std::string& metric, const std::string& against,
                    const std::string& field);

GoldenStages faulty(const GoldenParams& p, const GoldenHooks& hooks = {}) {
  Fixture& f = fixture();
  return renderGoldenStages(f.scene, f.camera, f.light, p, hooks);
}

TEST(Validate, GoldenAgainstItselfPasses) {
  const Outcome o = validateAgainstGolden(fixture().goldenDir);
  ASSERT_EQ(o.exitCode, 0) << o.out << o.err;
  for (const ContractStage& s : contractStages()) EXPECT_EQ(o.verdict(s.name), "PASS") << s.name;
  EXPECT_EQ(o.blamed(), "");
}

TEST(Validate, RegeneratesFromTheSceneWithThePortsParameters) {
  const Outcome o = validate(fixture().goldenDir, fixture().scenePath);
  ASSERT_EQ(o.exitCode, 0) << o.out << o.err;
  for (const ContractStage& s : contractStages()) EXPECT_EQ(o.verdict(s.name), "PASS") << s.name;
}

TEST(Validate, RsmShiftedByOneTexelIsBlamedOnTheRsm) {
  const Fixture& f = fixture();
  const std::string port = test::makeTempDir("port-shift");
  for (const auto& e : fs::directory_iterator(f.goldenDir))
    fs::copy(e.path(), port + "/" + e.path().filename().string());
  const Image golden = readImage(f.goldenDir + "/rsm.exr");
  Image shifted = golden;
  for (int y = 0; y < golden.height; ++y)
    for (int x = 0; x < golden.width; ++x)
      for (int c = 0; c < golden.channelCount(); ++c)
        shifted.at(x, y, c) = golden.at(std::max(0, x - 1), y, c);  // texel x shows what x − 1 holds
  writeExr(port + "/rsm.exr", shifted);
  const Outcome o = validateAgainstGolden(port);
  EXPECT_EQ(o.exitCode, 2) << o.out;
  EXPECT_EQ(o.blamed(), "rsm") << o.out;
  EXPECT_EQ(o.metricVerdict("rsm", "position"), "FAIL") << o.out;
  EXPECT_EQ(o.report["stages"][1]["downstreamOf"], "rsm");
  EXPECT_TRUE(fs::exists(o.report.is_null() ? "" : fs::path(o.report["port"].get<std::string>()).string()));
}

TEST(Validate, FluxWithoutTheSolidAngleFactorIsBlamedOnTheRsm) {
  GoldenHooks h;
  h.editRsm = [](Rsm& rsm) {
    for (size_t i = 0; i < rsm.texelCount(); ++i)
      if (rsm.solidAngle[i] > 0) rsm.flux[i] /= rsm.solidAngle[i];
  };
  const Outcome o = validateAgainstGolden(writePort("port-flux", faulty(fixture().params, h), fixture().params));
  EXPECT_EQ(o.exitCode, 2) << o.out;
  EXPECT_EQ(o.blamed(), "rsm") << o.out;
  EXPECT_EQ(o.metricVerdict("rsm", "flux"), "FAIL") << o.out;
  EXPECT_EQ(o.metricVerdict("rsm", "position"), "PASS") << o.out;
  EXPECT_EQ(o.verdict("indirect_raw"), "FAIL") << o.out;  // and it shows downstream
}

TEST(Validate, NormalsNotNormalisedAreBlamedOnTheirStage) {
  GoldenHooks h;
  h.editRsm = [](Rsm& rsm) {
    for (auto& n : rsm.nWorld) n *= 1.25f;
  };
  const Outcome o = validateAgainstGolden(writePort("port-nrsm", faulty(fixture().params, h), fixture().params));
  EXPECT_EQ(o.exitCode, 2) << o.out;
  EXPECT_EQ(o.blamed(), "rsm") << o.out;
  EXPECT_EQ(o.metricVerdict("rsm", "normal_length"), "FAIL") << o.out;
  EXPECT_EQ(o.metricVerdict("rsm", "normal"), "PASS") << o.out;  // the direction is right

  GoldenHooks hg;
  hg.editGBuffer = [](GBuffer& g) {
    for (auto& n : g.nWorld) n *= 0.8f;
  };
  const Outcome og = validateAgainstGolden(writePort("port-ng", faulty(fixture().params, hg), fixture().params));
  EXPECT_EQ(og.exitCode, 2) << og.out;
  EXPECT_EQ(og.blamed(), "gbuffer") << og.out;
  EXPECT_EQ(og.verdict("rsm"), "PASS") << og.out;
  EXPECT_EQ(og.metricVerdict("gbuffer", "normal_length"), "FAIL") << og.out;
}

TEST(Validate, WrongElevationAngleMappingIsBlamedOnTheIndirectBuffer) {
  const int M = fixture().params.estimate.slots;
  GoldenHooks h;
  // The bug: φ taken as if it ranged over [0, π] (idx = ⌊φ/π · M⌋), while the contract's φ ∈ [−π/2, π/2]
  // (idx = ⌊(φ + π/2)/π · M⌋): every downward pixel light lands in slot 0.
  h.slotMapping = [M](float dx, float dy, float dz) {
    const double phi = std::atan2(static_cast<double>(dz), std::sqrt(double(dx) * dx + double(dy) * dy));
    return static_cast<int>(std::floor(phi / glm::pi<double>() * M));
  };
  const Outcome o = validateAgainstGolden(writePort("port-elev", faulty(fixture().params, h), fixture().params));
  EXPECT_EQ(o.exitCode, 2) << o.out;
  EXPECT_EQ(o.blamed(), "indirect_raw") << o.out;
  EXPECT_EQ(o.verdict("rsm"), "PASS");
  EXPECT_EQ(o.verdict("gbuffer"), "PASS");
}

TEST(Validate, MicroLinearBufferWithoutPropagationIsBlamedOnTheIndirectBuffer) {
  GoldenParams basic = fixture().params;
  basic.estimate.variant = MlbVariant::Basic;  // Algorithm 2, while the manifest claims Algorithm 3
  const Outcome o = validateAgainstGolden(writePort("port-basic", faulty(basic), fixture().params));
  EXPECT_EQ(o.exitCode, 2) << o.out;
  EXPECT_EQ(o.blamed(), "indirect_raw") << o.out;
  EXPECT_EQ(o.verdict("gbuffer"), "PASS");
}

TEST(Validate, NineTapBlurIsBlamedOnTheUpsampledIndirect) {
  GoldenParams nine = fixture().params;
  nine.blur.size = 9;
  const Outcome o = validateAgainstGolden(writePort("port-blur9", faulty(nine), fixture().params));
  EXPECT_EQ(o.exitCode, 2) << o.out;
  EXPECT_EQ(o.blamed(), "indirect") << o.out;
  EXPECT_EQ(o.verdict("indirect_raw"), "PASS") << o.out;
  EXPECT_EQ(o.report["stages"][4]["downstreamOf"], "indirect");
}

TEST(Validate, Fp16StorageIsWithinTolerance) {
  GoldenParams half = fixture().params;
  half.fp16 = true;
  const Outcome o = validateAgainstGolden(writePort("port-fp16", faulty(half), half));
  // rsmref's own fp16 pipeline against the fp32 golden: every estimator-stage difference is upstream (the replay
  // runs at fp16 and matches), the G-buffer's one differing shadow pixel lies on a shadow edge.
  EXPECT_EQ(o.exitCode, 0) << o.out << o.err;
  EXPECT_EQ(o.blamed(), "") << o.out;
  const int64_t warn = metricField(o, "indirect", "irradiance", "golden", "warnPixels");
  EXPECT_GT(warn, 100) << o.out;
  EXPECT_EQ(metricField(o, "indirect", "irradiance", "golden", "upstreamWarnPixels"), warn) << o.out;
  EXPECT_EQ(metricField(o, "indirect_raw", "decisions", "replay", "warnPixels"), 0) << o.out;
}

TEST(Validate, MismatchedParameterExitsThreeNamingIt) {
  GoldenParams other = fixture().params;
  other.estimate.slots = 4;
  const Outcome o = validateAgainstGolden(writePort("port-slots", faulty(other), other));
  EXPECT_EQ(o.exitCode, 3) << o.out << o.err;
  EXPECT_NE(o.err.find("slots"), std::string::npos) << o.err;
}

TEST(Validate, SizeMismatchExitsThree) {
  GoldenParams small = fixture().params;
  small.rsmSize = 32;
  const Outcome o = validateAgainstGolden(writePort("port-size", faulty(small), fixture().params));
  EXPECT_EQ(o.exitCode, 3) << o.out << o.err;
  EXPECT_NE(o.err.find("32x32"), std::string::npos) << o.err;
}

TEST(Validate, MissingChannelExitsThree) {
  const std::string port = test::makeTempDir("port-channel");
  Image g = readImage(fixture().goldenDir + "/gbuffer.exr");
  Image cut(g.width, g.height, {"P.X", "P.Y", "P.Z", "mask"});
  for (const std::string& c : cut.channels) cut.setPlane(c, g.plane(c));
  writeExr(port + "/gbuffer.exr", cut);
  const Outcome o = validateAgainstGolden(port);
  EXPECT_EQ(o.exitCode, 3) << o.out << o.err;
  EXPECT_NE(o.err.find("has no channel"), std::string::npos) << o.err;
}

TEST(Validate, UnreadableInputExitsFour) {
  const std::string port = test::makeTempDir("port-bad");
  std::ofstream(port + "/rsm.exr") << "not an EXR file";
  const Outcome o = validateAgainstGolden(port);
  EXPECT_EQ(o.exitCode, 4) << o.out << o.err;
  EXPECT_NE(o.err.find("rsm.exr"), std::string::npos) << o.err;
  EXPECT_EQ(validateAgainstGolden(port + "/does-not-exist").exitCode, 4);
  const std::string empty = test::makeTempDir("port-empty");
  EXPECT_EQ(validateAgainstGolden(empty).exitCode, 4);
  const std::string badManifest = test::makeTempDir("port-manifest");
  fs::copy(fixture().goldenDir + "/rsm.exr", badManifest + "/rsm.exr");
  std::ofstream(badManifest + "/manifest.json") << "{ not json";
  EXPECT_EQ(validateAgainstGolden(badManifest).exitCode, 4);
}

TEST(Validate, FailingStagesWriteErrorMaps) {
  GoldenParams nine = fixture().params;
  nine.blur.size = 9;
  const std::string port = writePort("port-maps", faulty(nine), fixture().params);
  const std::string out = test::makeTempDir("validate-maps");
  const test::CommandResult r = test::runCommand(test::rsmrefBinary() + " validate --port " + port + " --golden " +
                                                 fixture().goldenDir + " -o " + out);
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_TRUE(fs::exists(out + "/indirect_irradiance.png")) << r.out;
  EXPECT_FALSE(fs::exists(out + "/rsm_position.png"));
  // A per-stage override loosens the failing metric: the verdict follows the thresholds file.
  const std::string th = out + "/thresholds.json";
  std::ofstream(th) << R"({"indirect": {"irradiance": {"fail": 100}, "flip": {"fail": 1}},
                           "final": {"radiance": {"fail": 100}, "flip": {"fail": 1}}})";
  const Outcome o = validateAgainstGolden(port, "--thresholds " + th);
  EXPECT_NE(o.exitCode, 2) << o.out;
}

TEST(Validate, StatisticalModePassesAnotherSeedAndFailsABiasedPort) {
  for (uint32_t seed : {1u, 2u, 3u}) {
    GoldenParams other = fixture().params;
    other.estimate.seed = seed;
    const Outcome o = validateAgainstGolden(writePort("port-seed", faulty(other), other), "--statistical");
    EXPECT_EQ(o.exitCode, 0) << "seed " << seed << "\n" << o.out << o.err;
    if (seed == 1) {
      // Without --statistical the seed is a parameter (exit 3), and a port that claims the golden's seed but
      // draws other numbers is a texel-by-texel failure.
      EXPECT_EQ(validateAgainstGolden(writePort("port-seed-exact", faulty(other), other)).exitCode, 3);
      EXPECT_EQ(validateAgainstGolden(writePort("port-seed-claim", faulty(other), fixture().params)).exitCode, 2);
    }
  }
  GoldenParams other = fixture().params;
  other.estimate.seed = 7;
  GoldenStages biased = faulty(other);
  for (const std::string& c : channels::rgb(channels::kIndirect)) {
    std::vector<float> v = biased.indirectRaw.plane(c);
    // 10 %: at this fixture's 16 tiles of 8×8 pixels a 5 % bias sits at the edge of the test's power (min p
    // 6.7e-4 against Holm's first threshold 0.01/16 = 6.25e-4 after a rasterizer change moved the noise).
    for (float& x : v) x *= 1.10f;
    biased.indirectRaw.setPlane(c, v);
  }
  const Outcome o = validateAgainstGolden(writePort("port-biased", biased, other), "--statistical");
  EXPECT_EQ(o.exitCode, 2) << o.out << o.err;
  EXPECT_EQ(o.blamed(), "indirect_raw") << o.out;
  ASSERT_TRUE(o.report.contains("statisticalTest")) << o.out;
  EXPECT_GT(o.report.at("statisticalTest").at("rejected").get<int>(), 0);
  ASSERT_TRUE(o.report.contains("errorMaps") && !o.report.at("errorMaps").empty()) << o.out;
  EXPECT_EQ(o.report.at("errorMaps").at(0), "indirect_raw_tiles.png");
}

// The command lines of data/golden/sets.txt (scripts/bless-golden) reproduce the committed sets, on one thread
// and on all: the list is true and the output does not depend on the thread count.
TEST(Golden, CommandLinesReproduceTheCommittedSets) {
  const std::string bin = test::rsmrefBinary(), data = test::dataDir();
  std::istringstream in(test::readFileBytes(data + "/golden/sets.txt"));
  std::string line;
  int sets = 0;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::string name, scene, flags;
    words >> name >> scene;
    std::getline(words, flags);
    ++sets;
    const json committed = json::parse(std::ifstream(data + "/golden/" + name + "/manifest.json"));
    // scripts/bless-golden adds --seeds K (indirect_raw_seeds.exr, docs/port-contract.md §18).
    const std::string seeds =
        committed.contains("seeds") ? " --seeds " + std::to_string(committed["seeds"]["count"].get<int>()) : "";
    for (const char* threads : {"--threads 1", ""}) {
      const std::string out = test::makeTempDir("golden-cli");
      const test::CommandResult r = test::runCommand(bin + " golden " + data + "/../" + scene + " " + flags + seeds +
                                                     " " + threads + " -o " + out);
      ASSERT_EQ(r.exitCode, 0) << r.err;
      const json now = json::parse(std::ifstream(out + "/manifest.json"));
      EXPECT_EQ(now["params"], committed["params"]) << name;
      EXPECT_EQ(now["setup"], committed["setup"]) << name;
      EXPECT_EQ(now["scene"], committed["scene"]) << name;
      EXPECT_EQ(now["seeds"], committed["seeds"]) << name;  // the seeds and their image means, bit for bit
      for (const auto& [file, entry] : committed["files"].items())
        EXPECT_EQ(now["files"][file]["checksum"], entry["checksum"])
            << name << "/" << file << " " << threads << ": re-bless with scripts/bless-golden if intended";
    }
  }
  EXPECT_GE(sets, 6);
}

// Issue 17 item 14: a golden file whose pixels no longer match its manifest's checksum is refused, one line
// naming the file (exit 4), before anything is compared.
TEST(Validate, TamperedGoldenFileIsRefusedNamingIt) {
  const std::string golden = test::makeTempDir("golden-tampered");
  for (const auto& e : fs::directory_iterator(fixture().goldenDir))
    fs::copy(e.path(), golden + "/" + e.path().filename().string());
  Image g = readImage(golden + "/gbuffer.exr");
  g.at(10, 20, g.requireChannel("albedo.R")) += 0.25f;  // one value of one pixel
  writeExr(golden + "/gbuffer.exr", g);
  const test::CommandResult r = test::runCommand(test::rsmrefBinary() + " validate --port " + fixture().goldenDir +
                                                 " --golden " + golden + " -o " + test::makeTempDir("v-tamper"));
  EXPECT_EQ(r.exitCode, 4) << r.out << r.err;
  EXPECT_NE(r.err.find(golden + "/gbuffer.exr"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("checksum"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
  // The untouched copy passes, and a golden without its manifest is refused too.
  Image restored = readImage(fixture().goldenDir + "/gbuffer.exr");
  writeExr(golden + "/gbuffer.exr", restored);
  EXPECT_EQ(validate(fixture().goldenDir, "--golden " + golden).exitCode, 0);
  fs::remove(golden + "/manifest.json");
  const test::CommandResult noManifest =
      test::runCommand(test::rsmrefBinary() + " validate --port " + fixture().goldenDir + " --golden " + golden +
                       " -o " + test::makeTempDir("v-nomanifest"));
  EXPECT_EQ(noManifest.exitCode, 4) << noManifest.err;
  EXPECT_NE(noManifest.err.find("manifest.json"), std::string::npos) << noManifest.err;
}

// §16: keys a port leaves out take the defaults in both modes, and one line names them.
TEST(Validate, MissingParameterKeysTakeTheDefaultsInBothModes) {
  const std::string port = test::makeTempDir("port-sparse");
  for (const auto& e : fs::directory_iterator(fixture().goldenDir))
    fs::copy(e.path(), port + "/" + e.path().filename().string());
  json m = json::parse(std::ifstream(port + "/manifest.json"));
  m["params"] = {{"method", "mlb"}};
  std::ofstream(port + "/manifest.json") << m.dump(2);
  for (const std::string& mode : {"--golden " + fixture().goldenDir, fixture().scenePath}) {
    const Outcome o = validate(port, mode);
    EXPECT_EQ(o.exitCode, 0) << mode << "\n" << o.out << o.err;
    EXPECT_NE(o.out.find("leave out 22 keys, which take the contract's defaults: angleJitter,"), std::string::npos)
        << o.out;
    EXPECT_NE(o.out.find("rsmSize 64 taken from the port's rsm.exr"), std::string::npos) << o.out;
  }
  // The RSM size a port's rsm.exr shows is the one it used: a 48² port without rsmSize is not checked as 64².
  GoldenParams p48 = fixture().params;
  p48.rsmSize = 48;
  const std::string port48 = writePort("port-sparse-48", faulty(p48), p48);
  json m48 = json::parse(std::ifstream(port48 + "/manifest.json"));
  m48["params"] = {{"method", "mlb"}};
  std::ofstream(port48 + "/manifest.json") << m48.dump(2);
  const Outcome o48 = validate(port48, fixture().scenePath);
  EXPECT_EQ(o48.exitCode, 0) << o48.out << o48.err;
  EXPECT_NE(o48.out.find("rsmSize 48 taken from the port's rsm.exr"), std::string::npos) << o48.out;
  // An unknown key is still a mismatch.
  m["params"]["slotz"] = 5;
  std::ofstream(port + "/manifest.json") << m.dump(2);
  const Outcome bad = validate(port, "--golden " + fixture().goldenDir);
  EXPECT_EQ(bad.exitCode, 3) << bad.out << bad.err;
  EXPECT_NE(bad.err.find("slotz"), std::string::npos) << bad.err;
}

// §17: with the contract's random numbers indirect_raw is judged by its decisions, and the output says so; a slot
// mapping one too high (the issue's 4.98 % case, under the 5 % allowance) fails there.
TEST(Validate, DeterministicIndirectIsJudgedByDecisions) {
  const Outcome self = validateAgainstGolden(fixture().goldenDir);
  ASSERT_EQ(self.exitCode, 0) << self.out;
  EXPECT_NE(self.out.find("indirect_raw judged by decisions"), std::string::npos) << self.out;
  EXPECT_EQ(self.report["stages"][2]["judgement"], "decisions");
  EXPECT_EQ(self.metricVerdict("indirect_raw", "decisions"), "PASS");
  EXPECT_EQ(self.metricVerdict("indirect_raw", "irradiance"), "?");  // the allowance metric is not used

  const int M = fixture().params.estimate.slots;
  GoldenHooks h;
  const MlbSlotMap map(M);
  h.slotMapping = [M, &map](float dx, float dy, float dz) { return std::min(M - 1, map.slot(dx, dy, dz) + 1); };
  const Outcome o = validateAgainstGolden(writePort("port-slot1", faulty(fixture().params, h), fixture().params));
  EXPECT_EQ(o.exitCode, 2) << o.out;
  EXPECT_EQ(o.blamed(), "indirect_raw") << o.out;
  EXPECT_EQ(o.metricVerdict("indirect_raw", "decisions"), "FAIL") << o.out;
  EXPECT_EQ(o.metricVerdict("indirect_raw", "samples"), "PASS") << o.out;  // same texels, other decisions

  // An fp16 port against this fp32 golden is judged with the allowances, and the output says so.
  GoldenParams half = fixture().params;
  half.fp16 = true;
  const Outcome h16 = validateAgainstGolden(writePort("port-fp16-judge", faulty(half), half));
  EXPECT_NE(h16.out.find("indirect_raw judged with allowances"), std::string::npos) << h16.out;
  EXPECT_EQ(h16.report["stages"][2]["judgement"], "allowance");
}

int64_t metricField(const Outcome& o, const std::string& stage, const std::string& metric, const std::string& against,
                    const std::string& field) {
  for (const json& s : o.report["stages"])
    if (s["stage"] == stage && s.contains("metrics"))
      for (const json& m : s["metrics"])
        if (m["metric"] == metric && m["against"] == against) return m[field].get<int64_t>();
  ADD_FAILURE() << "no metric " << stage << " " << metric << " vs " << against << ": " << o.out;
  return -1;
}

// §14: a port need not write the header matrices; the replay takes the golden's (the host's).
TEST(Validate, APortWithoutHeaderMatricesIsReplayedWithTheGoldens) {
  const std::string port = writePort("port-no-matrices", faulty(fixture().params), fixture().params);
  for (const ContractStage& stage : contractStages()) {
    const std::string path = port + "/" + stage.file();
    Image image = readImage(path);
    image.matrices.clear();
    writeExr(path, image);
  }
  fs::remove(port + "/manifest.json");
  const Outcome o = validateAgainstGolden(port);
  EXPECT_EQ(o.exitCode, 0) << o.out << o.err;
  EXPECT_EQ(metricField(o, "indirect_raw", "decisions", "replay", "warnPixels"), 0) << o.out;
}

// §17, the replay: a port whose G-buffer positions differ from the golden's within the position tolerance has
// the consequences downstream (samples near texel edges read the neighbouring texel); a correct port computes
// its later stages from its own G-buffer, so it matches its replay and every difference from the golden is
// upstream. A few such pixels pass; many (a bias every stage kept within its tolerance) fail; a bug of the stage
// itself fails against the replay.
TEST(Validate, DifferencesInheritedFromTheGBufferAreUpstream) {
  const Fixture& f = fixture();
  auto movedBy = [&](float dx) {
    GoldenHooks h;
    h.editGBuffer = [dx](GBuffer& g) {
      for (glm::vec3& p : g.pWorld) p.x += dx;
    };
    return faulty(f.params, h);
  };
  struct Case {
    float dx;
    int exitCode;
  };
  for (const Case c : {Case{3e-6f, 0}, Case{6e-5f, 2}}) {
    SCOPED_TRACE(c.dx);
    const Outcome o = validateAgainstGolden(writePort("port-moved", movedBy(c.dx), f.params));
    ASSERT_EQ(o.exitCode, c.exitCode) << o.out << o.err;
    EXPECT_EQ(o.verdict("gbuffer"), "PASS") << o.out;  // within the position tolerance
    const int64_t warn = metricField(o, "indirect_raw", "samples", "golden", "warnPixels");
    EXPECT_GT(warn, 0) << o.out;
    EXPECT_EQ(metricField(o, "indirect_raw", "samples", "golden", "upstreamWarnPixels"), warn) << o.out;
    for (const char* m : {"samples", "decisions"})
      EXPECT_EQ(metricField(o, "indirect_raw", m, "replay", "warnPixels"), 0) << o.out;
    EXPECT_EQ(o.blamed(), c.exitCode == 2 ? "indirect_raw" : "") << o.out;
    std::printf("  G-buffer moved by %g m: %lld indirect_raw pixels differ from the golden, all upstream, exit %d\n",
                c.dx, static_cast<long long>(warn), o.exitCode);
  }
  // The same small move plus a bug of the stage: 12 pixels' E_ind off by 5 %.
  GoldenStages bugged = movedBy(3e-6f);
  const int e = bugged.indirectRaw.requireChannel("E_ind.R");
  for (int i = 0; i < 12; ++i) bugged.indirectRaw.at(2 * i + 4, 16, e) *= 1.05f;
  const Outcome o = validateAgainstGolden(writePort("port-moved-bug", bugged, f.params));
  EXPECT_EQ(o.exitCode, 2) << o.out;
  EXPECT_EQ(o.blamed(), "indirect_raw") << o.out;
  EXPECT_GE(metricField(o, "indirect_raw", "decisions", "replay", "failPixels"), 10) << o.out;
}

}  // namespace
}  // namespace rsmref
