#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include <OpenImageIO/strutil.h>

#include "common/analysis/colormap.h"
#include "common/analysis/compare.h"
#include "common/analysis/error_maps.h"
#include "common/analysis/font.h"
#include "common/core/image.h"
#include "tests/support.h"

using namespace rsmref;
using namespace rsmref::analysis;

// The first and last rows of matplotlib's _magma_data (lib/matplotlib/_cm_listed.py).
TEST(Colormap, MagmaEndpointsEqualThePublishedTable) {
  const auto& t = magmaTable();
  EXPECT_FLOAT_EQ(t[0][0], 0.001462f);
  EXPECT_FLOAT_EQ(t[0][1], 0.000466f);
  EXPECT_FLOAT_EQ(t[0][2], 0.013866f);
  EXPECT_FLOAT_EQ(t[128][0], 0.716387f);
  EXPECT_FLOAT_EQ(t[128][1], 0.214982f);
  EXPECT_FLOAT_EQ(t[128][2], 0.475290f);
  EXPECT_FLOAT_EQ(t[255][0], 0.987053f);
  EXPECT_FLOAT_EQ(t[255][1], 0.991438f);
  EXPECT_FLOAT_EQ(t[255][2], 0.749504f);
  EXPECT_EQ(magma(0.0), t[0]);
  EXPECT_EQ(magma(1.0), t[255]);
  EXPECT_EQ(magma(7.0), t[255]);
  EXPECT_EQ(magma(-1.0), t[0]);
  // Perceptually ordered: lightness (here the channel sum as a proxy) rises along the table.
  for (int i = 1; i < 256; ++i) EXPECT_GT(t[i][0] + t[i][1] + t[i][2], t[i - 1][0] + t[i - 1][1] + t[i - 1][2]);
}

TEST(Colormap, DivergingEndsAndCentre) {
  EXPECT_EQ(diverging(1.0), kDivergingTooBright);
  EXPECT_EQ(diverging(-1.0), kDivergingTooDark);
  EXPECT_EQ(diverging(0.0), kDivergingZero);
  EXPECT_EQ(diverging(5.0), kDivergingTooBright);
  EXPECT_GT(diverging(0.5)[0], diverging(0.5)[2]);  // warm side: red above blue
  EXPECT_LT(diverging(-0.5)[0], diverging(-0.5)[2]);
}

TEST(Font, GlyphsHaveTheirShapes) {
  // '1': the middle column is set on every row but the bottom bar spans three columns.
  for (int row = 0; row < 7; ++row) EXPECT_TRUE(glyphPixel('1', 2, row));
  EXPECT_TRUE(glyphPixel('1', 1, 6));
  EXPECT_FALSE(glyphPixel('1', 0, 0));
  EXPECT_FALSE(glyphPixel(' ', 2, 3));
  EXPECT_TRUE(glyphPixel('-', 0, 3));
  EXPECT_EQ(glyphPixel('a', 0, 3), glyphPixel('A', 0, 3));
  EXPECT_EQ(textWidth("ab", 1), 11);
}

