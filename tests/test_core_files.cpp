// The file layer (common/core/files.h, docs/hardening.md): outputs written through checked writes and renamed only
// whole (a full disk or a file size limit leaves the old file as it was: RLIMIT_FSIZE stands in for a full disk,
// which needs no root), text inputs only from regular files of a bounded size, output folders probed before work,
// and stale temporaries of killed writers removed, nothing else.
#include <fcntl.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include <gtest/gtest.h>

#include "common/core/error.h"
#include "common/core/files.h"
#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary);
  f << bytes;
}

using test::errorOf;

// Files in dir whose names start with '.' (our temporaries).
int hiddenFiles(const std::string& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string()[0] == '.';
  return n;
}

// Holds this process's file size limit at `bytes` (writes past it fail with EFBIG, SIGXFSZ ignored) until destroyed.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    ::getrlimit(RLIMIT_FSIZE, &old_);
    oldHandler_ = ::signal(SIGXFSZ, SIG_IGN);
    rlimit r = old_;
    r.rlim_cur = bytes;
    ::setrlimit(RLIMIT_FSIZE, &r);
  }
  ~FileSizeLimit() {
    ::setrlimit(RLIMIT_FSIZE, &old_);
    ::signal(SIGXFSZ, oldHandler_);
  }

 private:
  rlimit old_{};
  sighandler_t oldHandler_ = SIG_DFL;
};

// Noise does not compress: an 8-bit PNG of it is about as large as its pixels.
std::vector<uint8_t> noise(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<uint8_t> v(n);
  for (auto& b : v) b = static_cast<uint8_t>(rng());
  return v;
}

TEST(CoreFiles, CheckedWriterReportsAFullDevice) {
  CheckedWriter w("/dev/full");
  ASSERT_FALSE(w.failed()) << w.error();
  const std::string data(4096, 'x');
  EXPECT_FALSE(w.append(data.data(), data.size()));
  EXPECT_TRUE(w.failed());
  EXPECT_NE(w.error().find("No space left"), std::string::npos) << w.error();
  EXPECT_FALSE(w.append("y", 1)) << "a failure sticks";
  EXPECT_FALSE(w.finish());
}

// The issue's case: on a full disk, compare's PNGs were renamed into place torn (diff_signed.png 0 bytes), because
// OpenImageIO's PNG writer (libpng's fwrite) never reported the failed writes.
TEST(CoreFiles, AFailedWriteLeavesTheOldFileOfEveryWriter) {
  const std::string dir = test::makeTempDir("files");
  const std::string png = dir + "/map.png", exr = dir + "/img.exr", txt = dir + "/report.json";
  const int side = 128;
  writePng8(png, side, side, 3, noise(size_t(side) * side * 3, 1));
  Image img(side, side, {"R", "G", "B"});
  std::mt19937 rng(2);
  for (float& v : img.pixels) v = std::uniform_real_distribution<float>(0, 1)(rng);
  writeExr(exr, img);
  writeTextFileAtomic(txt, std::string(20000, 'a'));
  const std::string oldPng = test::readFileBytes(png), oldExr = test::readFileBytes(exr),
                    oldTxt = test::readFileBytes(txt);
  ASSERT_GT(oldPng.size(), 40000u);
  ASSERT_GT(oldExr.size(), 40000u);
  {
    const FileSizeLimit limit(16384);  // every new file stops at 16 KiB
    const std::string ePng = errorOf([&] { writePng8(png, side, side, 3, noise(size_t(side) * side * 3, 3)); });
    const std::string eExr = errorOf([&] {
      for (float& v : img.pixels) v = 1 - v;
      writeExr(exr, img);
    });
    const std::string eTxt = errorOf([&] { writeTextFileAtomic(txt, std::string(20000, 'b')); });
    for (const std::string* e : {&ePng, &eExr, &eTxt}) {
      EXPECT_NE(e->find("cannot write"), std::string::npos) << *e;
      EXPECT_NE(e->find("File too large"), std::string::npos) << *e;
      EXPECT_EQ(e->find('\n'), std::string::npos) << *e;
    }
  }
  EXPECT_EQ(test::readFileBytes(png), oldPng) << "the old PNG must survive a failed rewrite";
  EXPECT_EQ(test::readFileBytes(exr), oldExr);
  EXPECT_EQ(test::readFileBytes(txt), oldTxt);
  EXPECT_EQ(hiddenFiles(dir), 0) << "no temporary is left behind";
  // Without the limit the same writes go through and read back.
  writePng8(png, side, side, 3, noise(size_t(side) * side * 3, 3));
  EXPECT_NE(test::readFileBytes(png), oldPng);
  EXPECT_EQ(readImage(png).width, side);
}

