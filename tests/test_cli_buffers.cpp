// `rsmref buffers` end to end on the bundled Cornell box: the three EXRs read back with readImage, their channel
// sets and headers, the matrices against the stored positions and depths, fp16 as the quantized fp32, the RSM's
// flux conservation (Σ Φ_p/ρ_p = I·2π(1 − cos θ_outer) for the hard-cone spot), and the refusals.
#include <cmath>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <glm/mat4x4.hpp>
#include <glm/vec4.hpp>
#include <glm/gtc/constants.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/channels.h"
#include "common/core/image.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr auto quote = &test::shellQuote;

constexpr int kSize = 64;

std::string cornellDir() { return test::dataDir() + "/cornell-box"; }

// Runs `rsmref buffers` once per precision for the whole test program (each run takes well under a second).
struct Outputs {
  std::string dir;
  test::CommandResult result;
};
const Outputs& buffersRun(const std::string& precision) {
  static std::map<std::string, Outputs> runs;
  auto it = runs.find(precision);
  if (it != runs.end()) return it->second;
  Outputs o;
  o.dir = test::makeTempDir("cli-buffers-" + precision);
  o.result = test::runCommand(quote(test::rsmrefBinary()) + " buffers " + quote(cornellDir()) + " --rsm-size " +
                              std::to_string(kSize) + " --resolution " + std::to_string(kSize) + "x" +
                              std::to_string(kSize) + " --precision " + precision + " -q -o " + quote(o.dir));
  return runs[precision] = o;
}

std::set<std::string> channelSet(const Image& image) { return {image.channels.begin(), image.channels.end()}; }

std::set<std::string> expand(const std::vector<std::pair<std::string, std::string>>& groups) {
  std::set<std::string> s;
  for (const auto& [base, suffixes] : groups) {
    if (suffixes.empty()) s.insert(base);
    for (char c : suffixes) s.insert(base + "." + c);
  }
  return s;
}

class CliBuffers : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::is_directory(cornellDir()))
      GTEST_SKIP() << cornellDir() << " is absent (scripts/make_scenes.py writes it)";
  }
  static Image read(const std::string& precision, const std::string& file) {
    const Outputs& o = buffersRun(precision);
    EXPECT_EQ(o.result.exitCode, 0) << o.result.err;
    return readImage(o.dir + "/" + file);
  }
};

TEST_F(CliBuffers, WritesTheDocumentedChannelsAndHeaders) {
  const Image rsm = read("fp32", "rsm.exr"), gb = read("fp32", "gbuffer.exr"), direct = read("fp32", "direct.exr");
  EXPECT_EQ(channelSet(rsm), expand({{"P", "XYZ"},
                                     {"depth", ""},
                                     {"N", "XYZ"},
                                     {"flux", "RGB"},
                                     {"albedo", "RGB"},
                                     {"area", ""},
                                     {"solidAngle", ""},
                                     {"mask", ""}}));
  EXPECT_EQ(channelSet(gb),
            expand({{"P", "XYZ"}, {"depth", ""}, {"albedo", "RGB"}, {"N", "XYZ"}, {"shadow", ""}, {"mask", ""}}));
  EXPECT_EQ(channelSet(direct), expand({{"E_dir", "RGB"}, {"L_dir", "RGB"}, {"mask", ""}}));
  EXPECT_EQ(rsm.width, kSize);
  EXPECT_EQ(rsm.height, kSize);
  EXPECT_EQ(gb.width, kSize);
  EXPECT_EQ(gb.height, kSize);
  EXPECT_EQ(direct.width, kSize);

  for (const Image* image : {&rsm, &gb, &direct}) {
    EXPECT_EQ(image->strings.at(channels::kAttrCommand), "buffers");
    EXPECT_NE(image->strings.at(channels::kAttrScene).find("cornell-box"), std::string::npos);
    EXPECT_TRUE(image->strings.count(channels::kAttrVersion));
    const json params = json::parse(image->strings.at(channels::kAttrParams));
    EXPECT_EQ(params["raster"]["rsmSize"].get<int>(), kSize) << params.dump();
    EXPECT_EQ(params["raster"]["precision"], "fp32") << params.dump();
    EXPECT_EQ(params["camera"]["width"].get<int>(), kSize);
    EXPECT_EQ(params["light"]["type"], "spot");
    EXPECT_TRUE(image->matrices.count(channels::kAttrLightFromWorld));
    EXPECT_TRUE(image->matrices.count(channels::kAttrClipFromLight));
  }
  EXPECT_TRUE(gb.matrices.count(channels::kAttrCameraFromWorld));
  EXPECT_TRUE(gb.matrices.count(channels::kAttrClipFromCamera));
}

