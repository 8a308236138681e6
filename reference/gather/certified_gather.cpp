#include "reference/gather/certified_gather.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rsmref {
namespace {

// E_ind's float rounding, which the written bound also covers: the exact gather rounds each face's double sum to
// float and adds faces and lights in float (at most about ten roundings of 2^-24 each), and this mode rounds once.
// (E_ind_novis's own rounding, relative to its larger value, is not in the bound: its error is within the bound
// plus that rounding.)
constexpr double kRoundingSlack = 1e-6;

// What one step of a cut costs, in (pixel, light) pairs of the exact tile: a term summed on its own (its own ray,
// no packet, no certain-visibility proof) or a cluster bounded. Measured: several-lights, RSM 32², 64×64 pixels, one
// thread (docs/results.md, "Issue 31, the certified mode never slower than the exact sum"): the exact sum took
// 20 ns a pair; at ε = 5 % and 0.5 % the cut 216 ns a term and 184 ns a bound. A tile whose cut is on course to
// cost more than its pairs is summed exactly instead (a bound of 0 is within any ε): the mode is then never much
// slower than the exact sum. The choice depends on the tile's counts only, so it is the same for any thread count.
constexpr double kPairsPerCutStep = 10.0;

struct CutEntry {
  double priority;  // the bound's channel sum; +inf for a cluster without a bound (refined first)
  glm::dvec3 bound;
  uint32_t gather;
  int32_t cluster;
};

bool lowerPriority(const CutEntry& a, const CutEntry& b) { return a.priority < b.priority; }

// Rounded up to float, so that the written bound is no less than the computed one.
glm::vec3 roundedUp(const glm::dvec3& v) {
  glm::vec3 f(v);
  for (int c = 0; c < 3; ++c)
    if (double(f[c]) < v[c]) f[c] = std::nextafter(f[c], std::numeric_limits<float>::infinity());
  return f;
}

// One pixel's cut over every gather's light tree.
class PixelCut {
 public:
  PixelCut(const std::vector<const Gather*>& gathers, const std::vector<size_t>& lightOf, size_t lights,
           double tolerance)
      : gathers_(gathers),
        lightOf_(lightOf),
        tolerance_(tolerance),
        lightR_(lights),
        lightRNoVis_(lights),
        lightB_(lights) {}

  // Runs the cut at one pixel. overBudget(counters): whether the tile's cut so far costs too much (a test monotone in
  // the counters' steps, which only grow); checked after every step, the cut stops as soon as it holds and run
  // returns false: the same answer as the test after the whole pixel, which would hold too, at a fraction of the
  // cost (the pixel's cut would have gone on to its end first).
  template <class OverBudget>
  bool run(const glm::vec3& p, const glm::vec3& n, const glm::vec3& end, GatherCounters& counters,
           const OverBudget& overBudget) {
    r_ = rNoVis_ = b_ = glm::dvec3(0.0);
    std::fill(lightR_.begin(), lightR_.end(), glm::dvec3(0.0));
    std::fill(lightRNoVis_.begin(), lightRNoVis_.end(), glm::dvec3(0.0));
    std::fill(lightB_.begin(), lightB_.end(), glm::dvec3(0.0));
    heap_.clear();
    unbounded_ = 0;
    for (uint32_t g = 0; g < gathers_.size(); ++g) {
      glm::dvec3 a(0.0), aNoVis(0.0);
      gathers_[g]->addUnclusteredTerms(p, n, end, a, aNoVis, counters);
      addExact(g, a, aNoVis);
      if (!gathers_[g]->lightTree().clusters.empty()) push(g, 0, p, n, counters);
      if (overBudget(counters)) return false;
    }
    while (!heap_.empty()) {
      if (unbounded_ == 0 && satisfied()) {
        b_ = heapSum();  // the running sum has drifted by its subtractions: decide on the exact one
        if (satisfied()) break;
      }
      std::pop_heap(heap_.begin(), heap_.end(), lowerPriority);
      const CutEntry e = heap_.back();
      heap_.pop_back();
      if (std::isinf(e.priority))
        --unbounded_;
      else
        b_ -= e.bound;
      const LightCluster& c = gathers_[e.gather]->lightTree().clusters[static_cast<size_t>(e.cluster)];
      if (c.leaf()) {
        glm::dvec3 a(0.0), aNoVis(0.0);
        gathers_[e.gather]->addLightTerm(c.light, p, n, end, a, aNoVis, counters);
        addExact(e.gather, a, aNoVis);
      } else {
        push(e.gather, c.left, p, n, counters);
        push(e.gather, c.right, p, n, counters);
      }
      if (overBudget(counters)) return false;
    }
    b_ = heapSum();
    for (const CutEntry& e : heap_) lightB_[lightOf_[e.gather]] += e.bound;
    return true;
  }

  glm::vec3 value() const { return glm::vec3(r_ + 0.5 * b_); }
  glm::vec3 valueNoVis() const { return glm::vec3(rNoVis_ + 0.5 * b_); }
  glm::vec3 bound() const { return roundedUp(0.5 * b_ * (1.0 + 1e-9) + kRoundingSlack * (r_ + b_)); }
  glm::vec3 lightValue(size_t l) const { return glm::vec3(lightR_[l] + 0.5 * lightB_[l]); }
  glm::vec3 lightValueNoVis(size_t l) const { return glm::vec3(lightRNoVis_[l] + 0.5 * lightB_[l]); }

