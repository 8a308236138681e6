#pragma once
// The file layer every command goes through (docs/hardening.md): output paths against input paths (a command
// never writes over a file it reads), output folders checked before the work starts, outputs written through
// checked writes to a temporary sibling and renamed only when whole, and text inputs read only from regular files
// of a bounded size.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace rsmref {

// True when a and b name the same file: the same device and inode when both exist (so hard links, symbolic links
// and other spellings are caught), else the same path once the existing part of each is resolved.
bool sameFile(const std::string& a, const std::string& b);

// Throws Error("<command>: <output> is the input <input> (...): refusing to overwrite an input") for the first
// output that is the same file as an input. Empty strings are skipped.
void refuseOverwritingInputs(const std::string& command, const std::vector<std::string>& outputs,
                             const std::vector<std::string>& inputs);

// ---------------------------------------------------------------------------------------------------------------
// Reading

// What stands at path when it is not a regular file (symbolic links followed): "is a folder", "is a character
// device", "is a block device", "is a FIFO (named pipe)", "is a socket", "no such file"; "" for a regular file.
std::string notRegularFileProblem(const std::string& path);

// The whole content of a regular file of at most maxBytes. A folder, device, FIFO or socket is refused by what it
// is (the file is opened without blocking and checked with fstat, so /dev/zero or a FIFO never hangs or grows),
// and so is a larger file. what names the input as a noun: "setup file" gives "no such setup file", "is a FIFO
// (named pipe), not a setup file (...)", "is 52.4 MB, over the 16 MiB limit for a setup file". Throws
// InputError(path, ...).
std::string readRegularFile(const std::string& path, uint64_t maxBytes, const std::string& what);
void readRegularFile(const std::string& path, uint64_t maxBytes, const std::string& what,
                     std::vector<unsigned char>& bytes);
// The cap on text inputs read whole (setup files, validate's thresholds, golden manifests).
inline constexpr uint64_t kMaxTextInputBytes = uint64_t(16) << 20;

// ---------------------------------------------------------------------------------------------------------------
// Writing

// A temporary path next to path with the same extension, unique to this process ("dir/.name.tmp1234_0.exr").
std::string temporarySibling(const std::string& path);

// One file written through a descriptor with every write checked: the first failure (a full disk, a file size
// limit, an I/O error) is kept and every later write is skipped, so that a writer which ignores return values
// (libpng through OpenImageIO) still cannot produce a file that is taken for whole.
class CheckedWriter {
 public:
  explicit CheckedWriter(const std::string& path);  // creates or truncates path; failed() says whether it opened
  ~CheckedWriter();
  CheckedWriter(const CheckedWriter&) = delete;
  CheckedWriter& operator=(const CheckedWriter&) = delete;

  // Writes at offset (all of it, retrying short writes); false, and failed() from then on, on any failure.
  bool writeAt(const void* data, size_t size, uint64_t offset);
  bool append(const void* data, size_t size) { return writeAt(data, size, end_); }
  uint64_t size() const { return end_; }
  // fsync, then close: the data are on the disk when it returns true.
  bool finish();
  bool failed() const { return !error_.empty(); }
  const std::string& error() const { return error_; }  // "write: No space left on device"

 private:
  void fail(const char* what);
  int fd_ = -1;
  uint64_t end_ = 0;
  std::string error_;
};

// Writes path atomically: write() fills a temporary sibling, which is fsynced, closed and renamed over path only
// when every write, the fsync and the close succeeded. Otherwise the temporary is removed, path keeps its old
// content, and Error("<path>: cannot write (<why>)") is thrown (an exception from write() is passed on the same
// way). Stale temporaries of path left by killed processes are removed afterwards (removeStaleTemporaries).
void writeFileAtomic(const std::string& path, const std::function<void(CheckedWriter&)>& write);
void writeFileAtomic(const std::string& path, const std::string& bytes);
// Writes a folder's files all or nothing (compare's report: its pictures, report.json and report.html belong
// together): write(stage) fills a fresh staging folder, and only when it returns are the files moved into dir
// (the staging folder renamed to dir when dir did not exist, else each file renamed into it; every target is
// checked to be a regular file or absent first). When write throws, the staging folder is removed and dir keeps
// its old files; other files in dir are never touched. Staging folders of killed runs are removed first
// (removeStaleStagingFolders).
void writeFolderAtomic(const std::string& dir, const std::function<void(const std::string& stage)>& write);
// Writes text to path atomically (writeFileAtomic: every write checked, renamed only whole).
void writeTextFileAtomic(const std::string& path, const std::string& text);

// Removes the temporaries of path ("dir/.name.tmp<pid>_<n>.ext", temporarySibling's pattern, nothing else) whose
// writer is gone: the pid is not this process's, no process of that pid exists here (kill(pid, 0) fails with
// ESRCH), and the file was last modified more than minAgeSeconds ago (a guard for a writer on another machine or
// in another pid namespace sharing the folder). Returns how many it removed; never throws.
int removeStaleTemporaries(const std::string& path, double minAgeSeconds = 60);
// The same for writeFolderAtomic(dir)'s staging folders ("dir/.rsmref-stage.tmp<pid>_<n>/" and, for a new dir,
// "parent/.name.tmp<pid>_<n>/"; real folders only, never a link), removed with their contents when their writer is
// gone on the same terms. Returns how many it removed; never throws.
int removeStaleStagingFolders(const std::string& dir, double minAgeSeconds = 60);

// ---------------------------------------------------------------------------------------------------------------
// Output locations, checked before a command starts its work (so that an hour's render does not end on a write
// into a missing or read-only folder). Both probe the folder by creating and removing a temporary file, which
// also catches read-only file systems and holds for root. Throw Error("<command>: ...") naming the folder.

// An output file: path is not a folder, and its folder exists and takes new files.
void requireWritableOutputFile(const std::string& command, const std::string& path);
// An output folder the command creates when missing: dir is not a file, and dir (or, when it does not exist yet,
// the nearest existing folder above it) takes new files.
void requireWritableOutputFolder(const std::string& command, const std::string& dir);

}  // namespace rsmref
