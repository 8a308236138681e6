// rsmref estimate and buffers with several lights and point lights (issue 20, docs/port-contract.md "Lights"):
// the estimate of two spots is the per-pixel sum of the two single-light estimates; radial/mlb refuse a point light
// by name and --light; a point light's estimate in a closed white room has E_dir = I·cos θ/d²·(1 − shadow),
// computed here from the G-buffer that `rsmref buffers` writes; --per-light-layers layers sum to the summed
// channels; one light with --light 0 gives the pixels it gives without; buffers writes one RSM file per light and
// cube face, the faces' solid angles tile the sphere, and direct.exr is the sum of its light layers.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <glm/gtc/constants.hpp>

#include "common/core/channels.h"
#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
constexpr auto quote = &test::shellQuote;

const std::string kSmall = " --rsm-size 32 --resolution 32x32";

std::string scene(const std::string& name) { return quote(test::dataDir() + "/" + name); }

// `rsmref estimate SCENE` with the small sizes and args; the image it wrote (the test fails where it did not run).
Image estimate(const std::string& sceneName, const std::string& args, const std::string& out) {
  const auto r = test::runCommand(quote(test::rsmrefBinary()) + " estimate " + scene(sceneName) + kSmall + " " + args +
                                  " -o " + quote(out));
  EXPECT_EQ(r.exitCode, 0) << args << ": " << r.err;
  return r.exitCode == 0 ? readImage(out) : Image{};
}

std::vector<float> rgbPlane(const Image& img, const std::string& channel) { return img.plane(channel); }

// Largest |value| of a channel, the scale of its float rounding.
double maxAbs(const std::vector<float>& v) {
  double m = 0.0;
  for (float x : v) m = std::max(m, std::fabs(static_cast<double>(x)));
  return m;
}

// Every pixel of channel `c` of `sum` against the float sum of the same channel over `parts`, within
// relTol · (largest value of the channel): the rounding of the few adds and divisions that differ (the blur
// normalises Σ w E / Σ w once per light instead of once for the sum).
void expectChannelIsSum(const Image& sum, const std::vector<const Image*>& parts, const std::string& c,
                        const std::vector<std::string>& partChannels, double relTol) {
  const std::vector<float> s = rgbPlane(sum, c);
  std::vector<float> expected(s.size(), 0.0f);
  for (size_t p = 0; p < parts.size(); ++p) {
    const std::vector<float> v = rgbPlane(*parts[p], partChannels[p]);
    ASSERT_EQ(v.size(), s.size()) << c;
    for (size_t i = 0; i < s.size(); ++i) expected[i] += v[i];
  }
  const double tol = relTol * std::max(maxAbs(expected), 1e-30);
  int bad = 0;
  for (size_t i = 0; i < s.size(); ++i)
    if (std::fabs(double(s[i]) - expected[i]) > tol && bad++ < 5)
      ADD_FAILURE() << c << " pixel " << i << ": " << s[i] << " vs sum " << expected[i] << " (tol " << tol << ")";
  EXPECT_EQ(bad, 0) << c;
}

bool samePlane(const Image& a, const Image& b, const std::string& c) {
  const auto pa = a.plane(c), pb = b.plane(c);
  return pa.size() == pb.size() && std::memcmp(pa.data(), pb.data(), pa.size() * sizeof(float)) == 0;
}

double channelSum(const Image& img, const std::string& c) {
  double s = 0.0;
  for (float v : img.plane(c)) s += v;
  return s;
}

