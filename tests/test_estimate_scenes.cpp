// Estimators on the bundled scenes, rasterized by the raster stage: the light leak of data/leak-wall (mlb puts
// clearly less light into the second room than radial), and convergence of radial and rsm --weights unbiased to
// the reference gather without visibility on data/cornell-box (reference/gather, an independent computation).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "common/estimate/estimator.h"
#include "common/raster/gbuffer_render.h"
#include "common/raster/rsm_render.h"
#include "common/scene/gltf_loader.h"
#include "common/scene/setup.h"
#include "reference/gather/embree_scene.h"
#include "reference/gather/gather.h"
#include "tests/support.h"

using namespace rsmref;

namespace {

struct Rendered {
  Scene scene;
  Rsm rsm;
  GBuffer gbuffer;
};

Rendered render(const std::string& folder, int rsmSize, int gbufferSize) {
  Rendered r;
  const std::string path = test::dataDir() + "/" + folder + "/" + folder + ".gltf";
  r.scene = loadGltf(path);
  ResolvedSetup setup = resolveSetup(r.scene, SetupOverrides{});
  setup.camera.width = setup.camera.height = gbufferSize;
  RsmOptions ro;
  ro.size = rsmSize;
  r.rsm = renderRsm(r.scene, setup.onlyLight(), ro);
  r.gbuffer = renderGBuffer(r.scene, setup.camera, r.rsm, GBufferOptions{});
  return r;
}

}  // namespace

// What the micro linear buffer can and cannot do here. Every RSM texel of leak-wall lies on room 1's floor (the
// 20° cone lights nothing else), so the occluder — the shared wall — is not in the RSM at all, and the floor is
// a plane of constant light-eye z: along each sampling path the elevation angle seen from a room-2 point changes
// monotonically, samples in one slot come in runs, and Algorithm 3 propagates "visible" through every run. So
// Algorithms 3 and 5+6 leave the leak as radial has it (equal sums, asserted: the buffer cannot see an occluder
// the light does not see), while Algorithm 2 — which marks a slot occupied even for its own neighbours, the
// behaviour of thesis Fig. 3.4 (a) — removes most of it.
TEST(EstimateScenes, LeakWallMlbPutsLessLightIntoTheSecondRoom) {
  const Rendered r = render("leak-wall", 256, 128);  // default camera: room 2, looking at the shared wall
  EstimateOptions o;
  o.indirectScale = 1.0f;
  o.rmax = 1.5f;  // the whole RSM: without visibility every room-2 point would see all of room 1's floor
  auto room2 = [&](const IndirectBuffer& b, int& count) {
    double e = 0;
    count = 0;
    for (size_t i = 0; i < r.gbuffer.pixelCount(); ++i) {
      if (!r.gbuffer.valid[i] || !(r.gbuffer.pWorld[i].x > 0.01f)) continue;
      ++count;
      e += b.irradiance[i].x;
    }
    return e;
  };
  int n = 0;
  o.method = EstimateMethod::Radial;
  const double eRadial = room2(Estimator(r.rsm, o).estimate(r.gbuffer), n);
  o.method = EstimateMethod::Mlb;
  double e[3];
  for (MlbVariant v : {MlbVariant::Basic, MlbVariant::Improved, MlbVariant::Branchless}) {
    o.variant = v;
    e[int(v)] = room2(Estimator(r.rsm, o).estimate(r.gbuffer), n);
  }
  std::printf(
      "leak-wall room 2 (%d pixels), summed E_ind.R: radial %.6g; mlb basic %.6g (%.3f), improved %.6g "
      "(%.3f), branchless %.6g (%.3f)\n",
      n, eRadial, e[0], e[0] / eRadial, e[1], e[1] / eRadial, e[2], e[2] / eRadial);
  ASSERT_GT(n, 1000);
  ASSERT_GT(eRadial, 0.0);  // the leak exists without visibility
  EXPECT_LT(e[0], 0.7 * eRadial);
  EXPECT_EQ(e[1], e[2]);
  EXPECT_NEAR(e[1], eRadial, 1e-3 * eRadial);
}

TEST(EstimateScenes, CornellBoxConvergesToTheReferenceWithoutVisibility) {
  const Rendered r = render("cornell-box", 96, 24);
  const EmbreeScene embree(r.scene);
  GatherOptions go;
  go.visibility = false;
  const Gather gather(embree, r.rsm, r.gbuffer, go);
  std::vector<glm::vec3> reference(r.gbuffer.pixelCount(), glm::vec3(0.0f));
  for (int t = 0; t < gather.tileCount(); ++t) {
    const TileResult tr = gather.renderTile(t);
    const Tile tile = gather.tile(t);
    for (int y = tile.y0; y < tile.y1; ++y)
      for (int x = tile.x0; x < tile.x1; ++x)
        reference[r.gbuffer.index(x, y)] = tr.eIndNoVis[(y - tile.y0) * (tile.x1 - tile.x0) + (x - tile.x0)];
  }
  auto relError = [&](const IndirectBuffer& b) {
    double num = 0, den = 0;
    for (size_t i = 0; i < r.gbuffer.pixelCount(); ++i) {
      if (!r.gbuffer.valid[i]) continue;
      for (int c = 0; c < 3; ++c) {
        num += std::fabs(double(b.irradiance[i][c]) - reference[i][c]);
        den += reference[i][c];
      }
    }
    return num / den;
  };
  EstimateOptions o;
  o.indirectScale = 1.0f;
  o.rmax = 1.5f;  // r_max beyond the RSM's diagonal: the all-texel sum within r_max is the full reference
  std::vector<double> radialErr, rsmErr;
  for (int step = 0; step < 3; ++step) {
    o.method = EstimateMethod::Radial;
    o.paths = 15 << step;
    o.samplesPerPath = 10 << step;
    radialErr.push_back(relError(Estimator(r.rsm, o).estimate(r.gbuffer)));
    o.method = EstimateMethod::Rsm;
    o.weights = RsmWeights::Unbiased;
    o.rsmSamples = 400 << (2 * step);
    rsmErr.push_back(relError(Estimator(r.rsm, o).estimate(r.gbuffer)));
    std::printf("cornell-box: radial %d×%d rel. error %.4f; rsm unbiased N=%d rel. error %.4f\n", o.paths,
                o.samplesPerPath, radialErr.back(), o.rsmSamples, rsmErr.back());
  }
  for (size_t s = 1; s < radialErr.size(); ++s) {
    EXPECT_LT(radialErr[s], radialErr[s - 1]);
    EXPECT_LT(rsmErr[s], rsmErr[s - 1]);
  }
  EXPECT_LT(radialErr.back(), 0.05);
  EXPECT_LT(rsmErr.back(), 0.05);
}
