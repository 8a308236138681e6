// `rsmref reference` with several lights (issue 20), end to end on data/several-lights (spots key and fill, point
// light bulb): the light set's image is the sum of the single-light images, --per-light-layers gives each light's
// channels bit for bit as its own render, --tile slices of a light set merge to the whole, and a checkpoint of one
// light set is refused by another.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/channels.h"
#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace ch = channels;

std::string rsmref() { return test::rsmrefBinary(); }
std::string scene() { return test::dataDir() + "/several-lights"; }
const std::string kSmall = " --rsm-size 32 --resolution 36x36 --tile-size 8 --quiet";

Image render(const std::string& dir, const std::string& name, const std::string& args) {
  const std::string out = dir + "/" + name + ".exr";
  const auto r = test::runCommand(rsmref() + " reference " + scene() + kSmall + args + " -o " + out);
  EXPECT_EQ(r.exitCode, 0) << r.err;
  return readExr(out);
}

std::vector<float> plane(const Image& image, const std::string& channel) {
  EXPECT_TRUE(image.hasChannel(channel)) << channel;
  return image.hasChannel(channel) ? image.plane(channel) : std::vector<float>{};
}

TEST(CliReferenceLights, LightSetIsTheSumOfItsLightsAndLayersAreTheirRenders) {
  const std::string dir = test::makeTempDir("clireflights");
  const Image key = render(dir, "key", " --light key");
  const Image fill = render(dir, "fill", " --light 1");  // by index
  const Image bulb = render(dir, "bulb", " --light bulb");
  const Image all = render(dir, "all", " --per-light-layers");
  const Image allPlain = render(dir, "allPlain", "");
  // Without --per-light-layers: exactly today's channels, the same summed pixels.
  EXPECT_EQ(allPlain.channels, key.channels);
  for (const std::string& c : allPlain.channels) EXPECT_EQ(plane(allPlain, c), plane(all, c)) << c;
  const nlohmann::json params = nlohmann::json::parse(all.strings.at(ch::kAttrParams));
  ASSERT_TRUE(params.contains("lights")) << params.dump();
  ASSERT_EQ(params["lights"].size(), 3u);
  EXPECT_EQ(params["lights"][2]["type"], "point");
  EXPECT_EQ(params["lights"][2]["index"], 2);
  EXPECT_FALSE(params.contains("light"));
  EXPECT_EQ(all.matrices.count(ch::kAttrLightFromWorld), 0u) << "a light set has no one light view";
  const nlohmann::json keyParams = nlohmann::json::parse(key.strings.at(ch::kAttrParams));
  EXPECT_TRUE(keyParams.contains("light") && !keyParams.contains("lights")) << "one light: recorded as before";
  const Image* singles[3] = {&key, &fill, &bulb};
  for (const std::string& base : {ch::kIndirect, ch::kIndirectNoVis, ch::kDirect, ch::kFinal}) {
    for (const std::string& c : ch::rgb(base)) {
      const std::string suffix = c.substr(base.size());
      for (size_t l = 0; l < 3; ++l)
        EXPECT_EQ(plane(all, ch::perLight(l, base) + suffix), plane(*singles[l], c)) << "light " << l << " " << c;
      const std::vector<float> sum = plane(all, c), a = plane(key, c), b = plane(fill, c), p = plane(bulb, c);
      double total = 0.0;
      for (size_t i = 0; i < sum.size(); ++i) {
        if (base == ch::kFinal)  // ρ/π · (E_dir + E_ind) of the sums: the same to float rounding
          ASSERT_NEAR(sum[i], (a[i] + b[i]) + p[i], 1e-6f * sum[i]) << c << " pixel " << i;
        else  // light order, float sums (gather_set.h, light_rsms.h)
          ASSERT_EQ(sum[i], (a[i] + b[i]) + p[i]) << c << " pixel " << i;
        total += sum[i];
      }
      EXPECT_GT(total, 0.0) << c;
    }
  }
}

TEST(CliReferenceLights, SlicesOfALightSetMergeToTheWholeAndCheckpointsKnowTheirLights) {
  const std::string dir = test::makeTempDir("clireflights");
  const Image whole = render(dir, "whole", " --light key --light bulb --per-light-layers");
  for (int i = 0; i < 2; ++i)
    render(dir, "part" + std::to_string(i),
           " --light key --light bulb --per-light-layers --tile " + std::to_string(i) + "/2");
  const auto merged =
      test::runCommand(rsmref() + " merge " + dir + "/part0.exr " + dir + "/part1.exr -o " + dir + "/merged.exr");
  ASSERT_EQ(merged.exitCode, 0) << merged.err;
  const Image m = readExr(dir + "/merged.exr");
  ASSERT_EQ(m.channels.size(), whole.channels.size());
  for (const std::string& c : whole.channels) EXPECT_EQ(plane(m, c), plane(whole, c)) << c;
  // A part of another light set does not merge.
  render(dir, "other1", " --light key --light fill --per-light-layers --tile 1/2");
  const auto mixed =
      test::runCommand(rsmref() + " merge " + dir + "/part0.exr " + dir + "/other1.exr -o " + dir + "/mixed.exr");
  EXPECT_NE(mixed.exitCode, 0);
  EXPECT_NE(mixed.err.find("other1.exr"), std::string::npos) << mixed.err;

  // A checkpoint is its light set's: the same set resumes to the same bits, another set is refused.
  const std::string ck = dir + "/set.ckpt";
  const std::string args = " --light key --light bulb --per-light-layers --checkpoint " + ck;
  const Image first = render(dir, "ck1", args);
  const Image resumed = render(dir, "ck2", args);  // every tile from the checkpoint
  for (const std::string& c : whole.channels) EXPECT_EQ(plane(resumed, c), plane(whole, c)) << c;
  for (const std::string& c : whole.channels) EXPECT_EQ(plane(first, c), plane(whole, c)) << c;
  const auto other = test::runCommand(rsmref() + " reference " + scene() + kSmall + " --light key --checkpoint " + ck +
                                      " -o " + dir + "/x.exr");
  EXPECT_EQ(other.exitCode, 1);
  EXPECT_NE(other.err.find(ck), std::string::npos) << other.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/x.exr"));
}

TEST(CliReferenceLights, UnknownLightIsAOneLineErrorListingTheLights) {
  const auto r = test::runCommand(rsmref() + " reference " + scene() + kSmall + " --light lamp -o " +
                                  test::makeTempDir("clireflights") + "/x.exr");
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("--light lamp"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("2 'bulb'"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

}  // namespace
}  // namespace rsmref
