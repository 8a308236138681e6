// compare's handling of images rsmref did not write (docs/compare.md): channel sets (auto, colour triplets from
// plain R,G,B names), the input transfer function, the fitted scale and the common factors.
#include <gtest/gtest.h>

#include <cmath>
#include <tuple>
#include <glm/gtc/constants.hpp>

#include "common/analysis/compare.h"
#include "common/core/color.h"
#include "common/core/error.h"

using namespace rsmref;
using namespace rsmref::analysis;

namespace {

Image withChannels(std::vector<std::string> names) { return Image(4, 3, std::move(names)); }

std::vector<std::string> names(const ChannelSet& s) { return s.names; }

}  // namespace

TEST(InputChannels, ThreeColourNamesAreATripletInRedGreenBlueOrder) {
  const Image plain = withChannels({"A", "B", "G", "R"});  // OpenImageIO's order for an EXR
  ChannelSet s = resolveChannels(plain, "R,G,B");
  EXPECT_TRUE(s.rgbTriplet);
  EXPECT_EQ(names(s), (std::vector<std::string>{"R", "G", "B"}));
  s = resolveChannels(plain, "B,G,R");
  EXPECT_TRUE(s.rgbTriplet);
  EXPECT_EQ(names(s), (std::vector<std::string>{"R", "G", "B"}));
  EXPECT_FALSE(resolveChannels(plain, "R,G,A").rgbTriplet);
  EXPECT_FALSE(resolveChannels(plain, "R,G").rgbTriplet);

  const Image lower = withChannels({"r", "g", "b"});
  EXPECT_TRUE(resolveChannels(lower, "r,g,b").rgbTriplet);
  const Image layered = withChannels({"beauty.red", "beauty.green", "beauty.blue", "other.G"});
  s = resolveChannels(layered, "beauty.blue,beauty.green,beauty.red");
  EXPECT_TRUE(s.rgbTriplet);
  EXPECT_EQ(names(s), (std::vector<std::string>{"beauty.red", "beauty.green", "beauty.blue"}));
  EXPECT_TRUE(resolveChannels(layered, "beauty").rgbTriplet);  // a base name takes its triplet, any case
  // Different bases are not one colour.
  EXPECT_FALSE(resolveChannels(layered, "beauty.red,other.G,beauty.blue").rgbTriplet);
  EXPECT_THROW(resolveChannels(plain, "R,G,X"), Error);
}

TEST(InputChannels, AutoTakesEIndThenRgbThenTheFirstLayerThenGrey) {
  EXPECT_EQ(names(resolveChannels(withChannels({"R", "G", "B", "E_ind.B", "E_ind.G", "E_ind.R"}), "auto")),
            (std::vector<std::string>{"E_ind.R", "E_ind.G", "E_ind.B"}));
  ChannelSet s = resolveChannels(withChannels({"A", "B", "G", "R"}), "auto");
  EXPECT_TRUE(s.rgbTriplet);
  EXPECT_EQ(names(s), (std::vector<std::string>{"R", "G", "B"}));  // never alpha
  s = resolveChannels(
      withChannels({"Z", "specular.B", "specular.G", "specular.R", "diffuse.B", "diffuse.G", "diffuse.R", "diffuse.A"}),
      "auto");
  EXPECT_EQ(names(s), (std::vector<std::string>{"diffuse.R", "diffuse.G", "diffuse.B"}));
  s = resolveChannels(withChannels({"Y"}), "auto");
  EXPECT_FALSE(s.rgbTriplet);
  EXPECT_EQ(names(s), (std::vector<std::string>{"Y"}));
  EXPECT_EQ(names(resolveChannels(withChannels({"Y", "A"}), "auto")), (std::vector<std::string>{"Y"}));
  try {
    resolveChannels(withChannels({"P.X", "P.Y", "P.Z"}), "auto");
    ADD_FAILURE() << "no set to take";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("channels: P.X, P.Y, P.Z"), std::string::npos) << e.what();
  }
  EXPECT_THROW(resolveChannels(withChannels({"depth", "mask"}), "auto"), Error);
}

