#pragma once
// Post processing (thesis 4.5): upsample the indirect illumination buffer to the G-buffer's resolution, remove
// the sampling noise with an edge-aware blur (a bilateral filter of kernel size 17 whose weights depend on the
// distance within the kernel, the depth difference and the normal continuity), and compose with the direct
// light: L = ρ/π · (E_dir + E_ind).
//
// Choices the thesis leaves open (docs/port-contract.md, "Upsampling" and "Edge-aware blur"):
// - Upsampling is bilinear in the indirect buffer, whose pixel i sits on G-buffer pixel floor(i·W/w): G-buffer
//   pixel x reads the indirect buffer at f = x·w/W, so pixels the sampler shaded get their own value back.
//   Indirect pixels without a surface get weight 0 and the rest are renormalised.
// - The blur is separable (17 horizontal taps, then 17 vertical), each tap weighted by
//     w(p, q) = exp(−k²/(2σ_s²)) · max(0, 1 − |d_q − d_p| / (τ_d · d_p)) · max(0, n_p·n_q)^e
//   with k the tap offset in pixels, σ_s = (size − 1)/4 (4 px for 17 taps), τ_d = 0.05 (5 % of the centre's
//   linear depth), e = 8; d and n from the G-buffer; taps outside the image or without a surface get 0, and the
//   result is Σ w E / Σ w (the centre tap always counts). A 17×17 2-D filter is 8.5× the work for the same
//   support; the separable form is exact for the Gaussian factor and an approximation for the edge factors.
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/core/image.h"
#include "common/estimate/estimator.h"
#include "common/raster/gbuffer.h"

namespace rsmref {

struct BlurOptions {
  bool enabled = true;
  int size = 17;  // taps per axis (odd)
  float depthTolerance = 0.05f;
  float normalExponent = 8.0f;  // applied as an integer power when integral
  bool separable = true;        // false: the full size × size 2-D filter (for comparing)
};

// The largest blur size, 129 taps per axis (radius 64): what the GL port's blur.comp holds (kMaxRadius), so that
// every parameter set the CPU estimator accepts, a port can run too.
inline constexpr int kMaxBlurSize = 129;
// "" for a valid blur size (odd, in [1, kMaxBlurSize]), else the one message of every reader of a size (the CLI,
// golden parameters, the GL port): "must be odd and in [1, 129]".
std::string blurSizeProblem(int size);

// Bilinear upsampling of an indirect-resolution signal to the G-buffer (pixels without a surface get 0): eight
// pixels at a time with AVX2, bit for bit upsampledPixelPlain (blur_plain.h), which is the formula.
std::vector<glm::vec3> upsampleIndirect(const IndirectBuffer& ind, const std::vector<glm::vec3>& signal,
                                        const GBuffer& g);

// The edge-aware blur of signals at the G-buffer's resolution; every signal gets the same weights. Its formula,
// one pixel and one tap at a time, is edgeAwareBlurPlain (blur_plain.h), which these rows reproduce bit for bit.
void edgeAwareBlur(const GBuffer& g, const BlurOptions& o, std::vector<std::vector<glm::vec3>*> signals);

struct EstimateFrame {
  std::vector<glm::vec3> indirectRaw;    // upsampled, not blurred (E_ind_raw)
  std::vector<glm::vec3> indirect;       // upsampled and blurred (E_ind)
  std::vector<glm::vec3> indirectNoVis;  // the same without visibility (E_ind_novis)
};
// Upsampling + blur of E_ind and E_ind_novis. withNoVis = false processes E_ind only, as the thesis's pass does
// (indirectNoVis is then a copy of indirect): the benchmark's thesis configuration.
EstimateFrame postProcess(const IndirectBuffer& ind, const GBuffer& g, const BlurOptions& o, bool withNoVis = true);

// The output image with the reference's channels (E_ind, E_ind_novis, V_ind, L_ind, E_dir, L_dir, final, mask)
// plus E_ind_raw. directIrradiance may be empty (E_dir = 0 then).
Image composeEstimateImage(const GBuffer& g, const EstimateFrame& frame,
                           const std::vector<glm::vec3>& directIrradiance);

// A layer to append to an image: an RGB triplet <name>.R/G/B or one channel <name>, one value per pixel.
struct ImageLayer {
  std::string name;
  const std::vector<glm::vec3>* rgb = nullptr;  // exactly one of rgb and scalar
  const std::vector<float>* scalar = nullptr;
};
// Appends the layers' channels after img's own, in the order given (one re-interleave for all of them).
void appendLayers(Image& img, const std::vector<ImageLayer>& layers);

// --per-light-layers (docs/port-contract.md, "Lights"): one light's E_ind, E_ind_novis, V_ind, E_dir, L_ind, L_dir
// and final (the reference's layer set), from that light's own post-processed frame and direct irradiance and by the
// formulas of composeEstimateImage, appended to img as channels::perLight(lightIndex, ...).
void appendLightLayers(Image& img, const GBuffer& g, size_t lightIndex, const EstimateFrame& frame,
                       const std::vector<glm::vec3>& directIrradiance);

}  // namespace rsmref
