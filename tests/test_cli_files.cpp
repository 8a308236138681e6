// The file layer end to end (issue 17, second round; docs/hardening.md): a full disk leaves compare's old outputs
// as they were; an output into a missing, unusable or read-only folder is refused before the work starts; devices,
// FIFOs and huge files as text inputs fail at once; messages say what a path is and which unit an option takes;
// a resume says what a damaged checkpoint record cost; stale temporaries of killed runs are removed.
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
constexpr auto q = &test::shellQuote;
std::string rsmref() { return q(test::rsmrefBinary()); }

// This file's commands run under a 120 s kill timeout (tests/support.h: runTimed, expectQuickRefusal).
test::TimedResult timed(const std::string& cmd) { return test::runTimed(cmd, 120); }
void expectQuickRefusal(const std::string& cmd, const std::string& needle, double maxMs = 3000) {
  test::expectQuickRefusal(cmd, needle, maxMs, 120);
}

std::map<std::string, std::string> folderBytes(const std::string& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::directory_iterator(dir))
    m[e.path().filename().string()] = test::readFileBytes(e.path().string());
  return m;
}

void writeNoiseExr(const std::string& path, unsigned seed) {
  Image img(64, 64, {"R", "G", "B"});
  std::mt19937 rng(seed);
  for (float& v : img.pixels) v = std::uniform_real_distribution<float>(0, 1)(rng);
  writeExr(path, img);
}

// The issue's case 2: a second compare into the same folder on a full disk replaced diff_signed.png with 0 bytes
// and error_abs.png with a torn file. A file size limit of 4 KiB (`ulimit -f 8`, SIGXFSZ ignored) makes every write
// past it fail as a full disk would.
TEST(CliFiles, CompareOnAFullDiskKeepsTheOldOutputs) {
  const std::string dir = test::makeTempDir("clifiles");
  writeNoiseExr(dir + "/a.exr", 1);
  writeNoiseExr(dir + "/b.exr", 2);
  writeNoiseExr(dir + "/c.exr", 3);
  const auto first =
      test::runCommand(rsmref() + " compare " + q(dir + "/a.exr") + " " + q(dir + "/b.exr") + " -o " + q(dir + "/out"));
  ASSERT_EQ(first.exitCode, 0) << first.err;
  const auto before = folderBytes(dir + "/out");
  ASSERT_GE(before.count("diff_signed.png"), 1u);
  const auto full = test::runCommand("ulimit -f 8; trap '' XFSZ; exec " + rsmref() + " compare " + q(dir + "/c.exr") +
                                     " " + q(dir + "/b.exr") + " -o " + q(dir + "/out"));
  EXPECT_NE(full.exitCode, 0);
  EXPECT_NE(full.err.find("cannot write"), std::string::npos) << full.err;
  EXPECT_NE(full.err.find("File too large"), std::string::npos) << full.err;
  EXPECT_EQ(full.err.find('\n'), full.err.size() - 1) << full.err;
  const auto after = folderBytes(dir + "/out");
  EXPECT_EQ(after.size(), before.size()) << "no temporary is left behind";
  for (const auto& [name, bytes] : before) {
    ASSERT_TRUE(after.count(name)) << name;
    EXPECT_EQ(after.at(name).size(), bytes.size()) << name << " was replaced";
    EXPECT_TRUE(after.at(name) == bytes) << name << " was replaced";
  }
}