TEST(InputChannels, AutoResolvesEachImageOnItsOwn) {
  Image capture = withChannels({"A", "B", "G", "R"});
  Image ref = withChannels({"E_ind.B", "E_ind.G", "E_ind.R", "mask"});
  const ComparedChannels c = checkComparable(capture, "capture.exr", ref, "ref.exr", "auto");
  EXPECT_EQ(names(c.test), (std::vector<std::string>{"R", "G", "B"}));
  EXPECT_EQ(names(c.ref), (std::vector<std::string>{"E_ind.R", "E_ind.G", "E_ind.B"}));
  // A grey image against a colour one is not the same kind of set: exit 3 in the CLI.
  try {
    checkComparable(withChannels({"Y"}), "grey.png", ref, "ref.exr", "auto");
    ADD_FAILURE();
  } catch (const MismatchError& e) {
    EXPECT_NE(std::string(e.what()).find("grey.png's channels Y"), std::string::npos) << e.what();
  }
  // A named set needs the same names in both.
  EXPECT_THROW(checkComparable(capture, "capture.exr", ref, "ref.exr", "R,G,B"), MismatchError);
}

TEST(InputTransfer, IntegerImagesAreSrgbDecodedByCodeValueAndAlphaIsKept) {
  Image img(2, 1, {"R", "G", "B", "A"});
  img.encoding.displayReferred = true;
  img.encoding.dataType = "uint8";
  const float c128 = 128 / 255.0f, c64 = 64 / 255.0f;
  for (int c = 0; c < 4; ++c) img.at(0, 0, c) = c128;
  for (int c = 0; c < 4; ++c) img.at(1, 0, c) = c64;
  Image linear = img;
  decodeInputTransfer(linear, InputTransfer::Linear, "mask");
  EXPECT_EQ(linear.pixels, img.pixels);
  decodeInputTransfer(img, InputTransfer::Auto, "mask");
  // IEC 61966-2-1 at code 128: ((128/255 + 0.055) / 1.055)^2.4 = 0.2158605 (test_scene_gltf's value).
  EXPECT_NEAR(img.at(0, 0, 0), 0.215860500, 1e-7);
  EXPECT_NEAR(img.at(1, 0, 2), 0.051269458, 1e-7);
  EXPECT_FLOAT_EQ(img.at(0, 0, 3), c128);  // alpha stays linear
  EXPECT_EQ(img.encoding.transfer, "srgb");
  // A float image is linear unless told otherwise.
  Image f(1, 1, {"R"});
  f.at(0, 0, 0) = 0.5f;
  decodeInputTransfer(f, InputTransfer::Auto, "mask");
  EXPECT_EQ(f.at(0, 0, 0), 0.5f);
  decodeInputTransfer(f, InputTransfer::Srgb, "mask");
  EXPECT_FLOAT_EQ(f.at(0, 0, 0), static_cast<float>(srgbToLinear(0.5)));
}

TEST(InputTransfer, AutoFlipIsLdrOnlyWhenBothInputsAreDisplayReferred) {
  Image png(1, 1, {"R"}), exr(1, 1, {"R"});
  png.encoding.displayReferred = true;
  EXPECT_EQ(resolveFlipMode(FlipMode::Auto, png, png), FlipMode::Ldr);
  EXPECT_EQ(resolveFlipMode(FlipMode::Auto, png, exr), FlipMode::Hdr);
  EXPECT_EQ(resolveFlipMode(FlipMode::Auto, exr, exr), FlipMode::Hdr);
  EXPECT_EQ(resolveFlipMode(FlipMode::Hdr, png, png), FlipMode::Hdr);
  EXPECT_THROW(parseFlipMode("sdr"), Error);
  EXPECT_THROW(parseInputTransfer("gamma"), Error);
}