// The header matrices are the ones the buffers were rendered with: every stored position projects into its own
// texel/pixel and its eye-space depth is the stored depth.
void expectMatricesReproject(const Image& image, const glm::mat4& eyeFromWorld, const glm::mat4& clipFromEye,
                             const char* what) {
  const int px = image.requireChannel("P.X"), py = image.requireChannel("P.Y"), pz = image.requireChannel("P.Z");
  const int depth = image.requireChannel("depth"), mask = image.requireChannel("mask");
  int valid = 0, wrongTexel = 0;
  double maxDepthError = 0.0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      if (image.at(x, y, mask) == 0.0f) continue;
      ++valid;
      const glm::vec4 e = eyeFromWorld * glm::vec4(image.at(x, y, px), image.at(x, y, py), image.at(x, y, pz), 1.0f);
      const glm::vec4 c = clipFromEye * e;
      const double u = (c.x / c.w * 0.5 + 0.5) * image.width, v = (0.5 - c.y / c.w * 0.5) * image.height;
      // Half a texel of slack beyond the texel for float rounding of the interpolated position.
      if (std::abs(u - (x + 0.5)) > 0.51 || std::abs(v - (y + 0.5)) > 0.51) ++wrongTexel;
      maxDepthError =
          std::max(maxDepthError, static_cast<double>(std::abs(-e.z - image.at(x, y, depth)) / std::max(1e-3f, -e.z)));
    }
  EXPECT_GT(valid, image.width * image.height / 2) << what;
  EXPECT_EQ(wrongTexel, 0) << what;
  EXPECT_LT(maxDepthError, 1e-5) << what;
}

TEST_F(CliBuffers, HeaderMatricesReprojectTheStoredPositions) {
  const Image rsm = read("fp32", "rsm.exr"), gb = read("fp32", "gbuffer.exr");
  expectMatricesReproject(rsm, rsm.matrices.at(channels::kAttrLightFromWorld),
                          rsm.matrices.at(channels::kAttrClipFromLight), "rsm.exr");
  expectMatricesReproject(gb, gb.matrices.at(channels::kAttrCameraFromWorld),
                          gb.matrices.at(channels::kAttrClipFromCamera), "gbuffer.exr");
  // The G-buffer and direct files carry the same light matrices as the RSM.
  for (const std::string& name : {channels::kAttrLightFromWorld, channels::kAttrClipFromLight}) {
    EXPECT_EQ(gb.matrices.at(name), rsm.matrices.at(name)) << name;
    EXPECT_EQ(read("fp32", "direct.exr").matrices.at(name), rsm.matrices.at(name)) << name;
  }
}

TEST_F(CliBuffers, FluxOverAlbedoSumsToTheSpotPower) {
  // The light as the loaded scene defines it (the CLI's default light is the glTF one: its header says so).
  const Scene scene = loadGltf(resolveScenePath(cornellDir()));
  ASSERT_FALSE(scene.lights.empty());
  const Light& light = scene.lights[0];
  ASSERT_EQ(light.type, LightType::Spot);
  ASSERT_GE(light.innerConeAngle, light.outerConeAngle) << "the conservation law below is for a hard cone";
  const Image rsm = read("fp32", "rsm.exr");
  const json params = json::parse(rsm.strings.at(channels::kAttrParams));
  EXPECT_FLOAT_EQ(params["light"]["intensity"].get<float>(), light.intensity);
  EXPECT_FLOAT_EQ(params["light"]["outerConeAngle"].get<float>(), light.outerConeAngle);

  const int mask = rsm.requireChannel("mask");
  double sum[3] = {0, 0, 0};
  int valid = 0;
  for (int y = 0; y < rsm.height; ++y)
    for (int x = 0; x < rsm.width; ++x) {
      if (rsm.at(x, y, mask) == 0.0f) continue;
      ++valid;
      for (int c = 0; c < 3; ++c) {
        const std::string ch(1, "RGB"[c]);
        const float rho = rsm.at(x, y, rsm.requireChannel("albedo." + ch));
        const float flux = rsm.at(x, y, rsm.requireChannel("flux." + ch));
        ASSERT_GT(rho, 0.0f) << "a lit Cornell-box surface with zero albedo at texel " << x << "," << y;
        sum[c] += flux / rho;
      }
    }
  // The box is closed around the light: every texel sees a surface.
  EXPECT_EQ(valid, kSize * kSize);
  for (int c = 0; c < 3; ++c) {
    const double power =
        light.intensity * light.color[c] * 2.0 * glm::pi<double>() * (1.0 - std::cos(light.outerConeAngle));
    EXPECT_NEAR(sum[c], power, 0.005 * power) << "channel " << c;
  }
}