// The legend strip under a map holds the colour bar and the numbers: many distinct colours, text pixels.
TEST(ErrorMaps, LegendIsDrawnUnderTheImage) {
  const int W = 4, H = 3;
  std::vector<double> v(W * H);
  for (int i = 0; i < W * H; ++i) v[i] = i;
  std::vector<uint8_t> valid(W * H, 1);
  valid[5] = 0;
  const Rgb8Image img = renderErrorMap(v, W, H, valid, MapKind::Magma, {"abs error", 0, 11, "note"});
  const int mag = mapMagnification(W, H);
  EXPECT_EQ(mag, 64);
  EXPECT_EQ(img.height, H * mag + legendHeight(img.width));
  EXPECT_GE(img.width, 320);
  std::set<std::array<uint8_t, 3>> legendColours;
  int textPixels = 0;
  for (int y = H * mag; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const size_t o = (static_cast<size_t>(y) * img.width + x) * 3;
      const std::array<uint8_t, 3> c = {img.rgb[o], img.rgb[o + 1], img.rgb[o + 2]};
      legendColours.insert(c);
      if (c == std::array<uint8_t, 3>{235, 235, 235}) ++textPixels;
    }
  EXPECT_GT(legendColours.size(), 100u);
  EXPECT_GT(textPixels, 50);
  // The image area: pixel 0 has the low end of magma, pixel 11 the high end, pixel 5 the invalid grey.
  auto at = [&](int x, int y) {
    const size_t o = (static_cast<size_t>(y * mag + mag / 2) * img.width + x * mag + mag / 2) * 3;
    return std::array<int, 3>{img.rgb[o], img.rgb[o + 1], img.rgb[o + 2]};
  };
  EXPECT_EQ(at(0, 0), (std::array<int, 3>{0, 0, 4}));        // round(255 · magma[0])
  EXPECT_EQ(at(3, 2), (std::array<int, 3>{252, 253, 191}));  // round(255 · magma[255])
  EXPECT_EQ(at(1, 1), (std::array<int, 3>{48, 48, 48}));

  // Written as a PNG that reads back with the same pixels.
  const std::string dir = test::makeTempDir("maps");
  writeRgbPng(dir + "/m.png", img);
  const Image back = readImage(dir + "/m.png");
  ASSERT_EQ(back.width, img.width);
  ASSERT_EQ(back.height, img.height);
  EXPECT_NEAR(back.pixels[0] * 255.0f, 0.0f, 0.5f);
}

// The report page embeds its PNGs and float planes with OpenImageIO's encoder: it must stay RFC 4648 base64
// (standard alphabet, '=' padding, no line breaks), binary bytes included.
TEST(Report, Base64MatchesRfc4648Vectors) {
  using OIIO::Strutil::base64_encode;
  EXPECT_EQ(base64_encode(""), "");
  EXPECT_EQ(base64_encode("f"), "Zg==");
  EXPECT_EQ(base64_encode("fo"), "Zm8=");
  EXPECT_EQ(base64_encode("foo"), "Zm9v");
  EXPECT_EQ(base64_encode("foob"), "Zm9vYg==");
  EXPECT_EQ(base64_encode("fooba"), "Zm9vYmE=");
  EXPECT_EQ(base64_encode("foobar"), "Zm9vYmFy");
  EXPECT_EQ(base64_encode(std::string("\0\xff\xfe\x80", 4)), "AP/+gA==");  // the last two sextets of the alphabet
  // 3000 bytes 0xfb are 1000 groups "+/v7" in one line, with no line break every 76 characters (RFC 2045).
  std::string groups;
  for (int i = 0; i < 1000; ++i) groups += "+/v7";
  EXPECT_EQ(base64_encode(std::string(3000, '\xfb')), groups);
}

TEST(MapRange, ParsesMaxPercentilesAndValues) {
  EXPECT_EQ(parseMapRange("max").kind, MapRangeSpec::Kind::Max);
  const MapRangeSpec p = parseMapRange("p99.9");
  EXPECT_EQ(p.kind, MapRangeSpec::Kind::Percentile);
  EXPECT_EQ(p.value, 99.9);
  EXPECT_EQ(mapRangeName(p), "p99.9");
  const MapRangeSpec v = parseMapRange("0.25");
  EXPECT_EQ(v.kind, MapRangeSpec::Kind::Value);
  EXPECT_EQ(v.value, 0.25);
  for (const char* bad : {"p100", "p0", "p", "x", "-2", "0", "inf", "nan", "1e999", "p99x"})
    EXPECT_THROW(parseMapRange(bad), Error) << bad;
}

// 100 valid values 0.01 .. 1.00 and an invalid 50: p90 interpolates at rank 89.1, ten values lie above it,
// the invalid pixel counts nowhere; a field that is 0 at over 99 % of its pixels falls back to its max.
TEST(MapRange, PercentileTopMaxAndClippedCount) {
  std::vector<double> v;
  std::vector<uint8_t> valid;
  for (int i = 1; i <= 100; ++i) v.push_back(i / 100.0), valid.push_back(1);
  v.push_back(50.0), valid.push_back(0);
  const MapRange r = mapRange(v, valid, parseMapRange("p90"));
  EXPECT_NEAR(r.hi, 0.90 + 0.1 * 0.01, 1e-12);
  EXPECT_EQ(r.max, 1.0);
  EXPECT_EQ(r.clipped, 10);
  EXPECT_EQ(r.validPixels, 100);
  EXPECT_EQ(mapRange(v, valid, parseMapRange("max")).clipped, 0);
  EXPECT_EQ(mapRange(v, valid, parseMapRange("0.5")).clipped, 50);
  std::vector<double> sparse(1000, 0.0);
  sparse[3] = 2.0;
  const MapRange s = mapRange(sparse, std::vector<uint8_t>(1000, 1), MapRangeSpec{});
  EXPECT_EQ(s.hi, 2.0);
  EXPECT_EQ(s.how, "max (p99 is 0)");
  EXPECT_EQ(s.clipped, 0);
}

