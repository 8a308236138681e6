#pragma once
// The indirect illumination buffer (thesis 4.4, Fig. 4.4): the RSM sampling pass's output at the indirect
// resolution, one shading point per pixel, and the counts of what its samples found.
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

namespace rsmref {

struct EstimatorStats {
  uint64_t pixels = 0;             // indirect-buffer pixels showing a surface
  uint64_t pixelsBehindLight = 0;  // shading points with light-clip w ≤ 0 (no projection: E = 0)
  uint64_t samplesRetrieved = 0;   // pixel lights retrieved (inside the RSM, valid texel, r ≤ r_max)
  uint64_t samplesOutside = 0;     // positions outside the RSM
  uint64_t samplesInvalid = 0;     // texels without a surface
  uint64_t samplesBeyondRmax = 0;  // radial: r_k > r_max after the scale jitter
  uint64_t samplesOccluded = 0;    // mlb: visibility 0

  EstimatorStats& operator+=(const EstimatorStats& o) {
    pixels += o.pixels;
    pixelsBehindLight += o.pixelsBehindLight;
    samplesRetrieved += o.samplesRetrieved;
    samplesOutside += o.samplesOutside;
    samplesInvalid += o.samplesInvalid;
    samplesBeyondRmax += o.samplesBeyondRmax;
    samplesOccluded += o.samplesOccluded;
    return *this;
  }
};

struct IndirectBuffer {
  int width = 0, height = 0;
  std::vector<glm::vec3> irradiance;  // E_ind estimate (with the micro linear buffer for mlb), W/m²
  // The same samples without visibility; empty where the estimate was asked for E_ind only (withNoVis = false).
  std::vector<glm::vec3> irradianceNoVis;
  std::vector<float> depth;  // the G-buffer's linear depth (thesis Fig. 4.4 packs it here)
  std::vector<uint8_t> valid;
  std::vector<int32_t> gbufferIndex;  // the G-buffer pixel each indirect pixel shades
  EstimatorStats stats;
};

// A buffer of width × height pixels, all zero (no surface); withNoVis = false: without irradianceNoVis.
IndirectBuffer makeIndirectBuffer(int width, int height, bool withNoVis = true);
// Rounds the stored channels (irradiance with and, where held, without visibility, depth) to half floats where fp16 is
// set, as an RGBA16F indirect buffer stores them (quantizeHalfIf).
void storeIndirectBufferAs(bool fp16, IndirectBuffer& buffer);

}  // namespace rsmref
