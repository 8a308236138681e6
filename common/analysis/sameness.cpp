#include <glm/gtc/constants.hpp>

#include "common/analysis/sameness.h"

#include <cmath>
#include <cstdio>

#include "common/core/channels.h"

namespace rsmref::analysis {

namespace {

using nlohmann::json;

bool hasRsmrefHeader(const Image& img) {
  return img.strings.count(channels::kAttrParams) > 0 || img.strings.count(channels::kAttrCommand) > 0;
}

json paramsOf(const Image& img) {
  auto it = img.strings.find(channels::kAttrParams);
  if (it == img.strings.end()) return json();
  json p = json::parse(it->second, nullptr, false);
  return p.is_object() ? p : json();
}

std::string stringAttr(const Image& img, const std::string& key) {
  auto it = img.strings.find(key);
  return it == img.strings.end() ? std::string() : it->second;
}

// Equal up to float round trips: numbers within a relative 1e-5 (a float printed and read back, a setup file's
// 0.1 against a glTF's), everything else exactly.
bool jsonClose(const json& a, const json& b) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    return std::fabs(x - y) <= 1e-5 * std::max({1.0, std::fabs(x), std::fabs(y)});
  }
  if (a.is_array() && b.is_array()) {
    if (a.size() != b.size()) return false;
    for (size_t i = 0; i < a.size(); ++i)
      if (!jsonClose(a[i], b[i])) return false;
    return true;
  }
  if (a.is_object() && b.is_object()) {
    if (a.size() != b.size()) return false;
    for (auto it = a.begin(); it != a.end(); ++it)
      if (!b.contains(it.key()) || !jsonClose(it.value(), b[it.key()])) return false;
    return true;
  }
  return a == b;
}

std::string numberText(const json& v) {
  if (!v.is_number()) return v.dump();
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v.get<double>());
  return buf;
}

std::string vecText(const json& v) {
  if (!v.is_array()) return v.dump();
  std::string s = "(";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + numberText(v[i]);
  return s + ")";
}

// The used lights of a header, each without its index and name (which do not change the light).
json lightList(const json& params) {
  json list = json::array();
  if (params.contains("lights") && params["lights"].is_array()) {
    list = params["lights"];
  } else if (params.contains("light") && params["light"].is_object()) {
    list.push_back(params["light"]);
  } else {
    return json();
  }
  return list;
}

json withoutNames(json list) {
  for (auto& l : list)
    if (l.is_object()) {
      l.erase("index");
      l.erase("name");
    }
  return list;
}

std::string lightsText(const json& list) {
  std::string s = std::to_string(list.size()) + (list.size() == 1 ? " light" : " lights");
  std::string names;
  for (const auto& l : list) {
    std::string one = l.contains("name") && l["name"].is_string() && !l["name"].get<std::string>().empty()
                          ? l["name"].get<std::string>()
                          : l.value("type", std::string("light"));
    if (l.contains("intensity")) one += " " + numberText(l["intensity"]);
    if (l.contains("position") && l.value("type", "") != "directional") one += " at " + vecText(l["position"]);
    names += (names.empty() ? "" : ", ") + one;
  }
  return s + " (" + names + ")";
}

std::string cameraText(const json& c) {
  std::string s = "eye " + vecText(c.value("eye", json())) + ", target " + vecText(c.value("target", json()));
  if (c.contains("yfov") && c["yfov"].is_number())
    s += ", yfov " + numberText(c["yfov"].get<double>() * 180.0 / glm::pi<double>()) + " deg";
  if (c.contains("width") && c.contains("height")) s += ", " + numberText(c["width"]) + "x" + numberText(c["height"]);
  return s;
}

// The kernel keys (recordKernel) at the top of a header's params or under "gather" (a reference's).
json kernelOf(const json& params) {
  const json& k = params.contains("kernel") ? params : params.value("gather", json::object());
  if (!k.is_object() || !k.contains("kernel")) return json();
  return {{"kernel", k["kernel"]},
          {"kernelDiscTerm", k.value("kernelDiscTerm", json())},
          {"kernelMinDistance", k.value("kernelMinDistance", json())}};
}

std::string kernelText(const json& k) {
  std::string s = k["kernel"].is_string() ? k["kernel"].get<std::string>() : k["kernel"].dump();
  if (k["kernelDiscTerm"].is_boolean()) s += k["kernelDiscTerm"].get<bool>() ? ", disc term" : ", no disc term";
  if (k["kernelMinDistance"].is_number()) s += ", min distance " + numberText(k["kernelMinDistance"]);
  return s;
}

std::string sceneText(const json& params, const Image& img) {
  std::string s =
      params["scene"]["hash"].is_string() ? params["scene"]["hash"].get<std::string>() : params["scene"]["hash"].dump();
  if (s.size() > 16) s = s.substr(0, 16) + "...";
  const std::string path = stringAttr(img, channels::kAttrScene);
  return "scene " + s + (path.empty() ? "" : " (" + path + ")");
}

bool hasSceneHash(const json& p) {
  return p.contains("scene") && p["scene"].is_object() && p["scene"].contains("hash");
}

