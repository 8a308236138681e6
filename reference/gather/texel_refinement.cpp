#include "reference/gather/texel_refinement.h"

#include <cmath>

#include <glm/geometric.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>

#include "common/raster/light_geometry.h"
#include "common/raster/rasterizer.h"
#include "common/raster/texel_footprint.h"
#include "reference/gather/ray_ends.h"

namespace rsmref {

namespace {

// Neighbours this different are on another surface: another orientation (more than 5.7°), or a parallel
// plane farther than a tenth of a texel (a step seen from the light).
constexpr float kSameSurfaceCos = 0.995f;
constexpr float kSameSurfacePlaneOffset = 0.1f;

bool discontinuous(const Rsm& rsm, int x, int y) {
  const size_t i = rsm.index(x, y);
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const int nx = x + dx, ny = y + dy;
      if ((dx == 0 && dy == 0) || nx < 0 || ny < 0 || nx >= rsm.width || ny >= rsm.height) continue;
      const size_t j = rsm.index(nx, ny);
      if (rsm.valid[i] != rsm.valid[j]) return true;
      if (!rsm.valid[i]) continue;
      if (glm::dot(rsm.nWorld[i], rsm.nWorld[j]) < kSameSurfaceCos) return true;
      const float offset = std::abs(glm::dot(rsm.nWorld[i], rsm.pWorld[j] - rsm.pWorld[i]));
      if (offset > kSameSurfacePlaneOffset * std::sqrt(rsm.area[i])) return true;
    }
  return false;
}

// Radiant flux per unit of the texel measure (per sr for a spot: Φ/(ρ·Δω); per texel for a directional light:
// Φ/ρ) from texel j, channel by channel; false where j carries none.
bool fluxPerMeasure(const Rsm& rsm, size_t j, bool spot, glm::vec3& out) {
  if (!rsm.valid[j]) return false;
  const float measure = spot ? rsm.solidAngle[j] : 1.0f;
  if (!(measure > 0.0f)) return false;
  for (int c = 0; c < 3; ++c) {
    if (!(rsm.albedo[j][c] > 0.0f)) return false;
    out[c] = rsm.flux[j][c] / (rsm.albedo[j][c] * measure);
  }
  return true;
}

bool referenceFlux(const Rsm& rsm, int x, int y, bool spot, glm::vec3& out) {
  if (fluxPerMeasure(rsm, rsm.index(x, y), spot, out)) return true;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const int nx = x + dx, ny = y + dy;
      if (nx < 0 || ny < 0 || nx >= rsm.width || ny >= rsm.height) continue;
      if (fluxPerMeasure(rsm, rsm.index(nx, ny), spot, out)) return true;
    }
  return false;
}

// The first surface the light's ray from origin along dir (t in [0, 1]) reaches as the RSM sees it: back faces
// of single-sided materials culled, alpha-masked texels below the cutoff passed through.
bool firstLitHit(const EmbreeScene& embree, const glm::vec3& origin, const glm::vec3& dir, uint32_t& triangle,
                 glm::vec3& bary, bool& backFacing) {
  const Scene& scene = embree.scene();
  float tnear = 0.0f;
  for (int attempt = 0; attempt < 16; ++attempt) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    RTCRayHit rh{};
    rh.ray.org_x = origin.x;
    rh.ray.org_y = origin.y;
    rh.ray.org_z = origin.z;
    rh.ray.dir_x = dir.x;
    rh.ray.dir_y = dir.y;
    rh.ray.dir_z = dir.z;
    rh.ray.tnear = tnear;
    rh.ray.tfar = 1.0f;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(embree.handle(), &context, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
    triangle = rh.hit.primID;
    bary = glm::vec3(1.0f - rh.hit.u - rh.hit.v, rh.hit.u, rh.hit.v);
    const uint32_t* tri = &scene.indices[3 * static_cast<size_t>(triangle)];
    const glm::vec3 front = glm::cross(scene.positions[tri[1]] - scene.positions[tri[0]],
                                       scene.positions[tri[2]] - scene.positions[tri[0]]);
    backFacing = glm::dot(front, dir) > 0.0f;
    const Material& m = scene.materials[scene.triangleMaterial[triangle]];
    bool pass = backFacing && !m.doubleSided;
    if (!pass && m.alphaMode == AlphaMode::Mask) {
      const glm::vec2 uv =
          bary.x * scene.texcoords[tri[0]] + bary.y * scene.texcoords[tri[1]] + bary.z * scene.texcoords[tri[2]];
      pass = scene.baseColor(triangle, uv).a < m.alphaCutoff;
    }
    if (!pass) return true;
    tnear = std::nextafter(rh.ray.tfar, 2.0f);
  }
  return false;
}