// The fitted K = Σ r / Σ t makes the energies equal; the least-squares K beside it minimises Σ (K t − r)²: the
// derivative Σ t (K t − r) vanishes there and the sum grows on either side.
TEST(InputScale, RatioOfSumsAndLeastSquaresScale) {
  const int W = 8, H = 6;
  Image ref(W, H, {"R", "G", "B"}), test(W, H, {"R", "G", "B"});
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) {
        ref.at(x, y, c) = 0.1f + 0.05f * x + 0.1f * c;
        test.at(x, y, c) = 3.0f * ref.at(x, y, c) + (((x + y + c) % 3) - 1) * 0.02f;
      }
  std::vector<uint8_t> valid(W * H, 1);
  valid[5] = 0;
  const ChannelSet set = resolveChannels(ref, "R,G,B");
  const ScaleFit fit = fitTestScale(test, set, ref, set, valid);
  const double k = fit.leastSquares;
  auto sse = [&](double kk) {
    double s = 0, d = 0, energy = 0;
    for (int p = 0; p < W * H; ++p)
      for (int c = 0; c < 3; ++c) {
        if (!valid[p]) continue;
        const double t = test.pixels[3 * p + c], r = ref.pixels[3 * p + c];
        s += (kk * t - r) * (kk * t - r);
        d += t * (kk * t - r);
        energy += kk * t - r;
      }
    return std::tuple{s, d, energy};
  };
  EXPECT_NEAR(std::get<2>(sse(fit.k)), 0.0, 1e-9);  // Σ K t = Σ r
  EXPECT_NEAR(fit.k, 1.0 / 3.0, 2e-3);
  EXPECT_NE(fit.k, fit.leastSquares);
  EXPECT_NEAR(k, 1.0 / 3.0, 2e-3);
  EXPECT_NEAR(std::get<1>(sse(k)), 0.0, 1e-9);
  EXPECT_LT(std::get<0>(sse(k)), std::get<0>(sse(k * 1.001)));
  EXPECT_LT(std::get<0>(sse(k)), std::get<0>(sse(k * 0.999)));

  // An exact multiple: K = 1/2, every error 0 after scaling, and the metrics before scaling are the test's own.
  Image twice = ref;
  for (float& v : twice.pixels) v *= 2.0f;
  CompareOptions o;
  o.channels = "R,G,B";
  o.fitScale = true;
  o.maps = false;
  o.flip = FlipMode::Off;
  const CompareResult r = runComparison(twice, "t", ref, "r", nullptr, o);
  EXPECT_DOUBLE_EQ(r.scale, 0.5);
  EXPECT_EQ(r.metrics.rmse, 0.0);
  ASSERT_TRUE(r.metricsBeforeScale.has_value());
  double meanRef = 0;
  for (float v : ref.pixels) meanRef += v;
  meanRef /= static_cast<double>(ref.pixels.size());
  EXPECT_NEAR(r.metricsBeforeScale->mae, meanRef, 1e-6);  // |2r − r| = r
  // A black test has no scale.
  Image black(W, H, {"R", "G", "B"});
  EXPECT_THROW(fitTestScale(black, set, ref, set, valid), Error);
  // The common factors: the nearest in log scale, named within 2 % only.
  const double pi = glm::pi<double>();
  EXPECT_EQ(nearestCommonFactor(1.0 / pi * 1.01).factor->name, "1/pi");
  EXPECT_TRUE(nearestCommonFactor(1.0 / pi * 1.01).within());
  EXPECT_NEAR(nearestCommonFactor(1.0 / pi * 1.01).off, 0.01, 1e-12);
  EXPECT_FALSE(nearestCommonFactor(1.0 / 3.0).within());  // 4.7 % from 1/π
  EXPECT_EQ(nearestCommonFactor(4.0 * pi).factor->name, "4pi");
  EXPECT_EQ(nearestCommonFactor(1e-3 * 1.015).factor->name, "1e-3");
  EXPECT_EQ(nearestCommonFactor(0.99).factor->name, "1");
  CompareOptions bad;
  EXPECT_THROW(parseScale("-2", bad), Error);
  EXPECT_THROW(parseScale("x", bad), Error);
  parseScale("0.25", bad);
  EXPECT_EQ(bad.scale, 0.25);
  EXPECT_FALSE(bad.fitScale);
}

// The mask and alpha are not units: --scale leaves them as they are.
TEST(InputScale, ScaledImageKeepsMaskAndAlpha) {
  Image img(1, 1, {"R", "A", "mask", "E_ind.R"});
  for (int c = 0; c < 4; ++c) img.at(0, 0, c) = 0.5f;
  const Image s = scaledImage(img, 4.0, "mask");
  EXPECT_EQ(s.at(0, 0, 0), 2.0f);
  EXPECT_EQ(s.at(0, 0, 1), 0.5f);
  EXPECT_EQ(s.at(0, 0, 2), 0.5f);
  EXPECT_EQ(s.at(0, 0, 3), 2.0f);
}
