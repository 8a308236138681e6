#pragma once
// The four passes of the thesis's GPU pipeline (thesis chapter 4) in OpenGL 4.3 / GLSL, following
// docs/port-contract.md: 1 RSM generation, 2 G-buffer generation (with Algorithm 4's shadow density), 3 RSM
// sampling with the micro linear buffer (Algorithms 5 + 6, a compute shader at the indirect resolution),
// 4 post-processing (upsampling, the separable 17-tap edge-aware blur, direct light and composition).
//
// What runs on the host, as in any GL application: the scene is loaded by rsmref's loader (the port is of the
// passes, not of glTF parsing); the light and camera matrices come from makeLightView / makeCameraView (the
// matrices are uniforms, so a port only has to agree on them, and validate checks that it does through the
// positions); the RSM texel solid angles Δω_p are a per-texel table computed in double precision (GLSL has no
// double-precision atan), and the blur's Gaussian taps and the slot boundaries c_k are small uniform arrays.
// Everything per texel or per pixel is computed in the shaders.
#include <memory>
#include <string>

#include "common/contract/golden.h"
#include "common/contract/golden_set.h"
#include "common/scene/scene.h"

namespace rsmref::gl {

// GPU time of each pass of one frame (GL_TIMESTAMP pairs), in milliseconds (thesis Table 5.3's rows).
struct PassTimes {
  double rsm = 0.0, gbuffer = 0.0, sampling = 0.0, post = 0.0;
  double total() const { return rsm + gbuffer + sampling + post; }
};

class GlPipeline {
 public:
  // Needs a current OpenGL 4.3 core context (EglContext). params.estimate.method must be Mlb and the variant
  // Branchless (the pass this port implements); throws rsmref::Error otherwise or when a shader fails.
  // defines are prepended to every shader (planted faults).
  GlPipeline(const Scene& scene, const Camera& camera, const Light& light, const GoldenParams& params,
             const std::string& defines = "");
  ~GlPipeline();
  GlPipeline(const GlPipeline&) = delete;
  GlPipeline& operator=(const GlPipeline&) = delete;

  // Renders one frame (all four passes) and returns the GPU time of each.
  PassTimes renderFrame();
  // Reads the last frame's buffers back in the contract's layout (§15); shadowBias is the resolved bias.
  GoldenStages readStages() const;

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace rsmref::gl