TEST_F(CliBuffers, HalfPrecisionFilesAreTheQuantizedFloatOnes) {
  const Image rsm32 = read("fp32", "rsm.exr"), rsm16 = read("fp16", "rsm.exr");
  const Image gb32 = read("fp32", "gbuffer.exr"), gb16 = read("fp16", "gbuffer.exr");
  const Image direct32 = read("fp32", "direct.exr"), direct16 = read("fp16", "direct.exr");
  EXPECT_EQ(json::parse(rsm16.strings.at(channels::kAttrParams))["raster"]["precision"], "fp16");
  // Every RSM channel, and every G-buffer channel computed from the full-precision surface point.
  auto expectQuantized = [](const Image& full, const Image& half, const std::string& channel, const char* file) {
    const std::vector<float> a = full.plane(channel), b = half.plane(channel);
    ASSERT_EQ(a.size(), b.size());
    int differ = 0, nonzero = 0;
    for (size_t i = 0; i < a.size(); ++i) {
      differ += quantizeHalf(a[i]) != b[i];
      nonzero += b[i] != 0.0f;
    }
    EXPECT_EQ(differ, 0) << file << " " << channel;
    EXPECT_GT(nonzero, 0) << file << " " << channel;
  };
  for (const std::string& ch : rsm32.channels) expectQuantized(rsm32, rsm16, ch, "rsm.exr");
  for (const std::string& ch : gb32.channels)
    if (ch != "shadow") expectQuantized(gb32, gb16, ch, "gbuffer.exr");
  // The shadow test reads the (quantized) RSM depths, as the GPU does from its RGBA16F RSM: the density may
  // change only at the few pixels whose PCF samples sit within a half-float step of the bias.
  const std::vector<float> s32 = gb32.plane("shadow"), s16 = gb16.plane("shadow");
  int shadowDiffer = 0;
  for (size_t i = 0; i < s32.size(); ++i) shadowDiffer += quantizeHalf(s32[i]) != s16[i];
  EXPECT_LE(shadowDiffer, static_cast<int>(s32.size() / 100));
  // Direct light is computed from the stored (half) G-buffer: close to the float one where the shadow agrees.
  expectQuantized(direct32, direct16, "mask", "direct.exr");
  const int e32 = direct32.requireChannel("E_dir.R"), e16 = direct16.requireChannel("E_dir.R");
  double maxRel = 0.0;
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x) {
      const size_t i = static_cast<size_t>(y) * kSize + x;
      if (quantizeHalf(s32[i]) != s16[i]) continue;
      const double a = direct32.at(x, y, e32), b = direct16.at(x, y, e16);
      if (a > 0.0)
        maxRel = std::max(maxRel, std::abs(a - b) / a);
      else
        EXPECT_EQ(b, 0.0) << x << "," << y;
    }
  EXPECT_LT(maxRel, 1e-2);
}

TEST_F(CliBuffers, BadScenePathFailsWithOneLineNamingTheFile) {
  const std::string missing = test::makeTempDir("cli-buffers-bad") + "/no-such-scene.gltf";
  const std::string out = test::makeTempDir("cli-buffers-bad-out");
  const test::CommandResult r =
      test::runCommand(quote(test::rsmrefBinary()) + " buffers " + quote(missing) + " -o " + quote(out));
  EXPECT_NE(r.exitCode, 0);
  EXPECT_LT(r.exitCode, 128) << "killed by a signal";
  EXPECT_NE(r.err.find("no-such-scene.gltf"), std::string::npos) << r.err;
  std::string trimmed = r.err;
  while (!trimmed.empty() && trimmed.back() == '\n') trimmed.pop_back();
  EXPECT_EQ(trimmed.find('\n'), std::string::npos) << "more than one line: " << r.err;
  EXPECT_TRUE(fs::is_empty(out)) << "an output was written for a failed run";
}

TEST_F(CliBuffers, OutputOntoAnExistingFileIsRefused) {
  const std::string dir = test::makeTempDir("cli-buffers-file");
  const std::string file = dir + "/not-a-folder";
  {
    std::ofstream f(file);
    f << "keep me\n";
  }
  const test::CommandResult r = test::runCommand(quote(test::rsmrefBinary()) + " buffers " + quote(cornellDir()) +
                                                 " --rsm-size 16 --resolution 16x16 -o " + quote(file));
  EXPECT_NE(r.exitCode, 0);
  EXPECT_LT(r.exitCode, 128) << "killed by a signal";
  EXPECT_NE(r.err.find("not-a-folder"), std::string::npos) << r.err;
  std::string trimmed = r.err;
  while (!trimmed.empty() && trimmed.back() == '\n') trimmed.pop_back();
  EXPECT_EQ(trimmed.find('\n'), std::string::npos) << "more than one line: " << r.err;
  std::ifstream f(file);
  std::stringstream content;
  content << f.rdbuf();
  EXPECT_EQ(content.str(), "keep me\n");
  // Nothing but the file in its folder (no temporaries left behind).
  int entries = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++entries;
  EXPECT_EQ(entries, 1);
}

}  // namespace
}  // namespace rsmref
