// The gather's term rows (reference/gather/term_rows.h): each point's sum is its terms added one by one in the order
// they were queued, with visibility from their own rays, bit for bit, however rows and packets interleave; the
// vectorized kernel and row add are the scalar definitions' bits in either build; and a whole gather equals, pixel by
// pixel, its terms summed pair by pair with a ray each (Gather::addLightTerm, independent of the rows and packets).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include <gtest/gtest.h>

#include "common/core/cpu.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/light_rsms.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "reference/gather/gather.h"
#include "reference/gather/term_rows.h"
#include "tests/support.h"
#include "tests/test_gather_fixtures.h"

namespace rsmref {
namespace {

// A floor of points under a ceiling of ray origins, a quad between them that shadows some segments.
struct RowsScene {
  Scene scene;
  std::vector<glm::vec3> ends, origins;
  RowsScene(size_t points, size_t lights, std::mt19937& rng) {
    test::addQuad(scene, {0.3f, 0.5f, 0.3f}, {0.4f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.4f});
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    for (size_t i = 0; i < points; ++i) ends.push_back({u(rng), 0.01f, u(rng)});
    for (size_t v = 0; v < lights; ++v) origins.push_back({u(rng), 0.99f, u(rng)});
  }
};

// A float whose exponent spans 2^±20, so that the double sums' rounding depends on the order of the terms.
float wideValue(std::mt19937& rng) {
  std::uniform_real_distribution<float> m(1.0f, 2.0f);
  std::uniform_int_distribution<int> e(-20, 20);
  return std::ldexp(m(rng), e(rng));
}

TEST(TermRows, EachPointsSumIsItsTermsAddedInQueueOrder) {
  std::mt19937 rng(31);
  const size_t points = 200, lights = 700;
  const RowsScene s(points, lights, rng);
  const EmbreeScene embree(s.scene);
  // A small queue (the rows of at least 17 lights, 81 at this size) so that rows wrap around and a full queue casts
  // a partial packet; rows without rays follow rows whose rays wait.
  TermRows rows(embree.handle(), s.ends.data(), points, 17);
  std::vector<glm::dvec3> expected(points, glm::dvec3(0.0)), expectedAll(points, glm::dvec3(0.0));
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  uint64_t rays = 0, occluded = 0;
  for (size_t v = 0; v < lights; ++v) {
    // Every third light is a group of 1 to 16 rows (a refined texel's sub-texel lights).
    const int n = v % 3 == 0 ? 1 + static_cast<int>(rng() % 16) : 1;
    const size_t first = rows.reserve(n);
    const bool withRays = u(rng) < 0.6f;  // else: every term certain
    for (int k = 0; k < n; ++k) {
      float* row = rows.row(first + k);
      const glm::vec3 flux(wideValue(rng), wideValue(rng), wideValue(rng));
      const glm::vec3 origin = s.origins[(v + static_cast<size_t>(k)) % lights];
      const size_t lo = rng() % points, hi = lo + rng() % (points - lo + 1);
      for (size_t i = 0; i < points; ++i) row[i] = (i >= lo && i < hi && u(rng) < 0.7f) ? wideValue(rng) : 0.0f;
      for (size_t i = lo; i < hi; ++i) {
        if (row[i] == 0.0f) continue;
        bool visible = true;
        if (withRays) {
          ++rays;
          visible = !embree.occluded(origin, s.ends[i] - origin, 1.0f);
          occluded += visible ? 0 : 1;
        }
        if (visible) expected[i] += glm::dvec3(flux * row[i]);
        expectedAll[i] += glm::dvec3(flux * row[i]);
      }
      // One by one, or as batches of random lengths (TermRows::rays), so that batches straddle packets.
      if (withRays && v % 2 == 0) {
        for (size_t i = lo; i < hi; ++i)
          if (row[i] != 0.0f) rows.ray(first + k, i, origin);
      } else if (withRays) {
        std::vector<uint32_t> terms;
        for (size_t i = lo; i < hi; ++i)
          if (row[i] != 0.0f) terms.push_back(static_cast<uint32_t>(i));
        for (size_t j = 0; j < terms.size();) {
          const size_t n = std::min(terms.size() - j, size_t(1) + rng() % 40);
          rows.rays(first + k, terms.data() + j, n, origin);
          j += n;
        }
      }
      rows.commit(first + k, flux, lo, hi);
    }
  }
  rows.finish();
  EXPECT_EQ(rows.raysCast(), rays);
  EXPECT_EQ(rows.raysOccluded(), occluded);
  EXPECT_GT(occluded, rays / 20) << "the quad shadows some segments";
  for (size_t i = 0; i < points; ++i) {
    const SetSums &sums = rows.withVisibility(), &all = rows.withoutVisibility();
    ASSERT_EQ(glm::dvec3(sums.x[i], sums.y[i], sums.z[i]), expected[i]) << "point " << i;
    ASSERT_EQ(glm::dvec3(all.x[i], all.y[i], all.z[i]), expectedAll[i]) << "point " << i;
  }
}

TEST(TermRows, TheKernelRowAndTheRowAddAreTheScalarDefinitionsBits) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const size_t count = 203;  // not a multiple of any vector width
  std::vector<glm::vec3> p(count), n(count);
  for (size_t i = 0; i < count; ++i) {
    p[i] = {u(rng), u(rng), u(rng)};
    n[i] = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(0.0f, 0.3f, 0.0f));
  }
  p[5] = glm::vec3(0.25f, 0.5f, -0.125f);  // on the light: d² = 0
  const SetPointsSoa soa(p.data(), n.data(), count);
  const glm::vec3 pVpl(0.25f, 0.5f, -0.125f), nVpl = glm::normalize(glm::vec3(0.2f, -1.0f, 0.1f));
  for (const VplKernel& kernel : {VplKernel{}, VplKernel{KernelKind::Physical, false, 0.0f},
                                  VplKernel{KernelKind::Thesis, true, 0.0f}, VplKernel{KernelKind::Thesis, true, 0.3f}})
    for (bool avx2 : {false, true}) {
      std::vector<float> row(count);
      kernelRow(kernel, soa, count, pVpl, nVpl, 0.01f, row.data(), avx2);
      size_t positive = 0;
      for (size_t i = 0; i < count; ++i) {
        const float g = vplGeometryTerm(kernel, p[i], n[i], pVpl, nVpl, 0.01f);
        ASSERT_EQ(std::memcmp(&row[i], &g, sizeof g), 0) << "point " << i << ", AVX2 allowed: " << avx2;
        positive += g > 0.0f;
      }
      EXPECT_GT(positive, count / 5);
      EXPECT_LT(positive, count);
      std::vector<uint32_t> index(count + 8);
      ASSERT_EQ(positiveEntries(row.data(), count, index.data(), avx2), positive);
      for (size_t k = 0, i = 0; i < count; ++i) {
        if (row[i] > 0.0f) {
          ASSERT_EQ(index[k++], i);
        }
      }
      // The block starts: per block of kEntryBlock positions, the positive entries below it, counted one by one.
      const size_t blocks = (count + kEntryBlock - 1) / kEntryBlock;
      std::vector<uint32_t> blockStart(count / kEntryBlock + 2, 999u), fromIndex(blockStart.size(), 999u);
      std::vector<uint32_t> again(count + 8);
      ASSERT_EQ(positiveEntries(row.data(), count, again.data(), avx2, blockStart.data()), positive);
      ASSERT_EQ(again, index);
      entryBlockStarts(index.data(), positive, count, fromIndex.data());
      for (size_t b = 0; b <= blocks; ++b) {
        size_t below = 0;
        for (size_t i = 0; i < std::min(count, b * kEntryBlock); ++i) below += row[i] > 0.0f;
        ASSERT_EQ(blockStart[b], below) << "block " << b << ", AVX2 allowed: " << avx2;
        ASSERT_EQ(fromIndex[b], below) << "block " << b;
      }
      // A subset of the positions (every other survivor), as the near field's compaction leaves them.
      std::vector<uint32_t> subset;
      for (size_t k = 0; k < positive; k += 2) subset.push_back(index[k]);
      entryBlockStarts(subset.data(), subset.size(), count, fromIndex.data());
      for (size_t b = 0; b <= blocks; ++b) {
        size_t below = 0;
        for (uint32_t i : subset) below += i < b * kEntryBlock ? 1 : 0;
        ASSERT_EQ(fromIndex[b], below) << "subset, block " << b;
      }
      // Every third term occluded (its sign bit set): in the sum without visibility only.
      for (size_t i = 0; i < count; i += 3) row[i] = -row[i];
      SetSums visible(count), all(count);
      std::vector<glm::dvec3> expectVisible(count, glm::dvec3(0.0)), expectAll(count, glm::dvec3(0.0));
      for (int r = 0; r < 3; ++r) {
        const glm::vec3 flux(wideValue(rng), wideValue(rng), wideValue(rng));
        addRow(flux, row.data(), 3, count - 2, visible, all, avx2);
        for (size_t i = 3; i < count - 2; ++i) {
          if (row[i] > 0.0f) expectVisible[i] += glm::dvec3(flux * row[i]);
          if (row[i] != 0.0f) expectAll[i] += glm::dvec3(flux * std::abs(row[i]));
        }
      }
      for (size_t i = 0; i < count; ++i) {
        const glm::dvec3 sums(visible.x[i], visible.y[i], visible.z[i]), noVis(all.x[i], all.y[i], all.z[i]);
        ASSERT_EQ(sums, expectVisible[i]) << "point " << i;
        ASSERT_EQ(noVis, expectAll[i]) << "point " << i;
      }
    }
}

