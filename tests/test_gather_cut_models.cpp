// How large a certified cut (certified_gather.h) must be under three models of what is known of an unrefined cluster,
// measured per pixel against each light's exact term (its own ray): the question is which bound is worth building.
//   (a) today:       [0, Φ·Ĝmax]                     (visibility only known to lie in [0, 1])
//   (b) visibility:  [Φ·Ĝmin, Φ·Ĝmax] where every light of the cluster is visible from x, 0 where none is, else (a):
//                    an oracle for proofs of a whole cluster's visibility (certain_visibility.h), which can only do
//                    less
//   (c) second order: (b), and where every light is visible the estimate Φ_C·G(centroid) with a half-width of its
//                    actual error: an oracle for any rigorous second-order bound, which can only be wider
//   (d) bounded 2nd: (b), and where every light is visible clusterEstimate's estimate and half-width (light_tree.h)
// A cut refines the cluster of widest interval until Σ half-widths ≤ ε · (R + Σ lower ends) (a lower bound of the
// exact value). Its steps are the clusters bounded and the lights summed on their own. The test asserts that every
// model's interval holds each cluster's true sum (and so Ĝmin and Ĝmax bound each light's kernel), and prints the
// cut sizes. RSMREF_CUT_MODELS="RSM PIXELS STRIDE [TILESTRIDE]" sets the sizes (default "16 24 7": small, for the
// suite); with TILESTRIDE every TILESTRIDE-th tile is also studied whole, for the cut its pixels would share.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <queue>

#include <gtest/gtest.h>

#include "common/core/vpl_kernel.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/light_rsms.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "reference/gather/gather.h"
#include "reference/gather/gather_set.h"
#include "reference/gather/light_tree.h"
#include "tests/support.h"

namespace rsmref {
namespace {

struct Sizes {
  int rsm = 16, pixels = 24, stride = 7;
  int tileStride = 0;  // > 0: also every tileStride-th tile whole, for the cut its pixels would share
};

Sizes sizesFromEnvironment() {
  Sizes s;
  if (const char* e = std::getenv("RSMREF_CUT_MODELS"))
    std::sscanf(e, "%d %d %d %d", &s.rsm, &s.pixels, &s.stride, &s.tileStride);
  return s;
}

double channelSum(const glm::dvec3& v) { return v.x + v.y + v.z; }

// One cluster's facts at one pixel: the true sums with and without visibility, whether all or none of its lights are
// visible, its flux-weighted centroid, mean normal and area (for the second-order estimate).
struct ClusterFacts {
  double sum = 0.0, sumNoVis = 0.0;
  bool allVisible = true, noneVisible = true;
  glm::dvec3 centroid{0.0}, normal{0.0};
  double flux = 0.0, area = 0.0;
};

struct Interval {
  double lo = 0.0, hi = 0.0;
  bool bounded = true;
};

enum class Model { Today, Visibility, SecondOrder, Rigorous };

class PixelStudy {
 public:
  PixelStudy(const Gather& g, const std::vector<ClusterMoments>& moments, const glm::vec3& x, const glm::vec3& n,
             const glm::vec3& end)
      : g_(g), moments_(moments), x_(x), n_(n) {
    const auto& cl = g.lightTree().clusters;
    facts_.resize(cl.size());
    GatherCounters counters;
    for (size_t c = cl.size(); c-- > 0;) {
      ClusterFacts& f = facts_[c];
      if (cl[c].leaf()) {
        glm::dvec3 a(0.0), aNoVis(0.0);
        g.addLightTerm(cl[c].light, x, n, end, a, aNoVis, counters);
        f.sum = channelSum(a);
        f.sumNoVis = channelSum(aNoVis);
        f.allVisible = f.sum == f.sumNoVis;
        f.noneVisible = f.sum == 0.0 && f.sumNoVis > 0.0;  // a light of G = 0 casts no ray: not known occluded
        f.flux = channelSum(cl[c].flux);
        f.centroid = glm::dvec3(cl[c].lower) * f.flux;
        f.normal = cl[c].axis * cl[c].maxNormal * f.flux;
        f.area = cl[c].minArea * f.flux;
      } else {
        const ClusterFacts &l = facts_[static_cast<size_t>(cl[c].left)], &r = facts_[static_cast<size_t>(cl[c].right)];
        f.sum = l.sum + r.sum;
        f.sumNoVis = l.sumNoVis + r.sumNoVis;
        f.allVisible = l.allVisible && r.allVisible;
        f.noneVisible = l.noneVisible && r.noneVisible;
        f.flux = l.flux + r.flux;
        f.centroid = l.centroid + r.centroid;
        f.normal = l.normal + r.normal;
        f.area = l.area + r.area;
      }
    }
    unclustered_ = glm::dvec3(0.0);
    glm::dvec3 noVis(0.0);
    g.addUnclusteredTerms(x, n, end, unclustered_, noVis, counters);
  }

