#pragma once
// Wall-clock seconds for the timings the commands print and record (never an input to a pixel).
#include <chrono>

namespace rsmref {

inline double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace rsmref
