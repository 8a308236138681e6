// The certified reference (reference/gather/certified_gather.h, `reference --tolerance ε`): against the exact sum on
// every bundled and every shared scene, the true per-pixel error never exceeds the written bound E_ind_bound, and the
// bound is within ε of the value; at ε = 0 the bits are the exact sum's and the bound is 0; it sums fewer terms; and a
// tile whose cut would cost more than its exact sum is summed exactly.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <gtest/gtest.h>

#include "common/raster/gbuffer_render.h"
#include "common/raster/light_rsms.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "reference/gather/certified_gather.h"
#include "reference/gather/gather.h"
#include "reference/gather/gather_set.h"
#include "reference/gather/light_tree.h"
#include "tests/support.h"
#include "tests/test_gather_fixtures.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;

struct SceneCase {
  std::string name, gltfDir, setupFile;  // setupFile empty: the glTF's own camera and lights
};

std::vector<SceneCase> bundledScenes() {
  std::vector<SceneCase> cases;
  for (const char* name : {"cornell-box", "leak-wall", "open-plane", "several-lights", "white-room"})
    cases.push_back({name, test::dataDir() + "/" + name, ""});
  return cases;
}

std::vector<SceneCase> sharedScenes() {
  std::vector<SceneCase> cases;
  const std::string shared = test::sharedDir();
  if (shared.empty()) return cases;
  for (const auto& entry : fs::directory_iterator(test::dataDir() + "/setups")) {
    const std::string name = entry.path().stem().string();
    if (fs::is_directory(shared + "/scenes/" + name))
      cases.push_back({name, shared + "/scenes/" + name, entry.path().string()});
  }
  std::sort(cases.begin(), cases.end(), [](const SceneCase& a, const SceneCase& b) { return a.name < b.name; });
  return cases;
}

// One scene's inputs at a small size: its lights' RSMs and a G-buffer.
struct Inputs {
  Scene scene;
  std::vector<LightRsms> lights;
  GBuffer gbuffer;
  Inputs(const SceneCase& c, int rsmSize, int pixels) {
    scene = loadGltf(resolveScenePath(c.gltfDir));
    const ResolvedSetup setup =
        resolveSetup(scene, c.setupFile.empty() ? SetupOverrides{} : parseSetupFile(c.setupFile));
    RsmOptions ro;
    ro.size = rsmSize;
    lights = renderLightRsms(scene, setup.lights, ro);
    Camera cam = setup.camera;
    cam.width = cam.height = pixels;
    gbuffer = renderGBuffer(scene, cam, lights[0], GBufferOptions{});
  }
};

// Every pixel and channel: |certified − exact| ≤ bound, bound ≤ ε · exact (+ the outputs' float rounding, which the
// bound also covers), and E_ind_novis's error within the bound and its own float rounding. Returns the largest error /
// (ε · value) seen, for the log.
double expectWithinBound(const GatherResult& exact, const GatherResult& certified, float tolerance,
                         const std::string& what) {
  EXPECT_TRUE(exact.complete && certified.complete) << what;
  EXPECT_TRUE(exact.eIndBound.empty()) << what;
  EXPECT_EQ(certified.eIndBound.size(), exact.eInd.size()) << what;
  double worst = 0.0;
  int failures = 0;
  for (size_t i = 0; i < exact.eInd.size() && i < certified.eIndBound.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const double e = exact.eInd[i][c], b = certified.eIndBound[i][c];
      const double err = std::abs(double(certified.eInd[i][c]) - e);
      const double errNoVis = std::abs(double(certified.eIndNoVis[i][c]) - double(exact.eIndNoVis[i][c]));
      const double noVis = exact.eIndNoVis[i][c];
      const bool ok = err <= b && errNoVis <= b + 1e-6 * noVis && b <= (double(tolerance) + 1e-5) * e && b >= 0.0;
      if (!ok && ++failures <= 5)
        ADD_FAILURE() << what << ": pixel " << i << " channel " << c << ": exact " << e << ", certified "
                      << certified.eInd[i][c] << " (error " << err << ", no-visibility error " << errNoVis
                      << "), bound " << b << ", ε·exact " << tolerance * e;
      if (e > 0.0) worst = std::max(worst, err / (double(tolerance) * e));
    }
  return worst;
}