 private:
  void addExact(uint32_t g, const glm::dvec3& a, const glm::dvec3& aNoVis) {
    r_ += a;
    rNoVis_ += aNoVis;
    lightR_[lightOf_[g]] += a;
    lightRNoVis_[lightOf_[g]] += aNoVis;
  }

  void push(uint32_t g, int32_t cluster, const glm::vec3& p, const glm::vec3& n, GatherCounters& counters) {
    const Gather& gather = *gathers_[g];
    glm::dvec3 b;
    ++counters.clustersBounded;
    if (!clusterBound(gather.options().kernel, gather.lightTree().clusters[static_cast<size_t>(cluster)], p, n, b)) {
      heap_.push_back({std::numeric_limits<double>::infinity(), glm::dvec3(0.0), g, cluster});
      ++unbounded_;
    } else {
      const double priority = b.x + b.y + b.z;
      if (!(priority > 0.0)) return;  // nothing of it can reach x
      heap_.push_back({priority, b, g, cluster});
      b_ += b;
    }
    std::push_heap(heap_.begin(), heap_.end(), lowerPriority);
  }

  // ½ ΣB ≤ ε R in every channel.
  bool satisfied() const {
    for (int c = 0; c < 3; ++c)
      if (0.5 * b_[c] > tolerance_ * r_[c]) return false;
    return true;
  }

  glm::dvec3 heapSum() const {
    glm::dvec3 s(0.0);
    for (const CutEntry& e : heap_) s += e.bound;
    return s;
  }

  const std::vector<const Gather*>& gathers_;
  const std::vector<size_t>& lightOf_;
  double tolerance_;
  glm::dvec3 r_{0.0}, rNoVis_{0.0}, b_{0.0};
  std::vector<glm::dvec3> lightR_, lightRNoVis_, lightB_;
  std::vector<CutEntry> heap_;
  int unbounded_ = 0;
};

// The tile's exact sum, its bound 0; the counters add the abandoned cut's work (its rays were cast).
TileResult exactTileAfterCut(const GatherSet& set, int index, size_t pixels, GatherCounters cut) {
  TileResult exact = set.renderExactTile(index);
  exact.eIndBound.assign(pixels, glm::vec3(0.0f));
  cut.pairs = 0;  // the exact tile's pairs are these
  exact.counters.add(cut);
  exact.counters.tilesSummedExactly += 1;
  return exact;
}

}  // namespace

TileResult renderCertifiedTile(const GatherSet& set, int index, CutBudgetCheck check) {
  std::vector<const Gather*> gathers;
  std::vector<size_t> lightOf;
  for (size_t l = 0; l < set.gathers().size(); ++l)
    for (const auto& g : set.gathers()[l]) {
      gathers.push_back(g.get());
      lightOf.push_back(l);
    }
  const size_t lights = set.lightCount();
  std::vector<uint32_t> local;
  std::vector<glm::vec3> p, n, end;
  set.first().tilePoints(index, local, p, n, end);
  const Tile t = set.tile(index);
  const size_t pixels = static_cast<size_t>(t.x1 - t.x0) * (t.y1 - t.y0);
  TileResult result;
  result.index = index;
  result.eInd.assign(pixels, glm::vec3(0.0f));
  result.eIndNoVis.assign(pixels, glm::vec3(0.0f));
  result.eIndBound.assign(pixels, glm::vec3(0.0f));
  if (lights > 1) {
    result.lightInd.assign(lights * pixels, glm::vec3(0.0f));
    result.lightIndNoVis.assign(lights * pixels, glm::vec3(0.0f));
  }
  result.counters.pairs = set.tilePairs(index);
  PixelCut cut(gathers, lightOf, lights, double(set.options().tolerance));
  const double exactCost = double(result.counters.pairs);
  const bool exactWhenCheaper = set.options().exactWhenCheaper;
  for (size_t i = 0; i < local.size(); ++i) {
    // After pixel i, the cut's steps so far extrapolated to the tile's pixels against its pairs. Checked after every
    // step of pixel i (the steps only grow): a tile is abandoned where the check after the whole pixel would abandon
    // it, no sooner and no later, so the same tiles are cut and the bits do not change.
    const auto overBudget = [&](const GatherCounters& c) {
      const double cutSteps = double(c.termsEvaluated + c.clustersBounded);
      return exactWhenCheaper && cutSteps * kPairsPerCutStep * double(local.size()) > exactCost * double(i + 1);
    };
    const bool done = check == CutBudgetCheck::EveryStep
                          ? cut.run(p[i], n[i], end[i], result.counters, overBudget)
                          : cut.run(p[i], n[i], end[i], result.counters, [](const GatherCounters&) { return false; });
    if (!done || overBudget(result.counters)) return exactTileAfterCut(set, index, pixels, result.counters);
    result.eInd[local[i]] = cut.value();
    result.eIndNoVis[local[i]] = cut.valueNoVis();
    result.eIndBound[local[i]] = cut.bound();
    if (lights > 1)
      for (size_t l = 0; l < lights; ++l) {
        result.lightInd[l * pixels + local[i]] = cut.lightValue(l);
        result.lightIndNoVis[l * pixels + local[i]] = cut.lightValueNoVis(l);
      }
  }
  return result;
}

}  // namespace rsmref
