#include "reference/gather/points_json.h"

#include <charconv>

#include <glm/vec3.hpp>

#include "common/core/json_text.h"

namespace rsmref {

namespace {

template <class T>
void appendNumber(std::string& out, T value) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, value);
  out.append(buf, r.ptr);
}

template <class V>
void appendTriple(std::string& out, const char* key, const V& v) {
  out += '"';
  out += key;
  out += "\": [";
  for (int c = 0; c < 3; ++c) {
    if (c) out += ", ";
    appendNumber(out, v[c]);
  }
  out += ']';
}

}  // namespace

std::string pointsJsonText(const nlohmann::json& head, const std::vector<glm::vec3>& positions,
                           const std::vector<glm::vec3>& normals, const std::vector<glm::dvec3>& eInd,
                           const std::vector<glm::dvec3>& eIndNoVis) {
  std::string out = jsonText(head, 2);
  out.resize(out.size() - 2);  // reopen the object: drop "\n}"
  out += head.empty() ? "\n" : ",\n";
  out += "  \"points\": [";
  out.reserve(out.size() + positions.size() * size_t(kPointsJsonBytesPerPoint));
  for (size_t i = 0; i < positions.size(); ++i) {
    out += i ? ",\n    {" : "\n    {";
    appendTriple(out, "position", positions[i]);
    out += ", ";
    appendTriple(out, "normal", normals[i]);
    out += ", ";
    appendTriple(out, "E_ind", eInd[i]);
    out += ", ";
    appendTriple(out, "E_ind_novis", eIndNoVis[i]);
    out += ", ";
    glm::dvec3 v;
    for (int c = 0; c < 3; ++c) v[c] = eIndNoVis[i][c] > 0.0 ? eInd[i][c] / eIndNoVis[i][c] : 1.0;
    appendTriple(out, "V_ind", v);
    out += '}';
  }
  out += positions.empty() ? "]\n}\n" : "\n  ]\n}\n";
  return out;
}

}  // namespace rsmref
