// The ETA (reference/gather/progress.h) on synthetic progress: tiles rendered in spreadOrder make the time per pair
// so far a fair estimate of the rest even where cost varies across the image; in image order it was not.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "reference/gather/gather.h"
#include "reference/gather/progress.h"

namespace rsmref {
namespace {

TEST(GatherProgress, SpreadOrderIsAPermutationWhosePrefixesCoverTheList) {
  for (int n : {1, 2, 7, 64, 100, 257}) {
    std::vector<int> tiles;
    for (int t = 0; t < n; ++t) tiles.push_back(3 * t + 1);
    std::vector<int> order = spreadOrder(tiles);
    ASSERT_EQ(order.size(), tiles.size());
    std::vector<int> sorted = order;
    std::sort(sorted.begin(), sorted.end());
    EXPECT_EQ(sorted, tiles);
  }
  // 64 tiles: the first 2^k hold one tile of each run of 64 / 2^k.
  std::vector<int> tiles(64);
  for (int t = 0; t < 64; ++t) tiles[t] = t;
  const std::vector<int> order = spreadOrder(tiles);
  for (int k = 0; k <= 6; ++k) {
    const int prefix = 1 << k, run = 64 / prefix;
    std::vector<int> perRun(static_cast<size_t>(prefix), 0);
    for (int j = 0; j < prefix; ++j) perRun[static_cast<size_t>(order[static_cast<size_t>(j)] / run)] += 1;
    for (int c : perRun) EXPECT_EQ(c, 1) << "prefix " << prefix;
  }
}

// The worst error of the ETA while a fraction from to until of the tiles is done, relative to the time left (or, with
// ofTotal, to the whole run's), tiles of equal pairs whose cost is 1 in the top half of the image and 4 in the
// bottom half (the several-lights scene's shape).
double worstEtaError(const std::vector<int>& order, double from, double until, bool ofTotal) {
  const int n = static_cast<int>(order.size());
  auto cost = [n](int t) { return t < n / 2 ? 1.0 : 4.0; };
  double total = 0.0;
  for (int t : order) total += cost(t);
  GatherProgress p;
  p.tilesTotal = n;
  p.pairsTotal = static_cast<uint64_t>(n) * 1000;
  double worst = 0.0;
  for (int j = 0; j < n - 1; ++j) {
    p.seconds += cost(order[static_cast<size_t>(j)]);
    p.tilesDone = j + 1;
    p.pairsDone = static_cast<uint64_t>(j + 1) * 1000;
    if (p.tilesDone < from * n || p.tilesDone > until * n) continue;
    const double left = total - p.seconds;
    worst = std::max(worst, std::abs(etaSeconds(p) - left) / (ofTotal ? total : left));
  }
  return worst;
}

TEST(GatherProgress, EtaIsHonestInSpreadOrderAndWasNotInImageOrder) {
  std::vector<int> image(256);
  for (int t = 0; t < 256; ++t) image[t] = t;
  // In image order, at 50 % the ETA reads the cheap half's rate: 128 s where 512 s remain.
  EXPECT_GT(worstEtaError(image, 0.1, 0.9, false), 0.7);
  // Spread over the image, from an eighth of the tiles on it is within 3 % of the run's time, and within 10 % of
  // the time left until three quarters are done (near the end one expensive tile is a large share of what is left).
  const std::vector<int> spread = spreadOrder(image);
  EXPECT_LT(worstEtaError(spread, 0.125, 1.0, true), 0.03);
  EXPECT_LT(worstEtaError(spread, 0.125, 0.75, false), 0.10);
}

TEST(GatherProgress, EtaCountsTheFramesLeft) {
  GatherProgress p;
  p.pairsTotal = 1000;
  p.pairsDone = 250;
  p.seconds = 10.0;
  EXPECT_DOUBLE_EQ(etaSeconds(p), 30.0);
  // Frame 1 of 4 (0-based) a quarter done: 30 s left in it, two more frames of 40 s.
  EXPECT_DOUBLE_EQ(etaSeconds(p, 1, 4), 30.0 + 2 * 40.0);
  p.pairsDone = 0;
  EXPECT_LT(etaSeconds(p), 0.0);  // unknown before any pair
  p.pairsDone = 1000;
  EXPECT_EQ(etaSeconds(p), 0.0);
}

// The line printed once a thirty-second of the pairs is done, even where plain lines are throttled (a log file):
// the whole run's estimate, before the run ends.
TEST(GatherProgress, PrintsTheEstimatedTotalOnceEarly) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    ProgressLine line(false, f, 1e9);  // not a terminal; no plain line until the end
    GatherProgress p;
    p.tilesTotal = 64;
    p.pairsTotal = 64 * 100;
    for (int t = 1; t <= 64; ++t) {
      p.tilesDone = t;
      p.pairsDone = static_cast<uint64_t>(t) * 100;
      p.seconds = 2.0 * t;  // 2 s a tile: 128 s in all
      line.update(p);
    }
    line.finish();
  }
  std::rewind(f);
  std::string text;
  char buf[256];
  while (std::fgets(buf, sizeof buf, f)) text += buf;
  std::fclose(f);
  const size_t first = text.find("estimated total");
  ASSERT_NE(first, std::string::npos) << text;
  EXPECT_EQ(text.find("estimated total", first + 1), std::string::npos) << text;
  EXPECT_NE(text.find("estimated total 2m08s (from 2 of 64 tiles"), std::string::npos) << text;
  EXPECT_LT(first, text.find("100.0%")) << text;
}

}  // namespace
}  // namespace rsmref
