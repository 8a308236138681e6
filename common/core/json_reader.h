#pragma once
// The checked reading of a JSON value a user wrote (setup files, golden parameters and manifests, validate
// thresholds, reference headers): typed access that throws InputError(file, "<key> must be ...") naming the file
// and the key, so that every reader refuses a wrong type, a non-finite number or a missing key in one line.
// Parsing stays parseJsonUniqueKeys (core/json_text.h), which refuses a duplicate key.
#include <string>

#include <glm/vec3.hpp>
#include <nlohmann/json.hpp>

#include "common/core/enum_names.h"
#include "common/core/error.h"

namespace rsmref {

class JsonReader {
 public:
  // How a key is named in a message. Parameter: "parameter 'rsmSize' must be an integer" (golden parameters and
  // manifests). Field: "'camera.yfov' must be a number, got "a"" (setup files, thresholds), with the value given.
  enum class Wording { Parameter, Field };

  explicit JsonReader(std::string file, Wording wording = Wording::Field) : file_(std::move(file)), wording_(wording) {}
  const std::string& file() const { return file_; }

  // InputError(file, "<key> <problem>"), and with Field wording and a value given ", got <value>".
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const;
  [[noreturn]] void fail(const std::string& key, const std::string& problem, const nlohmann::json& value) const;

  // object[key]; InputError(file, "<owner> has no '<path>'") when object is not an object or lacks key.
  const nlohmann::json& member(const nlohmann::json& object, const std::string& key, const std::string& path,
                               const std::string& owner) const;
  // An object (else "<key> must be an object<shape>").
  const nlohmann::json& object(const nlohmann::json& v, const std::string& key, const std::string& shape = "") const;

  // A finite number, as a double.
  double number(const nlohmann::json& v, const std::string& key) const;
  // A number that is finite as a float (1e39 is a finite double but an infinite float).
  float finiteFloat(const nlohmann::json& v, const std::string& key) const;
  // A number with an integer value that fits an int.
  int integer(const nlohmann::json& v, const std::string& key) const;
  bool boolean(const nlohmann::json& v, const std::string& key) const;
  std::string string(const nlohmann::json& v, const std::string& key) const;
  // [x, y, z] of finiteFloat numbers (elements named "<key>[i]").
  glm::vec3 vec3(const nlohmann::json& v, const std::string& key) const;

  // A spelling the table lists. Parameter: "must be a|b, not 'x'"; Field: "must be "a" or "b", got "x"".
  template <class T>
  T enumeration(const nlohmann::json& v, const std::string& key, const EnumTable<T>& table) const {
    if (v.is_string())
      if (auto e = enumFromName(table, v.get<std::string>())) return *e;
    if (wording_ == Wording::Field) fail(key, "must be " + enumNameList(table, " or ", "\""), v);
    if (!v.is_string()) fail(key, "must be a string");
    fail(key, "must be " + enumNameList(table) + ", not '" + v.get<std::string>() + "'");
  }

 private:
  std::string label(const std::string& key) const;
  std::string file_;
  Wording wording_;
};

}  // namespace rsmref
