// rsmref reference --tolerance ε end to end: the certified mode writes E_ind_bound and records ε in rsmref:params, its
// E_ind is within that bound of the exact render's, compare's report shows the bound, --tolerance 0 is the exact
// render's bits with a zero bound, and what it does not combine with is refused in one line.
#include <cmath>
#include <cstring>
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref {
namespace {

std::string rsmref() { return test::rsmrefBinary(); }
const std::string kSmall =
    " " + test::dataDir() + "/several-lights --rsm-size 16 --resolution 32x32 --tile-size 8 --quiet";

TEST(CliReferenceTolerance, WritesTheBoundAndCompareShowsIt) {
  const std::string dir = test::makeTempDir("clitol");
  const auto exact = test::runCommand(rsmref() + " reference" + kSmall + " -o " + dir + "/exact.exr");
  ASSERT_EQ(exact.exitCode, 0) << exact.err;
  const auto tol =
      test::runCommand(rsmref() + " reference" + kSmall + " --tolerance 0.02 --cut-every-tile -o " + dir + "/tol.exr");
  ASSERT_EQ(tol.exitCode, 0) << tol.err;
  const Image e = readImage(dir + "/exact.exr"), t = readImage(dir + "/tol.exr");
  EXPECT_FALSE(e.hasChannel("E_ind_bound.R"));
  ASSERT_TRUE(t.hasChannel("E_ind_bound.R") && t.hasChannel("E_ind_bound.G") && t.hasChannel("E_ind_bound.B"));
  const auto params = nlohmann::json::parse(t.strings.at("rsmref:params"));
  EXPECT_FLOAT_EQ(params["gather"]["tolerance"].get<float>(), 0.02f);
  EXPECT_TRUE(params["gather"]["cutEveryTile"].get<bool>());
  EXPECT_FALSE(nlohmann::json::parse(e.strings.at("rsmref:params"))["gather"].contains("tolerance"));
  int bounded = 0;
  for (const char* c : {"R", "G", "B"}) {
    const auto ev = e.plane(std::string("E_ind.") + c), tv = t.plane(std::string("E_ind.") + c);
    const auto b = t.plane(std::string("E_ind_bound.") + c);
    for (size_t k = 0; k < ev.size(); ++k) {
      EXPECT_LE(std::abs(double(tv[k]) - double(ev[k])), double(b[k])) << c << " pixel " << k;
      EXPECT_LE(double(b[k]), (0.02 + 1e-5) * double(ev[k])) << c << " pixel " << k;
      bounded += b[k] > 0.0f;
    }
  }
  EXPECT_GT(bounded, 100);  // not every pixel refined to its last light
  const auto cmp = test::runCommand(rsmref() + " compare " + dir + "/exact.exr " + dir + "/tol.exr -o " + dir + "/cmp");
  ASSERT_EQ(cmp.exitCode, 0) << cmp.err;
  const auto report = nlohmann::json::parse(test::readFileBytes(dir + "/cmp/report.json"));
  ASSERT_TRUE(report.contains("certifiedBound")) << report.dump();
  const auto& bound = report["certifiedBound"]["reference"];
  EXPECT_FLOAT_EQ(bound["tolerance"].get<float>(), 0.02f);
  EXPECT_LE(bound["maxRelative"].get<double>(), 0.02 + 1e-5);
  EXPECT_GT(bound["p90Relative"].get<double>(), 0.0);
  EXPECT_FALSE(report["certifiedBound"].contains("test"));
  EXPECT_NE(cmp.out.find("reference is certified (tolerance 0.02)"), std::string::npos) << cmp.out;
  EXPECT_NE(test::readFileBytes(dir + "/cmp/report.html").find("certified-bound-reference"), std::string::npos);
}

// By default a tile whose cut would cost more than its exact sum is summed exactly: on several-lights every tile,
// so the image is the exact render's, bit for bit, with a bound of 0, and the summary and stats say so.
TEST(CliReferenceTolerance, TilesWhoseCutCostsMoreAreSummedExactly) {
  const std::string dir = test::makeTempDir("clitolx");
  const auto exact = test::runCommand(rsmref() + " reference" + kSmall + " -o " + dir + "/exact.exr");
  ASSERT_EQ(exact.exitCode, 0) << exact.err;
  const std::string loud = " " + test::dataDir() + "/several-lights --rsm-size 16 --resolution 32x32 --tile-size 8";
  const auto tol = test::runCommand(rsmref() + " reference" + loud + " --tolerance 0.02 -o " + dir + "/tol.exr");
  ASSERT_EQ(tol.exitCode, 0) << tol.err;
  EXPECT_NE(tol.err.find("16 of 16 tiles summed exactly"), std::string::npos) << tol.err;
  const Image e = readImage(dir + "/exact.exr"), t = readImage(dir + "/tol.exr");
  for (const char* c : {"E_ind.R", "E_ind.G", "E_ind.B", "E_ind_novis.R"}) {
    const auto pe = e.plane(c), pt = t.plane(c);
    ASSERT_EQ(pe.size(), pt.size()) << c;
    EXPECT_EQ(std::memcmp(pe.data(), pt.data(), pe.size() * sizeof(float)), 0) << c;
  }
  for (const char* c : {"E_ind_bound.R", "E_ind_bound.G", "E_ind_bound.B"})
    for (float b : t.plane(c)) EXPECT_EQ(b, 0.0f) << c;
  const auto stats = nlohmann::json::parse(t.strings.at("rsmref:stats"));
  EXPECT_EQ(stats["tilesSummedExactly"].get<int>(), 16);
  EXPECT_FALSE(nlohmann::json::parse(t.strings.at("rsmref:params"))["gather"].contains("cutEveryTile"));
}

// --cut-every-tile without a tolerance renders the exact sum, and says that the flag did nothing.
TEST(CliReferenceTolerance, CutEveryTileWithoutAToleranceIsSaidToDoNothing) {
  const std::string dir = test::makeTempDir("clitolc");
  const std::string loud = " " + test::dataDir() + "/several-lights --rsm-size 8 --resolution 8x8";
  const auto r = test::runCommand(rsmref() + " reference" + loud + " --cut-every-tile -o " + dir + "/x.exr");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("--cut-every-tile does nothing without the certified mode"), std::string::npos) << r.err;
  EXPECT_FALSE(readImage(dir + "/x.exr").hasChannel("E_ind_bound.R"));
}

TEST(CliReferenceTolerance, ZeroIsTheExactRenderWithAZeroBound) {
  const std::string dir = test::makeTempDir("clitol0");
  ASSERT_EQ(test::runCommand(rsmref() + " reference" + kSmall + " -o " + dir + "/exact.exr").exitCode, 0);
  const auto zero = test::runCommand(rsmref() + " reference" + kSmall + " --tolerance 0 -o " + dir + "/zero.exr");
  ASSERT_EQ(zero.exitCode, 0) << zero.err;
  const Image e = readImage(dir + "/exact.exr"), z = readImage(dir + "/zero.exr");
  for (const auto& c : e.channels) {
    const auto pe = e.plane(c), pz = z.plane(c);
    EXPECT_EQ(std::memcmp(pe.data(), pz.data(), pe.size() * sizeof(float)), 0) << c;
  }
  for (const char* c : {"E_ind_bound.R", "E_ind_bound.G", "E_ind_bound.B"})
    for (float b : z.plane(c)) EXPECT_EQ(b, 0.0f) << c;
}

TEST(CliReferenceTolerance, WhatItDoesNotCombineWithIsRefused) {
  const std::string dir = test::makeTempDir("clitolbad");
  for (const std::string& extra : {std::string(" --tolerance 0.01 --checkpoint ") + dir + "/c.ckpt",
                                   std::string(" --tolerance 0.01 --window-rmax 0.2"), std::string(" --tolerance 1e-6"),
                                   std::string(" --tolerance 0.7")}) {
    const auto r = test::runCommand(rsmref() + " reference" + kSmall + extra + " -o " + dir + "/x.exr");
    EXPECT_NE(r.exitCode, 0) << extra;
    EXPECT_NE(r.err.find("tolerance"), std::string::npos) << extra << ": " << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir + "/x.exr")) << extra;
  }
}

}  // namespace
}  // namespace rsmref