struct Sample {
  glm::vec3 p, nShading, rho;
  glm::dvec3 nGeometric;  // unit, on the side of nShading
  glm::dvec2 ndc;
};

struct PlaneGroup {
  glm::dvec3 n, p;               // the plane
  glm::vec3 rho, nShade;         // its albedo and shading normal
  std::vector<glm::dvec2> refs;  // NDC points known to be on it (texel centres): the side of a crease they lie on
  std::vector<int> members;      // the samples on it
};

// Solid angle of the triangle of directions a, b, c (Van Oosterom & Strackee, IEEE Trans. Biomed. Eng. 1983).
double triangleSolidAngle(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const double la = glm::length(a), lb = glm::length(b), lc = glm::length(c);
  const double num = std::abs(glm::dot(a, glm::cross(b, c)));
  const double den = la * lb * lc + glm::dot(a, b) * lc + glm::dot(a, c) * lb + glm::dot(b, c) * la;
  return 2.0 * std::atan2(num, den);
}

// The part of a convex 2-D polygon where side·(m·(q − q0)) ≥ 0.
std::vector<glm::dvec2> clipHalfPlane(const std::vector<glm::dvec2>& poly, const glm::dvec2& q0, const glm::dvec2& m,
                                      double side) {
  std::vector<glm::dvec2> out;
  for (size_t i = 0; i < poly.size(); ++i) {
    const glm::dvec2 &a = poly[i], &b = poly[(i + 1) % poly.size()];
    const double ha = side * glm::dot(m, a - q0), hb = side * glm::dot(m, b - q0);
    if (ha >= 0.0) out.push_back(a);
    if ((ha >= 0.0) != (hb >= 0.0)) out.push_back(a + (ha / (ha - hb)) * (b - a));
  }
  return out;
}

enum class Split { Uniform, Exact, Fallback };

glm::dvec2 texelCentreNdc(const Rsm& rsm, int x, int y) {
  return {(2.0 * x + 1.0) / rsm.width - 1.0, 1.0 - (2.0 * y + 1.0) / rsm.height};
}

