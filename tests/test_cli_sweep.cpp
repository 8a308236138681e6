// rsmref sweep runs each grid point in process, through `rsmref estimate`'s own parser and pipeline (issue 19):
// it works with PATH empty and its executable deleted while it runs (a sweep that started child rsmref
// processes, through std::system or otherwise, would fail there), each run's EXR holds the same pixels as the
// `rsmref estimate` command recorded for it, and a run the estimate command refuses fails the sweep with the
// command's own message in the run's log.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/contract/params.h"
#include "common/core/image.h"
#include "tests/support.h"

extern char** environ;

using namespace rsmref;
using test::shellQuote;

namespace {

namespace fs = std::filesystem;

const std::string kSize = " --resolution 24x24 --rsm-size 32";

std::string makeReference(const std::string& dir) {
  const auto r =
      test::runCommand(test::rsmrefBinary() + " reference" + kSize + " -q -o " + shellQuote(dir + "/ref.exr"));
  EXPECT_EQ(r.exitCode, 0) << r.err;
  return dir + "/ref.exr";
}

// Runs argv with PATH empty and stdout/stderr to files in dir; once the process runs the executable, the
// executable is deleted. Returns the exit status (-1 where it could not be started).
int runThenDeleteExecutable(const std::vector<std::string>& argv, const std::string& dir) {
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, (dir + "/out.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&files, 2, (dir + "/err.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  char path[] = "PATH=";
  char* env[] = {path, nullptr};
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, argv[0].c_str(), &files, nullptr, args.data(), env);
  posix_spawn_file_actions_destroy(&files);
  if (spawned != 0) return -1;
  // posix_spawn may return before the child has executed the file: wait until /proc shows it running it.
  const std::string exe = "/proc/" + std::to_string(pid) + "/exe";
  for (int i = 0; i < 2000; ++i) {
    std::error_code ec;
    if (fs::read_symlink(exe, ec) == fs::path(argv[0])) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  fs::remove(argv[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace

TEST(CliSweep, RunsInProcessWithPathEmptyAndItsExecutableDeleted) {
  const std::string dir = test::makeTempDir("cli-sweep-inproc");
  const std::string ref = makeReference(dir);
  const std::string copy = dir + "/rsmref-copy";
  fs::copy_file(test::rsmrefBinary(), copy);
  fs::permissions(copy, fs::perms::owner_all);
  const int status = runThenDeleteExecutable(
      {copy, "sweep", "--reference", ref, "--param", "slots=1,5", "--estimate-args", kSize, "-o", dir + "/sweep"}, dir);
  EXPECT_FALSE(fs::exists(copy));
  ASSERT_EQ(status, 0) << test::readFileBytes(dir + "/err.txt");
  const auto j = nlohmann::json::parse(test::readFileBytes(dir + "/sweep/sweep.json"));
  ASSERT_EQ(j["runs"].size(), 2u);
  for (int i = 0; i < 2; ++i) {
    const std::string log = test::readFileBytes(dir + "/sweep/runs/run_000" + std::to_string(i) + ".log");
    EXPECT_NE(log.find(": mlb estimate of "), std::string::npos) << log;
    EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;
    EXPECT_TRUE(j["runs"][i]["metrics"]["rmse"].is_number());
  }
}

// Reruns a sweep run's recorded command as its own process into dir/direct<i>.exr and checks that its image has
// exactly the pixels (every channel, every bit) and the parameters of the run's; returns the run's image.
Image expectRunIsItsCommand(const nlohmann::json& run, const std::string& dir, size_t i) {
  const std::string direct = dir + "/direct" + std::to_string(i) + ".exr";
  std::string command = run["command"].get<std::string>();
  command = command.substr(0, command.rfind(" -o ")) + " -o " + shellQuote(direct);
  const auto r = test::runCommand(command);
  EXPECT_EQ(r.exitCode, 0) << command << ": " << r.err;
  const Image a = readImage(run["file"].get<std::string>());
  if (r.exitCode != 0) return a;
  const Image b = readImage(direct);
  EXPECT_EQ(a.channels, b.channels);
  EXPECT_EQ(a.pixels.size(), b.pixels.size());
  if (a.pixels.size() == b.pixels.size()) {
    EXPECT_EQ(0, std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(float))) << command;
  }
  EXPECT_EQ(a.strings.at("rsmref:params"), b.strings.at("rsmref:params"));
  return a;
}

// Each run's EXR has exactly the pixels (every channel, every bit) of the estimate command the sweep records for
// it, run as its own process.
TEST(CliSweep, EachRunIsTheEstimateCommandItRecords) {
  const std::string dir = test::makeTempDir("cli-sweep-same");
  const std::string ref = makeReference(dir);
  auto r = test::runCommand(test::rsmrefBinary() + " sweep --reference " + shellQuote(ref) +
                            " --param method=radial,mlb --param slots=3" + " --estimate-args " +
                            shellQuote(kSize + " --seed 7") + " -o " + shellQuote(dir + "/sweep"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = nlohmann::json::parse(test::readFileBytes(dir + "/sweep/sweep.json"));
  ASSERT_EQ(j["runs"].size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const Image a = expectRunIsItsCommand(j["runs"][i], dir, i);
    if (::testing::Test::HasFailure()) return;
  }
}

// A run that `rsmref estimate` refuses stops the sweep naming the run's log, which holds the one line the
// command prints for it.
TEST(CliSweep, ARefusedRunFailsWithTheCommandsMessageInItsLog) {
  const std::string dir = test::makeTempDir("cli-sweep-refused");
  const std::string ref = makeReference(dir);
  const std::string args = kSize + " --no-such-flag";
  const auto r =
      test::runCommand(test::rsmrefBinary() + " sweep --reference " + shellQuote(ref) +
                       " --param slots=2 --estimate-args " + shellQuote(args) + " -o " + shellQuote(dir + "/sweep"));
  EXPECT_EQ(r.exitCode, 1);
  const std::string log = dir + "/sweep/runs/run_0000.log";
  EXPECT_NE(r.err.find("estimate failed for slots=2 (its output: " + log + ")"), std::string::npos) << r.err;
  const auto direct =
      test::runCommand(test::rsmrefBinary() + " estimate" + args + " --slots 2 -o " + shellQuote(dir + "/direct.exr"));
  EXPECT_NE(direct.exitCode, 0);
  EXPECT_NE(direct.err.find("--no-such-flag"), std::string::npos) << direct.err;
  EXPECT_EQ(test::readFileBytes(log), direct.err);
}

// Several lights (issue 20): the sweep's in-process estimate sums every light of data/several-lights (two spots and
// the point light 'bulb') as `rsmref estimate` does, bit for bit, with the light set in each run's parameters; a
// method that cannot sample the point light fails the run with the command's message naming it and --light. The
// reference is a many-sample rsm estimate of the same lights: the comparison needs an image of the same scene and
// camera, and this keeps the test on the estimate command alone.
TEST(CliSweep, RunsWithSeveralLightsAsTheEstimateCommandDoes) {
  const std::string dir = test::makeTempDir("cli-sweep-lights");
  const std::string scene = shellQuote(test::dataDir() + "/several-lights");
  const std::string ref = dir + "/ref.exr";
  auto r = test::runCommand(test::rsmrefBinary() + " estimate " + scene + kSize +
                            " --method rsm --rsm-samples 2000 -o " + shellQuote(ref));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::runCommand(test::rsmrefBinary() + " sweep " + scene + " --reference " + shellQuote(ref) +
                       " --param rsm-samples=50,200 --estimate-args " + shellQuote(kSize + " --method rsm") + " -o " +
                       shellQuote(dir + "/sweep"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = nlohmann::json::parse(test::readFileBytes(dir + "/sweep/sweep.json"));
  ASSERT_EQ(j["runs"].size(), 2u);
  std::vector<double> rmse;
  for (size_t i = 0; i < 2; ++i) {
    const Image a = expectRunIsItsCommand(j["runs"][i], dir, i);
    if (::testing::Test::HasFailure()) return;
    const auto params = nlohmann::json::parse(a.strings.at("rsmref:params"));
    ASSERT_EQ(params.at("lights").size(), 3u);
    EXPECT_EQ(params["lights"][2]["name"], "bulb");
    rmse.push_back(j["runs"][i]["metrics"]["rmse"].get<double>());
  }
  EXPECT_GT(rmse[0], rmse[1]) << "more samples, closer to the many-sample estimate";
  r = test::runCommand(test::rsmrefBinary() + " sweep " + scene + " --reference " + shellQuote(ref) +
                       " --param method=mlb --estimate-args " + shellQuote(kSize) + " -o " +
                       shellQuote(dir + "/sweep-mlb"));
  EXPECT_EQ(r.exitCode, 1);
  const std::string log = test::readFileBytes(dir + "/sweep-mlb/runs/run_0000.log");
  EXPECT_NE(log.find("'bulb'"), std::string::npos) << log;
  EXPECT_NE(log.find("--light"), std::string::npos) << log;
}

// The sweepable parameters are the schema's (issue 33): a grid point sets its value by the parameter's name, typed
// and checked by the schema, and each run is still the estimate command it records, bit for bit. The schema's
// blur depth tolerance (no sweep listed it by hand) is varied by its schema name.
TEST(CliSweep, SchemaParametersAreSweepableByName) {
  const auto help = test::runCommand(test::rsmrefBinary() + " sweep --help");
  ASSERT_EQ(help.exitCode, 0);
  for (const ParamSpec& spec : pipelineParams()) {
    if (!spec.flag.empty() && spec.flag.rfind("no-", 0) != 0) {
      EXPECT_NE(help.out.find(spec.flag), std::string::npos) << spec.flag;
    }
  }
  const std::string dir = test::makeTempDir("cli-sweep-schema");
  const std::string ref = makeReference(dir);
  auto r = test::runCommand(test::rsmrefBinary() + " sweep --reference " + shellQuote(ref) +
                            " --param blurDepthTolerance=0.01,0.5 --estimate-args " + shellQuote(kSize) + " -o " +
                            shellQuote(dir + "/sweep"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto j = nlohmann::json::parse(test::readFileBytes(dir + "/sweep/sweep.json"));
  ASSERT_EQ(j["runs"].size(), 2u);
  std::vector<std::string> planes;
  for (size_t i = 0; i < 2; ++i) {
    const Image a = expectRunIsItsCommand(j["runs"][i], dir, i);
    if (::testing::Test::HasFailure()) return;
    const auto params = nlohmann::json::parse(a.strings.at("rsmref:params"));
    EXPECT_FLOAT_EQ(params.at("blurDepthTolerance").get<float>(), i == 0 ? 0.01f : 0.5f);
    const std::vector<float> e = a.plane("E_ind.R");
    planes.emplace_back(reinterpret_cast<const char*>(e.data()), e.size() * sizeof(float));
  }
  EXPECT_NE(planes[0], planes[1]) << "the tolerance reaches the blur";
  // A value out of the schema's range fails the run with the parameter's flag and range in its log.
  r = test::runCommand(test::rsmrefBinary() + " sweep --reference " + shellQuote(ref) +
                       " --param blur-depth-tolerance=-1 --estimate-args " + shellQuote(kSize) + " -o " +
                       shellQuote(dir + "/bad"));
  EXPECT_EQ(r.exitCode, 1);
  const std::string log = test::readFileBytes(dir + "/bad/runs/run_0000.log");
  EXPECT_NE(log.find("--blur-depth-tolerance"), std::string::npos) << log;
  EXPECT_NE(log.find("must be a finite number > 0"), std::string::npos) << log;
}

// --repeats N (issue 37): each run's estimate is timed N times; sweep.json keeps the N times and their median,
// sweep.html plots error vs time with a bar from the fastest to the slowest repeat per run and says whether the
// spread is smaller than the differences. Without repeats the page plots no time (one timing shows no spread).
TEST(CliSweep, RepeatsGiveTimesWithTheirSpread) {
  const std::string dir = test::makeTempDir("cli-sweep-repeats");
  const std::string ref = makeReference(dir);
  auto sweep = [&](const std::string& out, const std::string& extra) {
    const auto r = test::runCommand(test::rsmrefBinary() + " sweep --reference " + shellQuote(ref) +
                                    " --param method=rsm,mlb --estimate-args " + shellQuote(kSize) + extra + " -o " +
                                    shellQuote(dir + "/" + out));
    EXPECT_EQ(r.exitCode, 0) << r.err;
    return test::readFileBytes(dir + "/" + out + "/sweep.html");
  };
  const std::string plain = sweep("once", "");
  EXPECT_NE(plain.find("No time plot"), std::string::npos);
  EXPECT_EQ(plain.find("RMSE vs estimate time"), std::string::npos);

  const std::string html = sweep("thrice", " --repeats 3");
  const nlohmann::json js = nlohmann::json::parse(test::readFileBytes(dir + "/thrice/sweep.json"));
  ASSERT_EQ(js.at("runs").size(), 2u);
  for (const auto& run : js.at("runs")) {
    std::vector<double> t = run.at("secondsRepeats").get<std::vector<double>>();
    ASSERT_EQ(t.size(), 3u);
    for (double s : t) EXPECT_GT(s, 0.0);
    std::sort(t.begin(), t.end());
    EXPECT_EQ(run.at("secondsMedian").get<double>(), t[1]);
  }
  EXPECT_NE(html.find("RMSE vs estimate time"), std::string::npos);
  size_t bars = 0;
  for (size_t at = 0; (at = html.find("class=\"errorbar\"", at)) != std::string::npos; ++at) ++bars;
  EXPECT_EQ(bars, 2u);
  EXPECT_NE(html.find("The largest spread of one run's 3 repeats"), std::string::npos);
  for (const auto& e : fs::directory_iterator(dir + "/thrice/runs"))  // the repeats' scratch files are gone
    EXPECT_EQ(e.path().string().find(".repeat."), std::string::npos) << e.path();
  EXPECT_NE(test::runCommand(test::rsmrefBinary() + " sweep --reference " + shellQuote(ref) +
                             " --param method=rsm --repeats 0 -o " + shellQuote(dir + "/zero"))
                .exitCode,
            0);
}
