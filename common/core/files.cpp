#include "common/core/files.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>

#include "common/core/error.h"

namespace rsmref {

namespace fs = std::filesystem;

bool sameFile(const std::string& a, const std::string& b) {
  if (a.empty() || b.empty()) return false;
  struct stat sa {
  }, sb{};
  if (::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0)
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
  std::error_code ea, eb;
  const fs::path ca = fs::weakly_canonical(a, ea), cb = fs::weakly_canonical(b, eb);
  return !ea && !eb && ca == cb;
}

void refuseOverwritingInputs(const std::string& command, const std::vector<std::string>& outputs,
                             const std::vector<std::string>& inputs) {
  for (const std::string& out : outputs)
    for (const std::string& in : inputs)
      if (sameFile(out, in))
        throw Error(command + ": " + out + " is the input " + in + (out == in ? "" : " (the same file)") +
                    ": refusing to overwrite an input");
}

// ---------------------------------------------------------------------------------------------------------------
// Reading

namespace {

std::string kindOf(mode_t mode) {
  if (S_ISREG(mode)) return "";
  if (S_ISDIR(mode)) return "is a folder";
  if (S_ISCHR(mode)) return "is a character device";
  if (S_ISBLK(mode)) return "is a block device";
  if (S_ISFIFO(mode)) return "is a FIFO (named pipe)";
  if (S_ISSOCK(mode)) return "is a socket";
  return "is not a regular file";
}

// "52.4 MB", "812 bytes"
std::string sizeText(uint64_t bytes) {
  if (bytes < 10000) return std::to_string(bytes) + " bytes";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f MB", double(bytes) / 1e6);
  return buf;
}

std::string capText(uint64_t bytes) {
  if (bytes % (uint64_t(1) << 20) == 0) return std::to_string(bytes >> 20) + " MiB";
  return std::to_string(bytes) + " bytes";
}

}  // namespace

std::string notRegularFileProblem(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    return errno == ENOENT || errno == ENOTDIR ? "no such file" : std::strerror(errno);
  return kindOf(st.st_mode);
}

namespace {

template <class Bytes>
void readRegularFileInto(const std::string& path, uint64_t maxBytes, const std::string& what, Bytes& text) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer; fstat then refuses it.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    const int e = errno;
    if (e == ENOENT || e == ENOTDIR) throw InputError(path, "no such " + what);
    throw InputError(path, std::string("cannot be opened for reading (") + std::strerror(e) + ")");
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw InputError(path, std::string("cannot be read (") + std::strerror(errno) + ")");
  if (const std::string kind = kindOf(st.st_mode); !kind.empty())
    throw InputError(path, kind + ", not a " + what + " (only regular files are read)");
  if (static_cast<uint64_t>(st.st_size) > maxBytes)
    throw InputError(path, "is " + sizeText(st.st_size) + ", over the " + capText(maxBytes) + " limit for a " + what);
  text.assign(static_cast<size_t>(st.st_size), 0);
  size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::read(fd, text.data() + got, text.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw InputError(path, std::string("read error (") + std::strerror(errno) + ")");
    if (n == 0) break;
    got += static_cast<size_t>(n);
  }
  char more = 0;
  if (got == text.size() && ::read(fd, &more, 1) > 0) throw InputError(path, "grew while it was read");
  text.resize(got);
}

}  // namespace

std::string readRegularFile(const std::string& path, uint64_t maxBytes, const std::string& what) {
  std::string text;
  readRegularFileInto(path, maxBytes, what, text);
  return text;
}

void readRegularFile(const std::string& path, uint64_t maxBytes, const std::string& what,
                     std::vector<unsigned char>& bytes) {
  readRegularFileInto(path, maxBytes, what, bytes);
}

// ---------------------------------------------------------------------------------------------------------------
// Writing

std::string temporarySibling(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  const fs::path p(path);
  // Built by appending: GCC 12 gives a false -Wrestrict for `"." + std::string` chains.
  std::string name = ".";
  name += p.stem().string();
  name += ".tmp";
  name += std::to_string(::getpid());
  name += "_";
  name += std::to_string(counter++);
  name += p.extension().string();
  return (p.parent_path() / name).string();
}

CheckedWriter::CheckedWriter(const std::string& path) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC | O_NOFOLLOW, 0666);
  if (fd_ < 0) fail("create");
}

CheckedWriter::~CheckedWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void CheckedWriter::fail(const char* what) {
  if (error_.empty()) error_ = std::string(what) + ": " + std::strerror(errno);
}