// Rows added in one pass (addRows: up to four at once, more in several passes) are the rows added one after the
// other, bit for bit, whatever their ranges (nested, disjoint, empty, shorter than a block of four).
// The AVX2 kernel row stores +0 for a block of eight points that all fail the cosines' or the distance's test,
// without computing it: blocks wholly behind the light, in its plane, or mixed give the scalar definition's bits, and
// a row with no term at all says so (kernelRow's false), one with a single term does not.
TEST(TermRows, TheKernelRowsSkippedBlocksAreTheScalarDefinitionsZeros) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const size_t count = 61;  // seven blocks of eight and a tail
  std::vector<glm::vec3> p(count), n(count, glm::vec3(0.0f, 1.0f, 0.0f));
  for (size_t i = 0; i < count; ++i) {
    const size_t block = i / 8;
    // Blocks 0, 3: on the floor y = 0 (the light's plane); 1, 5: below it; 2, 4, 6 and the tail: above it, facing down.
    const float y = block == 0 || block == 3 ? 0.0f : block == 1 || block == 5 ? -0.5f - u(rng) : 0.2f + u(rng);
    p[i] = {u(rng), y, u(rng)};
    if (y > 0.0f) n[i] = glm::vec3(0.0f, -1.0f, 0.0f);
  }
  n[20] = glm::vec3(0.0f, 1.0f, 0.0f);  // a point above the light that faces away: a zero lane in a live block
  const glm::vec3 nVpl(0.0f, 1.0f, 0.0f);
  for (const VplKernel& kernel : {VplKernel{}, VplKernel{KernelKind::Physical, false, 0.0f},
                                  VplKernel{KernelKind::Thesis, true, 0.0f}, VplKernel{KernelKind::Thesis, true, 0.3f}})
    for (bool avx2 : {false, true}) {
      const glm::vec3 pVpl(0.5f, 0.0f, 0.5f);
      const SetPointsSoa soa(p.data(), n.data(), count);
      std::vector<float> row(count, 7.0f);
      EXPECT_TRUE(kernelRow(kernel, soa, count, pVpl, nVpl, 0.01f, row.data(), avx2));
      size_t zeros = 0;
      for (size_t i = 0; i < count; ++i) {
        const float g = vplGeometryTerm(kernel, p[i], n[i], pVpl, nVpl, 0.01f);
        ASSERT_EQ(std::memcmp(&row[i], &g, sizeof g), 0) << "point " << i << ", AVX2 allowed: " << avx2;
        zeros += g == 0.0f ? 1 : 0;
      }
      EXPECT_GE(zeros, 4 * 8u + 1);
      // Only the points in the light's plane and below it: no term anywhere.
      const size_t flat = 2 * 8;
      const SetPointsSoa below(p.data(), n.data(), flat);
      std::vector<float> none(flat, 7.0f);
      EXPECT_EQ(kernelRow(kernel, below, flat, pVpl, nVpl, 0.01f, none.data(), avx2), !(avx2 && cpuHasAvx2()));
      for (size_t i = 0; i < flat; ++i) ASSERT_EQ(std::memcmp(&none[i], "\0\0\0\0", 4), 0) << "point " << i;
    }
}