// The issue's case 10: such a command ran to the end and then failed on the write.
TEST(CliFiles, OutputsInMissingOrUnusableFoldersAreRefusedBeforeWork) {
  const std::string dir = test::makeTempDir("clifiles");
  std::ofstream(dir + "/file") << "x";
  fs::create_directories(dir + "/folder");
  const std::string missing = dir + "/missing", file = dir + "/file";
  // reference at its default size takes minutes here: a refusal within seconds is one before the work.
  expectQuickRefusal(rsmref() + " reference -o " + q(missing + "/r.exr"),
                     "reference: the folder '" + missing + "' of the output '" + missing + "/r.exr' does not exist");
  expectQuickRefusal(rsmref() + " reference --checkpoint " + q(missing + "/r.ckpt") + " -o " + q(dir + "/r.exr"),
                     "the folder '" + missing + "'");
  expectQuickRefusal(rsmref() + " estimate -o " + q(missing + "/e.exr"), "estimate: the folder '" + missing + "'");
  expectQuickRefusal(rsmref() + " estimate -o " + q(dir + "/folder"),
                     "estimate: the output '" + dir + "/folder' is a folder; give a file name");
  expectQuickRefusal(rsmref() + " buffers -o " + q(file + "/b"),
                     "buffers: the output folder '" + file + "/b' cannot be made: '" + file + "' is a file");
  expectQuickRefusal(rsmref() + " golden -o " + q(file + "/g"), "golden: the output folder");
  writeNoiseExr(dir + "/a.exr", 1);
  expectQuickRefusal(rsmref() + " compare " + q(dir + "/a.exr") + " " + q(dir + "/a.exr") + " -o " + q(file),
                     "compare: the output folder '" + file + "' cannot be made: '" + file + "' is a file");
  expectQuickRefusal(rsmref() + " merge " + q(dir + "/a.exr") + " -o " + q(missing + "/m.exr"),
                     "merge: the folder '" + missing + "'");
  expectQuickRefusal(rsmref() + " sweep --reference " + q(dir + "/a.exr") + " --param seed=1,2 -o " + q(file + "/s"),
                     "sweep: the output folder");
  expectQuickRefusal(rsmref() + " validate --port " + q(dir) + " --golden " + q(dir) + " -o " + q(file + "/v"),
                     "validate: the output folder");
}

TEST(CliFiles, DevicesFifosAndHugeTextInputsFailAtOnce) {
  const std::string dir = test::makeTempDir("clifiles");
  for (const char* dev : {"/dev/zero", "/dev/urandom"})
    expectQuickRefusal(rsmref() + " estimate --setup " + dev + " -o " + q(dir + "/e.exr"),
                       std::string(dev) + ": is a character device, not a setup file");
  const std::string fifo = dir + "/fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  expectQuickRefusal(rsmref() + " estimate --setup " + q(fifo) + " -o " + q(dir + "/e.exr"),
                     "is a FIFO (named pipe), not a setup file");
  expectQuickRefusal(rsmref() + " reference --points /dev/zero", "/dev/zero: is a character device, not a points file");
  expectQuickRefusal(rsmref() + " estimate --setup " + q(dir) + " -o " + q(dir + "/e.exr"),
                     "is a folder, not a setup file");

  const auto g = test::runCommand(rsmref() + " golden --rsm-size 16 --resolution 16x16 -o " + q(dir + "/golden"));
  ASSERT_EQ(g.exitCode, 0) << g.err;
  const std::string validate = rsmref() + " validate --port " + q(dir + "/golden") + " --golden " + q(dir + "/golden") +
                               " -o " + q(dir + "/v") + " --thresholds ";
  expectQuickRefusal(validate + "/dev/zero", "/dev/zero: is a character device, not a thresholds file");
  {
    std::ofstream big(dir + "/big.json");
    big << "{\"x\": [";
    for (int i = 0; i < 25'000'000; ++i) big << "0,";
    big << "0]}";
  }
  expectQuickRefusal(validate + q(dir + "/big.json"), "is 50.0 MB, over the 1 MiB limit for a thresholds file");
}

