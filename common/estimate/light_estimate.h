#pragma once
// Several lights (issue 20; thesis 3.1: one RSM per shadow-casting light): the RSM sampling pass (thesis 4.4) once
// per RSM, a spot or directional light's one or a point light's six cube faces (common/raster/cube_faces.h), and
// their indirect buffers summed per indirect pixel in light order, then face order, before the post-processing,
// which then runs once on the sum (docs/port-contract.md, "Lights"). Upsampling and the edge-aware blur are linear
// in the values and their weights depend on the G-buffer only, so processing the sum is processing each light and
// adding, up to float rounding; it is what a GPU does that accumulates every light into one indirect buffer with
// additive blending.
//
// Point lights: only the original RSM estimator (EstimateMethod::Rsm) samples a cube. A shading point is sampled
// in every face it projects into (clip w > 0, Estimator's own test), each face with the RSM pattern around the
// point's projection into that face and its r_max in that face's texels; samples outside the face are dropped,
// as for any RSM. Every pixel light belongs to one face, so none is counted twice. The radial pattern
// (Algorithms 1-3, 5, 6) has no faithful cube version: its paths and micro linear buffers live in one RSM's texel
// grid, and at a face seam a path would continue in another face's parametrisation.
#include <string>
#include <vector>

#include "common/estimate/estimator.h"
#include "common/estimate/indirect_buffer.h"
#include "common/raster/gbuffer.h"
#include "common/raster/light_rsms.h"

namespace rsmref {

// "" when the method can sample every RSM of the light, else why not (a point light with radial or mlb).
std::string lightEstimateProblem(const LightRsms& light, EstimateMethod method);

// Adds `add` into `sum` (irradiance with and without visibility) pixel by pixel; where fp16 is set every sum is
// rounded to half again, as an RGBA16F target stores it after each additive blend. The stats add up but for
// `pixels`, which stays the count of shaded pixels: the other counts are then per (pixel, RSM), so with a point
// light pixelsBehindLight counts each pixel once per face it is behind. Both buffers are of the same G-buffer
// (same size and valid pixels); throws Error otherwise.
void accumulateIndirect(IndirectBuffer& sum, const IndirectBuffer& add, bool fp16);

// Where estimateLight spends its time: preparing the RSMs (the Estimator's constructor) and sampling
// (Estimator::estimate and the sums), in seconds.
struct LightEstimateTimes {
  double secondsPrepare = 0.0, secondsSampling = 0.0;
};

// The indirect buffer of one light: an Estimator per RSM, in face order, summed with accumulateIndirect (one RSM:
// exactly Estimator(rsm, options).estimate(gbuffer)). Throws Error where lightEstimateProblem says why.
IndirectBuffer estimateLight(const LightRsms& light, const GBuffer& gbuffer, const EstimateOptions& options,
                             LightEstimateTimes* times = nullptr);

// Σ of the lights' indirect buffers in the order given (one buffer: a copy of it). Throws Error when empty.
IndirectBuffer sumIndirect(const std::vector<IndirectBuffer>& perLight, bool fp16);

}  // namespace rsmref
