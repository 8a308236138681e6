#pragma once
// What the tests that render with the GL port share (test_port_gl_faults.cpp, test_port_gl_statistical.cpp): the
// port's command and the check that it can render here. RSMREF_GL_BINARY is set per test target by
// tests/CMakeLists.txt ("" when CMake found no OpenGL/EGL).
#include <string>

#include <gtest/gtest.h>

#include "tests/support.h"

namespace rsmref::test {

// The port's command line prefix ("" when it was not built); leak checks off, as in test_port_gl.cpp.
inline const std::string kGl =
    std::string(RSMREF_GL_BINARY).empty() ? "" : std::string("ASAN_OPTIONS=detect_leaks=0 ") + RSMREF_GL_BINARY;

}  // namespace rsmref::test

// Skips the test, saying why, when the port was not built or cannot render (no OpenGL context).
#define RSMREF_REQUIRE_GL_PORT()                                                                                \
  do {                                                                                                          \
    if (::rsmref::test::kGl.empty())                                                                            \
      GTEST_SKIP() << "the GL port was not built (CMake found no OpenGL/EGL): skipping";                        \
    const ::rsmref::test::CommandResult probe = ::rsmref::test::runCommand(                                     \
        ::rsmref::test::kGl + " " + ::rsmref::test::dataDir() + "/cornell-box --rsm-size 8 --resolution 8x8");  \
    if (probe.exitCode != 0) GTEST_SKIP() << "rsmref-gl cannot render here (no OpenGL context): " << probe.err; \
  } while (0)
