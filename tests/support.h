#pragma once
// Helpers shared by the tests: where the bundled data and ../shared live, temporary folders, running rsmref.
#include <functional>
#include <string>
#include <vector>

namespace rsmref {
struct Image;
}

namespace rsmref::test {

// The same channels (a file lists them sorted) and every channel's pixels the same bits (gtest assertions).
void expectSameBits(const Image& a, const Image& b, const std::string& what);

// <repo>/data
std::string dataDir();
// <repo>/../shared, or "" when absent (tests that need it call GTEST_SKIP with a message).
std::string sharedDir();
// A fresh empty folder under the system temp dir, removed at process exit.
std::string makeTempDir(const std::string& tag);
// Path of the built rsmref binary.
std::string rsmrefBinary();

struct CommandResult {
  int exitCode = -1;  // exit status, or 128 + signal
  std::string out;    // stdout
  std::string err;    // stderr
};
// Runs a shell command line, capturing stdout and stderr.
CommandResult runCommand(const std::string& commandLine);
// The whole content of a file, bytes as they are ("" when it cannot be read).
std::string readFileBytes(const std::string& path);
// A command line run under `timeout timeoutSeconds`, with its wall time.
struct TimedResult {
  CommandResult r;
  double ms = 0;     // wall time
  double cpuMs = 0;  // user + system CPU time of the command and its descendants (getrusage RUSAGE_CHILDREN)
};
TimedResult runTimed(const std::string& commandLine, int timeoutSeconds);
// A refusal: non-zero exit (not a crash, hang or kill), one line on stderr holding needle, within maxMs of CPU time
// (starting the process and reading the scene; doing what was asked would take minutes of CPU). CPU time, not wall
// time: on a loaded machine the wall time of a start grows several-fold, the work done does not. Prints both.
void expectQuickRefusal(const std::string& commandLine, const std::string& needle, double maxMs, int timeoutSeconds);
// A refusal without a time bound: non-zero exit below 128 (no crash), exactly one line on stderr holding every
// needle, nothing on stdout.
void expectRefusal(const std::string& commandLine, const std::vector<std::string>& needles);
// What f throws as rsmref::Error, or "" when it returns.
std::string errorOf(const std::function<void()>& f);
// s as one single-quoted POSIX shell word (a ' inside becomes '\'').
std::string shellQuote(const std::string& s);

}  // namespace rsmref::test

// Skips the current test with a message when ../shared is absent.
#define RSMREF_REQUIRE_SHARED()                                                                  \
  do {                                                                                           \
    if (::rsmref::test::sharedDir().empty())                                                     \
      GTEST_SKIP() << "../shared is absent beside the checkout: skipping a test on shared data"; \
  } while (0)