// A set on an axis-aligned plane and a light behind it, or a light on an axis-aligned plane with the set behind it:
// every term of the pair is +0, as the gather then takes without a kernel row; over random sets and lights (lights
// on the set's plane and just off it among them) each claim holds, and both are made.
TEST(TermRows, LightsBehindAnAxisPlaneGiveNoTerm) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const std::vector<VplKernel> kernels = {VplKernel{}, VplKernel{KernelKind::Physical, false, 0.0f},
                                          VplKernel{KernelKind::Thesis, true, 0.3f}};
  int setClaims = 0, lightClaims = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const int k = trial % 3;
    const float sign = trial % 2 ? 1.0f : -1.0f, plane = 0.25f * u(rng);
    glm::vec3 n(0.0f);
    n[k] = sign;
    std::vector<glm::vec3> p(16), nn(16, n);
    for (glm::vec3& q : p) {
      q = {u(rng), u(rng), u(rng)};
      q[k] = plane + sign * (trial % 4 == 0 ? 0.0f : 1e-4f * (u(rng) + 1.0f));  // on the plane or lifted off it
    }
    glm::vec3 lower = p[0], upper = p[0];
    for (const glm::vec3& q : p) lower = glm::min(lower, q), upper = glm::max(upper, q);
    const AxisPlane set = axisPlaneOf(p.data(), nn.data(), p.size());
    ASSERT_EQ(set.axis, k);
    // A light on the plane, just off it either side, or anywhere; facing along an axis or not.
    glm::vec3 pLight(u(rng), u(rng), u(rng));
    const int place = trial % 5;
    if (place < 3) pLight[k] = plane + (place == 0 ? 0.0f : place == 1 ? 2e-4f : -2e-4f);
    glm::vec3 nLight(0.0f);
    nLight[(trial / 3) % 3] = (trial / 7) % 2 ? 1.0f : -1.0f;
    if (trial % 11 == 0) nLight = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)));
    const bool bySet = behindAxisPlane(set, pLight), byLight = boxBehindAxisLight(pLight, nLight, lower, upper);
    setClaims += bySet ? 1 : 0;
    lightClaims += byLight ? 1 : 0;
    if (!bySet && !byLight) continue;
    for (const VplKernel& kernel : kernels)
      for (size_t i = 0; i < p.size(); ++i) {
        const float g = vplGeometryTerm(kernel, p[i], nn[i], pLight, nLight, 0.01f);
        ASSERT_EQ(std::memcmp(&g, "\0\0\0\0", 4), 0) << "trial " << trial << ", point " << i;
      }
  }
  EXPECT_GT(setClaims, 300);
  EXPECT_GT(lightClaims, 300);
  // Not one normal, or not along an axis: no claim.
  std::vector<glm::vec3> p = {{0, 0, 0}, {1, 0, 0}}, n = {{0, 1, 0}, {0, 1, 0}};
  EXPECT_EQ(axisPlaneOf(p.data(), n.data(), 2).axis, 1);
  n[1] = glm::vec3(0.0f, -1.0f, 0.0f);
  EXPECT_EQ(axisPlaneOf(p.data(), n.data(), 2).axis, -1);
  n[0] = n[1] = glm::normalize(glm::vec3(0.0f, 1.0f, 1e-3f));
  EXPECT_EQ(axisPlaneOf(p.data(), n.data(), 2).axis, -1);
  EXPECT_FALSE(behindAxisPlane(axisPlaneOf(p.data(), n.data(), 2), glm::vec3(0.0f, 5.0f, 0.0f)));
  EXPECT_FALSE(boxBehindAxisLight(glm::vec3(0.0f), n[0], glm::vec3(-1.0f), glm::vec3(-0.5f)));
}

