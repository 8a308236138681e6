// Same bits whatever the thread count, after a checkpointed interrupt and resume, and after --tile slicing
// and merging; checkpoints and parts from other inputs are refused.
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>
#include <limits>
#include <filesystem>

#include <gtest/gtest.h>

#include "common/core/channels.h"
#include "common/core/error.h"
#include "reference/gather/checkpoint.h"
#include "reference/gather/gather.h"
#include "reference/gather/reference_image.h"
#include "tests/support.h"
#include "tests/test_gather_fixtures.h"

namespace rsmref {
namespace {

// An emitter square over a receiver square with a blocker between them: a partial shadow with many rays.
struct ShadowSetup {
  Scene scene;
  Rsm rsm;
  GBuffer gbuffer;
  GatherOptions options;
  ShadowSetup() {
    test::addQuad(scene, {0, 0, 1}, {1, 0, 0}, {0, 0, -1});                // receiver, +y
    test::addQuad(scene, {0, 1, 0}, {1, 0, 0}, {0, 0, 1});                 // emitter, −y
    test::addQuad(scene, {0.3f, 0.5f, 0.3f}, {0.3f, 0, 0}, {0, 0, 0.3f});  // blocker
    rsm =
        test::makeRsm(test::squareEmitter({0, 1, 0}, {1, 0, 0}, {0, 0, 1}, 1.0f, 20, {0, -1, 0}, {1.0f, 0.5f, 0.25f}));
    gbuffer = test::squareReceiver({0, 0, 0}, {1, 0, 0}, {0, 0, 1}, 1.0f, 37, {0, 1, 0});
    gbuffer.valid[5] = 0;  // an invalid pixel (background) on the way
    options.tileSize = 8;  // 5 × 5 tiles, the last row and column partial
  }
};

bool sameBits(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(glm::vec3)) == 0;
}

GatherResult renderWithThreads(const ShadowSetup& s, const EmbreeScene& embree, int threads) {
  ThreadLimit limit(threads);
  return gatherReference(embree, s.rsm, s.gbuffer, s.options);
}

TEST(GatherDeterminism, OneAndTwoThreadsGiveTheSameBits) {
  ShadowSetup s;
  EmbreeScene embree(s.scene);
  const GatherResult one = renderWithThreads(s, embree, 1);
  const GatherResult two = renderWithThreads(s, embree, 2);
  EXPECT_EQ(one.threads, 1);
  ASSERT_TRUE(one.complete && two.complete);
  EXPECT_TRUE(sameBits(one.eInd, two.eInd));
  EXPECT_TRUE(sameBits(one.eIndNoVis, two.eIndNoVis));
  EXPECT_EQ(one.counters.raysCast, two.counters.raysCast);
  EXPECT_EQ(one.counters.raysOccluded, two.counters.raysOccluded);
  // The blocker does shadow: some but not all rays are occluded (cast, or proven: certain_visibility.h).
  EXPECT_GT(one.counters.raysOccluded, 0u);
  EXPECT_LT(one.counters.raysOccluded, one.counters.raysCast + one.counters.raysCertain);
  EXPECT_EQ(one.counters.raysCertain, two.counters.raysCertain);
  // The tile size only schedules: per-pixel sums have the same order with any tile size.
  ShadowSetup other;
  other.options.tileSize = 5;
  const GatherResult five = gatherReference(embree, other.rsm, other.gbuffer, other.options);
  EXPECT_TRUE(sameBits(one.eInd, five.eInd));
}

TEST(GatherDeterminism, CheckpointResumeIsBitIdentical) {
  ShadowSetup s;
  EmbreeScene embree(s.scene);
  const GatherResult full = gatherReference(embree, s.rsm, s.gbuffer, s.options);
  GatherSet gather(embree, s.rsm, s.gbuffer, s.options);
  const uint64_t hash = hashGatherInputs("{\"test\":1}", s.scene, s.rsm, s.gbuffer);
  const std::string path = test::makeTempDir("ckpt") + "/run.ckpt";
  {
    Checkpoint ck(path, hash, gather);
    EXPECT_TRUE(ck.completed().empty());
    GatherRun run;
    run.onTileDone = [&](const TileResult& t) { ck.append(t); };
    run.stopAfterTiles = 7;  // the simulated interrupt
    const GatherResult partial = gatherReference(embree, s.rsm, s.gbuffer, s.options, run);
    EXPECT_FALSE(partial.complete);
  }
  // A kill in the middle of writing a record: cut the last record short.
  const auto sizeBefore = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, sizeBefore - 100);
  {
    Checkpoint ck(path, hash, gather);
    EXPECT_EQ(ck.completed().size(), 6u);
    EXPECT_GT(ck.droppedBytes(), 0u);
    GatherRun run;
    run.completed = &ck.completed();
    run.onTileDone = [&](const TileResult& t) { ck.append(t); };
    int rendered = 0;
    run.onProgress = [&](const GatherProgress& p) { rendered = p.tilesDone; };
    const GatherResult resumed = gatherReference(embree, s.rsm, s.gbuffer, s.options, run);
    ASSERT_TRUE(resumed.complete);
    EXPECT_EQ(rendered, gather.tileCount());
    EXPECT_TRUE(sameBits(full.eInd, resumed.eInd));
    EXPECT_TRUE(sameBits(full.eIndNoVis, resumed.eIndNoVis));
    EXPECT_EQ(full.counters.raysCast, resumed.counters.raysCast);
  }
  {
    // Complete now: a third run renders nothing and still gives the same bits.
    Checkpoint ck(path, hash, gather);
    EXPECT_EQ(ck.completed().size(), static_cast<size_t>(gather.tileCount()));
    GatherRun run;
    run.completed = &ck.completed();
    run.onTileDone = [&](const TileResult&) { ADD_FAILURE() << "nothing should be rendered"; };
    const GatherResult again = gatherReference(embree, s.rsm, s.gbuffer, s.options, run);
    EXPECT_TRUE(sameBits(full.eInd, again.eInd));
  }
  // Other inputs: refused with a message naming the file.
  const uint64_t otherHash = hashGatherInputs("{\"test\":2}", s.scene, s.rsm, s.gbuffer);
  EXPECT_NE(hash, otherHash);
  try {
    Checkpoint ck(path, otherHash, gather);
    ADD_FAILURE() << "a checkpoint of other inputs was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("another render"), std::string::npos) << e.what();
  }
  // Garbage is refused too.
  const std::string junk = test::makeTempDir("ckpt") + "/junk.ckpt";
  {
    FILE* f = std::fopen(junk.c_str(), "wb");
    std::fputs("hello", f);
    std::fclose(f);
  }
  EXPECT_THROW(Checkpoint(junk, hash, gather), InputError);
}

