#pragma once
#include <stdexcept>
#include <string>

namespace rsmref {

// Any failure the user can act on. what() is one line; the CLI prints it and exits non-zero.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bad input: names the file and the problem ("scene.gltf: accessor 3 reads past the end of buffer 0").
class InputError : public Error {
 public:
  InputError(const std::string& file, const std::string& problem)
      : Error(file + ": " + problem), file_(file), problem_(problem) {}
  const std::string& file() const { return file_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string file_;
  std::string problem_;
};

// A run stopped on request (Ctrl-C, SIGTERM, a caller's progress hook) before it finished; what() says what was
// kept (a reference's checkpoint) and how to resume. The CLI prints it as any Error; the Python module raises
// rsmref.Interrupted (a KeyboardInterrupt).
class Interrupted : public Error {
 public:
  using Error::Error;
};

}  // namespace rsmref