void checkScene(const SceneCase& c) {
  const Inputs in(c, 16, 24);
  const EmbreeScene embree(in.scene);
  GatherOptions options;
  const GatherResult exact = gatherReference(GatherSet(embree, in.lights, in.gbuffer, options));
  options.exactWhenCheaper = false;  // the cut's own bound is under test, in every tile
  for (float tolerance : {0.005f, 0.1f}) {
    options.tolerance = tolerance;
    const GatherResult certified = gatherReference(GatherSet(embree, in.lights, in.gbuffer, options));
    const std::string what = c.name + " at tolerance " + std::to_string(tolerance);
    const double worst = expectWithinBound(exact, certified, tolerance, what);
    std::printf(
        "%s: %llu pixel-light terms evaluated (the exact sum: %llu pairs with G > 0); largest error %.3f of ε · "
        "value\n",
        what.c_str(), static_cast<unsigned long long>(certified.counters.termsEvaluated),
        static_cast<unsigned long long>(exact.counters.pairs - exact.counters.culled), worst);
    EXPECT_GT(certified.counters.termsEvaluated, 0u) << what;
  }
}

TEST(CertifiedGather, TheErrorIsWithinTheBoundOnEveryBundledScene) {
  for (const SceneCase& c : bundledScenes()) checkScene(c);
}

TEST(CertifiedGather, TheErrorIsWithinTheBoundOnEverySharedScene) {
  RSMREF_REQUIRE_SHARED();
  const std::vector<SceneCase> cases = sharedScenes();
  if (cases.empty()) GTEST_SKIP() << "no shared scene of data/setups is in ../shared/scenes: nothing to check";
  for (const SceneCase& c : cases) checkScene(c);
}

TEST(CertifiedGather, ToleranceZeroIsTheExactSumWithABoundOfZero) {
  const Inputs in(bundledScenes()[3], 16, 24);  // several-lights: two spots and a point light's six faces
  const EmbreeScene embree(in.scene);
  GatherOptions options;
  const GatherResult exact = gatherReference(GatherSet(embree, in.lights, in.gbuffer, options));
  options.tolerance = 0.0f;
  const GatherResult zero = gatherReference(GatherSet(embree, in.lights, in.gbuffer, options));
  ASSERT_EQ(zero.eInd.size(), exact.eInd.size());
  EXPECT_EQ(std::memcmp(zero.eInd.data(), exact.eInd.data(), exact.eInd.size() * sizeof(glm::vec3)), 0);
  EXPECT_EQ(std::memcmp(zero.eIndNoVis.data(), exact.eIndNoVis.data(), exact.eInd.size() * sizeof(glm::vec3)), 0);
  ASSERT_EQ(zero.eIndBound.size(), exact.eInd.size());
  for (const glm::vec3& b : zero.eIndBound) EXPECT_EQ(b, glm::vec3(0.0f));
  EXPECT_EQ(zero.counters.raysCast, exact.counters.raysCast);
}

// A small receiver square under one corner of a wide emitter half a metre above it, nothing between: most of the
// emitter is far and adds little (the kernel falls as 1/d⁴), so the tree bounds it in a few clusters and the certified
// mode sums far fewer terms and casts far fewer rays than the exact sum, each of whose pairs has G > 0.
TEST(CertifiedGather, ItSumsFewerTermsAndCastsFewerRays) {
  Scene scene;
  test::addQuad(scene, {0, 0, 0.25f}, {0.25f, 0, 0}, {0, 0, -0.25f});
  test::addQuad(scene, {-0.5f, 0.5f, -0.5f}, {6, 0, 0}, {0, 0, 6});
  const Rsm rsm = test::makeRsm(
      test::squareEmitter({-0.5f, 0.5f, -0.5f}, {1, 0, 0}, {0, 0, 1}, 6.0f, 64, {0, -1, 0}, {4.0f, 2.0f, 1.0f}));
  const GBuffer gbuffer = test::squareReceiver({0, 0, 0}, {1, 0, 0}, {0, 0, 1}, 0.25f, 16, {0, 1, 0});
  const EmbreeScene embree(scene);
  GatherOptions options;
  options.certainVisibility = false;  // every pair with G > 0 casts its ray: the count to beat
  const GatherResult exact = gatherReference(embree, rsm, gbuffer, options);
  options.tolerance = 0.05f;
  options.exactWhenCheaper = false;  // the cut's counts are under test
  const GatherResult certified = gatherReference(embree, rsm, gbuffer, options);
  expectWithinBound(exact, certified, options.tolerance, "wide emitter");
  const uint64_t terms = exact.counters.pairs - exact.counters.culled;
  std::printf("wide emitter at 5 %%: %llu terms and %llu rays against %llu and %llu\n",
              static_cast<unsigned long long>(certified.counters.termsEvaluated),
              static_cast<unsigned long long>(certified.counters.raysCast), static_cast<unsigned long long>(terms),
              static_cast<unsigned long long>(exact.counters.raysCast));
  EXPECT_EQ(terms, exact.counters.pairs);
  EXPECT_LT(certified.counters.termsEvaluated * 4, terms);
  EXPECT_LT(certified.counters.raysCast * 4, exact.counters.raysCast);
}