// Issue 17 item 6: two renders on one checkpoint interleaved their records; a forged record injected NaN.
TEST(GatherDeterminism, OneWriterPerCheckpointAndNoForgedValues) {
  ShadowSetup s;
  EmbreeScene embree(s.scene);
  GatherSet gather(embree, s.rsm, s.gbuffer, s.options);
  const uint64_t hash = hashGatherInputs("{\"test\":1}", s.scene, s.rsm, s.gbuffer);
  const std::string path = test::makeTempDir("ckpt-lock") + "/run.ckpt";
  auto refusal = [&]() -> std::string {
    try {
      Checkpoint second(path, hash, gather);
    } catch (const InputError& e) {
      return e.what();
    }
    return "(opened)";
  };
  {
    Checkpoint first(path, hash, gather);
    // A second open while the first is held is refused (flock conflicts across open file descriptions, so
    // this holds within one process as it does between two).
    EXPECT_NE(refusal().find("in use by another running render"), std::string::npos) << refusal();
  }
  EXPECT_EQ(refusal(), "(opened)");  // released with the first
  {
    Checkpoint ck(path, hash, gather);
    const Tile t = gather.tile(0);
    TileResult forged;
    forged.index = 0;
    forged.eInd.assign(size_t(t.x1 - t.x0) * (t.y1 - t.y0), glm::vec3(std::numeric_limits<float>::quiet_NaN()));
    forged.eIndNoVis.assign(forged.eInd.size(), glm::vec3(1.0f));
    ck.append(forged);  // a whole record with a valid checksum
  }
  EXPECT_NE(refusal().find("non-finite values for tile 0"), std::string::npos) << refusal();
}