TEST(TermRows, RowsInOnePassAreTheRowsOneAfterTheOther) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  const size_t count = 203, most = 6;
  std::vector<std::vector<float>> entries(most, std::vector<float>(count));
  for (auto& row : entries)
    for (size_t i = 0; i < count; ++i) {
      // Zeros, occluded terms (the sign bit) and visible ones, in blocks of four with none of any row's terms too.
      auto entry = [&]() { return u(rng) < 0.3f ? 0.0f : (u(rng) < 0.3f ? -1.0f : 1.0f) * wideValue(rng); };
      row[i] = (i / 4) % 5 == 2 ? 0.0f : entry();
    }
  const std::pair<size_t, size_t> fixed[][2] = {{{3, 201}, {10, 150}}, {{50, 61}, {0, 203}}, {{0, 40}, {100, 203}},
                                                {{7, 190}, {7, 190}},  {{20, 20}, {5, 9}},   {{100, 203}, {0, 101}}};
  std::uniform_int_distribution<size_t> at(0, count);
  for (int trial = 0; trial < 60; ++trial) {
    const size_t n = 1 + static_cast<size_t>(trial) % most;
    std::vector<RowTerms> rows(n);
    for (size_t r = 0; r < n; ++r) {
      size_t lo = at(rng), hi = at(rng);
      if (trial < 6 && r < 2) lo = fixed[trial][r].first, hi = fixed[trial][r].second;
      if (lo > hi) std::swap(lo, hi);
      rows[r] = {glm::vec3(wideValue(rng), wideValue(rng), wideValue(rng)), entries[r].data(), lo, hi};
    }
    for (bool avx2 : {false, true}) {
      SetSums visible(count), all(count), expectVisible(count), expectAll(count);
      for (size_t i = 0; i < count; ++i) {  // sums that already hold something, as after earlier rows
        visible.x[i] = visible.y[i] = visible.z[i] = expectVisible.x[i] = expectVisible.y[i] = expectVisible.z[i] =
            wideValue(rng);
        all.x[i] = all.y[i] = all.z[i] = expectAll.x[i] = expectAll.y[i] = expectAll.z[i] = wideValue(rng);
      }
      addRows(rows.data(), n, visible, all, avx2);
      for (const RowTerms& r : rows) addRow(r.flux, r.entries, r.lo, r.hi, expectVisible, expectAll, false);
      for (size_t i = 0; i < count; ++i) {
        ASSERT_EQ(glm::dvec3(visible.x[i], visible.y[i], visible.z[i]),
                  glm::dvec3(expectVisible.x[i], expectVisible.y[i], expectVisible.z[i]))
            << "point " << i << ", trial " << trial << " (" << n << " rows), AVX2 allowed: " << avx2;
        ASSERT_EQ(glm::dvec3(all.x[i], all.y[i], all.z[i]), glm::dvec3(expectAll.x[i], expectAll.y[i], expectAll.z[i]))
            << "point " << i << ", trial " << trial;
      }
    }
  }
}

