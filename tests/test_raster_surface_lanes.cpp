// interpolateSurfaceRow (surface_lanes.h), the resolves' four-wide interpolation, against the plain definition
// interpolateSurfaceInline, bit for bit: random meshes with and without normals and texture coordinates, normals
// that cancel to zero (the geometric fallback) or are not finite, barycentrics inside and slightly outside the
// triangle (pixels covered only by snapping), rows with empty pixels at random places and rows whose pixels lie in
// runs of one triangle.
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "common/raster/surface_lanes.h"

namespace rsmref {
namespace {

Scene randomMesh(std::mt19937& rng, bool normals, bool texcoords) {
  Scene s;
  std::uniform_real_distribution<float> coordinate(-10.0f, 10.0f);
  const int vertices = 60;
  for (int v = 0; v < vertices; ++v) {
    s.positions.push_back({coordinate(rng), coordinate(rng), coordinate(rng)});
    if (normals) s.normals.push_back({coordinate(rng), coordinate(rng), coordinate(rng)});
    if (texcoords) s.texcoords.push_back({coordinate(rng), coordinate(rng)});
  }
  if (normals) {
    s.normals[1] = -s.normals[0];  // triangles (0, 1, ·) at b = (½, ½, 0) have a zero normal
    s.normals[2] = glm::vec3(0.0f);
    s.normals[3] = glm::vec3(std::numeric_limits<float>::quiet_NaN(), 0.0f, 1.0f);
  }
  std::uniform_int_distribution<uint32_t> vertex(0, vertices - 1);
  for (int t = 0; t < 200; ++t) {
    const uint32_t a = t < 20 ? t % 4 : vertex(rng), b = t < 20 ? (t + 1) % 4 : vertex(rng), c = vertex(rng);
    s.indices.insert(s.indices.end(), {a, b, c});
  }
  return s;
}

bool sameBits(const SurfacePoint& a, const SurfacePoint& b) {
  return std::memcmp(&a.pWorld, &b.pWorld, sizeof a.pWorld) == 0 &&
         std::memcmp(&a.nWorld, &b.nWorld, sizeof a.nWorld) == 0 && std::memcmp(&a.uv, &b.uv, sizeof a.uv) == 0;
}

TEST(RasterSurfaceLanes, RowInterpolationGivesThePlainDefinitionsBits) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> weight(-0.05f, 1.05f), unit(0.0f, 1.0f);
  int checked = 0, fallbacks = 0, sharedGroups = 0;
  for (int mesh = 0; mesh < 12; ++mesh) {
    const Scene s = randomMesh(rng, mesh % 3 != 2, mesh % 2 == 0);
    const uint32_t triangles = static_cast<uint32_t>(s.indices.size() / 3);
    for (int row = 0; row < 300; ++row) {
      const int count = 1 + static_cast<int>(rng() % kMaxRowPixels);
      uint32_t tri[kMaxRowPixels];
      glm::vec3 bary[kMaxRowPixels];
      const bool runs = row % 2 == 0;  // runs of pixels in one triangle (the lanes' shared loads) or none
      for (int k = 0; k < count; ++k) {
        tri[k] = unit(rng) < 0.2f ? kNoTriangle : static_cast<uint32_t>(rng() % triangles);
        if (runs && k > 0 && unit(rng) < 0.85f) tri[k] = tri[k - 1];
        const float b1 = weight(rng), b2 = weight(rng);
        bary[k] = unit(rng) < 0.1f ? glm::vec3(0.5f, 0.5f, 0.0f) : glm::vec3(1.0f - b1 - b2, b1, b2);
      }
      for (int k = 0; k < count; ++k) {  // four consecutive pixels of one triangle (a lower bound of the lanes')
        if (k >= 3 && tri[k] != kNoTriangle && tri[k] == tri[k - 1] && tri[k] == tri[k - 2] && tri[k] == tri[k - 3])
          ++sharedGroups;
      }
      RowSurfaces got;
      interpolateSurfaceRow(s, tri, bary, count, got);
      for (int k = 0; k < count; ++k) {
        if (tri[k] == kNoTriangle) continue;
        const SurfacePoint want = interpolateSurfaceInline(s, tri[k], bary[k]);
        ASSERT_TRUE(sameBits(got[k], want)) << "mesh " << mesh << " row " << row << " pixel " << k;
        ++checked;
        const uint32_t* idx = &s.indices[static_cast<size_t>(tri[k]) * 3];
        fallbacks += !s.normals.empty() && !(glm::length(bary[k].x * s.normals[idx[0]] + bary[k].y * s.normals[idx[1]] +
                                                         bary[k].z * s.normals[idx[2]]) > 0.0f);
      }
    }
  }
  EXPECT_GT(checked, 30000);
  EXPECT_GT(fallbacks, 50);       // the lanes' fallback to the geometric normal was exercised
  EXPECT_GT(sharedGroups, 1000);  // and their loads for four pixels of one triangle
}

}  // namespace
}  // namespace rsmref
