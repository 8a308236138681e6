#pragma once
// The RSM, G-buffer and direct light as named-channel images (rsm.exr, gbuffer.exr, direct.exr) and back.
// Channel layouts (docs/conventions.md, "Buffer channel layouts"):
//   rsm.exr:     P.X P.Y P.Z  depth  N.X N.Y N.Z  flux.R flux.G flux.B  albedo.R albedo.G albedo.B  area
//                solidAngle  mask;  header rsmref:lightFromWorld, rsmref:clipFromLight
//   gbuffer.exr: P.X P.Y P.Z  depth  albedo.R albedo.G albedo.B  N.X N.Y N.Z  shadow  mask;
//                header rsmref:cameraFromWorld, rsmref:clipFromCamera
//   direct.exr:  E_dir.R E_dir.G E_dir.B  L_dir.R L_dir.G L_dir.B  mask
// Every file also carries rsmref:version. Texels where mask = 0 hold zeros (solidAngle excepted: it is a
// property of the texel and is stored for every texel of a spot RSM).
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "common/core/image.h"
#include "common/raster/gbuffer.h"
#include "common/raster/rsm.h"

namespace rsmref {

Image rsmToImage(const Rsm& rsm);
Image gbufferToImage(const GBuffer& gbuffer);
Image directToImage(const GBuffer& gbuffer, const std::vector<glm::vec3>& irradiance,
                    const std::vector<glm::vec3>& radiance);

// Inverse readers (for validate). file names the source in errors: InputError(file, "has no channel 'flux.R'").
// The light view (type, near/far, field of view or box) is recovered from rsmref:clipFromLight.
Rsm imageToRsm(const Image& image, const std::string& file);
GBuffer imageToGBuffer(const Image& image, const std::string& file);

}  // namespace rsmref
