// Resource limits and no lost work, end to end (docs/hardening.md): absurd sizes are refused in milliseconds
// with one line, before anything is allocated; no subcommand writes over one of its inputs (same path, another
// spelling, a symbolic or a hard link); a SIGKILL while an output is being written leaves the old output intact.
#include <signal.h>
#include <sys/types.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;

constexpr auto q = &test::shellQuote;

std::string rsmref() { return q(test::rsmrefBinary()); }
std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {(std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>()};
}

// This file's commands run under a 60 s kill timeout; a refusal comes within 3 s, well within the time of
// starting the process (allocating and touching what was asked for would take minutes, or end in the OOM killer).
test::TimedResult timed(const std::string& cmd) { return test::runTimed(cmd, 60); }
void expectQuickRefusal(const std::string& cmd, const std::string& needle) {
  test::expectQuickRefusal(cmd, needle, 3000, 60);
}

TEST(CliHardening, HugeResolutionsAreRefusedInMilliseconds) {
  const std::string dir = test::makeTempDir("hard");
  for (const char* cmd : {"buffers", "reference", "estimate", "golden"}) {
    const std::string out = std::string(cmd) == "buffers" || std::string(cmd) == "golden" ? dir + "/o" : dir + "/o.exr";
    expectQuickRefusal(rsmref() + " " + cmd + " --resolution 100000x100000 -o " + q(out),
                       "--resolution: expected WxH with each in [1, 16384], got '100000x100000'");
  }
  std::ofstream(dir + "/setup.json") << R"({"camera": {"resolution": [100000, 100000]}})";
  expectQuickRefusal(rsmref() + " buffers --setup " + q(dir + "/setup.json") + " -o " + q(dir + "/o"),
                     "setup.json: 'camera.resolution[0]' must be an integer in [1, 16384], got 100000");
  // Within the per-axis caps, the memory estimate decides: 16384² camera pixels and RSM texels ≈ 110 GiB.
  expectQuickRefusal(
      rsmref() + " buffers --resolution 16384x16384 --rsm-size 16384 --max-memory 64G -o " + q(dir + "/o"),
      "buffers: needs about 110 GiB (camera 16384x16384 60 GiB, RSM 16384x16384 50 GiB, base 160 MiB), "
      "over the memory limit of 64 GiB (--max-memory 64G)");
  expectQuickRefusal(rsmref() + " reference --resolution 16384x16384 --max-memory 16G -o " + q(dir + "/o.exr"),
                     "reference: needs about 60.2 GiB");
  expectQuickRefusal(
      rsmref() + " estimate --resolution 16384x16384 --indirect-scale 1 --max-memory 16G -o " + q(dir + "/o.exr"),
      "estimate: needs about 80.2 GiB (camera 16384x16384 70 GiB, indirect buffer 10 GiB, base 160 MiB)");
  expectQuickRefusal(rsmref() + " golden --resolution 8192x8192 --max-memory 16G -o " + q(dir + "/g"),
                     "golden: needs about 27 GiB (camera 8192x8192 26.2 GiB, indirect buffer 640 MiB, base 160 MiB)");
  EXPECT_FALSE(fs::exists(dir + "/o")) << "nothing is written when refused";
}

TEST(CliHardening, MemoryLimitComesFromTheFlagTheEnvironmentOrTheRam) {
  const std::string dir = test::makeTempDir("hard");
  const std::string small = " buffers --rsm-size 32 --resolution 32x32 -o " + q(dir + "/b");
  // The default limit (3/4 of the RAM) lets a small render through; 100 MiB does not (the base alone is 160 MiB).
  const auto ok = test::runCommand(rsmref() + small);
  EXPECT_EQ(ok.exitCode, 0) << ok.err;
  EXPECT_TRUE(fs::exists(dir + "/b/gbuffer.exr"));
  expectQuickRefusal(rsmref() + small + " --max-memory 100M", "over the memory limit of 100 MiB (--max-memory 100M)");
  expectQuickRefusal("env RSMREF_MAX_MEMORY=100MiB " + rsmref() + small,
                     "over the memory limit of 100 MiB (RSMREF_MAX_MEMORY=100MiB)");
  // The flag wins over the environment.
  const auto flagWins = test::runCommand("env RSMREF_MAX_MEMORY=100M " + rsmref() + small + " --max-memory 2G");
  EXPECT_EQ(flagWins.exitCode, 0) << flagWins.err;
  expectQuickRefusal(rsmref() + small + " --max-memory 12Q", "--max-memory: expected a size such as 512M, 8G or 1.5T");
  expectQuickRefusal(rsmref() + small + " --max-memory 0", "--max-memory: expected a size");
  expectQuickRefusal("env RSMREF_MAX_MEMORY=lots " + rsmref() + small, "RSMREF_MAX_MEMORY: expected a size");
  // Readers too: a 32x32 dump of 7 channels needs 56 KiB of pixels to read.
  expectQuickRefusal(rsmref() + " compare " + q(dir + "/b/gbuffer.exr") + " " + q(dir + "/b/gbuffer.exr") + " -o " +
                         q(dir + "/c") + " --max-memory 16K",
                     "over the memory limit of 16 KiB (--max-memory 16K)");
}