  const ClusterFacts& facts(int32_t c) const { return facts_[static_cast<size_t>(c)]; }
  double exact() const { return facts_.empty() ? channelSum(unclustered_) : facts_[0].sum + channelSum(unclustered_); }
  double unclustered() const { return channelSum(unclustered_); }

  Interval interval(Model m, int32_t c) const {
    const LightCluster& cl = g_.lightTree().clusters[static_cast<size_t>(c)];
    const ClusterFacts& f = facts(c);
    glm::dvec3 hi, lo;
    Interval out;
    if (!clusterBound(g_.options().kernel, cl, x_, n_, hi)) {
      out.bounded = false;
      return out;
    }
    out.hi = channelSum(hi);
    EXPECT_LE(f.sumNoVis, out.hi * (1.0 + 1e-9) + 1e-30) << "upper bound of cluster " << c;
    if (m == Model::Today) return out;
    if (f.noneVisible) return {0.0, 0.0, true};
    if (!f.allVisible) return out;
    EXPECT_TRUE(clusterLowerBound(g_.options().kernel, cl, x_, n_, lo));
    out.lo = channelSum(lo);
    EXPECT_LE(out.lo, f.sum * (1.0 + 1e-9)) << "lower bound of cluster " << c;
    if (m == Model::Rigorous) {
      glm::dvec3 estimate, halfWidth;
      if (clusterEstimate(g_.options().kernel, cl, moments_[static_cast<size_t>(c)], x_, n_, estimate, halfWidth)) {
        EXPECT_LE(std::abs(channelSum(estimate) - f.sum), channelSum(halfWidth) * (1.0 + 1e-9))
            << "second-order estimate of cluster " << c;
        out.lo = std::max(out.lo, channelSum(estimate - halfWidth));
        out.hi = std::min(out.hi, channelSum(estimate + halfWidth));
      }
    }
    if (m == Model::SecondOrder && f.flux > 0.0) {
      const glm::vec3 y(f.centroid / f.flux), ny(f.normal / f.flux);
      const double estimate =
          f.flux * double(vplGeometryTerm(g_.options().kernel, x_, n_, y, ny, float(f.area / f.flux)));
      const double err = std::abs(estimate - f.sum);
      out.lo = std::max(out.lo, estimate - err);
      out.hi = std::min(out.hi, estimate + err);
    }
    return out;
  }

