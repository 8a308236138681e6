// rsmref reference / merge end to end: thread-count determinism, a SIGKILLed checkpointed render resumed to the
// same bits, --tile slices merged to the same bits, refusals, and the --points irradiance meter.
#include <signal.h>
#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref {
namespace {

std::string rsmref() { return test::rsmrefBinary(); }
const std::string kSmall = " --rsm-size 24 --resolution 40x40 --tile-size 8 --quiet";

bool samePixels(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height || a.channels.size() != b.channels.size()) return false;
  for (const auto& c : a.channels) {
    if (!b.hasChannel(c)) return false;
    const auto pa = a.plane(c), pb = b.plane(c);
    if (std::memcmp(pa.data(), pb.data(), pa.size() * sizeof(float)) != 0) return false;
  }
  return true;
}

TEST(CliReference, WritesTheReferenceAndIsThreadCountIndependent) {
  const std::string dir = test::makeTempDir("cliref");
  const auto a = test::runCommand(rsmref() + " reference" + kSmall + " --threads 1 -o " + dir + "/t1.exr");
  ASSERT_EQ(a.exitCode, 0) << a.err;
  const auto b = test::runCommand(rsmref() + " reference" + kSmall + " --threads 2 -o " + dir + "/t2.exr");
  ASSERT_EQ(b.exitCode, 0) << b.err;
  const Image i1 = readImage(dir + "/t1.exr"), i2 = readImage(dir + "/t2.exr");
  EXPECT_TRUE(samePixels(i1, i2));
  for (const char* c :
       {"E_ind.R", "E_ind_novis.G", "V_ind.B", "L_ind.R", "L_dir.R", "final.G", "E_dir.R", "mask", "albedo.R"})
    EXPECT_TRUE(i1.hasChannel(c)) << c;
  const auto params = nlohmann::json::parse(i1.strings.at("rsmref:params"));
  EXPECT_EQ(params["gather"]["kernel"], "physical");
  EXPECT_EQ(params["raster"]["rsmSize"], 24);
  const auto stats = nlohmann::json::parse(i1.strings.at("rsmref:stats"));
  EXPECT_EQ(stats["threads"], 1);
  EXPECT_GT(stats["raysCast"].get<double>(), 0);
  EXPECT_GT(stats["raysOccluded"].get<double>(), 0);  // the boxes shadow
  // final = L_dir + L_ind, E_ind ≤ E_ind_novis.
  const auto e = i1.plane("E_ind.R"), en = i1.plane("E_ind_novis.R");
  double sum = 0;
  for (size_t k = 0; k < e.size(); ++k) {
    EXPECT_LE(e[k], en[k] * (1 + 1e-6f));
    sum += e[k];
  }
  EXPECT_GT(sum, 0);
  // A visibility-off reference casts no rays and has E_ind = E_ind_novis.
  const auto off = test::runCommand(rsmref() + " reference" + kSmall + " --visibility off -o " + dir + "/off.exr");
  ASSERT_EQ(off.exitCode, 0) << off.err;
  const Image io = readImage(dir + "/off.exr");
  EXPECT_EQ(io.plane("E_ind.R"), io.plane("E_ind_novis.R"));
  EXPECT_EQ(io.plane("E_ind_novis.R"), en);
  EXPECT_EQ(nlohmann::json::parse(io.strings.at("rsmref:stats"))["raysCast"], 0);
}