// A copy of data/cornell-box and a setup file in a fresh folder.
struct Scene {
  std::string dir, gltf, bin, setup;
};
Scene sceneCopy() {
  Scene s;
  s.dir = test::makeTempDir("hard");
  fs::copy(test::dataDir() + "/cornell-box", s.dir + "/scene");
  s.gltf = s.dir + "/scene/cornell-box.gltf";
  s.bin = s.dir + "/scene/cornell-box.bin";
  s.setup = s.dir + "/setup.json";
  std::ofstream(s.setup) << R"({"camera": {"resolution": [16, 16]}})";
  return s;
}

// cmd must be refused as overwriting `input`, which must come out unchanged.
void expectInputKept(const std::string& cmd, const std::string& input, const std::string& command) {
  SCOPED_TRACE(cmd);
  const std::string before = slurp(input);
  ASSERT_FALSE(before.empty());
  const test::TimedResult t = timed(cmd);
  EXPECT_EQ(t.r.exitCode, 1) << t.r.err;
  EXPECT_NE(t.r.err.find("rsmref: " + command + ": "), std::string::npos) << t.r.err;
  EXPECT_NE(t.r.err.find("refusing to overwrite an input"), std::string::npos) << t.r.err;
  EXPECT_EQ(t.r.err.find('\n'), t.r.err.size() - 1) << "one line: " << t.r.err;
  EXPECT_EQ(slurp(input), before) << input << " was modified";
}

TEST(CliHardening, NoSubcommandWritesOverItsInputs) {
  const Scene s = sceneCopy();
  const std::string scene = q(s.gltf) + " --setup " + q(s.setup) + " --rsm-size 16";
  // buffers: gbuffer.exr is a hard link to the scene's buffer.
  fs::create_directories(s.dir + "/b");
  fs::create_hard_link(s.bin, s.dir + "/b/gbuffer.exr");
  expectInputKept(rsmref() + " buffers " + scene + " -o " + q(s.dir + "/b"), s.bin, "buffers");
  // estimate: the glTF itself, spelt another way.
  expectInputKept(rsmref() + " estimate " + scene + " -o " + q(s.dir + "/scene/../scene/./cornell-box.gltf"), s.gltf,
                  "estimate");
  // reference: -o is a symbolic link to the setup file; --checkpoint is the scene's buffer.
  fs::create_symlink(s.setup, s.dir + "/ref.exr");
  expectInputKept(rsmref() + " reference " + scene + " -o " + q(s.dir + "/ref.exr"), s.setup, "reference");
  expectInputKept(rsmref() + " reference " + scene + " --checkpoint " + q(s.bin) + " -o " + q(s.dir + "/r.exr"), s.bin,
                  "reference");
  // golden: its manifest.json is a hard link to the setup file.
  fs::create_directories(s.dir + "/g");
  fs::create_hard_link(s.setup, s.dir + "/g/manifest.json");
  expectInputKept(rsmref() + " golden " + scene + " -o " + q(s.dir + "/g"), s.setup, "golden");

  // Image inputs for merge, compare, validate and sweep: a small golden set.
  const auto g = test::runCommand(rsmref() + " golden " + scene + " -o " + q(s.dir + "/set"));
  ASSERT_EQ(g.exitCode, 0) << g.err;
  const std::string rsm = s.dir + "/set/rsm.exr";
  expectInputKept(rsmref() + " merge " + q(rsm) + " -o " + q(s.dir + "/set/./rsm.exr"), rsm, "merge");
  fs::create_directories(s.dir + "/c");
  fs::create_hard_link(rsm, s.dir + "/c/report.json");
  expectInputKept(rsmref() + " compare " + q(rsm) + " " + q(rsm) + " -o " + q(s.dir + "/c"), rsm, "compare");
  // validate: the output folder's validate.json is the thresholds file; or an error map is a port dump.
  fs::create_directories(s.dir + "/v");
  std::ofstream(s.dir + "/v/validate.json") << "{}";
  expectInputKept(rsmref() + " validate --port " + q(s.dir + "/set") + " --golden " + q(s.dir + "/set") +
                      " --thresholds " + q(s.dir + "/v/validate.json") + " -o " + q(s.dir + "/v"),
                  s.dir + "/v/validate.json", "validate");
  fs::create_hard_link(rsm, s.dir + "/v/rsm_flux.png");
  expectInputKept(
      rsmref() + " validate --port " + q(s.dir + "/set") + " --golden " + q(s.dir + "/set") + " -o " + q(s.dir + "/v"),
      rsm, "validate");
  // sweep: the reference sits where a run's EXR would go.
  fs::create_directories(s.dir + "/s/runs");
  fs::copy_file(s.dir + "/set/final.exr", s.dir + "/s/runs/run_0001.exr");
  expectInputKept(
      rsmref() + " sweep --reference " + q(s.dir + "/s/runs/run_0001.exr") + " --param seed=1,2 -o " + q(s.dir + "/s"),
      s.dir + "/s/runs/run_0001.exr", "sweep");
}