// Where a tile's cut is on course to cost more than its exact sum, the tile is summed exactly: the exact render's
// bits, a bound of 0, and the tile counted. On several-lights at 0.5 % the cut would sum most terms on their own, at
// ten pairs' cost or more each (certified_gather.cpp), so every tile is. Where a few bright lights carry most of
// the light and many dim ones the rest, the cut sums the few and bounds the many in a few clusters: no tile is
// summed exactly, and the cut's bound holds.
void expectSameValues(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(glm::vec3)), 0) << what << ": not the same bits";
}

TEST(CertifiedGather, ATileWhoseCutWouldCostMoreIsSummedExactly) {
  const Inputs in(bundledScenes()[3], 16, 24);  // several-lights
  const EmbreeScene embree(in.scene);
  GatherOptions options;
  const GatherResult exact = gatherReference(GatherSet(embree, in.lights, in.gbuffer, options));
  options.tolerance = 0.005f;
  const GatherResult certified = gatherReference(GatherSet(embree, in.lights, in.gbuffer, options));
  EXPECT_EQ(certified.counters.tilesSummedExactly, static_cast<uint64_t>(certified.tileDone.size()));
  expectSameValues(certified.eInd, exact.eInd, "E_ind");
  expectSameValues(certified.eIndNoVis, exact.eIndNoVis, "E_ind_novis");
  for (size_t l = 0; l < exact.lightInd.size(); ++l)
    expectSameValues(certified.lightInd[l], exact.lightInd[l], "light");
  for (const glm::vec3& b : certified.eIndBound) EXPECT_EQ(b, glm::vec3(0.0f));
  // The abandoned cuts' work is counted on top of the exact sum's.
  EXPECT_GT(certified.counters.termsEvaluated, 0u);
  EXPECT_GE(certified.counters.raysCast, exact.counters.raysCast);
  EXPECT_EQ(certified.counters.pairs, exact.counters.pairs);
}

// A small bright emitter just over a receiver and a wide dim one far above: the cut sums the bright one's 16 lights
// and bounds the 65,536 others in a few clusters.
struct BrightAndDimEmitters {
  Scene scene;
  Rsm rsm;
  GBuffer gbuffer;
  BrightAndDimEmitters() {
    test::addQuad(scene, {0, 0, 0.25f}, {0.25f, 0, 0}, {0, 0, -0.25f});
    std::vector<test::Vpl> vpls =
        test::squareEmitter({0, 0.3f, 0}, {1, 0, 0}, {0, 0, 1}, 0.25f, 4, {0, -1, 0}, {8, 4, 2});
    const std::vector<test::Vpl> far =
        test::squareEmitter({-3, 3, -3}, {1, 0, 0}, {0, 0, 1}, 6.0f, 256, {0, -1, 0}, {0.4f, 0.2f, 0.1f});
    vpls.insert(vpls.end(), far.begin(), far.end());
    rsm = test::makeRsm(vpls);
    gbuffer = test::squareReceiver({0, 0, 0}, {1, 0, 0}, {0, 0, 1}, 0.25f, 8, {0, 1, 0});
  }
};

