#pragma once
// Channel and header names shared by every rsmref EXR (reference, estimate, buffers, golden, port dumps), so
// that compare and validate find a quantity by one name. docs/conventions.md lists their meaning and units.
#include <array>
#include <string>

namespace rsmref::channels {

// RGB triplets are written as <base>.R, <base>.G, <base>.B; vectors as <base>.X, <base>.Y, <base>.Z.
inline std::array<std::string, 3> rgb(const std::string& base) { return {base + ".R", base + ".G", base + ".B"}; }
inline std::array<std::string, 3> xyz(const std::string& base) { return {base + ".X", base + ".Y", base + ".Z"}; }

// Lighting images (camera resolution), W/m² for E, W/(m²·sr) for L.
inline const std::string kIndirect = "E_ind";             // indirect irradiance, with visibility (or its estimate)
inline const std::string kIndirectNoVis = "E_ind_novis";  // indirect irradiance without visibility
// reference --tolerance: per pixel a proven bound of |E_ind − the exact sum| (and of E_ind_novis's error)
inline const std::string kIndirectBound = "E_ind_bound";
inline const std::string kIndirectRaw = "E_ind_raw";   // estimator: indirect irradiance before the blur
inline const std::string kVisibility = "V_ind";        // E_ind / E_ind_novis (1 where E_ind_novis = 0)
inline const std::string kDirect = "E_dir";            // direct irradiance
inline const std::string kRadianceIndirect = "L_ind";  // ρ/π · E_ind
inline const std::string kRadianceDirect = "L_dir";    // ρ/π · E_dir
inline const std::string kFinal = "final";             // L_dir + L_ind
inline const std::string kMask = "mask";               // 1 where the pixel shows a surface, else 0
// The reference's exact frame (issue 30): the direct light with ray-traced visibility, what a path tracer shows.
inline const std::string kDirectTraced = "E_dir_traced";          // direct irradiance, one shadow ray per light
inline const std::string kRadianceDirectTraced = "L_dir_traced";  // ρ/π · E_dir_traced
inline const std::string kFinalTraced = "final_traced";           // L_dir_traced + L_ind

// Geometry buffers (thesis Figs. 4.2-4.4).
inline const std::string kPosition = "P";             // world-space position (P.X, P.Y, P.Z)
inline const std::string kNormal = "N";               // world-space unit normal (N.X, N.Y, N.Z)
inline const std::string kDepth = "depth";            // linear eye-space depth of the buffer's own view
inline const std::string kAlbedo = "albedo";          // albedo.R, .G, .B
inline const std::string kFlux = "flux";              // RSM reflected flux Φ_p (flux.R, .G, .B), W
inline const std::string kArea = "area";              // RSM texel world-space area A_p, m²
inline const std::string kSolidAngle = "solidAngle";  // RSM texel solid angle Δω_p, sr
inline const std::string kShadowDensity = "shadow";   // G-buffer shadow density (Algorithm 4), 0 lit .. 1 shadowed

// Per-light layers (--per-light-layers, several lights): the summed channel's name under "light<i>.", i the
// light's index as `rsmref info` and --light give it (light0.E_ind.R, light2.E_dir.G, ...).
inline std::string perLight(size_t lightIndex, const std::string& base) {
  return "light" + std::to_string(lightIndex) + "." + base;
}

// Header attributes.
inline const std::string kAttrVersion = "rsmref:version";
inline const std::string kAttrCommand = "rsmref:command";  // the subcommand that wrote the file
inline const std::string kAttrScene = "rsmref:scene";      // scene path
inline const std::string kAttrParams = "rsmref:params";    // JSON object of every parameter of the run
inline const std::string kAttrStats = "rsmref:stats";      // JSON object: ray counts, timings
inline const std::string kAttrLightFromWorld = "rsmref:lightFromWorld";
inline const std::string kAttrClipFromLight = "rsmref:clipFromLight";
inline const std::string kAttrCameraFromWorld = "rsmref:cameraFromWorld";
inline const std::string kAttrClipFromCamera = "rsmref:clipFromCamera";

}  // namespace rsmref::channels
