#pragma once
// The JSON `rsmref reference --points` writes: {"version", "params", "stats", "points": [{"position", "normal",
// "E_ind", "E_ind_novis", "V_ind"}, ...]} (docs/reference.md). Written as text point by point, not as a JSON
// tree: a tree costs about 1.6 kB per point (600k points took 1.9 GB, issue 17), the text about 200 bytes.
#include <string>
#include <vector>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

namespace rsmref {

// Bytes of output text reserved per point (and counted by the memory estimate): 600k random points took 265
// bytes each (159 MB, shortest-exact numbers from std::to_chars); a number takes at most 24 characters, so 15
// of them and the keys stay under 400.
inline constexpr double kPointsJsonBytesPerPoint = 400;

// head: the top-level keys before "points" (version, params, stats). V_ind = E_ind / E_ind_novis per channel,
// 1 where E_ind_novis = 0. Values are finite (the reader refuses others; sums of finite terms).
std::string pointsJsonText(const nlohmann::json& head, const std::vector<glm::vec3>& positions,
                           const std::vector<glm::vec3>& normals, const std::vector<glm::dvec3>& eInd,
                           const std::vector<glm::dvec3>& eIndNoVis);

}  // namespace rsmref