TEST(CertifiedGather, ATileWhoseCutCostsLessIsCut) {
  const BrightAndDimEmitters e;
  const Scene& scene = e.scene;
  const Rsm& rsm = e.rsm;
  const GBuffer& gbuffer = e.gbuffer;
  const EmbreeScene embree(scene);
  GatherOptions options;
  const GatherResult exact = gatherReference(embree, rsm, gbuffer, options);
  options.tolerance = 0.05f;
  const GatherResult certified = gatherReference(embree, rsm, gbuffer, options);
  std::printf("bright and dim emitters at 5 %%: %llu terms, %llu clusters bounded for %llu pairs\n",
              static_cast<unsigned long long>(certified.counters.termsEvaluated),
              static_cast<unsigned long long>(certified.counters.clustersBounded),
              static_cast<unsigned long long>(certified.counters.pairs));
  EXPECT_EQ(certified.counters.tilesSummedExactly, 0u);
  EXPECT_LT((certified.counters.termsEvaluated + certified.counters.clustersBounded) * 10, certified.counters.pairs);
  expectWithinBound(exact, certified, options.tolerance, "bright and dim emitters at 5 %");
}

// The cut's budget tested after every step (the mode's) against after each pixel's whole cut (the plain
// definition): every tile the same bits and the same counts where it is cut; where it is summed exactly the same bits
// and fewer steps: the abandoned cut stopped within a step of its budget (pixel i's: (i + 1) · lights / 10 steps,
// certified_gather.cpp), where after the pixel it ran on to the pixel's end. Returns the tiles abandoned and cut, and
// both checks' steps in the abandoned tiles.
struct BudgetCounts {
  uint64_t abandoned = 0, cut = 0, stepsEach = 0, stepsPlain = 0, budget = 0;
};

BudgetCounts expectSameTilesEitherCheck(const GatherSet& set, const std::string& what) {
  BudgetCounts counts;
  for (int t = 0; t < set.tileCount(); ++t) {
    const TileResult each = renderCertifiedTile(set, t, CutBudgetCheck::EveryStep);
    const TileResult plain = renderCertifiedTile(set, t, CutBudgetCheck::AfterEachPixel);
    const std::string tile = what + ", tile " + std::to_string(t);
    expectSameValues(each.eInd, plain.eInd, tile.c_str());
    expectSameValues(each.eIndNoVis, plain.eIndNoVis, tile.c_str());
    expectSameValues(each.eIndBound, plain.eIndBound, tile.c_str());
    expectSameValues(each.lightInd, plain.lightInd, tile.c_str());
    expectSameValues(each.lightIndNoVis, plain.lightIndNoVis, tile.c_str());
    EXPECT_EQ(each.counters.tilesSummedExactly, plain.counters.tilesSummedExactly) << tile;
    EXPECT_EQ(each.counters.pairs, plain.counters.pairs) << tile;
    const uint64_t eachSteps = each.counters.termsEvaluated + each.counters.clustersBounded;
    const uint64_t plainSteps = plain.counters.termsEvaluated + plain.counters.clustersBounded;
    if (plain.counters.tilesSummedExactly == 0) {
      ++counts.cut;
      EXPECT_EQ(eachSteps, plainSteps) << tile;
      EXPECT_EQ(each.counters.raysCast, plain.counters.raysCast) << tile;
      continue;
    }
    ++counts.abandoned;
    counts.stepsEach += eachSteps;
    counts.stepsPlain += plainSteps;
    counts.budget += set.vplCount() / 10;  // the first pixel's
    EXPECT_LE(eachSteps, plainSteps) << tile;
  }
  return counts;
}

TEST(CertifiedGather, TheBudgetTestedAfterEveryStepAbandonsTheSameTiles) {
  const Inputs in(bundledScenes()[3], 16, 40);  // several-lights, 40×40: whole and partial tiles
  const EmbreeScene embree(in.scene);
  for (float tolerance : {0.005f, 0.05f, 0.5f}) {
    GatherOptions options;
    options.tolerance = tolerance;
    const GatherSet set(embree, in.lights, in.gbuffer, options);
    const std::string what = "several-lights at " + std::to_string(tolerance);
    const BudgetCounts c = expectSameTilesEitherCheck(set, what);
    std::printf("%s: %llu tiles abandoned (%llu steps, after each pixel %llu; first pixels' budgets %llu), %llu cut\n",
                what.c_str(), static_cast<unsigned long long>(c.abandoned),
                static_cast<unsigned long long>(c.stepsEach), static_cast<unsigned long long>(c.stepsPlain),
                static_cast<unsigned long long>(c.budget), static_cast<unsigned long long>(c.cut));
    // Every tile abandoned at its first pixel, within a step (two bounds) of its budget.
    EXPECT_EQ(c.abandoned, static_cast<uint64_t>(set.tileCount())) << what;
    EXPECT_LE(c.stepsEach, c.budget + 2 * c.abandoned) << what;
    EXPECT_GT(c.stepsPlain, 5 * c.stepsEach) << what;
  }
  // Cut at 5 %; at 0.01 % the dim many must be refined too, and the tile is abandoned.
  const BrightAndDimEmitters e;
  const EmbreeScene emitters(e.scene);
  uint64_t cut = 0, abandoned = 0;
  for (float tolerance : {0.05f, 0.0001f}) {
    GatherOptions options;
    options.tolerance = tolerance;
    const GatherSet set(emitters, e.rsm, e.gbuffer, options);
    const std::string what = "bright and dim emitters at " + std::to_string(tolerance);
    const BudgetCounts c = expectSameTilesEitherCheck(set, what);
    std::printf("%s: %llu tiles abandoned (%llu steps, after each pixel %llu), %llu cut\n", what.c_str(),
                static_cast<unsigned long long>(c.abandoned), static_cast<unsigned long long>(c.stepsEach),
                static_cast<unsigned long long>(c.stepsPlain), static_cast<unsigned long long>(c.cut));
    cut += c.cut;
    abandoned += c.abandoned;
  }
  EXPECT_GT(cut, 0u);
  EXPECT_GT(abandoned, 0u);
}

