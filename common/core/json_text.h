#pragma once
// JSON as text that never throws: a string that is not UTF-8 (a file name from a file system that is not UTF-8)
// has its bad bytes replaced by U+FFFD, where nlohmann::json::dump throws type_error.316 (issue 17). Every JSON
// the tool writes or puts in a header goes through here.
#include <string>

#include <nlohmann/json.hpp>

namespace rsmref {

// indent < 0: one line; else pretty-printed with that many spaces.
inline std::string jsonText(const nlohmann::json& j, int indent = -1) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace rsmref
