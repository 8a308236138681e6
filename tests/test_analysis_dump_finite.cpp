// validate's dump reader refuses NaN and Inf, naming the first pixel and channel (docs/hardening.md).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/contract/validate.h"
#include "common/core/error.h"
#include "tests/support.h"

using namespace rsmref;

namespace {

std::string problemOf(const std::string& path) {
  try {
    analysis::readStageDump(path);
    return "";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), path);
    return e.problem();
  }
}

}  // namespace

TEST(DumpFinite, NanAndInfAreRefusedWithThePixelAndChannel) {
  const std::string dir = std::string(RSMREF_SOURCE_DIR) + "/tests/fuzz-regressions/exr/";
  EXPECT_EQ(problemOf(dir + "ok-4x3-flux.exr"), "");
  EXPECT_EQ(problemOf(dir + "nan-pixel-3-2.exr"),
            "pixel (3, 2) channel 'flux.R' is NaN: a dump must hold finite values only");
  EXPECT_EQ(problemOf(dir + "inf-pixel-3-2.exr"),
            "pixel (3, 2) channel 'flux.R' is +Inf: a dump must hold finite values only");
}

TEST(DumpFinite, FirstNonFiniteValueIsNamedAndTheOthersCounted) {
  Image img(5, 4, {"E_ind.R", "E_ind.G", "E_ind.B"});
  img.at(4, 3, 0) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_NO_THROW(analysis::requireFinitePixels(Image(5, 4, {"E_ind.R"}), "clean.exr"));
  img.at(2, 1, 2) = -std::numeric_limits<float>::infinity();
  img.at(3, 1, 0) = std::numeric_limits<float>::infinity();
  try {
    analysis::requireFinitePixels(img, "port/indirect.exr");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(),
                 "port/indirect.exr: pixel (2, 1) channel 'E_ind.B' is -Inf (and 2 more non-finite values): a dump "
                 "must hold finite values only");
  }
}