 private:
  const Gather& g_;
  const std::vector<ClusterMoments>& moments_;
  glm::vec3 x_, n_;
  std::vector<ClusterFacts> facts_;
  glm::dvec3 unclustered_{0.0};
};

struct CutSize {
  uint64_t terms = 0, bounds = 0;
};

// The greedy cut of one model over every gather's tree at one pixel; expanded (when given) gets the clusters it
// refined into their children, as (gather, cluster).
CutSize cutOf(const std::vector<PixelStudy>& studies, const std::vector<const Gather*>& gathers, Model m,
              double tolerance, std::vector<std::pair<size_t, int32_t>>* expanded = nullptr) {
  struct Entry {
    double width;
    Interval iv;
    size_t gather;
    int32_t cluster;
    bool operator<(const Entry& o) const { return width < o.width; }
  };
  std::priority_queue<Entry> heap;
  CutSize size;
  double r = 0.0, lowSum = 0.0, widthSum = 0.0;
  int unbounded = 0;
  auto push = [&](size_t g, int32_t c) {
    ++size.bounds;
    const Interval iv = studies[g].interval(m, c);
    const double width = iv.bounded ? iv.hi - iv.lo : std::numeric_limits<double>::infinity();
    if (iv.bounded && !(iv.hi > 0.0)) return;
    if (!iv.bounded)
      ++unbounded;
    else {
      lowSum += iv.lo;
      widthSum += width;
    }
    heap.push({width, iv, g, c});
  };
  for (size_t g = 0; g < gathers.size(); ++g) {
    r += studies[g].unclustered();
    if (!gathers[g]->lightTree().clusters.empty()) push(g, 0);
  }
  while (!heap.empty()) {
    if (unbounded == 0 && 0.5 * widthSum <= tolerance * (r + lowSum)) break;
    const Entry e = heap.top();
    heap.pop();
    if (e.iv.bounded) {
      lowSum -= e.iv.lo;
      widthSum -= e.width;
    } else {
      --unbounded;
    }
    const LightCluster& cl = gathers[e.gather]->lightTree().clusters[static_cast<size_t>(e.cluster)];
    if (cl.leaf()) {
      ++size.terms;
      r += studies[e.gather].facts(e.cluster).sum;
    } else {
      if (expanded) expanded->push_back({e.gather, e.cluster});
      push(e.gather, cl.left);
      push(e.gather, cl.right);
    }
  }
  return size;
}

// The cut a tile's pixels would share: the coarsest one that refines every pixel's own (its nodes: the children of
// every cluster some pixel refined that no pixel refined, and the roots none refined). Each pixel would evaluate each
// of its nodes (a bound, an estimate or, for a leaf, its term), in the tile's packets like the exact sum's pairs.
void studyTiles(const std::string& name, const GatherSet& set, const std::vector<const Gather*>& gathers,
                const std::vector<std::vector<ClusterMoments>>& moments, size_t pairsPerPixel, const Sizes& s) {
  const double tolerance = 0.005;
  const Model models[] = {Model::SecondOrder, Model::Rigorous};
  const char* modelNames[] = {"(c) + 2nd order", "(d) + bounded 2nd"};
  for (int m = 0; m < 2; ++m) {
    double nodes = 0.0, leaves = 0.0, perPixel = 0.0;
    int tiles = 0;
    size_t pixels = 0;
    for (int t = 0; t < set.tileCount(); t += s.tileStride) {
      std::vector<uint32_t> local;
      std::vector<glm::vec3> p, n, end;
      set.first().tilePoints(t, local, p, n, end);
      if (local.empty()) continue;
      std::vector<std::vector<uint8_t>> refined(gathers.size());
      for (size_t g = 0; g < gathers.size(); ++g) refined[g].assign(gathers[g]->lightTree().clusters.size(), 0);
      for (size_t i = 0; i < local.size(); ++i) {
        std::vector<PixelStudy> studies;
        for (size_t g = 0; g < gathers.size(); ++g) studies.emplace_back(*gathers[g], moments[g], p[i], n[i], end[i]);
        std::vector<std::pair<size_t, int32_t>> expanded;
        const CutSize c = cutOf(studies, gathers, models[m], tolerance, &expanded);
        perPixel += double(c.terms + c.bounds);
        for (const auto& e : expanded) refined[e.first][static_cast<size_t>(e.second)] = 1;
      }
      pixels += local.size();
      ++tiles;
      for (size_t g = 0; g < gathers.size(); ++g) {
        const auto& cl = gathers[g]->lightTree().clusters;
        auto count = [&](int32_t c) {
          if (refined[g][static_cast<size_t>(c)]) return;
          nodes += 1.0;
          if (cl[static_cast<size_t>(c)].leaf()) leaves += 1.0;
        };
        if (!cl.empty()) count(0);
        for (size_t c = 0; c < cl.size(); ++c)
          if (refined[g][c]) {
            count(cl[c].left);
            count(cl[c].right);
          }
      }
    }
    ASSERT_GT(tiles, 0) << name;
    std::printf(
        "%s RSM %d², ε 0.5 %%, %-18s: %d tiles, %zu pixels; a pixel's own cut %.0f steps; the shared cut %.0f "
        "nodes (%.0f leaves), %.4f of the %zu pairs a pixel\n",
        name.c_str(), s.rsm, modelNames[m], tiles, pixels, perPixel / double(pixels), nodes / tiles, leaves / tiles,
        nodes / tiles / double(pairsPerPixel), pairsPerPixel);
  }
}

void studyScene(const std::string& name, const std::string& gltfDir, const std::string& setupFile, const Sizes& s) {
  const Scene scene = loadGltf(resolveScenePath(gltfDir));
  const ResolvedSetup setup = resolveSetup(scene, setupFile.empty() ? SetupOverrides{} : parseSetupFile(setupFile));
  RsmOptions ro;
  ro.size = s.rsm;
  const std::vector<LightRsms> lights = renderLightRsms(scene, setup.lights, ro);
  Camera cam = setup.camera;
  cam.width = cam.height = s.pixels;
  const GBuffer gbuffer = renderGBuffer(scene, cam, lights[0], GBufferOptions{});
  const EmbreeScene embree(scene);
  GatherOptions options;
  options.tolerance = 0.005f;  // builds the light trees
  const GatherSet set(embree, lights, gbuffer, options);
  std::vector<const Gather*> gathers;
  std::vector<std::vector<ClusterMoments>> moments;
  size_t pairsPerPixel = 0;
  for (const auto& perLight : set.gathers())
    for (const auto& g : perLight) {
      gathers.push_back(g.get());
      moments.push_back(clusterMoments(g->lightTree(), g->lightTreeInput()));
      pairsPerPixel += g->vplCount();
    }
  if (s.tileStride > 0) studyTiles(name, set, gathers, moments, pairsPerPixel, s);
  const Model models[] = {Model::Today, Model::Visibility, Model::SecondOrder, Model::Rigorous};
  const char* modelNames[] = {"(a) today", "(b) + visibility", "(c) + 2nd order", "(d) + bounded 2nd"};
  for (double tolerance : {0.005, 0.05}) {
    std::vector<double> steps[4], terms[4];
    size_t sampled = 0;
    for (int t = 0; t < set.tileCount(); ++t) {
      std::vector<uint32_t> local;
      std::vector<glm::vec3> p, n, end;
      set.first().tilePoints(t, local, p, n, end);
      for (size_t i = 0; i < local.size(); ++i) {
        if ((sampled++ % static_cast<size_t>(s.stride)) != 0) continue;
        std::vector<PixelStudy> studies;
        double exact = 0.0;
        for (size_t g = 0; g < gathers.size(); ++g) {
          studies.emplace_back(*gathers[g], moments[g], p[i], n[i], end[i]);
          exact += studies.back().exact();
        }
        if (!(exact > 0.0)) continue;
        for (int m = 0; m < 4; ++m) {
          const CutSize c = cutOf(studies, gathers, models[m], tolerance);
          steps[m].push_back(double(c.terms + c.bounds));
          terms[m].push_back(double(c.terms));
        }
      }
    }
    for (int m = 0; m < 4; ++m) {
      std::vector<double>& v = steps[m];
      double meanTerms = 0.0;
      for (double x : terms[m]) meanTerms += x / double(terms[m].size());
      ASSERT_FALSE(v.empty()) << name;
      std::sort(v.begin(), v.end());
      double mean = 0.0;
      for (double x : v) mean += x;
      mean /= double(v.size());
      std::printf(
          "%s RSM %d², ε %.3g %%, %-18s: %zu pixels, %zu pairs a pixel; steps a pixel p50 %.0f, p90 %.0f, mean "
          "%.0f (terms %.0f); mean steps / pairs %.4f\n",
          name.c_str(), s.rsm, 100 * tolerance, modelNames[m], v.size(), pairsPerPixel, v[v.size() / 2],
          v[v.size() * 9 / 10], mean, meanTerms, mean / double(pairsPerPixel));
    }
  }
}

TEST(CertifiedCutModels, EachModelHoldsTheTrueSumsAndItsCutSizeIsPrinted) {
  const Sizes s = sizesFromEnvironment();
  studyScene("several-lights", test::dataDir() + "/several-lights", "", s);
  studyScene("cornell-box", test::dataDir() + "/cornell-box", "", s);
}

TEST(CertifiedCutModels, OnTheMcGuireCornellBox) {
  RSMREF_REQUIRE_SHARED();
  const std::string dir = test::sharedDir() + "/scenes/cornell-box-mcguire";
  if (test::sharedDir().empty() || !std::filesystem::is_directory(dir))
    GTEST_SKIP() << "../shared/scenes/cornell-box-mcguire is not there: nothing to measure";
  studyScene("cornell-box-mcguire", dir, test::dataDir() + "/setups/cornell-box-mcguire.json", sizesFromEnvironment());
}

}  // namespace
}  // namespace rsmref
