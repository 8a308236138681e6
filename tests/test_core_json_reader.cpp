// The checked-JSON reader (common/core/json_reader.h): every refusal is one InputError that names the file and
// the key, in both wordings, and the parse step refuses a duplicate key.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/json_reader.h"
#include "common/core/json_text.h"
#include "tests/support.h"

namespace rsmref {
namespace {

using nlohmann::json;

std::string problem(const std::function<void()>& f) { return test::errorOf(f); }

const JsonReader kField("setup.json");
const JsonReader kParameter("manifest.json", JsonReader::Wording::Parameter);

TEST(JsonReader, AMissingKeyNamesFileOwnerAndPath) {
  const json camera = json::parse(R"({"eye": [0, 0, 1]})");
  EXPECT_EQ(kField.member(camera, "eye", "camera.eye", "setup"), json::parse("[0, 0, 1]"));
  EXPECT_EQ(problem([&] { kField.member(camera, "up", "camera.up", "setup"); }),
            "setup.json: setup has no 'camera.up'");
  EXPECT_EQ(problem([&] { kField.member(json(3), "up", "camera.up", ""); }), "setup.json: has no 'camera.up'");
}

TEST(JsonReader, AWrongTypeNamesFileAndKey) {
  EXPECT_EQ(problem([] { kField.number(json("a"), "camera.yfov"); }),
            "setup.json: 'camera.yfov' must be a number, got \"a\"");
  EXPECT_EQ(problem([] { kParameter.number(json("a"), "rmax"); }), "manifest.json: parameter 'rmax' must be a number");
  EXPECT_EQ(problem([] { kParameter.integer(json(2.5), "paths"); }),
            "manifest.json: parameter 'paths' must be an integer");
  EXPECT_EQ(problem([] { kParameter.integer(json(3e9), "paths"); }),
            "manifest.json: parameter 'paths' must be an integer");
  EXPECT_EQ(problem([] { kParameter.boolean(json(1), "blur"); }),
            "manifest.json: parameter 'blur' must be true or false");
  EXPECT_EQ(problem([] { kField.boolean(json(1), "blur"); }), "setup.json: 'blur' must be true or false, got 1");
  EXPECT_EQ(problem([] { kField.string(json(1), "light.name"); }), "setup.json: 'light.name' must be a string");
  EXPECT_EQ(problem([] { kField.object(json::array(), "camera"); }), "setup.json: 'camera' must be an object");
  EXPECT_EQ(problem([] { kField.vec3(json::parse("[1, 2]"), "light.color"); }),
            "setup.json: 'light.color' must be an array of 3 numbers, got [1,2]");
  EXPECT_EQ(problem([] { kField.vec3(json::parse(R"([1, 2, "z"])"), "light.color"); }),
            "setup.json: 'light.color[2]' must be a number, got \"z\"");
}

TEST(JsonReader, ANonFiniteNumberNamesFileAndKey) {
  const json inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(problem([&] { kField.number(inf, "camera.znear"); }), "setup.json: 'camera.znear' is not a finite number");
  EXPECT_EQ(problem([&] { kParameter.number(inf, "rmax"); }), "manifest.json: parameter 'rmax' must be finite");
  // 1e39 is a finite double and an infinite float.
  EXPECT_EQ(kField.number(json(1e39), "intensity"), 1e39);
  EXPECT_EQ(problem([] { kField.finiteFloat(json(1e39), "light.intensity"); }),
            "setup.json: 'light.intensity' is not a finite number");
}

TEST(JsonReader, ReadsTheValuesItAccepts) {
  EXPECT_EQ(kParameter.integer(json(-7.0), "k"), -7);
  EXPECT_FLOAT_EQ(kField.finiteFloat(json(0.25), "k"), 0.25f);
  EXPECT_TRUE(kField.boolean(json(true), "k"));
  EXPECT_EQ(kField.string(json("x"), "k"), "x");
  const glm::vec3 v = kField.vec3(json::parse("[1, -2, 3.5]"), "k");
  EXPECT_EQ(v, glm::vec3(1.0f, -2.0f, 3.5f));
}

enum class Fruit { Apple, Pear };
const EnumTable<Fruit> kFruitNames = {{"apple", Fruit::Apple}, {"pear", Fruit::Pear}};

TEST(JsonReader, AnEnumTakesItsTablesSpellingsOnly) {
  EXPECT_EQ(kParameter.enumeration(json("pear"), "fruit", kFruitNames), Fruit::Pear);
  EXPECT_EQ(problem([] { kParameter.enumeration(json("plum"), "fruit", kFruitNames); }),
            "manifest.json: parameter 'fruit' must be apple|pear, not 'plum'");
  EXPECT_EQ(problem([] { kParameter.enumeration(json(1), "fruit", kFruitNames); }),
            "manifest.json: parameter 'fruit' must be a string");
  EXPECT_EQ(problem([] { kField.enumeration(json("plum"), "fruit", kFruitNames); }),
            "setup.json: 'fruit' must be \"apple\" or \"pear\", got \"plum\"");
  EXPECT_EQ(enumName(kFruitNames, Fruit::Apple), "apple");
  EXPECT_FALSE(enumFromName(kFruitNames, "Apple"));  // spellings are exact
  EXPECT_EQ(enumNameList(kFruitNames), "apple|pear");
}

TEST(JsonReader, TheParseStepRefusesADuplicateKey) {
  EXPECT_THROW(parseJsonUniqueKeys(R"({"camera": {"yfov": 40, "yfov": 50}})"), DuplicateJsonKey);
  try {
    parseJsonUniqueKeys(R"({"a": 1, "b": {"c": 1, "c": 2}})");
    FAIL() << "no DuplicateJsonKey";
  } catch (const DuplicateJsonKey& e) {
    EXPECT_STREQ(e.what(), "the key 'c' appears twice in one object");
  }
  // The same key in two objects is not a duplicate.
  EXPECT_NO_THROW(parseJsonUniqueKeys(R"({"a": {"c": 1}, "b": {"c": 2}})"));
}

}  // namespace
}  // namespace rsmref