// The exact split of texel (x, y) among the planes it straddles (class comment in the header). The planes are
// the texel's own (its centre's), those of its samples and those of its neighbours — a sliver of another
// surface narrower than the samples' spacing is found from the neighbour that lies on it.
Split splitTexel(const Rsm& rsm, const glm::dmat4& clipFromWorld, int x, int y, const std::vector<Sample>& samples,
                 double texelSide, std::vector<PlaneGroup>& groups, std::vector<std::vector<glm::dvec2>>& regions) {
  const double planeTolerance = 1e-3 * texelSide;
  auto find = [&](const glm::dvec3& n, const glm::dvec3& p) {
    for (size_t g = 0; g < groups.size(); ++g)
      if (glm::dot(groups[g].n, n) > 0.99999 && std::abs(glm::dot(groups[g].n, p - groups[g].p)) < planeTolerance)
        return static_cast<int>(g);
    return -1;
  };
  const size_t i = rsm.index(x, y);
  if (rsm.valid[i])
    groups.push_back({glm::dvec3(rsm.nWorld[i]),
                      glm::dvec3(rsm.pWorld[i]),
                      rsm.albedo[i],
                      rsm.nWorld[i],
                      {texelCentreNdc(rsm, x, y)},
                      {}});
  for (int k = 0; k < static_cast<int>(samples.size()); ++k) {
    const Sample& s = samples[k];
    const int g = find(s.nGeometric, glm::dvec3(s.p));
    if (g >= 0)
      groups[static_cast<size_t>(g)].members.push_back(k);
    else
      groups.push_back({s.nGeometric, glm::dvec3(s.p), s.rho, s.nShading, {}, {k}});
  }
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      const int nx = x + dx, ny = y + dy;
      if ((dx == 0 && dy == 0) || nx < 0 || ny < 0 || nx >= rsm.width || ny >= rsm.height) continue;
      const size_t j = rsm.index(nx, ny);
      if (!rsm.valid[j]) continue;
      const int g = find(glm::dvec3(rsm.nWorld[j]), glm::dvec3(rsm.pWorld[j]));
      if (g >= 0) {
        groups[static_cast<size_t>(g)].refs.push_back(texelCentreNdc(rsm, nx, ny));
        continue;
      }
      groups.push_back({glm::dvec3(rsm.nWorld[j]),
                        glm::dvec3(rsm.pWorld[j]),
                        rsm.albedo[j],
                        rsm.nWorld[j],
                        {texelCentreNdc(rsm, nx, ny)},
                        {}});
    }
  if (groups.size() == 1) return Split::Uniform;
  if (groups.size() > 4) return Split::Fallback;
  const double u0 = 2.0 * x / rsm.width - 1.0, u1 = 2.0 * (x + 1) / rsm.width - 1.0;
  const double v0 = 1.0 - 2.0 * (y + 1) / rsm.height, v1 = 1.0 - 2.0 * y / rsm.height;
  regions.assign(groups.size(), {{u0, v0}, {u1, v0}, {u1, v1}, {u0, v1}});
  const glm::dvec3 reference = rsm.valid[i] ? glm::dvec3(rsm.pWorld[i]) : glm::dvec3(samples.front().p);
  const double onLine = 1e-3 * 2.0 / (kRefinementSubdivisions * double(rsm.width));
  struct Cut {
    size_t a, b;
    glm::dvec2 q0, m;  // the crease's image: m·(q − q0) = 0, unit m
    double sideA;
  };
  std::vector<Cut> cuts;
  for (size_t a = 0; a < groups.size(); ++a)
    for (size_t b = a + 1; b < groups.size(); ++b) {
      const PlaneGroup &ga = groups[a], &gb = groups[b];
      const glm::dvec3 d = glm::cross(ga.n, gb.n);
      if (glm::length(d) < 1e-6) {
        // Parallel planes meet nowhere: a step between them inside the texel cannot be split along a crease.
        if (!ga.members.empty() && !gb.members.empty()) return Split::Fallback;
        continue;
      }
      // The crease point nearest the texel, and a second one a texel along the crease.
      const double c = glm::dot(ga.n, gb.n), ha = glm::dot(ga.n, ga.p - reference),
                   hb = glm::dot(gb.n, gb.p - reference);
      const double det = 1.0 - c * c, alpha = (ha - c * hb) / det, beta = (hb - c * ha) / det;
      const glm::dvec3 p0 = reference + alpha * ga.n + beta * gb.n, p1 = p0 + texelSide * glm::normalize(d);
      const glm::dvec4 c0 = clipFromWorld * glm::dvec4(p0, 1.0), c1 = clipFromWorld * glm::dvec4(p1, 1.0);
      if (!(c0.w > 0.0) || !(c1.w > 0.0)) return Split::Fallback;
      const glm::dvec2 q0 = glm::dvec2(c0) / c0.w, q1 = glm::dvec2(c1) / c1.w;
      glm::dvec2 m(-(q1.y - q0.y), q1.x - q0.x);
      if (!(glm::length(m) > 0.0)) return Split::Fallback;
      m /= glm::length(m);
      // The side of the crease's image a plane is on: that of its first texel centre or sample off the image
      // (texel centres on a crease's image are common: a corner seen along the light's diagonal).
      auto sideOf = [&](const PlaneGroup& g) {
        for (const glm::dvec2& r : g.refs) {
          const double h = glm::dot(m, r - q0);
          if (std::abs(h) > onLine) return h > 0.0 ? 1.0 : -1.0;
        }
        for (int k : g.members) {
          const double hk = glm::dot(m, samples[k].ndc - q0);
          if (std::abs(hk) > onLine) return hk > 0.0 ? 1.0 : -1.0;
        }
        return 0.0;
      };
      const double sa = sideOf(ga), sb = sideOf(gb);
      if (sa == 0.0 || sb != -sa) return Split::Fallback;
      regions[a] = clipHalfPlane(regions[a], q0, m, sa);
      regions[b] = clipHalfPlane(regions[b], q0, m, -sa);
      cuts.push_back({a, b, q0, m, sa});
    }
  // Every sample inside its own plane's part (a sample on a crease's image belongs to either side).
  for (size_t g = 0; g < groups.size(); ++g)
    for (int k : groups[g].members)
      for (const Cut& cut : cuts) {
        if (cut.a != g && cut.b != g) continue;
        const double side = cut.a == g ? cut.sideA : -cut.sideA;
        if (side * glm::dot(cut.m, samples[k].ndc - cut.q0) < -onLine) return Split::Fallback;
      }
  // The parts tile the texel.
  auto area2d = [](const std::vector<glm::dvec2>& poly) {
    double a = 0.0;
    for (size_t k = 0; k < poly.size(); ++k) {
      const glm::dvec2 &p = poly[k], &q = poly[(k + 1) % poly.size()];
      a += p.x * q.y - q.x * p.y;
    }
    return 0.5 * std::abs(a);
  };
  double covered = 0.0;
  int parts = 0;
  for (auto& r : regions) {
    if (r.size() < 3) r.clear();
    covered += r.empty() ? 0.0 : area2d(r);
    parts += r.empty() ? 0 : 1;
  }
  const double square = (u1 - u0) * (v1 - v0);
  if (std::abs(covered / square - 1.0) > 1e-6) return Split::Fallback;
  if (parts == 1 && rsm.valid[i] && !regions[0].empty()) return Split::Uniform;
  return Split::Exact;
}

}  // namespace