TEST(CliHardening, ValidateRefusesANanInAPortDumpNamingThePixel) {
  const std::string dir = test::makeTempDir("hard");
  const auto g = test::runCommand(rsmref() + " golden --rsm-size 16 --resolution 16x16 -o " + q(dir + "/golden"));
  ASSERT_EQ(g.exitCode, 0) << g.err;
  fs::copy(dir + "/golden", dir + "/port");
  Image gbuffer = readExr(dir + "/port/gbuffer.exr");
  gbuffer.at(5, 7, gbuffer.requireChannel("N.Y")) = std::numeric_limits<float>::quiet_NaN();
  writeExr(dir + "/port/gbuffer.exr", gbuffer);
  const auto v =
      test::runCommand(rsmref() + " validate --port " + q(dir + "/port") + " --golden " + q(dir + "/golden"));
  EXPECT_EQ(v.exitCode, 4) << v.out << v.err;
  EXPECT_EQ(v.err, "rsmref: " + dir +
                       "/port/gbuffer.exr: pixel (5, 7) channel 'N.Y' is NaN: a dump must hold finite "
                       "values only\n");
}

TEST(CliHardening, SigkillDuringTheOutputWriteLeavesTheOldOutputIntact) {
  // buffers at 1536² spends most of its time compressing gbuffer.exr (~110 MB of floats), so the write is a
  // window of a second or more; the temporary it writes (.gbuffer.tmp<pid>_<n>.exr) shows when it is open.
  const std::string dir = test::makeTempDir("hard");
  const std::string args = " buffers --rsm-size 16 --resolution 1536x1536 --threads 1 -o " + q(dir);
  const auto old = test::runCommand(rsmref() + args + " --yfov 30");
  ASSERT_EQ(old.exitCode, 0) << old.err;
  const std::string oldBytes = slurp(dir + "/gbuffer.exr");
  ASSERT_GT(oldBytes.size(), 1000000u);

  const std::string pidFile = dir + "/pid";
  // Built by appending: GCC 12 gives a false -Wrestrict for `"(" + std::string` chains.
  std::string background = "(";
  background += rsmref() + args + " --yfov 50 >/dev/null 2>&1 & echo $! > " + q(pidFile) + ")";
  ASSERT_EQ(std::system(background.c_str()), 0);
  pid_t pid = 0;
  for (int i = 0; i < 200 && pid == 0; ++i) {
    std::ifstream(pidFile) >> pid;
    if (pid == 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_GT(pid, 0);
  std::string tmp;
  uintmax_t tmpSize = 0;
  bool killed = false;
  for (int i = 0; i < 60000 && !killed && ::kill(pid, 0) == 0; ++i) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      const std::string name = e.path().filename().string();
      if (name.rfind(".gbuffer.tmp", 0) != 0) continue;
      tmpSize = fs::file_size(e.path(), ec);
      if (!ec && tmpSize > 4096) {  // past the header: pixels are being written
        tmp = e.path().string();
        killed = ::kill(pid, SIGKILL) == 0;
      }
    }
    if (!killed) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  for (int i = 0; i < 1000 && ::kill(pid, 0) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(killed) << "the write finished before it could be killed";
  std::printf("  killed with %ju bytes of %s written\n", tmpSize, tmp.c_str());
  EXPECT_EQ(slurp(dir + "/gbuffer.exr"), oldBytes) << "the old output was touched";
  const Image back = readExr(dir + "/gbuffer.exr");
  EXPECT_EQ(back.width, 1536);
  const auto params = nlohmann::json::parse(back.strings.at("rsmref:params"));
  EXPECT_NEAR(params["camera"]["yfov"].get<double>(), 30 * 3.14159265358979 / 180, 1e-6) << "the old run's file";
  EXPECT_TRUE(fs::exists(tmp)) << "the torn temporary stays beside it, under its own name";
}

}  // namespace
}  // namespace rsmref
