#include "common/estimate/prepared_rsm.h"

#include <string>

#include <glm/vec4.hpp>

#include "common/core/error.h"
#include "common/core/image.h"
#include "common/estimate/estimator_window.h"

namespace rsmref {

PreparedRsm prepareRsm(const Rsm& rsm, bool fp16) {
  PreparedRsm out;
  out.width = rsm.width;
  out.height = rsm.height;
  out.lightFromWorld = rsm.view.lightFromWorld;
  out.lightClipFromWorld = rsm.view.clipFromLight * rsm.view.lightFromWorld;
  const size_t n = rsm.texelCount();
  if (rsm.pWorld.size() != n || rsm.nWorld.size() != n || rsm.flux.size() != n || rsm.valid.size() != n)
    throw Error("RSM buffers do not match its size " + std::to_string(rsm.width) + "x" + std::to_string(rsm.height));
  const bool hasArea = rsm.area.size() == n;
  out.texels.resize(n);
  for (size_t i = 0; i < n; ++i) {
    PackedTexel& t = out.texels[i];
    const glm::vec3 p = quantizeHalfIf(fp16, rsm.pWorld[i]);
    t.px = p.x;
    t.py = p.y;
    t.pz = p.z;
    t.area = hasArea ? quantizeHalfIf(fp16, rsm.area[i]) : 0.0f;
    const glm::vec3 nrm = quantizeHalfIf(fp16, rsm.nWorld[i]);
    t.nx = nrm.x;
    t.ny = nrm.y;
    t.nz = nrm.z;
    t.valid = rsm.valid[i] ? 1.0f : 0.0f;
    const glm::vec3 flux = quantizeHalfIf(fp16, rsm.flux[i]);
    t.fr = flux.x;
    t.fg = flux.y;
    t.fb = flux.z;
    t.pad0 = 0.0f;
    const glm::vec4 l = out.lightFromWorld * glm::vec4(p, 1.0f);
    t.lx = l.x;
    t.ly = l.y;
    t.lz = l.z;
    t.pad1 = 0.0f;
  }
  return out;
}

bool projectToRsm(const PreparedRsm& rsm, const glm::vec3& pWorld, RsmProjection& out) {
  if (!rsmTexelCoordinates(rsm.lightClipFromWorld, rsm.width, rsm.height, pWorld, out.s, out.t)) return false;
  out.pLightView = glm::vec3(rsm.lightFromWorld * glm::vec4(pWorld, 1.0f));
  return true;
}

}  // namespace rsmref