bool CheckedWriter::writeAt(const void* data, size_t size, uint64_t offset) {
  if (failed() || fd_ < 0) return false;
  const auto* p = static_cast<const char*>(data);
  uint64_t at = offset;
  for (size_t left = size; left > 0;) {
    const ssize_t n = ::pwrite(fd_, p, left, static_cast<off_t>(at));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = ENOSPC;  // a zero-byte write of a non-empty buffer: no room
      fail("write");
      return false;
    }
    p += n;
    at += static_cast<uint64_t>(n);
    left -= static_cast<size_t>(n);
  }
  end_ = std::max(end_, at);
  return true;
}

bool CheckedWriter::finish() {
  if (fd_ < 0) return false;
  if (!failed() && ::fsync(fd_) != 0) fail("fsync");
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) fail("close");
  return !failed();
}

namespace {

// Flushes a file's (or a folder's) data to the disk; false when it cannot.
bool syncPath(const std::string& path, int flags) {
  const int fd = ::open(path.c_str(), flags | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  ::close(fd);
  return ok;
}

}  // namespace

namespace {
// What an existing path (or the target of a link: /dev/stdout) is when it is not a regular file ("is a character
// device"), else "".
std::string existingNonRegularKind(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return "";
  return kindOf(st.st_mode);
}
}  // namespace

void writeFileAtomic(const std::string& path, const std::function<void(CheckedWriter&)>& write) {
  const std::string tmp = temporarySibling(path);
  std::string why;
  {
    CheckedWriter out(tmp);
    try {
      if (!out.failed()) write(out);
    } catch (...) {
      out.finish();
      std::error_code ec;
      fs::remove(tmp, ec);
      throw;
    }
    if (!out.finish()) why = out.error();
  }
  if (!why.empty()) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw Error(path + ": cannot write (" + why + "); the old file, if any, is untouched");
  }
  // Only a regular file (or a link) is renamed over: a rename over -o /dev/null, a FIFO or a socket would
  // replace the device with a file (as root, /dev/null itself).
  if (const std::string kind = existingNonRegularKind(path); !kind.empty()) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw Error(path + ": " + kind + "; rsmref writes regular files only (nothing written)");
  }
  // Renamed over path with the data already synced; the folder's fsync makes the rename itself durable.
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw Error(path + ": cannot write (" + ec.message() + ")");
  }
  const fs::path dir = fs::path(path).parent_path();
  syncPath(dir.empty() ? "." : dir.string(), O_RDONLY | O_DIRECTORY);  // best effort
  removeStaleTemporaries(path);
}

void writeFolderAtomic(const std::string& dir, const std::function<void(const std::string& stage)>& write) {
  fs::path target = fs::absolute(dir).lexically_normal();
  if (target.filename().empty()) target = target.parent_path();  // "out/"
  removeStaleStagingFolders(target.string());  // of killed runs: their partial files belong to no report
  std::error_code ec;
  const bool existed = fs::is_directory(target, ec);
  // Staged beside the folder when it is new (one rename makes it), else inside it (same file system: each file's
  // rename is atomic, and the staging folder keeps the other files of the folder out of it).
  const fs::path stage = temporarySibling((existed ? target / "rsmref-stage" : target).string());
  auto discard = [&stage]() {
    std::error_code e;
    fs::remove_all(stage, e);
  };
  if (!fs::create_directory(stage, ec))
    throw Error(stage.string() + ": cannot create a staging folder (" + (ec ? ec.message() : std::string("it exists")) +
                ")");
  try {
    write(stage.string());
    if (!existed) {
      fs::rename(stage, target, ec);  // onto a folder made meanwhile only when it is empty
      if (!ec) {
        syncPath(target.parent_path().string(), O_RDONLY | O_DIRECTORY);
        return;
      }
      fs::create_directories(target, ec);
    }
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(stage)) files.push_back(e.path().filename());
    for (const fs::path& f : files)  // all checked before any is moved
      if (const std::string kind = existingNonRegularKind((target / f).string()); !kind.empty())
        throw Error((target / f).string() + ": " + kind + "; rsmref writes regular files only (nothing written)");
    for (const fs::path& f : files) {
      fs::rename(stage / f, target / f, ec);
      if (ec) throw Error((target / f).string() + ": cannot write (" + ec.message() + ")");
    }
    syncPath(target.string(), O_RDONLY | O_DIRECTORY);
  } catch (...) {
    discard();
    throw;
  }
  discard();
}

void writeFileAtomic(const std::string& path, const std::string& bytes) {
  writeFileAtomic(path, [&](CheckedWriter& out) { out.append(bytes.data(), bytes.size()); });
}

void writeTextFileAtomic(const std::string& path, const std::string& text) { writeFileAtomic(path, text); }

