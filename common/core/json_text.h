#pragma once
// JSON as text that never throws: a string that is not UTF-8 (a file name from a file system that is not UTF-8)
// has its bad bytes replaced by U+FFFD, where nlohmann::json::dump throws type_error.316 (issue 17). Every JSON
// the tool writes or puts in a header goes through here.
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace rsmref {

// indent < 0: one line; else pretty-printed with that many spaces.
inline std::string jsonText(const nlohmann::json& j, int indent = -1) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

// A JSON object that names one key twice. RFC 8259 §4 leaves such an object's meaning to the parser, and
// nlohmann keeps the last value silently: a setup file with two "yfov" would use one of them without a word
// (issue 17, item 14).
struct DuplicateJsonKey : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// json::parse for files a user writes (setup, thresholds, manifests, points): throws json::exception on
// malformed text, as json::parse does, and DuplicateJsonKey("the key 'k' appears twice in one object").
inline nlohmann::json parseJsonUniqueKeys(const std::string& text) {
  std::vector<std::set<std::string>> open;  // the keys seen in each object being parsed, innermost last
  return nlohmann::json::parse(text, [&open](int, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    if (event == E::object_start)
      open.emplace_back();
    else if (event == E::object_end && !open.empty())
      open.pop_back();
    else if (event == E::key && !open.empty() && !open.back().insert(parsed.get<std::string>()).second)
      throw DuplicateJsonKey("the key '" + parsed.get<std::string>() + "' appears twice in one object");
    return true;
  });
}

}  // namespace rsmref