TEST(CoreFiles, TextInputsAreRegularFilesOfABoundedSize) {
  const std::string dir = test::makeTempDir("files");
  const auto t0 = std::chrono::steady_clock::now();
  const std::string zero = errorOf([] { readRegularFile("/dev/zero", 1 << 20, "setup file"); });
  EXPECT_NE(zero.find("/dev/zero: is a character device, not a setup file"), std::string::npos) << zero;
  const std::string urandom = errorOf([] { readRegularFile("/dev/urandom", 1 << 20, "setup file"); });
  EXPECT_NE(urandom.find("is a character device"), std::string::npos) << urandom;
  EXPECT_NE(
      errorOf([&] { readRegularFile(dir, 1 << 20, "thresholds file"); }).find("is a folder, not a thresholds file"),
      std::string::npos);
  const std::string fifo = dir + "/fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(errorOf([&] { readRegularFile(fifo, 1 << 20, "setup file"); }).find("is a FIFO"), std::string::npos)
      << "refused without waiting for a writer";
  EXPECT_NE(errorOf([&] { readRegularFile(dir + "/none.json", 1 << 20, "setup file"); }).find("no such setup file"),
            std::string::npos);
  writeBytes(dir + "/big.json", std::string(3 << 20, ' '));
  const std::string big = errorOf([&] { readRegularFile(dir + "/big.json", 1 << 20, "thresholds file"); });
  EXPECT_NE(big.find("is 3.1 MB, over the 1 MiB limit for a thresholds file"), std::string::npos) << big;
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 2.0);
  writeBytes(dir + "/ok.json", "{\"a\": 1}");
  EXPECT_EQ(readRegularFile(dir + "/ok.json", 8, "setup file"), "{\"a\": 1}");
  EXPECT_NE(errorOf([&] { readRegularFile(dir + "/ok.json", 7, "setup file"); }).find("over the 7 bytes limit"),
            std::string::npos);

  EXPECT_EQ(notRegularFileProblem(dir + "/ok.json"), "");
  EXPECT_EQ(notRegularFileProblem(dir), "is a folder");
  EXPECT_EQ(notRegularFileProblem(fifo), "is a FIFO (named pipe)");
  EXPECT_EQ(notRegularFileProblem("/dev/null"), "is a character device");
  EXPECT_EQ(notRegularFileProblem(dir + "/none"), "no such file");
  // compare's image readers say the same.
  EXPECT_NE(errorOf([&] { readAnyImage(dir); }).find(dir + ": is a folder"), std::string::npos);
  EXPECT_NE(errorOf([&] { readExr(fifo); }).find("is a FIFO"), std::string::npos);
}

pid_t deadPid() {
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ::waitpid(child, nullptr, 0);
  return child;
}

void ageFile(const std::string& path, int seconds) {
  fs::last_write_time(path, fs::last_write_time(path) - std::chrono::seconds(seconds));
}