// (a) The estimate of lights {key, fill} is the per-pixel sum of the estimates of key alone and of fill alone:
// the indirect buffers are summed before the post-processing, which is linear in them.
TEST(CliLightsEstimate, TwoSpotsAreTheSumOfTheSingleLightEstimates) {
  const std::string dir = test::makeTempDir("cli-lights-sum");
  const std::string rsm = "--method rsm --rsm-samples 64";
  const Image both = estimate("several-lights", rsm + " --light key --light fill", dir + "/both.exr");
  const Image key = estimate("several-lights", rsm + " --light key", dir + "/key.exr");
  const Image fill = estimate("several-lights", rsm + " --light fill", dir + "/fill.exr");
  ASSERT_FALSE(both.channels.empty());
  ASSERT_FALSE(key.channels.empty());
  ASSERT_FALSE(fill.channels.empty());
  for (const std::string& base : {channels::kIndirect, channels::kIndirectRaw, channels::kIndirectNoVis,
                                  channels::kDirect, channels::kRadianceDirect, channels::kFinal})
    for (const std::string& c : channels::rgb(base)) {
      // E_dir exactly: the same two adds, and fill's Algorithm 4 (shadowDensityOf) is the G-buffer pass's own.
      // The rest to float rounding: upsampling and blur (Σ w E / Σ w) run once on the sum instead of once per
      // light, ρ/π multiplies the sum; measured, the differences are a few float ulps of the channel's largest
      // value, so 1e-5 of it.
      expectChannelIsSum(both, {&key, &fill}, c, {c, c}, base == channels::kDirect ? 0.0 : 1e-5);
      EXPECT_GT(channelSum(key, c), 0.0) << c;
      EXPECT_GT(channelSum(fill, c), 0.0) << c;
    }
  const json params = json::parse(both.strings.at(channels::kAttrParams));
  ASSERT_TRUE(params.contains("lights"));
  ASSERT_EQ(params["lights"].size(), 2u);
  EXPECT_EQ(params["lights"][0]["name"], "key");
  EXPECT_EQ(params["lights"][1]["name"], "fill");
  EXPECT_FALSE(both.matrices.count(channels::kAttrLightFromWorld)) << "several RSMs: no single light matrix";
  EXPECT_TRUE(key.matrices.count(channels::kAttrLightFromWorld));
  // One light: "light" as the reference writes it (issue 29: compare's sameness check reads it), no "lights".
  const json one = json::parse(key.strings.at(channels::kAttrParams));
  ASSERT_TRUE(one.contains("light"));
  EXPECT_FALSE(one.contains("lights"));
  EXPECT_EQ(one["light"]["type"], "spot");
}

