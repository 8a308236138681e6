#include "common/core/json_reader.h"

#include <cmath>

#include "common/core/json_text.h"

namespace rsmref {

using nlohmann::json;

std::string JsonReader::label(const std::string& key) const {
  return (wording_ == Wording::Parameter ? "parameter '" : "'") + key + "'";
}

void JsonReader::fail(const std::string& key, const std::string& problem) const {
  throw InputError(file_, label(key) + " " + problem);
}

void JsonReader::fail(const std::string& key, const std::string& problem, const json& value) const {
  if (wording_ == Wording::Field) throw InputError(file_, label(key) + " " + problem + ", got " + jsonText(value));
  fail(key, problem);
}

const json& JsonReader::member(const json& object, const std::string& key, const std::string& path,
                               const std::string& owner) const {
  if (!object.is_object() || !object.contains(key))
    throw InputError(file_, (owner.empty() ? "" : owner + " ") + "has no '" + path + "'");
  return object.at(key);
}

const json& JsonReader::object(const json& v, const std::string& key, const std::string& shape) const {
  if (!v.is_object()) fail(key, "must be an object" + shape);
  return v;
}

double JsonReader::number(const json& v, const std::string& key) const {
  if (!v.is_number()) fail(key, "must be a number", v);
  const double d = v.get<double>();
  if (!std::isfinite(d)) fail(key, wording_ == Wording::Parameter ? "must be finite" : "is not a finite number");
  return d;
}

float JsonReader::finiteFloat(const json& v, const std::string& key) const {
  const double d = number(v, key);
  const float f = static_cast<float>(d);
  if (!std::isfinite(f)) fail(key, wording_ == Wording::Parameter ? "must be finite" : "is not a finite number");
  return f;
}

int JsonReader::integer(const json& v, const std::string& key) const {
  const double d = number(v, key);
  if (d != std::floor(d) || std::fabs(d) > 2147483647.0) fail(key, "must be an integer", v);
  return static_cast<int>(d);
}

bool JsonReader::boolean(const json& v, const std::string& key) const {
  if (!v.is_boolean()) fail(key, "must be true or false", v);
  return v.get<bool>();
}

std::string JsonReader::string(const json& v, const std::string& key) const {
  if (!v.is_string()) fail(key, "must be a string");
  return v.get<std::string>();
}

glm::vec3 JsonReader::vec3(const json& v, const std::string& key) const {
  if (!v.is_array() || v.size() != 3) fail(key, "must be an array of 3 numbers", v);
  return {finiteFloat(v[0], key + "[0]"), finiteFloat(v[1], key + "[1]"), finiteFloat(v[2], key + "[2]")};
}

}  // namespace rsmref