TEST(CoreFiles, StaleTemporariesOfGoneWritersAreRemovedAndNothingElse) {
  const std::string dir = test::makeTempDir("files");
  const std::string out = dir + "/out.exr";
  const std::string dead = std::to_string(deadPid()), alive = std::to_string(::getppid());
  const std::string stale = dir + "/.out.tmp" + dead + "_3.exr";
  const std::vector<std::string> kept = {
      dir + "/.out.tmp" + alive + "_0.exr",   // its writer is running
      dir + "/.out.tmp" + dead + "_4.exr",    // too recent (aged below)
      dir + "/.out.tmp" + dead + "_5.png",    // another output's
      dir + "/.other.tmp" + dead + "_0.exr",  // another output's
      dir + "/.out.tmp" + dead + "x_0.exr",   // not our pattern
      dir + "/.out.tmp_0.exr",                // not our pattern
      dir + "/out.tmp" + dead + "_0.exr",     // not hidden: not ours
  };
  writeBytes(stale, "torn");
  for (const auto& k : kept) writeBytes(k, "keep");
  ageFile(stale, 600);
  for (size_t i = 0; i < kept.size(); ++i)
    if (i != 1) ageFile(kept[i], 600);
  EXPECT_EQ(removeStaleTemporaries(out), 1);
  EXPECT_FALSE(fs::exists(stale));
  for (const auto& k : kept) EXPECT_TRUE(fs::exists(k)) << k;
  // A finished write cleans up after earlier killed writers of the same output.
  const std::string stale2 = dir + "/.report.tmp" + dead + "_0.json";
  writeBytes(stale2, "{");
  ageFile(stale2, 600);
  writeTextFileAtomic(dir + "/report.json", "{}\n");
  EXPECT_FALSE(fs::exists(stale2));
}

// A compare killed while it wrote its report left its staging folder (pictures, report.json) behind for good. The
// next folder write removes the staging folders of gone writers, inside the folder and beside it, and nothing
// else: not a live writer's, not a recent one, not a file or a link of that name, not another folder's.
TEST(CoreFiles, StaleStagingFoldersOfGoneWritersAreRemovedByTheNextFolderWrite) {
  const std::string dir = test::makeTempDir("files-stage");
  const std::string out = dir + "/rep";
  fs::create_directories(out);
  const std::string dead = std::to_string(deadPid()), alive = std::to_string(::getppid());
  auto stagingFolder = [](const std::string& path) {
    fs::create_directories(path);
    writeBytes(path + "/report.json", "{");
    fs::last_write_time(path, fs::last_write_time(path) - std::chrono::seconds(600));
  };
  const std::vector<std::string> stale = {out + "/.rsmref-stage.tmp" + dead + "_0", dir + "/.rep.tmp" + dead + "_7"};
  for (const auto& s : stale) stagingFolder(s);
  const std::vector<std::string> kept = {
      out + "/.rsmref-stage.tmp" + alive + "_0",  // its writer is running
      dir + "/.rep.tmp" + alive + "_1",           // its writer is running
      out + "/.rsmref-stage.tmp" + dead + "_1",   // too recent (not aged)
      dir + "/.other.tmp" + dead + "_0",          // another folder's
      out + "/.rsmref-stage.tmp" + dead + "x_0",  // not our pattern
  };
  for (size_t i = 0; i < kept.size(); ++i) {
    if (i == 2) {
      fs::create_directories(kept[i]);
    } else {
      stagingFolder(kept[i]);
    }
  }
  const std::string file = out + "/.rsmref-stage.tmp" + dead + "_2";  // a file of that name is not a folder
  writeBytes(file, "keep");
  ageFile(file, 600);
  const std::string link = out + "/.rsmref-stage.tmp" + dead + "_3";  // nor a link to one (never followed)
  fs::create_directory_symlink(dir + "/.other.tmp" + dead + "_0", link);
  writeFolderAtomic(out, [](const std::string& stage) { writeBytes(stage + "/report.json", "{}"); });
  for (const auto& s : stale) EXPECT_FALSE(fs::exists(s)) << s;
  for (const auto& k : kept) EXPECT_TRUE(fs::exists(k)) << k;
  EXPECT_TRUE(fs::exists(file));
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_TRUE(fs::exists(dir + "/.other.tmp" + dead + "_0/report.json"));
  EXPECT_EQ(test::readFileBytes(out + "/report.json"), "{}");
  // A folder not written yet: its stale sibling goes when the new folder is made.
  const std::string staleNew = dir + "/.fresh.tmp" + dead + "_0";
  stagingFolder(staleNew);
  writeFolderAtomic(dir + "/fresh", [](const std::string& stage) { writeBytes(stage + "/a.txt", "a"); });
  EXPECT_FALSE(fs::exists(staleNew));
  EXPECT_EQ(test::readFileBytes(dir + "/fresh/a.txt"), "a");
}