namespace {

// Removes what temporarySibling(path) named for writers that are gone (see removeStaleTemporaries): regular files,
// or with folders, the staging folders of writeFolderAtomic (real folders, never a link to one).
int removeStale(const std::string& path, double minAgeSeconds, bool folders) {
  const fs::path p(path);
  const std::string prefix = "." + p.stem().string() + ".tmp", ext = p.extension().string();
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  int removed = 0;
  std::error_code ec;
  fs::directory_iterator it(dir, ec), end;
  for (; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() <= prefix.size() + ext.size() || name.compare(0, prefix.size(), prefix) != 0 ||
        name.compare(name.size() - ext.size(), ext.size(), ext) != 0)
      continue;
    // <pid>_<n> between the prefix and the extension, digits only.
    const std::string middle = name.substr(prefix.size(), name.size() - prefix.size() - ext.size());
    const size_t underscore = middle.find('_');
    if (underscore == 0 || underscore == std::string::npos || underscore + 1 == middle.size() || underscore > 9 ||
        middle.find_first_not_of("0123456789_") != std::string::npos ||
        middle.find('_', underscore + 1) != std::string::npos)
      continue;
    const long pid = std::stol(middle.substr(0, underscore));
    if (pid <= 0 || pid == ::getpid()) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // alive, or not ours to judge
    struct stat st {};
    if (::lstat(it->path().c_str(), &st) != 0 || !(folders ? S_ISDIR(st.st_mode) : S_ISREG(st.st_mode))) continue;
    const double age = std::difftime(std::time(nullptr), st.st_mtime);
    if (!(age > minAgeSeconds)) continue;
    std::error_code rec;
    if (folders ? fs::remove_all(it->path(), rec) > 0 && !rec : ::unlink(it->path().c_str()) == 0) ++removed;
  }
  return removed;
}

}  // namespace

int removeStaleTemporaries(const std::string& path, double minAgeSeconds) {
  return removeStale(path, minAgeSeconds, false);
}

int removeStaleStagingFolders(const std::string& dir, double minAgeSeconds) {
  std::error_code ec;
  fs::path target = fs::absolute(dir, ec).lexically_normal();
  if (ec) return 0;
  if (target.filename().empty()) target = target.parent_path();
  return removeStale((target / "rsmref-stage").string(), minAgeSeconds, true) +
         removeStale(target.string(), minAgeSeconds, true);
}

// ---------------------------------------------------------------------------------------------------------------
// Output locations

namespace {

// Creates and removes a probe file in dir; "" when that works, else why not.
std::string probeFolder(const fs::path& dir) {
  const std::string probe = temporarySibling((dir / "probe").string());
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) return std::strerror(errno);
  ::close(fd);
  ::unlink(probe.c_str());
  return "";
}

}  // namespace

void requireWritableOutputFile(const std::string& command, const std::string& path) {
  if (path.empty()) return;
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw Error(command + ": the output '" + path + "' is a folder; give a file name");
  if (const std::string kind = existingNonRegularKind(path); !kind.empty())
    throw Error(command + ": the output '" + path + "' " + kind + "; rsmref writes regular files only");
  const fs::path parent = fs::path(path).parent_path().empty() ? fs::path(".") : fs::path(path).parent_path();
  const std::string kind = notRegularFileProblem(parent.string());
  if (kind == "no such file")
    throw Error(command + ": the folder '" + parent.string() + "' of the output '" + path + "' does not exist");
  if (kind != "is a folder")
    throw Error(command + ": the output '" + path + "' is not in a folder ('" + parent.string() + "' " + kind + ")");
  if (const std::string why = probeFolder(parent); !why.empty())
    throw Error(command + ": cannot write into the folder '" + parent.string() + "' of the output '" + path + "' (" +
                why + ")");
}

void requireWritableOutputFolder(const std::string& command, const std::string& dir) {
  if (dir.empty()) return;
  fs::path at = fs::path(dir);
  std::error_code ec;
  for (;;) {
    const std::string kind = notRegularFileProblem(at.string());
    if (kind == "is a folder") break;
    if (kind != "no such file")
      throw Error(command + ": the output folder '" + dir + "' cannot be made: '" + at.string() + "' " +
                  (kind.empty() ? "is a file" : kind));
    const fs::path up = at.parent_path();
    if (up.empty() || up == at) {
      at = ".";
      break;
    }
    at = up;
  }
  if (const std::string why = probeFolder(at); !why.empty())
    throw Error(command + ": cannot " +
                (at == fs::path(dir) ? "write into the output folder '" + dir + "'"
                                     : "create the output folder '" + dir + "' in '" + at.string() + "'") +
                " (" + why + ")");
}

}  // namespace rsmref