// The bounds of a cluster hold for every light in it, at points all around it (the kernel as the gather evaluates it):
// the sum of its lights' terms lies between clusterLowerBound and clusterBound.
TEST(CertifiedGather, AClusterBoundHoldsForEachOfItsLights) {
  std::vector<glm::vec3> p, n, flux;
  std::vector<float> area;
  uint32_t seed = 1;
  auto uniform = [&]() {
    seed = seed * 1664525u + 1013904223u;
    return float(seed >> 8) / float(1 << 24);
  };
  for (int i = 0; i < 200; ++i) {
    p.push_back(glm::vec3(uniform(), uniform(), uniform()) * 0.3f);
    n.push_back(glm::normalize(glm::vec3(uniform() - 0.5f, 1.0f, uniform() - 0.5f)));
    flux.push_back(glm::vec3(uniform(), uniform(), uniform()));
    area.push_back(1e-3f * (0.5f + uniform()));
  }
  const std::vector<glm::vec3> none(p.size(), glm::vec3(1e30f)), noneUpper(p.size(), glm::vec3(-1e30f));
  LightTreeInput in{p.data(), n.data(), flux.data(), area.data(), none.data(), noneUpper.data(), p.size()};
  const LightTree tree = buildLightTree(in);
  const std::vector<ClusterMoments> moments = clusterMoments(tree, in);
  ASSERT_EQ(tree.clusters.size(), 2 * p.size() - 1);
  for (const VplKernel kernel : {VplKernel{}, VplKernel{KernelKind::Thesis, false, 0.05f}}) {
    int bounded = 0, lowerPositive = 0, estimated = 0;
    double tightest = 0.0;  // the largest error / half-width seen
    for (int k = 0; k < 300; ++k) {
      const glm::vec3 x = glm::vec3(uniform() - 0.3f, uniform() * 2.0f - 0.5f, uniform() - 0.3f) * 2.0f;
      const glm::vec3 nx = glm::normalize(glm::vec3(uniform() - 0.5f, uniform() - 0.5f, uniform() - 0.5f));
      // Each cluster's lights: the sum of their terms against the cluster's bound.
      std::vector<glm::dvec3> sum(tree.clusters.size(), glm::dvec3(0.0));
      for (size_t c = tree.clusters.size(); c-- > 0;) {
        const LightCluster& cl = tree.clusters[c];
        if (cl.leaf()) {
          const uint32_t l = cl.light;
          sum[c] = glm::dvec3(flux[l] * vplGeometryTerm(kernel, x, nx, p[l], n[l], area[l]));
        } else {
          sum[c] = sum[static_cast<size_t>(cl.left)] + sum[static_cast<size_t>(cl.right)];
        }
      }
      for (size_t c = 0; c < tree.clusters.size(); ++c) {
        glm::dvec3 b, lower;
        if (!clusterBound(kernel, tree.clusters[c], x, nx, b)) continue;
        ++bounded;
        for (int ch = 0; ch < 3; ++ch) ASSERT_LE(sum[c][ch], b[ch]) << "cluster " << c << " at point " << k;
        ASSERT_TRUE(clusterLowerBound(kernel, tree.clusters[c], x, nx, lower));
        glm::dvec3 estimate, halfWidth;
        if (clusterEstimate(kernel, tree.clusters[c], moments[c], x, nx, estimate, halfWidth)) {
          ++estimated;
          for (int ch = 0; ch < 3; ++ch)
            if (halfWidth[ch] > 0.0) tightest = std::max(tightest, std::abs(sum[c][ch] - estimate[ch]) / halfWidth[ch]);
          for (int ch = 0; ch < 3; ++ch)
            ASSERT_LE(std::abs(sum[c][ch] - estimate[ch]), halfWidth[ch])
                << "cluster " << c << " at point " << k << " sum " << sum[c][ch] << " estimate " << estimate[ch]
                << " leaf " << tree.clusters[c].leaf() << " lower " << lower[ch] << " upper " << b[ch] << " kernel "
                << int(kernel.kind);
        }
        if (lower.x > 0.0) ++lowerPositive;
        for (int ch = 0; ch < 3; ++ch) ASSERT_LE(lower[ch], sum[c][ch]) << "cluster " << c << " at point " << k;
      }
    }
    EXPECT_GT(bounded, 1000);
    EXPECT_GT(lowerPositive, 100);  // the lower bound is not just 0
    EXPECT_GT(estimated, 100);
    std::printf("kernel %d: %d clusters estimated, the largest error %.3g of the half-width\n", int(kernel.kind),
                estimated, tightest);
    EXPECT_GT(tightest, 0.1);  // somewhere the bound is within ten times the error: not loose for nothing
  }
}