// A read-only folder that holds for root too: a read-only tmpfs when this process may mount one, else chmod 0555
// when it is not root. Returns "" when neither is possible here.
std::string readOnlyFolder(const std::string& base, bool& mounted) {
  const std::string dir = base + "/ro";
  fs::create_directory(dir);
  mounted = ::mount("tmpfs", dir.c_str(), "tmpfs", MS_RDONLY, "size=16k") == 0;
  if (mounted) return dir;
  if (::geteuid() != 0 && ::chmod(dir.c_str(), 0555) == 0) return dir;
  return "";
}

// `-o /dev/null` once replaced /dev/null with a regular file (as root: the atomic writer renamed its temporary
// over the device); found by fuzz/fuzz_cli.py. Devices, FIFOs and links to them are refused by every writer and by
// the output check before work, and stay what they were. Tried on nodes made in a temporary folder, never on
// /dev itself.
TEST(CoreFiles, DevicesAndFifosAreNeverReplacedByAnOutput) {
  const std::string dir = test::makeTempDir("files-devices");
  std::vector<std::pair<std::string, mode_t>> nodes = {{dir + "/fifo", S_IFIFO}};
  ASSERT_EQ(::mkfifo(nodes[0].first.c_str(), 0600), 0);
  if (::mknod((dir + "/null").c_str(), S_IFCHR | 0666, makedev(1, 3)) == 0)
    nodes.push_back({dir + "/null", S_IFCHR});
  else
    std::printf("not root: the character-device case is skipped (mknod: %s)\n", std::strerror(errno));
  fs::create_symlink(nodes[0].first, dir + "/link-to-fifo");
  nodes.push_back({dir + "/link-to-fifo", S_IFIFO});
  for (const auto& [path, type] : nodes) {
    try {
      writeTextFileAtomic(path, "text\n");
      ADD_FAILURE() << path << ": written";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("rsmref writes regular files only"), std::string::npos) << e.what();
    }
    EXPECT_THROW(requireWritableOutputFile("reference", path), Error) << path;
    struct stat st {};
    ASSERT_EQ(::stat(path.c_str(), &st), 0) << path;
    EXPECT_EQ(st.st_mode & S_IFMT, type) << path << " is no longer what it was";
  }
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << "left " << entry.path();
}

TEST(CoreFiles, OutputLocationsAreCheckedBeforeWork) {
  const std::string dir = test::makeTempDir("files");
  writeBytes(dir + "/file", "x");
  EXPECT_NO_THROW(requireWritableOutputFile("estimate", dir + "/out.exr"));
  EXPECT_NO_THROW(requireWritableOutputFolder("compare", dir + "/new/deeper"));
  EXPECT_NO_THROW(requireWritableOutputFolder("compare", dir));
  EXPECT_EQ(hiddenFiles(dir), 0) << "the probe is removed";
  const std::string missing = errorOf([&] { requireWritableOutputFile("estimate", dir + "/nope/out.exr"); });
  EXPECT_EQ(missing, "estimate: the folder '" + dir + "/nope' of the output '" + dir + "/nope/out.exr' does not exist");
  const std::string folder = errorOf([&] { requireWritableOutputFile("reference", dir); });
  EXPECT_EQ(folder, "reference: the output '" + dir + "' is a folder; give a file name");
  const std::string underFile = errorOf([&] { requireWritableOutputFolder("compare", dir + "/file/sub"); });
  EXPECT_NE(underFile.find("'" + dir + "/file' is a file"), std::string::npos) << underFile;
  EXPECT_NE(errorOf([&] { requireWritableOutputFolder("golden", dir + "/file"); }).find("is a file"),
            std::string::npos);

  bool mounted = false;
  const std::string ro = readOnlyFolder(dir, mounted);
  if (ro.empty()) {
    std::printf("  [read-only part skipped: running as root without mount rights, so no folder is read-only]\n");
    return;
  }
  const std::string e1 = errorOf([&] { requireWritableOutputFile("merge", ro + "/m.exr"); });
  EXPECT_NE(e1.find("merge: cannot write into the folder '" + ro + "'"), std::string::npos) << e1;
  const std::string e2 = errorOf([&] { requireWritableOutputFolder("validate", ro + "/v"); });
  EXPECT_NE(e2.find("validate: cannot create the output folder '" + ro + "/v' in '" + ro + "'"), std::string::npos)
      << e2;
  if (mounted) ::umount(ro.c_str());
}

}  // namespace
}  // namespace rsmref
