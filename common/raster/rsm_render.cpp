#include "common/raster/rsm_render.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>

#include "common/core/error.h"
#include "common/core/huge_pages.h"
#include "common/core/image.h"
#include "common/core/parallel.h"

#include <tbb/parallel_invoke.h>
#include "common/raster/cube_faces.h"
#include "common/raster/light_geometry.h"
#include "common/raster/rasterizer.h"
#include "common/raster/surface_lanes.h"
#include "common/scene/texture_lookup.h"

namespace rsmref {
namespace {

// Spot cones wider than this are clamped: tan(θ_outer) diverges at 90°.
constexpr float kMaxSpotOuterAngle = 1.5533430343f;  // 89°
// A fitted directional box leaves this many texels free on each side, so that Algorithm 4's kernel around any
// scene point stays inside the RSM for kernels up to 8 (shadow_density.h).
constexpr int kDirectionalPadTexels = 4;

// The world axis least aligned with the view direction: never parallel to it.
glm::vec3 robustUp(const glm::vec3& forward) {
  const glm::vec3 a = glm::abs(forward);
  if (a.y <= a.x && a.y <= a.z) return glm::vec3(0, 1, 0);
  if (a.z <= a.x) return glm::vec3(0, 0, 1);
  return glm::vec3(1, 0, 0);
}

void cornerDepthRange(const Bounds3& bounds, const glm::mat4& eyeFromWorld, float& minDepth, float& maxDepth,
                      glm::vec2* maxAbsXY = nullptr) {
  minDepth = 1e30f;
  maxDepth = -1e30f;
  glm::vec2 ext(0.0f);
  for (int c = 0; c < 8; ++c) {
    const glm::vec3 p((c & 1) ? bounds.upper.x : bounds.lower.x, (c & 2) ? bounds.upper.y : bounds.lower.y,
                      (c & 4) ? bounds.upper.z : bounds.lower.z);
    const glm::vec4 e = eyeFromWorld * glm::vec4(p, 1.0f);
    minDepth = std::min(minDepth, -e.z);
    maxDepth = std::max(maxDepth, -e.z);
    ext = glm::max(ext, glm::abs(glm::vec2(e.x, e.y)));
  }
  if (maxAbsXY) *maxAbsXY = ext;
}

}  // namespace

namespace {

// The bounds' corners bracket every surface; a near plane of 1e-4 × far loses nothing that matters and the
// rasterizer's depth key (1/w) keeps full precision whatever the near plane.
void fitPerspectiveDepthRange(const Bounds3& bounds, float radius, LightView& view) {
  float minDepth, maxDepth;
  cornerDepthRange(bounds, view.lightFromWorld, minDepth, maxDepth);
  view.zfar = maxDepth > 0.0f ? maxDepth * 1.01f : 2.0f * radius;
  view.znear = std::max(1e-4f * view.zfar, minDepth > 0.0f ? 0.99f * minDepth : 0.0f);
}

}  // namespace

LightView makeLightView(const Scene& scene, const Light& light, int size, int cubeFace) {
  if (size < 1 || size > kMaxRasterSize)
    throw Error("RSM size " + std::to_string(size) + " is outside 1.." + std::to_string(kMaxRasterSize));
  const bool point = light.type == LightType::Point;
  if (point != (cubeFace >= 0) || cubeFace >= kCubeFaceCount)
    throw Error("light '" + light.name + "': cube face " + std::to_string(cubeFace) +
                (point ? " is not one of 0..5" : " given for a light that is not a point light"));
  const float dirLength = glm::length(light.direction);
  if (!point && (!(dirLength > 0.0f) || !std::isfinite(dirLength)))
    throw Error("light '" + light.name + "' has no direction");
  const glm::vec3 dir = point ? glm::vec3(0.0f) : light.direction / dirLength;
  const Bounds3 bounds = scene.bounds.empty() ? Bounds3{glm::vec3(-1.0f), glm::vec3(1.0f)} : scene.bounds;
  const float radius = std::max(0.5f * glm::length(bounds.diagonal()), 1e-6f);

  LightView view;
  view.type = light.type;
  view.cubeFace = cubeFace;
  view.width = view.height = size;
  if (point) {
    const CubeFaceAxes axes = cubeFaceAxes(cubeFace);
    view.lightFromWorld = glm::lookAt(light.position, light.position + axes.forward, axes.up);
    view.tanHalfFov = 1.0f;
    fitPerspectiveDepthRange(bounds, radius, view);
    // glm::frustum with ±near: tan(half fov) is exactly 1, so the six faces meet without a gap or an overlap.
    view.clipFromLight = glm::frustum(-view.znear, view.znear, -view.znear, view.znear, view.znear, view.zfar);
  } else if (light.type == LightType::Spot) {
    view.lightFromWorld = glm::lookAt(light.position, light.position + dir, robustUp(dir));
    const float outer = std::clamp(light.outerConeAngle, 1e-4f, kMaxSpotOuterAngle);
    view.tanHalfFov = std::tan(outer);
    fitPerspectiveDepthRange(bounds, radius, view);
    view.clipFromLight = glm::perspective(2.0f * outer, 1.0f, view.znear, view.zfar);
  } else {
    const glm::vec3 centre = bounds.center();
    const glm::vec3 eye = centre - 2.0f * radius * dir;
    view.lightFromWorld = glm::lookAt(eye, centre, robustUp(dir));
    float minDepth, maxDepth;
    glm::vec2 ext;
    cornerDepthRange(bounds, view.lightFromWorld, minDepth, maxDepth, &ext);
    if (light.orthoHalfExtent > 0.0f) {
      view.orthoHalfExtent = light.orthoHalfExtent;
    } else {
      const float fitted = std::max({ext.x, ext.y, 1e-6f});
      const int free = std::min(kDirectionalPadTexels, (size - 1) / 2);
      view.orthoHalfExtent = fitted * static_cast<float>(size) / static_cast<float>(size - 2 * free);
    }
    view.znear = std::max(1e-6f, minDepth - 0.01f * radius);
    view.zfar = maxDepth + 0.01f * radius;
    const float h = view.orthoHalfExtent;
    view.clipFromLight = glm::ortho(-h, h, -h, h, view.znear, view.zfar);
  }
  return view;
}

void renderRsm(const Scene& scene, const Light& light, const RsmOptions& options, Rsm& rsm, int cubeFace) {
  rsm.view = makeLightView(scene, light, options.size, cubeFace);
  const int w = rsm.view.width, h = rsm.view.height;
  rsm.width = w;
  rsm.height = h;
  const bool spot = rsm.view.perspective();  // spot or cube face: Δω_p and the falloff f (1 for a point light)

  // Every texel is written below, so existing storage of the right size is reused as is (no fill, no faults).
  const size_t n = rsm.texelCount();
  tbb::parallel_invoke([&] { resizeAdvisingHugePages(rsm.pWorld, n); }, [&] { resizeAdvisingHugePages(rsm.nWorld, n); },
                       [&] { resizeAdvisingHugePages(rsm.flux, n); }, [&] { resizeAdvisingHugePages(rsm.albedo, n); },
                       [&] {
                         resizeAdvisingHugePages(rsm.depth, n);
                         resizeAdvisingHugePages(rsm.area, n);
                         resizeAdvisingHugePages(rsm.solidAngle, n);
                         resizeAdvisingHugePages(rsm.valid, n);
                       });

  // F at every texel corner (texelSolidAngle's terms, bit-identical to them), from one octant: F is odd in
  // each argument and symmetric (light_geometry.h), and corner n − i is exactly −(corner i). Entry (a, b) holds
  // F(a/n·t, b/n·t) for a, b = |2i − n| (same parity as n), at index a >> 1.
  const double tanHalf = rsm.view.tanHalfFov;
  const int half = w / 2 + 1;
  std::vector<double> octant;
  if (spot) {
    octant.resize(static_cast<size_t>(half) * half);
    parallelForChunks(half, 8, [&](int64_t k0, int64_t k1) {
      for (int64_t ka = k0; ka < k1; ++ka)
        for (int kb = static_cast<int>(ka); kb < half; ++kb) {
          const int a = 2 * static_cast<int>(ka) + (w & 1), b = 2 * kb + (w & 1);
          const double f =
              rectangleSolidAngleCorner(static_cast<double>(a) / w * tanHalf, static_cast<double>(b) / w * tanHalf);
          octant[ka * half + kb] = f;
        }
    });
    for (int ka = 0; ka < half; ++ka)
      for (int kb = 0; kb < ka; ++kb) octant[ka * half + kb] = octant[kb * half + ka];
  }
  auto cornerF = [&](int i, int j) {
    const int a = 2 * i - w, b = 2 * j - h;
    const double f = octant[static_cast<size_t>(std::abs(a) >> 1) * half + (std::abs(b) >> 1)];
    return (a < 0) != (b < 0) ? -f : f;
  };
  // texelCentreCosAxis(x, y) = 1 / sqrt((1 + uu_x²) + vv_y²) with uu_x and vv_y depending on one coordinate
  // each: the two terms per column and per row, with the same operations (light_geometry.h).
  std::vector<double> cosAxisColumn, cosAxisRow;
  if (spot) {
    cosAxisColumn.resize(static_cast<size_t>(w));
    cosAxisRow.resize(static_cast<size_t>(h));
    for (int x = 0; x < w; ++x) {
      const double uu = ((2.0 * x + 1.0) / w - 1.0) * tanHalf;
      cosAxisColumn[x] = 1.0 + uu * uu;
    }
    for (int y = 0; y < h; ++y) {
      const double vv = (1.0 - (2.0 * y + 1.0) / h) * tanHalf;
      cosAxisRow[y] = vv * vv;
    }
  }
  const float texelSide = 2.0f * rsm.view.orthoHalfExtent / static_cast<float>(w);
  const float texelCrossSection = texelSide * (2.0f * rsm.view.orthoHalfExtent / static_cast<float>(h));
  const glm::vec3 lightDir = glm::normalize(light.direction);
  const glm::vec3 radiant = light.intensity * light.color;  // I·color (W/sr) or E·color (W/m²)
  const SpotCone cone(light);
  const bool fp16 = options.fp16;

  // The texels' attributes, resolved a tile row at a time in the task that rasterized it.
  auto resolve = [&](const PixelRow& r) {
    const int y = r.y;
    const size_t rowStart = rsm.index(r.x0, y);
    RowSurfaces surface;
    interpolateSurfaceRow(scene, r.triangle, r.barycentric, r.count, surface);
    for (int k = 0; k < r.count; ++k) {
      const int x = r.x0 + k;
      const size_t i = rowStart + k;
      const uint32_t tri = r.triangle[k];
      double dOmega = 0.0;
      if (spot) dOmega = cornerF(x + 1, y + 1) - cornerF(x, y + 1) - cornerF(x + 1, y) + cornerF(x, y);
      rsm.solidAngle[i] = quantizeHalfIf(fp16, static_cast<float>(dOmega));
      if (tri == kNoTriangle) {
        // One store each (a chained assignment would reload every channel from the one it just wrote).
        const glm::vec3 none(0.0f);
        rsm.pWorld[i] = none;
        rsm.nWorld[i] = none;
        rsm.flux[i] = none;
        rsm.albedo[i] = none;
        rsm.depth[i] = 0.0f;
        rsm.area[i] = 0.0f;
        rsm.valid[i] = 0;
        continue;
      }
      const SurfacePoint& sp = surface[k];
      const glm::vec3 nrm = r.backFacing[k] ? -sp.nWorld : sp.nWorld;
      const glm::vec3 rho = texture::baseColor<3>(scene, tri, sp.uv);
      glm::vec3 flux;
      float area;
      if (spot) {
        const float f = cone.falloff(static_cast<float>(1.0 / std::sqrt(cosAxisColumn[x] + cosAxisRow[y])));
        flux = rho * radiant * (f * static_cast<float>(dOmega));
        const glm::vec3 toLight = light.position - sp.pWorld;
        const float d2 = glm::dot(toLight, toLight);
        const float cosP = d2 > 0.0f ? glm::dot(nrm, toLight) / std::sqrt(d2) : 1.0f;
        area = spotTexelArea(dOmega, d2, cosP);
      } else {
        flux = rho * radiant * texelCrossSection;
        area = directionalTexelArea(texelCrossSection, glm::dot(nrm, -lightDir));
      }
      rsm.pWorld[i] = quantizeHalfIf(fp16, sp.pWorld);
      rsm.nWorld[i] = quantizeHalfIf(fp16, nrm);
      rsm.albedo[i] = quantizeHalfIf(fp16, rho);
      rsm.flux[i] = quantizeHalfIf(fp16, flux);
      rsm.depth[i] = quantizeHalfIf(fp16, -(rsm.view.lightFromWorld * glm::vec4(sp.pWorld, 1.0f)).z);
      rsm.area[i] = quantizeHalfIf(fp16, area);
      rsm.valid[i] = 1;
    }
  };

  RasterView rv;
  rv.clipFromWorld = rsm.view.clipFromLight * rsm.view.lightFromWorld;
  rv.width = w;
  rv.height = h;
  rv.projection = spot ? Projection::Perspective : Projection::Orthographic;
  rv.cullBackFaces = options.cullBackFaces;
  RowLambdaSink<decltype(resolve)> sink(resolve);
  rasterize(scene, rv, sink);
}

Rsm renderRsm(const Scene& scene, const Light& light, const RsmOptions& options, int cubeFace) {
  Rsm rsm;
  renderRsm(scene, light, options, rsm, cubeFace);
  return rsm;
}

std::vector<Rsm> renderLightRsms(const Scene& scene, const Light& light, const RsmOptions& options) {
  const int count = rsmCountOf(light);
  std::vector<Rsm> rsms(static_cast<size_t>(count));
  for (int face = 0; face < count; ++face)
    renderRsm(scene, light, options, rsms[face], light.type == LightType::Point ? face : -1);
  return rsms;
}

}  // namespace rsmref