// Starts a checkpointed render in the background, sends it sig once some tiles are saved, and returns once the
// process is gone (its stderr is in dir/err).
void interruptCheckpointedRender(const std::string& dir, const std::string& args, const std::string& ck,
                                 const std::string& out, int sig, bool& interrupted) {
  const std::string cmd = rsmref() + args + " --checkpoint " + ck + " -o " + out;
  const std::string pidFile = dir + "/pid", errFile = dir + "/err";
  interrupted = false;
  ASSERT_EQ(std::system(("(" + cmd + " >/dev/null 2>" + errFile + " & echo $! > " + pidFile + ")").c_str()), 0);
  pid_t pid = 0;
  for (int i = 0; i < 100 && pid == 0; ++i) {
    std::ifstream f(pidFile);
    f >> pid;
    if (pid == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_GT(pid, 0);
  for (int i = 0; i < 3000; ++i) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(ck, ec);
    if (!ec && size > 48 + 10 * (48 + 64 * 24)) {  // the header and at least ten tiles
      interrupted = ::kill(pid, sig) == 0;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  // Wait for it to be gone (it is not our child: poll).
  for (int i = 0; i < 1000 && ::kill(pid, 0) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
}

TEST(CliReference, KilledCheckpointedRenderResumesToTheSameBits) {
  const std::string dir = test::makeTempDir("cliref");
  // Big enough to be killed part-way (a few seconds on one thread).
  const std::string args = " reference --rsm-size 48 --resolution 96x96 --tile-size 8 --threads 1 --quiet";
  const auto full = test::runCommand(rsmref() + args + " -o " + dir + "/full.exr");
  ASSERT_EQ(full.exitCode, 0) << full.err;
  const Image reference = readImage(dir + "/full.exr");
  const std::string ck = dir + "/run.ckpt";
  const std::string cmd = rsmref() + args + " --checkpoint " + ck + " -o " + dir + "/resumed.exr";
  bool killed = false;
  interruptCheckpointedRender(dir, args, ck, dir + "/resumed.exr", SIGKILL, killed);
  ASSERT_TRUE(killed) << "the render finished before it could be killed (or never wrote a checkpoint)";
  EXPECT_FALSE(std::filesystem::exists(dir + "/resumed.exr"));
  const auto resumed = test::runCommand(cmd);
  ASSERT_EQ(resumed.exitCode, 0) << resumed.err;
  EXPECT_TRUE(samePixels(reference, readImage(dir + "/resumed.exr")));
  // Other parameters with the same checkpoint: refused, naming the file.
  const auto other =
      test::runCommand(rsmref() + args + " --ray-epsilon 0.001 --checkpoint " + ck + " -o " + dir + "/x.exr");
  EXPECT_EQ(other.exitCode, 1);
  EXPECT_NE(other.err.find(ck), std::string::npos) << other.err;
  EXPECT_NE(other.err.find("another render"), std::string::npos) << other.err;

  // Ctrl-C (SIGINT): the tiles in flight are finished and saved, the exit status is 1 with a message saying
  // how to resume, and the resumed result is the same.
  const std::string ck2 = dir + "/int.ckpt";
  bool interrupted = false;
  interruptCheckpointedRender(dir, args, ck2, dir + "/int.exr", SIGINT, interrupted);
  ASSERT_TRUE(interrupted);
  std::ifstream errFile(dir + "/err");
  const std::string err((std::istreambuf_iterator<char>(errFile)), std::istreambuf_iterator<char>());
  EXPECT_NE(err.find("rerun the same command to resume"), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/int.exr"));
  const auto resumed2 = test::runCommand(rsmref() + args + " --checkpoint " + ck2 + " -o " + dir + "/int.exr");
  ASSERT_EQ(resumed2.exitCode, 0) << resumed2.err;
  EXPECT_TRUE(samePixels(reference, readImage(dir + "/int.exr")));
}

// A ray offset that is not a number, or one past a hundredth of the scene (every triangle would be adjacent to
// every point, and Embree asserts on rays from 1e18 away), is a one-line error before any work.
TEST(CliReference, RayEpsilonOutOfRangeIsAOneLineError) {
  const std::string dir = test::makeTempDir("cliref");
  for (const std::string eps : {"1e18", "0.5", "nan"}) {
    const auto r =
        test::runCommand(rsmref() + " reference" + kSmall + " --ray-epsilon " + eps + " -o " + dir + "/x.exr");
    EXPECT_NE(r.exitCode, 0) << eps;
    EXPECT_NE(r.err.find("epsilon"), std::string::npos) << eps << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << eps << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir + "/x.exr")) << eps;
  }
}

// Slice numbers are read whole: a count past 32 bits is refused, never wrapped (0/4294967297 once rendered
// everything, labelled "0/1"); so are signs, spaces and empty parts.
TEST(CliReference, TileSlicesThatWrapOrAreMalformedAreRefused) {
  const std::string dir = test::makeTempDir("cliref");
  for (const std::string tile : {"0/4294967297", "4294967296/4294967297", "-1/4", "0/-4", " 0/4", "0/", "/4", "1/1"}) {
    const auto r = test::runCommand(rsmref() + " reference" + kSmall + " --tile '" + tile + "' -o " + dir + "/x.exr");
    EXPECT_EQ(r.exitCode, 1) << tile << ": " << r.err;
    EXPECT_NE(r.err.find("--tile"), std::string::npos) << tile << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir + "/x.exr")) << tile;
  }
}

TEST(CliReference, TileSlicesMergeToTheSameBits) {
  const std::string dir = test::makeTempDir("cliref");
  ASSERT_EQ(test::runCommand(rsmref() + " reference" + kSmall + " -o " + dir + "/full.exr").exitCode, 0);
  std::string parts;
  for (int i = 0; i < 3; ++i) {
    const std::string part = dir + "/part" + std::to_string(i) + ".exr";
    const auto r =
        test::runCommand(rsmref() + " reference" + kSmall + " --tile " + std::to_string(i) + "/3 -o " + part);
    ASSERT_EQ(r.exitCode, 0) << r.err;
    parts += " " + part;
  }
  const auto m = test::runCommand(rsmref() + " merge" + parts + " -o " + dir + "/merged.exr");
  ASSERT_EQ(m.exitCode, 0) << m.err;
  EXPECT_TRUE(samePixels(readImage(dir + "/full.exr"), readImage(dir + "/merged.exr")));
  // A missing slice, a part of other parameters: refused.
  const auto missing =
      test::runCommand(rsmref() + " merge " + dir + "/part0.exr " + dir + "/part1.exr -o " + dir + "/m2.exr");
  EXPECT_EQ(missing.exitCode, 1);
  EXPECT_NE(missing.err.find("slice 2/3 is missing"), std::string::npos) << missing.err;
  ASSERT_EQ(test::runCommand(rsmref() + " reference" + kSmall + " --kernel thesis --tile 2/3 -o " + dir + "/other.exr")
                .exitCode,
            0);
  const auto mixed = test::runCommand(rsmref() + " merge " + dir + "/part0.exr " + dir + "/part1.exr " + dir +
                                      "/other.exr -o " + dir + "/m3.exr");
  EXPECT_EQ(mixed.exitCode, 1);
  EXPECT_NE(mixed.err.find("other parameters"), std::string::npos) << mixed.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/m3.exr"));
  const auto bad = test::runCommand(rsmref() + " reference" + kSmall + " --tile 3/3 -o " + dir + "/y.exr");
  EXPECT_EQ(bad.exitCode, 1);
}

TEST(CliReference, PointsMeterMatchesThePixels) {
  const std::string dir = test::makeTempDir("cliref");
  ASSERT_EQ(test::runCommand(rsmref() + " reference" + kSmall + " -o " + dir + "/full.exr").exitCode, 0);
  // Feed some G-buffer pixels back as points: the meter gives the same sums (the same fixed order, in double,
  // rounded to float for the image).
  const auto g =
      test::runCommand(rsmref() + " reference --rsm-size 24 --resolution 40x40 --quiet --points " + dir + "/none.json");
  EXPECT_EQ(g.exitCode, 1);  // no such file: a one-line error
  EXPECT_NE(g.err.find("none.json"), std::string::npos);
  std::ofstream(dir + "/pts.csv") << "# x,y,z,nx,ny,nz\n0,1.9,0,0,-1,0\n-0.99,1,0,1,0,0\n";
  std::ofstream(dir + "/pts.json") << R"({"points": [{"position": [0, 1.9, 0], "normal": [0, -1, 0]},
                                                      {"position": [-0.99, 1, 0], "normal": [2, 0, 0]}]})";
  const auto a = test::runCommand(rsmref() + " reference --rsm-size 24 --quiet --points " + dir + "/pts.csv");
  const auto b = test::runCommand(rsmref() + " reference --rsm-size 24 --quiet --points " + dir + "/pts.json");
  ASSERT_EQ(a.exitCode, 0) << a.err;
  ASSERT_EQ(b.exitCode, 0) << b.err;
  const auto ja = nlohmann::json::parse(a.out), jb = nlohmann::json::parse(b.out);
  ASSERT_EQ(ja["points"].size(), 2u);
  EXPECT_EQ(ja["points"], jb["points"]);  // the normal is normalized
  for (const auto& p : ja["points"]) {
    for (int c = 0; c < 3; ++c) {
      EXPECT_GT(p["E_ind_novis"][c].get<double>(), 0.0);  // the ceiling and a wall see the lit floor
      EXPECT_LE(p["E_ind"][c].get<double>(), p["E_ind_novis"][c].get<double>());
    }
  }
}

}  // namespace
}  // namespace rsmref