float maxAbsDifference(const glm::mat4& a, const glm::mat4& b) {
  float d = 0.0f;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) d = std::max(d, std::fabs(a[c][r] - b[c][r]));
  return d;
}

// The camera from the matrices both images carry (rsmref images of any version), where params lack it.
void compareCameraMatrices(const Image& test, const Image& ref, SamenessCheck& out) {
  for (const std::string* key : {&channels::kAttrCameraFromWorld, &channels::kAttrClipFromCamera}) {
    auto t = test.matrices.find(*key), r = ref.matrices.find(*key);
    if (t == test.matrices.end() || r == ref.matrices.end()) {
      out.notes.push_back("camera: not checked (" +
                          std::string(t == test.matrices.end() ? "the test" : "the reference") +
                          " has no camera in its header)");
      return;
    }
    const float d = maxAbsDifference(t->second, r->second);
    if (d > 1e-4f) {
      char buf[96];
      std::snprintf(buf, sizeof buf, "%s differs (largest element difference %.3g)", key->c_str(), double(d));
      out.mismatches.push_back({"camera", buf, "the reference's"});
      return;
    }
  }
}

}  // namespace

std::string quantityOf(const ChannelSet& set) {
  const std::string base = channelSetBase(set);
  if (base.empty()) return "";
  const std::string prefix = "light";
  if (base.rfind(prefix, 0) == 0) {
    const size_t dot = base.find('.');
    if (dot != std::string::npos && dot > prefix.size())
      return base + " (light " + base.substr(prefix.size(), dot - prefix.size()) + "'s layer)";
  }
  return base;
}

SamenessCheck checkSameInputs(const Image& test, const ChannelSet& testSet, const Image& ref,
                              const ChannelSet& refSet) {
  SamenessCheck out;
  const std::string qt = quantityOf(testSet), qr = quantityOf(refSet);
  if (!qt.empty() && !qr.empty() && qt != qr) out.mismatches.push_back({"quantity", qt, qr});
  if (qt.empty() && !qr.empty())
    out.notes.push_back("quantity: the test's channels do not name one; its colour is taken as the reference's " + qr);
  const bool th = hasRsmrefHeader(test), rh = hasRsmrefHeader(ref);
  if (!th || !rh) {
    const char* who = !th && !rh ? "neither image has an" : !th ? "the test has no" : "the reference has no";
    out.notes.push_back(std::string(who) +
                        " rsmref header (a capture?): the scene, lights, camera and kernel are not checked");
    return out;
  }
  const json pt = paramsOf(test), pr = paramsOf(ref);
  if (pt.is_null() || pr.is_null()) {
    out.notes.push_back("rsmref:params missing or unreadable: the scene, lights, camera and kernel are not checked");
    return out;
  }
  if (hasSceneHash(pt) && hasSceneHash(pr)) {
    if (pt["scene"]["hash"] != pr["scene"]["hash"])
      out.mismatches.push_back({"scene", sceneText(pt, test), sceneText(pr, ref)});
  } else {
    out.notes.push_back(std::string("scene: not checked (") + (hasSceneHash(pt) ? "the reference" : "the test") +
                        " has no scene hash in its header: written by an older rsmref)");
  }
  const json lt = lightList(pt), lr = lightList(pr);
  if (!lt.is_null() && !lr.is_null()) {
    if (!jsonClose(withoutNames(lt), withoutNames(lr)))
      out.mismatches.push_back({"lights", lightsText(lt), lightsText(lr)});
  } else {
    out.notes.push_back(std::string("lights: not checked (") + (lt.is_null() ? "the test" : "the reference") +
                        " names no light set in its header)");
  }
  if (pt.contains("camera") && pr.contains("camera")) {
    if (!jsonClose(pt["camera"], pr["camera"]))
      out.mismatches.push_back({"camera", cameraText(pt["camera"]), cameraText(pr["camera"])});
  } else {
    compareCameraMatrices(test, ref, out);
  }
  const json kt = kernelOf(pt), kr = kernelOf(pr);
  if (!kt.is_null() && !kr.is_null()) {
    if (!jsonClose(kt, kr)) out.mismatches.push_back({"kernel", kernelText(kt), kernelText(kr)});
  } else {
    out.notes.push_back(std::string("kernel: not checked (") + (kt.is_null() ? "the test" : "the reference") +
                        " names no kernel in its header)");
  }
  return out;
}

std::string differenceLine(const InputDifference& d, const std::string& testPath, const std::string& refPath) {
  return d.what + ": " + testPath + " is of " + d.test + ", " + refPath + " of " + d.ref;
}

json samenessJson(const SamenessCheck& check, const std::string& testPath, const std::string& refPath) {
  json m = json::array();
  for (const auto& d : check.mismatches)
    m.push_back(
        {{"what", d.what}, {"test", d.test}, {"reference", d.ref}, {"line", differenceLine(d, testPath, refPath)}});
  return {{"mismatches", m}, {"notes", check.notes}};
}

}  // namespace rsmref::analysis