// The several-lights scene (two spots, a point light's six faces: near fields, refined texels, certain visibility):
// every tile of every face's gather, at the default tile size and at one whose tiles are split into several sets
// (and there with the near field in float), against each pixel's terms added pair by pair with one ray each.
TEST(GatherRows, EveryPixelIsItsTermsAddedPairByPair) {
  const Scene scene = loadGltf(resolveScenePath(test::dataDir() + "/several-lights"));
  const ResolvedSetup setup = resolveSetup(scene, SetupOverrides{});
  RsmOptions ro;
  ro.size = 16;
  const std::vector<LightRsms> lights = renderLightRsms(scene, setup.lights, ro);
  Camera cam = setup.camera;
  cam.width = cam.height = 40;
  const GBuffer gbuffer = renderGBuffer(scene, cam, lights[0], GBufferOptions{});
  const EmbreeScene embree(scene);
  uint64_t certain = 0, refined = 0, faces = 0;
  // In float the set's near-field terms are evaluated eight points at a time (patch_terms.h), pair by pair one by one.
  for (const auto& [tileSize, inFloat] :
       {std::pair{16, false}, {40, false}, {40, true}}) {  // 40 × 40: sets of 1024, 576
    GatherOptions options;
    options.tileSize = tileSize;
    options.nearFieldFloat = inFloat;
    for (const LightRsms& light : lights)
      for (const Rsm& rsm : light.rsms) {
        const Gather gather(embree, rsm, gbuffer, options);
        ++faces;
        refined += gather.refinement().texels.size();
        for (int t = 0; t < gather.tileCount(); ++t) {
          const TileResult tile = gather.renderTile(t);
          certain += tile.counters.raysCertain;
          std::vector<uint32_t> local;
          std::vector<glm::vec3> p, n, end;
          gather.tilePoints(t, local, p, n, end);
          for (size_t i = 0; i < local.size(); ++i) {
            glm::dvec3 acc(0.0), accNoVis(0.0);
            GatherCounters counters;
            for (size_t v = 0; v < gather.vplCount(); ++v)
              gather.addLightTerm(v, p[i], n[i], end[i], acc, accNoVis, counters);
            gather.addUnclusteredTerms(p[i], n[i], end[i], acc, accNoVis, counters);
            const glm::vec3 e(acc), eNoVis(accNoVis);
            ASSERT_EQ(std::memcmp(&tile.eInd[local[i]], &e, sizeof e), 0)
                << "tile size " << tileSize << ", tile " << t << ", point " << i << ": " << tile.eInd[local[i]].x << " "
                << e.x << " novis " << tile.eIndNoVis[local[i]].x << " " << eNoVis.x;
            ASSERT_EQ(std::memcmp(&tile.eIndNoVis[local[i]], &eNoVis, sizeof e), 0)
                << "tile size " << tileSize << ", tile " << t << ", point " << i;
          }
        }
      }
  }
  EXPECT_EQ(faces, 3u * 8u);
  EXPECT_GT(certain, 0u) << "some rays proven certain";
  EXPECT_GT(refined, 0u) << "some texels refined (the near field's sub-texel lights)";
}

}  // namespace
}  // namespace rsmref
