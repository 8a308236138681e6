#include "common/estimate/rsm_gather.h"

namespace rsmref {

glm::vec3 rsmGather(const PreparedRsm& rsm, const RsmPattern& pattern, const VplKernel& kernel, const ShadingPoint& x,
                    EstimatorStats& stats, std::vector<SampleRecord>* trace) {
  glm::vec3 E(0.0f);
  for (size_t i = 0; i < pattern.du.size(); ++i) {
    int tx, ty;
    if (!texelOf(x.projection.s + pattern.du[i], x.projection.t + pattern.dv[i], rsm.width, rsm.height, tx, ty)) {
      ++stats.samplesOutside;
      continue;
    }
    const PackedTexel& T = rsm.texels[static_cast<size_t>(ty) * rsm.width + tx];
    if (T.valid == 0.0f) {
      ++stats.samplesInvalid;
      continue;
    }
    ++stats.samplesRetrieved;
    const float g =
        vplGeometryTerm(kernel, x.pWorld, x.nWorld, glm::vec3(T.px, T.py, T.pz), glm::vec3(T.nx, T.ny, T.nz), T.area);
    E += (pattern.weight[i] * g) * glm::vec3(T.fr, T.fg, T.fb);
    if (trace) trace->push_back({0, static_cast<int>(i), tx, ty, pattern.weight[i], g, -1, 1.0f});
  }
  return E;
}

}  // namespace rsmref