TEST(GatherDeterminism, TileSlicesMergeBitIdentically) {
  ShadowSetup s;
  EmbreeScene embree(s.scene);
  const std::vector<glm::vec3> eDir(s.gbuffer.pixelCount(), glm::vec3(2.0f, 1.0f, 0.5f));
  ReferenceHeader header;
  header.paramsJson = gatherParamsJson(s.options, 1e-4f).dump();
  header.inputsHash = 42;
  header.tileSize = s.options.tileSize;
  const GatherResult full = gatherReference(embree, s.rsm, s.gbuffer, s.options);
  const Image fullImage = makeReferenceImage(full, s.gbuffer, s.rsm, eDir, header);
  const int n = 3;
  GatherSet gather(embree, s.rsm, s.gbuffer, s.options);
  std::vector<Image> parts;
  uint64_t rays = 0;
  for (int i = n - 1; i >= 0; --i) {  // any order
    GatherRun run;
    run.tiles = sliceTiles(gather.tileCount(), i, n);
    const GatherResult part = gatherReference(embree, s.rsm, s.gbuffer, s.options, run);
    rays += part.counters.raysCast;
    ReferenceHeader h = header;
    h.slice = i;
    h.sliceCount = n;
    parts.push_back(makeReferenceImage(part, s.gbuffer, s.rsm, eDir, h));
  }
  EXPECT_EQ(rays, full.counters.raysCast);
  const Image merged = mergeReferenceParts(parts, {"a", "b", "c"});
  ASSERT_EQ(merged.channels, fullImage.channels);
  EXPECT_EQ(std::memcmp(merged.pixels.data(), fullImage.pixels.data(), merged.pixels.size() * sizeof(float)), 0);
  EXPECT_EQ(merged.strings.count(kAttrTile), 0u);
  EXPECT_EQ(merged.strings.at(channels::kAttrParams), fullImage.strings.at(channels::kAttrParams));
  // A part alone is not the image: the other slices' tiles are empty.
  EXPECT_NE(std::memcmp(parts[0].pixels.data(), fullImage.pixels.data(), merged.pixels.size() * sizeof(float)), 0);

  // Refusals: a missing slice, a repeated slice, other parameters, other inputs, a full render.
  EXPECT_THROW(mergeReferenceParts({parts[0], parts[1]}, {}), Error);
  EXPECT_THROW(mergeReferenceParts({parts[0], parts[1], parts[1]}, {}), InputError);
  Image otherParams = parts[2];
  otherParams.strings[channels::kAttrParams] = gatherParamsJson(s.options, 2e-4f).dump();
  EXPECT_THROW(mergeReferenceParts({parts[0], parts[1], otherParams}, {}), InputError);
  Image otherInputs = parts[2];
  otherInputs.strings[kAttrInputsHash] = "0000000000000001";
  EXPECT_THROW(mergeReferenceParts({parts[0], parts[1], otherInputs}, {}), InputError);
  EXPECT_THROW(mergeReferenceParts({fullImage}, {}), InputError);

  // Owned pixels are verified (issue 17 item 7): each refusal names the part.
  auto refusal = [&](const Image& bad) -> std::string {
    try {
      mergeReferenceParts({parts[0], parts[1], bad}, {"a", "b", "bad.exr"});
    } catch (const InputError& e) {
      return e.what();
    }
    return "(merged)";
  };
  const int eR = parts[2].requireChannel("E_ind.R");
  const Tile owned = tileAt(parts[2].width, parts[2].height, s.options.tileSize, 0);  // parts[2] is slice 0
  ASSERT_EQ(parts[2].strings.at(kAttrTile), "0/3");
  Image edited = parts[2];
  edited.at(owned.x0, owned.y0, eR) = std::nextafter(edited.at(owned.x0, owned.y0, eR), 1e30f);
  EXPECT_NE(refusal(edited).find("bad.exr: its pixels do not match"), std::string::npos) << refusal(edited);
  Image halved = parts[2];
  for (float& v : halved.pixels) v = quantizeHalf(v);
  EXPECT_NE(refusal(halved).find("do not match"), std::string::npos) << refusal(halved);
  Image forged = parts[2];  // a NaN with a recomputed, valid checksum
  forged.at(owned.x0, owned.y0, eR) = std::numeric_limits<float>::quiet_NaN();
  forged.strings[kAttrSliceChecksum] = sliceChecksum(forged, s.options.tileSize, 0, 3);
  EXPECT_NE(refusal(forged).find("non-finite value at pixel"), std::string::npos) << refusal(forged);
  Image unchecked = parts[2];
  unchecked.strings.erase(kAttrSliceChecksum);
  EXPECT_NE(refusal(unchecked).find("no rsmref:sliceChecksum"), std::string::npos) << refusal(unchecked);
  for (const char* label : {"0/3x", "4294967296/3", "-0/3", "0 /3"}) {
    Image relabelled = parts[2];
    relabelled.strings[kAttrTile] = label;
    EXPECT_NE(refusal(relabelled).find("malformed rsmref:tile"), std::string::npos)
        << label << ": " << refusal(relabelled);
  }
  // Two parts' labels swapped (a complete set of claims): the checksum covers the slice each claims.
  Image claimsOne = parts[2], claimsZero = parts[1];
  claimsOne.strings[kAttrTile] = "1/3";
  claimsZero.strings[kAttrTile] = "0/3";
  EXPECT_THROW(mergeReferenceParts({parts[0], claimsOne, claimsZero}, {}), InputError);
}

