#pragma once
// One name table per enum: the spellings a file or a flag gives an enum value, in one place, so that the JSON
// schema (common/contract/params.h), the setup files and the command-line parsers accept the same words.
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace rsmref {

template <class T>
using EnumTable = std::vector<std::pair<std::string, T>>;

// The spelling of value (the first one the table lists for it); "" when the table lacks it.
template <class T>
const std::string& enumName(const EnumTable<T>& table, T value) {
  static const std::string none;
  for (const auto& [name, v] : table)
    if (v == value) return name;
  return none;
}

// The value spelled `name`, nullopt when the table has no such spelling.
template <class T>
std::optional<T> enumFromName(const EnumTable<T>& table, const std::string& name) {
  for (const auto& [n, v] : table)
    if (n == name) return v;
  return std::nullopt;
}

// Every spelling, in the table's order (for CLI::IsMember and help texts).
template <class T>
std::vector<std::string> enumNames(const EnumTable<T>& table) {
  std::vector<std::string> names;
  for (const auto& [n, v] : table) names.push_back(n);
  return names;
}

// The spellings joined: "a|b|c" (separator "|"), or with quote = "\"" and separator " or ": "\"a\" or \"b\"".
template <class T>
std::string enumNameList(const EnumTable<T>& table, const std::string& separator = "|", const std::string& quote = "") {
  std::string list;
  for (const auto& [n, v] : table) list += (list.empty() ? "" : separator) + quote + n + quote;
  return list;
}

}  // namespace rsmref
