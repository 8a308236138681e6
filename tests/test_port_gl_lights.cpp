// rsmref-gl is one light's pipeline (cli::requireGoldenLights, as golden and validate): several lights or a point
// light are refused in one line naming them and --light, before a GL context is made or a dump written; --light
// picks the one light it renders.
#include <algorithm>
#include <filesystem>

#include <gtest/gtest.h>

#include "tests/gl_port_support.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
using test::kGl;
using test::shellQuote;

using test::expectRefusal;

TEST(PortGlLights, SeveralLightsAndPointLightsAreRefusedAndLightPicksOne) {
  if (kGl.empty()) GTEST_SKIP() << "the GL port was not built (CMake found no OpenGL/EGL): skipping";
  const std::string several = test::dataDir() + "/several-lights", room = test::dataDir() + "/white-room";
  if (!fs::is_directory(several) || !fs::is_directory(room))
    GTEST_SKIP() << "data/several-lights or data/white-room is absent (scripts/make_scenes.py writes them)";
  const std::string dir = test::makeTempDir("gl-lights");
  const std::string small = " --rsm-size 16 --resolution 16x16 --dump ";
  expectRefusal(kGl + " " + shellQuote(several) + small + shellQuote(dir + "/several"),
                {"rsmref-gl takes one light", "the scene uses 3 (0 'key', 1 'fill', 2 'bulb')", "--light NAME|INDEX"});
  expectRefusal(kGl + " " + shellQuote(room) + small + shellQuote(dir + "/room"),
                {"light 0 'bulb' is a point light", "no cube version", "the scene has no other light"});
  expectRefusal(kGl + " " + shellQuote(several) + " --light bulb" + small + shellQuote(dir + "/bulb"),
                {"light 2 'bulb' is a point light"});
  EXPECT_FALSE(fs::exists(dir + "/several"));
  EXPECT_FALSE(fs::exists(dir + "/room"));
  EXPECT_FALSE(fs::exists(dir + "/bulb"));

  RSMREF_REQUIRE_GL_PORT();
  const test::CommandResult key =
      test::runCommand(kGl + " " + shellQuote(several) + " --light key" + small + shellQuote(dir + "/key"));
  EXPECT_EQ(key.exitCode, 0) << key.err;
  EXPECT_TRUE(fs::exists(dir + "/key/rsm.exr")) << key.out << key.err;
}

}  // namespace
}  // namespace rsmref