TEST(CliFiles, MessagesSayWhatAPathIsAndWhichUnitAnOptionTakes) {
  const std::string dir = test::makeTempDir("clifiles");
  writeNoiseExr(dir + "/a.exr", 1);
  fs::create_directories(dir + "/folder");
  const auto c =
      test::runCommand(rsmref() + " compare " + q(dir + "/folder") + " " + q(dir + "/a.exr") + " -o " + q(dir + "/c"));
  EXPECT_EQ(c.exitCode, 4);
  EXPECT_NE(c.err.find(dir + "/folder: is a folder"), std::string::npos) << c.err;
  expectQuickRefusal(rsmref() + " estimate --yfov 179.9 -o " + q(dir + "/e.exr"),
                     "camera yfov 179.9 degrees is not in (0, 179] degrees");
  for (const char* v : {"inf", "2", "-1"}) {
    const test::TimedResult t = timed(rsmref() + " estimate --indirect-scale " + v + " -o " + q(dir + "/e.exr"));
    EXPECT_NE(t.r.exitCode, 0);
    EXPECT_NE(t.r.err.find("--indirect-scale"), std::string::npos) << t.r.err;
    EXPECT_EQ(t.r.err.find("EiB"), std::string::npos) << t.r.err;
  }
}

// The issue's case 15: a resume that threw away 47 valid tiles after a damaged record said "a torn record dropped".
TEST(CliFiles, AResumeSaysWhatADamagedRecordCost) {
  const std::string dir = test::makeTempDir("clifiles");
  const std::string args = " reference --rsm-size 16 --resolution 32x32 --tile-size 8 --threads 1";
  const std::string ck = dir + "/r.ckpt";
  const auto full =
      test::runCommand(rsmref() + args + " --quiet --checkpoint " + q(ck) + " -o " + q(dir + "/full.exr"));
  ASSERT_EQ(full.exitCode, 0) << full.err;
  ASSERT_TRUE(fs::exists(ck));
  const uint64_t size = fs::file_size(ck);
  const uint64_t record = 48 + 64 * 24 + 8;  // 16 tiles of 8x8
  ASSERT_EQ(size, 48 + 16 * record);
  {
    // One byte of the third record's pixels: records 0 and 1 stay, 13 whole ones follow the damaged one.
    std::fstream f(ck, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(48 + 2 * record + 100));
    f.put('\x7f');
  }
  const auto resumed = test::runCommand(rsmref() + args + " --checkpoint " + q(ck) + " -o " + q(dir + "/resumed.exr"));
  ASSERT_EQ(resumed.exitCode, 0) << resumed.err;
  const std::string expected = "(2 tiles done; a damaged or torn record at byte " + std::to_string(48 + 2 * record) +
                               " dropped with the " + std::to_string(14 * record) +
                               " bytes from there on, which held 13 more whole tiles after it: rendered again)";
  EXPECT_NE(resumed.err.find(expected), std::string::npos) << resumed.err;
  EXPECT_EQ(test::readFileBytes(dir + "/resumed.exr").size() > 0, true);
  EXPECT_EQ(readImage(dir + "/resumed.exr").pixels, readImage(dir + "/full.exr").pixels);
}

TEST(CliFiles, StaleTemporariesOfKilledRunsAreRemovedByTheNextWrite) {
  const std::string dir = test::makeTempDir("clifiles");
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ::waitpid(child, nullptr, 0);
  const std::string stale = dir + "/.e.tmp" + std::to_string(child) + "_0.exr";
  const std::string other = dir + "/.notours.tmp" + std::to_string(child) + "_0.exr";
  for (const auto& p : {stale, other}) {
    std::ofstream(p) << "torn";
    fs::last_write_time(p, fs::last_write_time(p) - std::chrono::minutes(10));
  }
  const auto e = test::runCommand(rsmref() + " estimate --rsm-size 16 --resolution 16x16 -o " + q(dir + "/e.exr"));
  ASSERT_EQ(e.exitCode, 0) << e.err;
  EXPECT_FALSE(fs::exists(stale)) << "a temporary of e.exr whose writer is gone";
  EXPECT_TRUE(fs::exists(other)) << "another output's temporary is not ours to remove";
}

// Output on standard output is checked as well: info into a full device was exit 0 with nothing written.
TEST(CliFiles, AFullStandardOutputIsAnError) {
  const auto r = test::runCommand("(" + rsmref() + " info > /dev/full)");  // the harness redirects stdout after
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_EQ(r.err, "rsmref: cannot write to standard output\n");
}

}  // namespace
}  // namespace rsmref