// (b) The radial pattern has no cube version: radial and mlb refuse the point light 'bulb' in one line naming it
// and --light; without it they run.
TEST(CliLightsEstimate, RadialAndMlbRefuseAPointLightByNameAndRunWithoutIt) {
  const std::string dir = test::makeTempDir("cli-lights-mlb");
  for (const std::string method : {"mlb", "radial"}) {
    const std::string out = dir + "/" + method + ".exr";
    const auto r = test::runCommand(quote(test::rsmrefBinary()) + " estimate " + scene("several-lights") + kSmall +
                                    " --method " + method + " -o " + quote(out));
    EXPECT_NE(r.exitCode, 0) << method;
    EXPECT_NE(r.err.find("'bulb'"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("--light"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("no cube version"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out));
    const Image img = estimate("several-lights", "--method " + method + " --light key --light fill", out);
    ASSERT_FALSE(img.channels.empty());
    EXPECT_GT(channelSum(img, "E_ind.R"), 0.0);
  }
}

// (c) A point light at the centre of a closed white room, --method rsm: finite, non-zero indirect light (VPLs of
// the neighbouring faces reach across the cube's seams), and E_dir = I·color·cos θ_x/d²·(1 − shadow) at every
// pixel, computed here from the positions, normals and shadow density of `rsmref buffers`' gbuffer.exr.
TEST(CliLightsEstimate, PointLightEstimateHasTheAnalyticDirectLight) {
  const std::string dir = test::makeTempDir("cli-lights-point");
  const Image img = estimate("white-room", "--method rsm --rmax 1", dir + "/e.exr");
  ASSERT_FALSE(img.channels.empty());
  EXPECT_TRUE(nonFiniteProblem(img).empty()) << nonFiniteProblem(img);
  EXPECT_GT(channelSum(img, "E_ind.R"), 0.0);
  const auto b = test::runCommand(quote(test::rsmrefBinary()) + " buffers " + scene("white-room") + kSmall + " -q -o " +
                                  quote(dir + "/buffers"));
  ASSERT_EQ(b.exitCode, 0) << b.err;
  EXPECT_FALSE(fs::exists(dir + "/buffers/rsm.exr"));
  const Image g = readImage(dir + "/buffers/gbuffer.exr");
  const json light = json::parse(g.strings.at(channels::kAttrParams)).at("light");
  ASSERT_EQ(light.at("type"), "point");
  const double lx = light["position"][0], ly = light["position"][1], lz = light["position"][2];
  const double intensity = light["intensity"];
  const auto P = [&](const char* c) { return g.plane(std::string("P.") + c); };
  const auto N = [&](const char* c) { return g.plane(std::string("N.") + c); };
  const auto px = P("X"), py = P("Y"), pz = P("Z"), nx = N("X"), ny = N("Y"), nz = N("Z");
  const auto shadow = g.plane("shadow"), mask = g.plane("mask");
  int lit = 0, bad = 0;
  for (int c = 0; c < 3; ++c) {
    const auto eDir = img.plane(channels::rgb(channels::kDirect)[c]);
    const double color = light["color"][c];
    for (size_t i = 0; i < eDir.size(); ++i) {
      double expected = 0.0;
      if (mask[i] > 0.5f) {
        const double dx = lx - px[i], dy = ly - py[i], dz = lz - pz[i], d2 = dx * dx + dy * dy + dz * dz;
        const double cosX = std::max(0.0, (nx[i] * dx + ny[i] * dy + nz[i] * dz) / std::sqrt(d2));
        expected = intensity * color * cosX / d2 * (1.0 - shadow[i]);
        lit += c == 0 && expected > 0.0;
      }
      if (std::fabs(eDir[i] - expected) > 1e-5 * std::max(1.0, expected) && bad++ < 5)
        ADD_FAILURE() << "pixel " << i << " channel " << c << ": " << eDir[i] << " vs " << expected;
    }
  }
  EXPECT_EQ(bad, 0);
  EXPECT_GT(lit, 32 * 32 / 2) << "the room is lit from its centre: most pixels see the light";
  // The six faces' files hold the whole sphere of the closed room: Σ Φ_p / ρ_p = 4π · I · color.
  for (int c = 0; c < 3; ++c) {
    double incident = 0.0;
    for (const std::string face : {"+x", "-x", "+y", "-y", "+z", "-z"}) {
      const Image rsm = readImage(dir + "/buffers/rsm-0-" + face + ".exr");
      const auto flux = rsm.plane(channels::rgb(channels::kFlux)[c]),
                 albedo = rsm.plane(channels::rgb(channels::kAlbedo)[c]), valid = rsm.plane(channels::kMask);
      for (size_t i = 0; i < flux.size(); ++i) {
        EXPECT_EQ(valid[i], 1.0f) << face << " texel " << i << ": the room is closed";
        if (albedo[i] > 0.0f) incident += flux[i] / albedo[i];
      }
    }
    const double expected = 4.0 * glm::pi<double>() * intensity * double(light["color"][c]);
    EXPECT_NEAR(incident, expected, 1e-4 * expected) << "channel " << c;
  }
}

// (d) --per-light-layers: the layers of every light (key, fill and the point light bulb) sum to the summed
// channels; E_dir exactly (the same adds in the same order), the post-processed channels to float rounding.
TEST(CliLightsEstimate, PerLightLayersSumToTheSummedChannels) {
  const std::string dir = test::makeTempDir("cli-lights-layers");
  const Image img = estimate("several-lights", "--method rsm --rsm-samples 64 --per-light-layers", dir + "/e.exr");
  ASSERT_FALSE(img.channels.empty());
  const Image plain = estimate("several-lights", "--method rsm --rsm-samples 64", dir + "/plain.exr");
  for (const std::string& c : plain.channels) EXPECT_TRUE(samePlane(img, plain, c)) << c << " changed by the flag";
  for (const std::string& c : img.channels)
    EXPECT_TRUE(plain.hasChannel(c) || c.rfind("light", 0) == 0) << "unexpected channel " << c;
  for (const std::string& base : {channels::kIndirect, channels::kIndirectNoVis, channels::kDirect,
                                  channels::kRadianceIndirect, channels::kRadianceDirect, channels::kFinal})
    for (size_t k = 0; k < 3; ++k) {
      const std::string c = channels::rgb(base)[k];
      std::vector<std::string> layers;
      for (size_t light = 0; light < 3; ++light) layers.push_back(channels::rgb(channels::perLight(light, base))[k]);
      for (const std::string& l : layers) ASSERT_TRUE(img.hasChannel(l)) << l;
      expectChannelIsSum(img, {&img, &img, &img}, c, layers, base == channels::kDirect ? 0.0 : 1e-5);
      EXPECT_GT(channelSum(img, layers[2]), 0.0) << "the point light's own " << c;
    }
  // V_ind per light, as the reference's layers have it: E_ind / E_ind_novis of that light (rsm: 1 everywhere).
  for (size_t light = 0; light < 3; ++light)
    for (const std::string& c : channels::rgb(channels::perLight(light, channels::kVisibility))) {
      ASSERT_TRUE(img.hasChannel(c)) << c;
      for (float v : img.plane(c)) EXPECT_EQ(v, 1.0f) << c;
    }
  EXPECT_TRUE(json::parse(img.strings.at(channels::kAttrParams)).value("perLightLayers", false));
  // mlb (visibility) of the two spots: each light's V_ind is its own E_ind / E_ind_novis, some of it occluded.
  const Image mlb =
      estimate("several-lights", "--method mlb --light key --light fill --per-light-layers", dir + "/mlb.exr");
  ASSERT_FALSE(mlb.channels.empty());
  int occluded = 0;
  for (size_t light : {0u, 1u})
    for (size_t k = 0; k < 3; ++k) {
      const auto e = mlb.plane(channels::rgb(channels::perLight(light, channels::kIndirect))[k]);
      const auto en = mlb.plane(channels::rgb(channels::perLight(light, channels::kIndirectNoVis))[k]);
      const auto v = mlb.plane(channels::rgb(channels::perLight(light, channels::kVisibility))[k]);
      for (size_t i = 0; i < v.size(); ++i) {
        EXPECT_EQ(v[i], en[i] > 0.0f ? e[i] / en[i] : 1.0f) << "light " << light << " pixel " << i;
        occluded += v[i] < 0.999f;
      }
    }
  EXPECT_GT(occluded, 0);
}

// Several lights give the same bits whatever the thread count: each RSM's pass is deterministic and the sums run
// in light and face order.
TEST(CliLightsEstimate, SeveralLightsAreTheSameBitsOnOneThreadAndOnTwo) {
  const std::string dir = test::makeTempDir("cli-lights-threads");
  const Image one = estimate("several-lights", "--method rsm --threads 1 --per-light-layers", dir + "/one.exr");
  const Image two = estimate("several-lights", "--method rsm --threads 2 --per-light-layers", dir + "/two.exr");
  ASSERT_FALSE(one.channels.empty());
  ASSERT_EQ(one.channels, two.channels);
  for (const std::string& c : one.channels) EXPECT_TRUE(samePlane(one, two, c)) << c;
}

// (e) One light: --light 0 selects the light every command used before, and the estimate's pixels and
// parameters do not depend on being asked; --per-light-layers with one light adds its layer, equal to the sums.
TEST(CliLightsEstimate, OneLightWithLightZeroIsTheSameEstimate) {
  const std::string dir = test::makeTempDir("cli-lights-one");
  const Image plain = estimate("cornell-box", "", dir + "/plain.exr");
  const Image zero = estimate("cornell-box", "--light 0", dir + "/zero.exr");
  const Image layers = estimate("cornell-box", "--light 0 --per-light-layers", dir + "/layers.exr");
  ASSERT_FALSE(plain.channels.empty());
  ASSERT_EQ(plain.channels, zero.channels);
  for (const std::string& c : plain.channels) EXPECT_TRUE(samePlane(plain, zero, c)) << c;
  EXPECT_EQ(plain.matrices, zero.matrices);
  for (const std::string& base : {channels::kIndirect, channels::kDirect, channels::kFinal})
    for (const std::string& c : channels::rgb(base)) {
      EXPECT_TRUE(samePlane(layers, plain, c)) << c;
      const std::vector<float> a = layers.plane(c), b = layers.plane("light0." + c);
      EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float))) << c;
    }
}