// A flat square of 8×8 lights facing a point off its axis: the second-order estimate's half-width relative to the value
// falls as (size / distance)², four times at twice the distance, where the first-order interval [lower, upper] only
// narrows about twice (on the axis it narrows as the square too: the cosines and the distance are stationary there).
TEST(CertifiedGather, TheSecondOrderEstimateNarrowsAsTheSquareOfSizeOverDistance) {
  std::vector<glm::vec3> p, n, flux;
  std::vector<float> area;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) {
      p.push_back(glm::vec3((float(i) + 0.5f) / 8.0f - 0.5f, 0.0f, (float(j) + 0.5f) / 8.0f - 0.5f) * 0.2f);
      n.push_back(glm::vec3(0, 1, 0));
      flux.push_back(glm::vec3(1.0f, 0.5f + 0.01f * float(i), 0.25f));
      area.push_back(0.025f * 0.025f);
    }
  const std::vector<glm::vec3> none(p.size(), glm::vec3(1e30f)), noneUpper(p.size(), glm::vec3(-1e30f));
  const LightTreeInput in{p.data(), n.data(), flux.data(), area.data(), none.data(), noneUpper.data(), p.size()};
  const LightTree tree = buildLightTree(in);
  const std::vector<ClusterMoments> moments = clusterMoments(tree, in);
  struct Widths {
    double second, first;
  };
  auto widthsAt = [&](float distance) {
    const glm::vec3 x(0.7f * distance, distance, 0.2f * distance), nx(0, -1, 0);
    glm::dvec3 estimate, halfWidth, lower, upper;
    EXPECT_TRUE(clusterEstimate(VplKernel{}, tree.clusters[0], moments[0], x, nx, estimate, halfWidth));
    EXPECT_TRUE(clusterBound(VplKernel{}, tree.clusters[0], x, nx, upper));
    EXPECT_TRUE(clusterLowerBound(VplKernel{}, tree.clusters[0], x, nx, lower));
    double sum = 0.0;
    for (size_t l = 0; l < p.size(); ++l) sum += flux[l].y * vplGeometryTerm(VplKernel{}, x, nx, p[l], n[l], area[l]);
    EXPECT_LE(std::abs(sum - estimate.y), halfWidth.y);
    return Widths{halfWidth.y / estimate.y, (upper.y - lower.y) / (upper.y + lower.y)};
  };
  const Widths near = widthsAt(1.0f), far = widthsAt(2.0f);
  std::printf("relative half-widths at 1 and 2 m: second order %.3g, %.3g; first order %.3g, %.3g\n", near.second,
              far.second, near.first, far.first);
  EXPECT_GT(near.second / far.second, 3.5);
  EXPECT_LT(near.first / far.first, 2.5);
}

}  // namespace
}  // namespace rsmref
