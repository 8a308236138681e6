#include "tests/support.h"

#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <vector>

#include "common/core/error.h"
#include "common/core/image.h"

namespace rsmref::test {

namespace fs = std::filesystem;

std::string dataDir() { return std::string(RSMREF_SOURCE_DIR) + "/data"; }

std::string sharedDir() {
  if (const char* env = std::getenv("RSMREF_SHARED_DIR")) return fs::is_directory(env) ? env : "";
  const fs::path p = fs::path(RSMREF_SOURCE_DIR).parent_path() / "shared";
  return fs::is_directory(p / "scenes") ? p.string() : "";
}

namespace {
struct TempDirs {
  std::mutex mutex;
  std::vector<fs::path> dirs;
  ~TempDirs() {
    if (std::getenv("RSMREF_KEEP_TEST_OUTPUT")) return;
    std::error_code ec;
    for (const auto& d : dirs) fs::remove_all(d, ec);
  }
};
TempDirs& tempDirs() {
  static TempDirs t;
  return t;
}
}  // namespace

std::string makeTempDir(const std::string& tag) {
  std::string tmpl = (fs::temp_directory_path() / ("rsmref-" + tag + "-XXXXXX")).string();
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  if (!mkdtemp(buf.data())) return {};
  std::lock_guard<std::mutex> lock(tempDirs().mutex);
  tempDirs().dirs.emplace_back(buf.data());
  return buf.data();
}

std::string rsmrefBinary() { return RSMREF_BINARY; }

CommandResult runCommand(const std::string& commandLine) {
  const std::string dir = makeTempDir("cmd");
  const std::string outPath = dir + "/stdout", errPath = dir + "/stderr";
  const std::string full = commandLine + " >" + outPath + " 2>" + errPath + " </dev/null";
  const int status = std::system(full.c_str());
  CommandResult r;
  if (status == -1)
    r.exitCode = -1;
  else if (WIFEXITED(status))
    r.exitCode = WEXITSTATUS(status);
  else if (WIFSIGNALED(status))
    r.exitCode = 128 + WTERMSIG(status);
  r.out = readFileBytes(outPath);
  r.err = readFileBytes(errPath);
  return r;
}

std::string readFileBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

namespace {
double childrenCpuMs() {
  rusage u{};
  getrusage(RUSAGE_CHILDREN, &u);
  const auto ms = [](const timeval& t) { return t.tv_sec * 1e3 + t.tv_usec * 1e-3; };
  return ms(u.ru_utime) + ms(u.ru_stime);
}
}  // namespace

TimedResult runTimed(const std::string& commandLine, int timeoutSeconds) {
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = childrenCpuMs();
  TimedResult t{runCommand("timeout " + std::to_string(timeoutSeconds) + " " + commandLine), 0, 0};
  t.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  t.cpuMs = childrenCpuMs() - cpu0;
  return t;
}

void expectQuickRefusal(const std::string& commandLine, const std::string& needle, double maxMs, int timeoutSeconds) {
  SCOPED_TRACE(commandLine);
  const TimedResult t = runTimed(commandLine, timeoutSeconds);
  EXPECT_NE(t.r.exitCode, 0);
  EXPECT_LT(t.r.exitCode, 124) << "crashed, hung or killed: " << t.r.err;
  EXPECT_NE(t.r.err.find(needle), std::string::npos) << t.r.err;
  EXPECT_EQ(t.r.err.find('\n'), t.r.err.size() - 1) << "one line: " << t.r.err;
  EXPECT_LT(t.cpuMs, maxMs) << t.r.err;
  std::printf("  refused in %.0f ms CPU (%.0f ms wall): %s", t.cpuMs, t.ms, t.r.err.c_str());
}

void expectRefusal(const std::string& commandLine, const std::vector<std::string>& needles) {
  SCOPED_TRACE(commandLine);
  const CommandResult r = runCommand(commandLine);
  EXPECT_NE(r.exitCode, 0);
  EXPECT_LT(r.exitCode, 128);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  for (const std::string& n : needles) EXPECT_NE(r.err.find(n), std::string::npos) << n << " in: " << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

void expectSameBits(const Image& a, const Image& b, const std::string& what) {
  ASSERT_EQ(a.width, b.width) << what;
  ASSERT_EQ(a.height, b.height) << what;
  std::vector<std::string> ca = a.channels, cb = b.channels;
  std::sort(ca.begin(), ca.end());
  std::sort(cb.begin(), cb.end());
  ASSERT_EQ(ca, cb) << what;
  for (const std::string& c : ca) {
    const std::vector<float> pa = a.plane(c), pb = b.plane(c);
    EXPECT_EQ(0, std::memcmp(pa.data(), pb.data(), pa.size() * sizeof(float))) << what << ": " << c;
  }
}

}  // namespace rsmref::test