// Several lights in `rsmref buffers`: one RSM file per light and cube face, each with its own light matrices;
// a point light's six faces tile the sphere (Σ Δω = 4π); direct.exr's E_dir is the sum of its light layers and
// gbuffer.exr's shadow is the first light's; the parameters list the lights and every RSM's view.
TEST(CliLightsEstimate, BuffersWriteOneRsmPerLightAndFace) {
  const std::string dir = test::makeTempDir("cli-lights-buffers");
  const auto r = test::runCommand(quote(test::rsmrefBinary()) + " buffers " + scene("several-lights") + kSmall +
                                  " --per-light-layers -o " + quote(dir));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/rsm.exr"));
  for (const std::string f : {"rsm-0.exr", "rsm-1.exr"}) {
    ASSERT_TRUE(fs::exists(dir + "/" + f)) << f;
    EXPECT_TRUE(readImage(dir + "/" + f).matrices.count(channels::kAttrClipFromLight)) << f;
    EXPECT_NE(r.out.find(f), std::string::npos) << r.out;
  }
  double solidAngle = 0.0;
  for (const std::string face : {"+x", "-x", "+y", "-y", "+z", "-z"}) {
    const std::string f = dir + "/rsm-2-" + face + ".exr";
    ASSERT_TRUE(fs::exists(f)) << f;
    const Image rsm = readImage(f);
    EXPECT_TRUE(rsm.matrices.count(channels::kAttrLightFromWorld)) << f;
    solidAngle += channelSum(rsm, channels::kSolidAngle);
  }
  EXPECT_NEAR(solidAngle, 4.0 * glm::pi<double>(), 4.0 * glm::pi<double>() * 1e-5);
  const Image direct = readImage(dir + "/direct.exr"), gbuffer = readImage(dir + "/gbuffer.exr");
  EXPECT_FALSE(direct.matrices.count(channels::kAttrLightFromWorld));
  for (const std::string& c : channels::rgb(channels::kDirect)) {
    std::vector<std::string> layers;
    for (size_t light = 0; light < 3; ++light)
      layers.push_back(channels::perLight(light, channels::kDirect) + c.substr(channels::kDirect.size()));
    expectChannelIsSum(direct, {&direct, &direct, &direct}, c, layers, 0.0);
    EXPECT_GT(channelSum(direct, layers[2]), 0.0) << "the point light lights the room";
  }
  const std::vector<float> s = gbuffer.plane("shadow"), s0 = gbuffer.plane("light0.shadow");
  EXPECT_EQ(0, std::memcmp(s.data(), s0.data(), s.size() * sizeof(float)));
  EXPECT_TRUE(gbuffer.hasChannel("light2.shadow"));
  const json params = json::parse(direct.strings.at(channels::kAttrParams));
  ASSERT_EQ(params.at("lights").size(), 3u);
  EXPECT_EQ(params["lights"][2]["type"], "point");
  ASSERT_EQ(params.at("rsmViews").size(), 8u);
  EXPECT_EQ(params["rsmViews"][7]["cubeFace"], "-z");
  EXPECT_EQ(params["rsmViews"][7]["light"], 2);
}

}  // namespace
}  // namespace rsmref