TexelRefinement refineDiscontinuities(const EmbreeScene& embree, const Rsm& rsm, const std::vector<int>& vplOfTexel,
                                      float nearFieldTexels, float rayEpsilon) {
  TexelRefinement out;
  if (!(nearFieldTexels > 0.0f) || rsm.view.width != rsm.width || rsm.view.height != rsm.height ||
      embree.scene().triangleCount() == 0)
    return out;
  const Scene& scene = embree.scene();
  const bool spot = rsm.view.perspective();
  const int m = kRefinementSubdivisions, wm = rsm.width * m, hm = rsm.height * m;
  const glm::dmat4 worldFromClip =
      glm::inverse(glm::dmat4(rsm.view.clipFromLight) * glm::dmat4(rsm.view.lightFromWorld));
  const glm::dmat4 clipFromWorld = glm::dmat4(rsm.view.clipFromLight) * glm::dmat4(rsm.view.lightFromWorld);
  const glm::vec3 lightPosition = glm::vec3(glm::inverse(rsm.view.lightFromWorld)[3]);
  const float subCrossSection = spot ? 0.0f
                                     : (2.0f * rsm.view.orthoHalfExtent / static_cast<float>(wm)) *
                                           (2.0f * rsm.view.orthoHalfExtent / static_cast<float>(hm));
  const ViewerSide fromLight = ViewerSide::ofView(rsm.view.lightFromWorld, rsm.view.clipFromLight);
  for (int y = 0; y < rsm.height; ++y)
    for (int x = 0; x < rsm.width; ++x) {
      if (!discontinuous(rsm, x, y)) continue;
      glm::vec3 perMeasure;
      if (!referenceFlux(rsm, x, y, spot, perMeasure)) continue;
      RefinedTexel rt;
      rt.first = static_cast<uint32_t>(out.lights.size());
      const size_t i = rsm.index(x, y);
      rt.vpl = vplOfTexel[i];
      rt.texelX = x;
      rt.texelY = y;
      glm::vec3 centroid(0.0f);
      float subArea = 0.0f;
      auto addLight = [&](SubTexelLight l) {
        l.rayOrigin = liftedRayEnd(embree, l.p, l.n, rayEpsilon, fromLight);
        centroid += l.p;
        subArea += l.pointArea;
        out.lights.push_back(l);
      };
      // The light's rays through the sub-texel centres.
      std::vector<Sample> samples;
      bool anyMiss = false;
      std::vector<SubTexelLight> perSample;
      for (int sy = 0; sy < m; ++sy)
        for (int sx = 0; sx < m; ++sx) {
          const int gx = x * m + sx, gy = y * m + sy;
          double u = 0.0, v = 0.0;
          glm::vec3 dir(0.0f);
          uint32_t tri = 0;
          glm::vec3 bary;
          bool back = false, hit = false;
          // A ray exactly along a crease can slip between the two surfaces' triangles (Embree is not
          // watertight there): it is tried again a thousandth of a sub-texel aside.
          for (int attempt = 0; attempt < 3 && !hit; ++attempt) {
            u = (2.0 * gx + 1.0 + 2e-3 * attempt) / wm - 1.0;
            v = 1.0 - (2.0 * gy + 1.0 + 1e-3 * attempt) / hm;
            const LightRay ray = lightRayThroughNdc(worldFromClip, u, v);
            dir = glm::vec3(ray.toFar);
            hit = firstLitHit(embree, glm::vec3(ray.origin), dir, tri, bary, back);
          }
          if (!hit) {
            anyMiss = true;
            continue;
          }
          const SurfacePoint sp = interpolateSurface(scene, tri, bary);
          SubTexelLight s;
          s.p = sp.pWorld;
          s.n = back ? -sp.nWorld : sp.nWorld;
          const glm::vec3 rho = glm::vec3(scene.baseColor(tri, sp.uv));
          const uint32_t* idx = &scene.indices[3 * static_cast<size_t>(tri)];
          glm::dvec3 ng = glm::normalize(glm::cross(glm::dvec3(scene.positions[idx[1]] - scene.positions[idx[0]]),
                                                    glm::dvec3(scene.positions[idx[2]] - scene.positions[idx[0]])));
          if (glm::dot(ng, glm::dvec3(s.n)) < 0.0) ng = -ng;
          samples.push_back({s.p, s.n, rho, ng, glm::dvec2(u, v)});
          float cosLight;
          if (spot) {
            const glm::vec3 toLight = lightPosition - s.p;
            const float d2 = glm::dot(toLight, toLight);
            cosLight = d2 > 0.0f ? glm::dot(s.n, toLight) / std::sqrt(d2) : 1.0f;
            const double dOmega = texelSolidAngle(gx, gy, wm, hm, rsm.view.tanHalfFov);
            s.flux = rho * perMeasure * static_cast<float>(dOmega);
            s.pointArea = spotTexelArea(dOmega, d2, cosLight);
          } else {
            cosLight = glm::dot(s.n, -glm::normalize(dir));
            s.flux = rho * perMeasure / static_cast<float>(m * m);
            s.pointArea = directionalTexelArea(subCrossSection, cosLight);
          }
          TexelPatch patch;
          if (texelFootprint(worldFromClip, gx, gy, wm, hm, glm::dvec3(s.p), glm::dvec3(s.n), patch) &&
              std::abs(patch.area / s.pointArea - 1.0) < 0.25) {
            for (int k = 0; k < 4; ++k) s.patch[k] = glm::vec3(patch.corner[k]);
            s.patchVertices = 4;
            s.patchArea = static_cast<float>(patch.area);
          }
          perSample.push_back(s);
        }
      std::vector<PlaneGroup> groups;
      std::vector<std::vector<glm::dvec2>> regions;
      const double texelSide = rsm.valid[i] ? std::sqrt(double(rsm.area[i])) : std::sqrt(double(subArea) + 1e-30);
      const Split split = anyMiss || samples.empty() ? Split::Fallback
                                                     : splitTexel(rsm, clipFromWorld, x, y, samples,
                                                                  texelSide > 0.0 ? texelSide : 1e-3, groups, regions);
      if (split == Split::Uniform) continue;  // one plane throughout: the texel's own pixel light is exact
      if (split == Split::Exact) {
        for (size_t g = 0; g < groups.size(); ++g) {
          const std::vector<glm::dvec2>& region = regions[g];
          if (region.size() < 3 || region.size() > static_cast<size_t>(kMaxPatchVertices)) continue;
          SubTexelLight l;
          const glm::vec3 rho = groups[g].rho;
          l.n = glm::normalize(groups[g].nShade);
          glm::dvec3 world[kMaxPatchVertices], dirs[kMaxPatchVertices];
          bool ok = true;
          for (size_t k = 0; k < region.size() && ok; ++k) {
            ok = lightRayOnPlane(lightRayThroughNdc(worldFromClip, region[k].x, region[k].y), groups[g].p, groups[g].n,
                                 world[k]);
            dirs[k] = glm::dvec3(region[k].x * rsm.view.tanHalfFov, region[k].y * rsm.view.tanHalfFov, -1.0);
          }
          if (!ok) continue;
          double measure = 0.0;  // spot: the part's solid angle; directional: its share of the texel
          if (spot) {
            for (size_t k = 1; k + 1 < region.size(); ++k) measure += triangleSolidAngle(dirs[0], dirs[k], dirs[k + 1]);
          } else {
            double ndcArea = 0.0;
            for (size_t k = 0; k < region.size(); ++k) {
              const glm::dvec2 &a = region[k], &b = region[(k + 1) % region.size()];
              ndcArea += a.x * b.y - b.x * a.y;
            }
            measure = 0.5 * std::abs(ndcArea) / (4.0 / (double(rsm.width) * rsm.height));
          }
          l.flux = rho * perMeasure * static_cast<float>(measure);
          if (!(l.flux.x > 0.0f || l.flux.y > 0.0f || l.flux.z > 0.0f)) continue;
          glm::dvec3 centre(0.0);
          for (size_t k = 0; k < region.size(); ++k) {
            l.patch[k] = glm::vec3(world[k]);
            centre += world[k];
          }
          l.patchVertices = static_cast<int>(region.size());
          l.patchArea = static_cast<float>(glm::length(polygonVectorArea(world, static_cast<int>(region.size()))));
          l.pointArea = l.patchArea;
          l.p = glm::vec3(centre / double(region.size()));
          if (!(l.patchArea > 0.0f)) continue;
          addLight(l);
        }
      } else {
        for (const SubTexelLight& l : perSample)
          if (l.flux.x > 0.0f || l.flux.y > 0.0f || l.flux.z > 0.0f) addLight(l);
      }
      rt.count = static_cast<uint32_t>(out.lights.size()) - rt.first;
      if (rt.count == 0) continue;  // nothing found: the texel keeps its own pixel light
      (split == Split::Exact ? out.splitTexels : out.subsampledTexels) += 1;
      rt.centre = rsm.valid[i] ? rsm.pWorld[i] : centroid / static_cast<float>(std::max<uint32_t>(rt.count, 1));
      const float area = rsm.valid[i] ? rsm.area[i] : subArea;
      rt.nearD2 = nearFieldTexels * nearFieldTexels * area;
      out.texels.push_back(rt);
    }
  return out;
}

}  // namespace rsmref