TEST(GatherDeterminism, SliceLabelsParseAs64BitDigits) {
  int i = -1, n = -1;
  EXPECT_TRUE(parseSliceLabel("2/5", i, n));
  EXPECT_EQ(i, 2);
  EXPECT_EQ(n, 5);
  EXPECT_TRUE(parseSliceLabel("2147483646/2147483647", i, n));
  for (const char* bad : {"", "5/5", "0/0", "0/4294967297", "1/2/3", "+1/2", "1/2 ", "a/b", "/2", "1/"})
    EXPECT_FALSE(parseSliceLabel(bad, i, n)) << bad;
}

TEST(GatherDeterminism, ReferenceImageChannels) {
  ShadowSetup s;
  EmbreeScene embree(s.scene);
  const GatherResult r = gatherReference(embree, s.rsm, s.gbuffer, s.options);
  const std::vector<glm::vec3> eDir(s.gbuffer.pixelCount(), glm::vec3(2.0f, 1.0f, 0.5f));
  const Image im = makeReferenceImage(r, s.gbuffer, s.rsm, eDir, ReferenceHeader{});
  const int cE = im.requireChannel("E_ind.R"), cN = im.requireChannel("E_ind_novis.R"),
            cV = im.requireChannel("V_ind.R"), cL = im.requireChannel("L_ind.R"), cF = im.requireChannel("final.R"),
            cM = im.requireChannel("mask"), cD = im.requireChannel("L_dir.R");
  int shadowed = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const size_t i = s.gbuffer.index(x, y);
      if (!s.gbuffer.valid[i]) {
        EXPECT_EQ(im.at(x, y, cM), 0.0f);
        EXPECT_EQ(im.at(x, y, cF), 0.0f);
        continue;
      }
      EXPECT_EQ(im.at(x, y, cM), 1.0f);
      EXPECT_EQ(im.at(x, y, cE), r.eInd[i].x);
      EXPECT_FLOAT_EQ(im.at(x, y, cV) * im.at(x, y, cN), im.at(x, y, cE));
      EXPECT_LE(im.at(x, y, cV), 1.0f);
      shadowed += im.at(x, y, cV) < 0.99f;
      EXPECT_FLOAT_EQ(im.at(x, y, cL), 0.5f / kPi * r.eInd[i].x);
      EXPECT_FLOAT_EQ(im.at(x, y, cD), 0.5f / kPi * 2.0f);
      EXPECT_FLOAT_EQ(im.at(x, y, cF), im.at(x, y, cL) + im.at(x, y, cD));
    }
  EXPECT_GT(shadowed, 10);
}

}  // namespace
}  // namespace rsmref
