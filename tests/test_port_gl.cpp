// The OpenGL port (ports/gl) validated by `rsmref validate` (issue: a real GPU port, validated): it renders the
// bundled scenes on whatever GL the machine has (Mesa's llvmpipe here and in CI), and the validator must find
// no failing stage; the same port built with a planted fault must fail, blamed on the sampling stage.
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support.h"

namespace rsmref::test {
namespace {

using nlohmann::json;

// Mesa's llvmpipe leaks 112 bytes from its driver, which eglTerminate unloads (so LeakSanitizer cannot even name
// it): under the sanitizer job (.ci/sanitize) leak checking is off for the port's processes only; ASan and UBSan
// stay on. The variable is ignored by a build without sanitizers.
const std::string kGlEnv = "ASAN_OPTIONS=detect_leaks=0 ";
const std::string kGl = std::string(RSMREF_GL_BINARY).empty() ? "" : kGlEnv + RSMREF_GL_BINARY;

// rsmref-gl's message when no context can be made (EglContext); its normal stderr names the EGL platform too.
bool noGlContext(const std::string& err) { return err.find("rsmref-gl: EGL: ") != std::string::npos; }

// Skips (with the reason) when the port was not built or no GL context can be made here.
#define RSMREF_REQUIRE_GL()                                                                             \
  do {                                                                                                  \
    if (kGl.empty()) GTEST_SKIP() << "the GL port was not built (CMake found no OpenGL/EGL): skipping"; \
    const CommandResult probe = runCommand(kGl + " --version");                                         \
    if (probe.exitCode != 0) GTEST_SKIP() << "rsmref-gl does not start: " << probe.err;                 \
  } while (0)

std::string sceneArg(const std::string& scene) { return dataDir() + "/" + scene; }

// Renders scene with the port into dir (small sizes: llvmpipe on 2 cores), failing the test on an error. A
// machine without any EGL display skips.
void renderWithPort(const std::string& binary, const std::string& scene, const std::string& dir,
                    const std::string& extra = "") {
  const CommandResult r =
      runCommand(binary + " " + sceneArg(scene) + " --rsm-size 64 --resolution 64x64 --dump " + dir + " " + extra);
  if (r.exitCode != 0 && noGlContext(r.err))
    GTEST_SKIP() << "no OpenGL context on this machine (install libegl-mesa0 libgl1-mesa-dri): " << r.err;
  ASSERT_EQ(r.exitCode, 0) << r.err;
}

json validate(const std::string& portDir, const std::string& scene, int& exitCode) {
  const CommandResult r =
      runCommand(rsmrefBinary() + " validate --port " + portDir + " " + sceneArg(scene) + " -o " + portDir + "/v");
  exitCode = r.exitCode;
  std::ifstream f(portDir + "/v/validate.json");
  EXPECT_TRUE(f.good()) << r.out << r.err;
  return f.good() ? json::parse(f) : json::object();
}

const json& metricOf(const json& report, const std::string& stage, const std::string& metric) {
  for (const json& s : report.at("stages"))
    if (s.at("stage") == stage)
      for (const json& m : s.at("metrics"))
        if (m.at("metric") == metric) return m;
  static const json none;
  ADD_FAILURE() << "validate.json has no " << stage << "." << metric;
  return none;
}

class GlPortScenes : public ::testing::TestWithParam<const char*> {};

TEST_P(GlPortScenes, EveryStageIsWithinTheContractsTolerances) {
  RSMREF_REQUIRE_GL();
  const std::string dir = makeTempDir("gl-port");
  renderWithPort(kGl, GetParam(), dir);
  if (HasFatalFailure() || IsSkipped()) return;
  int exitCode = -1;
  const json report = validate(dir, GetParam(), exitCode);
  // At these sizes every metric of every stage is within its warn threshold: validate passes (exit 0).
  EXPECT_EQ(exitCode, 0) << report.dump(1);
  EXPECT_EQ(report.at("verdict"), "PASS");
  EXPECT_TRUE(report.at("firstFailingStage").is_null()) << report.at("firstFailingStage");
  ASSERT_EQ(report.at("stages").size(), 5u);
  for (const json& s : report.at("stages")) {
    EXPECT_NE(s.at("verdict"), "FAIL") << s.at("stage");
    // The GPU rasterizer covers exactly the pixels the CPU's does (top-left rule, pixel centres).
    EXPECT_EQ(metricOf(report, s.at("stage"), "coverage").at("failPixels"), 0) << s.at("stage");
  }
  // Per-texel quantities computed the same way in GLSL and C++: far below the warn thresholds.
  EXPECT_LE(metricOf(report, "rsm", "flux").at("worst").get<double>(), 1e-5);
  EXPECT_LE(metricOf(report, "rsm", "solid_angle").at("worst").get<double>(), 1e-6);
  EXPECT_LE(metricOf(report, "rsm", "normal").at("worst").get<double>(), 0.05);
  EXPECT_EQ(metricOf(report, "rsm", "position").at("failPixels"), 0);
  EXPECT_EQ(metricOf(report, "gbuffer", "albedo").at("failPixels"), 0);
}

INSTANTIATE_TEST_SUITE_P(BundledScenes, GlPortScenes, ::testing::Values("cornell-box", "leak-wall"),
                         [](const auto& info) {
                           std::string n = info.param;
                           for (char& c : n)
                             if (c == '-') c = '_';
                           return n;
                         });

// The whole catalogue against the shipped goldens is tests/test_port_gl_faults.cpp; this one regenerates.
TEST(GlPort, PlantedWorldSpaceElevationFaultFailsAndIsBlamedOnTheSamplingStage) {
  RSMREF_REQUIRE_GL();
  const std::string dir = makeTempDir("gl-port-fault");
  renderWithPort(kGl, "cornell-box", dir, "--fault light-eye-skipped");
  if (HasFatalFailure() || IsSkipped()) return;
  int exitCode = -1;
  const json report = validate(dir, "cornell-box", exitCode);
  EXPECT_EQ(exitCode, 2);
  EXPECT_EQ(report.at("firstFailingStage"), "indirect_raw");
  // The port claims the contract's random numbers at the golden's precision: judged by its decisions (§17).
  EXPECT_EQ(metricOf(report, "indirect_raw", "decisions").at("verdict"), "FAIL");
  // The stages before it are untouched by the fault.
  for (const json& s : report.at("stages"))
    if (s.at("stage") == "rsm" || s.at("stage") == "gbuffer") {
      EXPECT_NE(s.at("verdict"), "FAIL") << s.at("stage");
    }
}

// §17: validate regenerates the golden with the port's parameters, its precision included, so RGBA16F targets
// are checked against rsmref's fp16 pipeline decision by decision (one half ulp of a store forgiven).
TEST(GlPort, HalfFloatTargetsPassAgainstTheFp16Pipeline) {
  RSMREF_REQUIRE_GL();
  const std::string dir = makeTempDir("gl-port-fp16");
  renderWithPort(kGl, "cornell-box", dir, "--precision fp16");
  if (HasFatalFailure() || IsSkipped()) return;
  int exitCode = -1;
  const json report = validate(dir, "cornell-box", exitCode);
  EXPECT_EQ(exitCode, 0) << report.dump(1);
  EXPECT_EQ(report.at("stages").at(2).at("judgement"), "decisions");
  EXPECT_EQ(metricOf(report, "rsm", "position").at("warnPixels").get<int>(), 0);
  EXPECT_TRUE(report.at("firstFailingStage").is_null());
}

TEST(GlPort, ReportsPerPassTimesAsTable53) {
  RSMREF_REQUIRE_GL();
  const std::string dir = makeTempDir("gl-port-times");
  const CommandResult r = runCommand(kGl + " " + sceneArg("cornell-box") +
                                     " --rsm-size 32 --resolution 32x32 --frames 3 --times-json " + dir + "/t.json");
  if (r.exitCode != 0 && noGlContext(r.err)) GTEST_SKIP() << r.err;
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* row : {"RSM generation", "G-buffer generation", "RSM sampling", "Post processing", "Total"})
    EXPECT_NE(r.out.find(row), std::string::npos) << row << " missing from\n" << r.out;
  std::ifstream f(dir + "/t.json");
  const json t = json::parse(f);
  EXPECT_EQ(t.at("frames"), 3);
  double sum = 0.0;
  for (const char* pass : {"rsm", "gbuffer", "sampling", "post"}) {
    ASSERT_EQ(t.at("perFrameMs").at(pass).size(), 3u);
    for (const json& v : t.at("perFrameMs").at(pass)) EXPECT_GE(v.get<double>(), 0.0);
    sum += t.at("perFrameMs").at(pass).at(0).get<double>();
  }
  EXPECT_GT(sum, 0.0);
}

TEST(GlPort, HugeRequestsAndOverwritingTheSceneAreRefusedBeforeAnyWork) {
  if (kGl.empty()) GTEST_SKIP() << "the GL port was not built (CMake found no OpenGL/EGL): skipping";
  const std::string dir = makeTempDir("gl-port-limits");
  const CommandResult big = runCommand(kGl + " " + sceneArg("cornell-box") +
                                       " --rsm-size 16384 --resolution 16384x16384 --dump " + dir + "/out");
  EXPECT_EQ(big.exitCode, 1);
  EXPECT_NE(big.err.find("memory"), std::string::npos) << big.err;
  EXPECT_EQ(big.err.find('\n'), big.err.size() - 1) << "not one line: " << big.err;
  // --times-json naming the scene's own glTF.
  const CommandResult clobber =
      runCommand("cp -r " + sceneArg("cornell-box") + " " + dir + "/scene && " + kGl + " " + dir +
                 "/scene --rsm-size 16 --resolution 16x16 --times-json " + dir + "/scene/cornell-box.gltf");
  EXPECT_EQ(clobber.exitCode, 1);
  EXPECT_NE(clobber.err.find("refusing to overwrite"), std::string::npos) << clobber.err;
  std::ifstream f(dir + "/scene/cornell-box.gltf");
  std::string first;
  std::getline(f, first);
  EXPECT_NE(first.find('{'), std::string::npos) << "the scene was overwritten";
}

TEST(GlPort, BadSceneIsAOneLineError) {
  if (kGl.empty()) GTEST_SKIP() << "the GL port was not built (CMake found no OpenGL/EGL): skipping";
  const std::string dir = makeTempDir("gl-port-bad");
  {
    std::ofstream f(dir + "/broken.gltf");
    f << "{ \"asset\": {\"version\": \"2.0\"}, \"meshes\": [ {";
  }
  const CommandResult r = runCommand(kGl + " " + dir + "/broken.gltf --dump " + dir + "/out");
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("broken.gltf"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
}

}  // namespace
}  // namespace rsmref::test
