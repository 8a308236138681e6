// rsmref-gl's outputs against each other (issue 35, item 4): --times-json naming a file of its own --dump was
// written over the dump (exit 0), and validate then called the dump torn ("not an OpenEXR file").
#include <filesystem>

#include <gtest/gtest.h>

#include "tests/gl_port_support.h"
#include "tests/support.h"

namespace rsmref::test {
namespace {

namespace fs = std::filesystem;

TEST(PortGlOutputs, TimesJsonInsideItsOwnDumpIsRefusedBeforeRendering) {
  if (kGl.empty()) GTEST_SKIP() << "the GL port was not built (CMake found no OpenGL/EGL): skipping";
  const std::string dir = makeTempDir("gl-outputs");
  const std::string scene = shellQuote(dataDir() + "/cornell-box") + " --rsm-size 8 --resolution 8x8";
  for (const char* file : {"manifest.json", "rsm.exr", "./final.exr"}) {
    const std::string dump = dir + "/gl", times = dump + "/" + file;
    // The refusal comes before the GL context: it holds on a machine without one too.
    expectRefusal(kGl + " " + scene + " --dump " + shellQuote(dump) + " --times-json " + shellQuote(times),
                  {"--times-json '" + times + "' is the dump's " + fs::path(file).filename().string(),
                   "give the times another file"});
    EXPECT_FALSE(fs::exists(times)) << file;
  }
}

}  // namespace
}  // namespace rsmref::test
