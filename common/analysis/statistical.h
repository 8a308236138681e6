#pragma once
// Statistical validation of a port whose random numbers differ from the golden's (`rsmref validate
// --statistical`, docs/port-contract.md §18).
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/analysis/validate.h"
#include "common/core/image.h"

namespace rsmref::analysis {

// --statistical: per-tile means of a port whose random numbers differ from the golden's.
// For each tile of tileSize² pixels valid in both, the paired differences d = Y(port) − Y(golden) of the
// luminance of channel triplet `base` have mean 0 under H0 (same expectation per pixel, independent noise), so
// t = mean(d) / (sd(d)/√n) follows Student's t with n − 1 degrees of freedom; the two-sided p-values of all tiles
// are corrected with Holm's step-down method, which keeps the probability of any false alarm over all tiles
// (the family-wise error rate) at most alpha. Tiles with fewer than 2 pixels are not tested; a tile with
// sd = 0 has p = 1 when mean(d) = 0, else p = 0.
struct TileTest {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int64_t n = 0;
  double meanPort = 0, meanGolden = 0, meanDiff = 0, sd = 0, t = 0, p = 1;
  double holmThreshold = 0;  // the α/(m − rank) this tile's p was held against (0 when not reached)
  bool rejected = false;
};
struct StatisticalResult {
  int tileSize = 8;
  double alpha = 0.01;
  int tested = 0, rejected = 0;
  double minP = 1;
  std::vector<TileTest> tiles;
  Verdict verdict = Verdict::Pass;
};
StatisticalResult statisticalCompare(const Image& port, const Image& golden, const std::string& base, int tileSize,
                                     double alpha);

// Two-sided p-value of Student's t with nu degrees of freedom: I_{ν/(ν+t²)}(ν/2, 1/2).
double studentTwoSidedP(double t, double nu);
// Regularized incomplete beta I_x(a, b) (continued fraction, Numerical Recipes 6.4).
double regularizedIncompleteBeta(double x, double a, double b);

nlohmann::json statisticalJson(const StatisticalResult& s);

}  // namespace rsmref::analysis