TEST(MapRange, ClippedValuesGetTheClipColoursAndTheBarShowsThem) {
  const MapLegend magmaLegend{"t", 0.0, 1.0, "", true};
  EXPECT_EQ(mapColour(1.5, MapKind::Magma, magmaLegend), kClipMagma);
  EXPECT_NE(mapColour(1.0, MapKind::Magma, magmaLegend), kClipMagma);
  MapLegend noClip = magmaLegend;
  noClip.clip = false;
  EXPECT_NE(mapColour(1.5, MapKind::Magma, noClip), kClipMagma);
  const MapLegend div{"t", -2.0, 2.0, "", true};
  EXPECT_EQ(mapColour(2.5, MapKind::Diverging, div), kClipDivergingHigh);
  EXPECT_EQ(mapColour(-2.5, MapKind::Diverging, div), kClipDivergingLow);
  // The clip colours are none of the bar's colours.
  for (int i = 0; i < 256; ++i) EXPECT_NE(mapColour(i / 255.0, MapKind::Magma, magmaLegend), kClipMagma);
  for (int i = -100; i <= 100; ++i) {
    const auto c = mapColour(i / 50.0, MapKind::Diverging, div);
    EXPECT_NE(c, kClipDivergingHigh);
    EXPECT_NE(c, kClipDivergingLow);
  }
  // The legend strip holds a swatch of each clip colour.
  const Rgb8Image img =
      renderErrorMap(std::vector<double>(4, 0.0), 2, 2, std::vector<uint8_t>(4, 1), MapKind::Diverging, div);
  int high = 0, low = 0;
  for (size_t i = 0; i + 2 < img.rgb.size(); i += 3) {
    const std::array<uint8_t, 3> c = {img.rgb[i], img.rgb[i + 1], img.rgb[i + 2]};
    high += c == kClipDivergingHigh;
    low += c == kClipDivergingLow;
  }
  EXPECT_GT(high, 100);
  EXPECT_GT(low, 100);
}

TEST(Histogram, CountsValidValuesInEqualBins) {
  const std::vector<double> v = {0.0, 0.1, 0.26, 0.5, 0.99, 1.0, 7.0, NAN, 0.3};
  const std::vector<uint8_t> valid = {1, 1, 1, 1, 1, 1, 1, 1, 0};
  const Histogram h = histogram(v, valid, 0.0, 1.0, 4);
  EXPECT_EQ(h.counts, (std::vector<int64_t>{2, 1, 1, 2}));  // 7 is outside, NaN and the invalid 0.3 skipped
  const std::string svg = svgHistogram(h, "t", "x", {{0.5, "median"}});
  EXPECT_EQ(svg.rfind("<svg", 0), 0u);
  EXPECT_EQ(std::count(svg.begin(), svg.end(), '\n'), 0);
  EXPECT_NE(svg.find(">median 0.5<"), std::string::npos);  // the marker's label with its value, in the legend box
  // Two markers a pixel apart: their labels are legend rows one line apart, not piled on each other at the lines.
  const std::string two = svgHistogram(h, "t", "x", {{0.001, "p50"}, {0.002, "p99"}});
  auto labelY = [&](const std::string& label) {
    const size_t at = two.find(">" + label + "<");
    EXPECT_NE(at, std::string::npos) << label;
    const size_t y = two.rfind(" y=\"", at);
    return std::stod(two.substr(y + 4));
  };
  EXPECT_GE(std::fabs(labelY("p99 0.002") - labelY("p50 0.001")), 11.0);
}
