// scripts/reference-convergence: the reference at RSM N and N/2 and the per-pixel relative difference of E_ind's
// luminance, checked against the same statistics computed here from the two renders it wrote.
#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/analysis/metrics.h"
#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref {
namespace {

std::vector<double> luminance(const Image& img, std::vector<float>& mask) {
  const int r = img.requireChannel("E_ind.R"), g = img.requireChannel("E_ind.G"), b = img.requireChannel("E_ind.B");
  const int m = img.requireChannel("mask"), nc = img.channelCount();
  std::vector<double> l;
  for (size_t p = 0; p < img.pixels.size() / nc; ++p) {
    const float* px = &img.pixels[p * nc];
    l.push_back(analysis::kLumR * px[r] + analysis::kLumG * px[g] + analysis::kLumB * px[b]);
    mask.push_back(px[m]);
  }
  return l;
}

TEST(CliConvergence, ReportsTheRelativeDifferenceOfTheTwoRenders) {
  const std::string dir = test::makeTempDir("conv");
  const std::string script = std::string(RSMREF_SOURCE_DIR) + "/scripts/reference-convergence";
  const auto run =
      test::runCommand(script + " --rsmref " + test::rsmrefBinary() + " --rsm-size 32 --resolution 24x24 -o " + dir);
  ASSERT_EQ(run.exitCode, 0) << run.err;
  const auto j = nlohmann::json::parse(run.out);
  EXPECT_EQ(j["rsmSizes"], nlohmann::json({32, 16}));
  std::vector<float> mf, mc;
  const std::vector<double> fine = luminance(readImage(dir + "/rsm-32.exr"), mf),
                            coarse = luminance(readImage(dir + "/rsm-16.exr"), mc);
  ASSERT_EQ(fine.size(), coarse.size());
  double mean = 0.0;
  int lit = 0;
  for (size_t p = 0; p < fine.size(); ++p)
    if (mf[p] > 0) mean += fine[p], ++lit;
  mean /= lit;
  std::vector<double> d;
  for (size_t p = 0; p < fine.size(); ++p)
    if (mf[p] > 0 && mc[p] > 0 && fine[p] > 1e-3 * mean) d.push_back(std::abs(fine[p] - coarse[p]) / fine[p]);
  std::sort(d.begin(), d.end());
  ASSERT_GT(d.size(), 100u);
  EXPECT_EQ(j["pixels"].get<size_t>(), d.size());
  EXPECT_NEAR(j["max"].get<double>(), d.back(), 1e-6 * d.back());
  const double rank = 0.9 * (d.size() - 1);
  const size_t lo = static_cast<size_t>(rank);
  const double p90 = d[lo] + (rank - lo) * (d[std::min(lo + 1, d.size() - 1)] - d[lo]);
  EXPECT_NEAR(j["p90"].get<double>(), p90, 1e-6 * p90);
  // Halving the RSM changes the answer, by less than its size: 0 < p50 <= p90 <= max < 1.
  EXPECT_GT(j["p50"].get<double>(), 0.0);
  EXPECT_LE(j["p50"].get<double>(), j["p90"].get<double>());
  EXPECT_LE(j["p90"].get<double>(), j["max"].get<double>());
  EXPECT_LT(j["max"].get<double>(), 1.0);
  test::expectRefusal(script + " --rsm-size 33 -o " + dir, {"--rsm-size", "even"});
}

}  // namespace
}  // namespace rsmref
