// The report pages: error maps on a robust range (--map-range), and the viewer of report.html and of the sweep
// summary driven in headless Chromium through the page's own self-test (#selftest=X,Y): zoom and pan keep every
// view on the same pixels (checked against the PNG files' colours), the readout equals the EXR's values, no
// console error, nothing wider than a 1280-pixel window.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include <nlohmann/json.hpp>

#include "common/analysis/colormap.h"
#include "common/analysis/error_maps.h"
#include "common/analysis/metrics.h"
#include "common/core/color.h"
#include "common/core/image.h"
#include "tests/support.h"

using namespace rsmref;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::string kChromium = "/usr/bin/chromium";

std::string q(const std::string& s) { return test::shellQuote(s); }

// A W × H grey pair (E_ind.R = G = B): the reference a ramp with a value unique to each pixel, the test the
// reference plus an error e(x, y) = 0.001 · (x + 1) that grows to the right, and one outlier pixel with error 5.
struct Pair {
  Image test, ref;
  int outlierX, outlierY;
};

double rampValue(int x, int y, int W) { return 0.5 + 0.001 * (y * W + x); }

Pair makePair(int W, int H) {
  Pair p{Image(W, H, {"E_ind.R", "E_ind.G", "E_ind.B"}), Image(W, H, {"E_ind.R", "E_ind.G", "E_ind.B"}), W - 2, 1};
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const double r = rampValue(x, y, W);
      const double e = x == p.outlierX && y == p.outlierY ? 5.0 : 0.001 * (x + 1);
      for (int c = 0; c < 3; ++c) {
        p.ref.at(x, y, c) = static_cast<float>(r);
        p.test.at(x, y, c) = static_cast<float>(r + e);
      }
    }
  return p;
}

// The per-pixel absolute error of the pair as the maps define it (luminance weights summing to 1 on a grey
// pair: the channel difference itself), from the float values written.
std::vector<double> absErrors(const Pair& p) {
  std::vector<double> e;
  for (int y = 0; y < p.ref.height; ++y)
    for (int x = 0; x < p.ref.width; ++x) {
      double s = 0;
      const double w[3] = {0.2126, 0.7152, 0.0722};
      for (int c = 0; c < 3; ++c) s += w[c] * std::fabs(double(p.test.at(x, y, c)) - double(p.ref.at(x, y, c)));
      e.push_back(s);
    }
  return e;
}

// The 8-bit colour of pixel (x, y) of a PNG.
std::array<int, 3> pngColour(const Image& png, int x, int y) {
  std::array<int, 3> c{};
  for (int k = 0; k < 3; ++k) c[k] = static_cast<int>(std::lround(png.at(x, y, k) * 255.0));
  return c;
}

std::array<int, 3> bytes(const std::array<float, 3>& c) {
  return {int(std::lround(c[0] * 255.0)), int(std::lround(c[1] * 255.0)), int(std::lround(c[2] * 255.0))};
}

std::string writePair(const std::string& dir, const Pair& p) {
  writeExr(dir + "/test.exr", p.test);
  writeExr(dir + "/ref.exr", p.ref);
  return q(dir + "/test.exr") + " " + q(dir + "/ref.exr");
}

// Runs headless Chromium on a page (with a fragment) and returns the self-test's JSON, or fails.
json runSelfTest(const std::string& dir, const std::string& page, const std::string& fragment,
                 std::string& stderrText) {
  const auto r = test::runCommand("timeout 120 " + kChromium +
                                  " --headless=new --no-sandbox --disable-gpu --disable-dev-shm-usage --no-first-run"
                                  " --user-data-dir=" +
                                  q(dir + "/profile") +
                                  " --window-size=1280,900 --enable-logging=stderr --v=0"
                                  " --virtual-time-budget=10000 --dump-dom " +
                                  q("file://" + page + fragment));
  stderrText = r.err;
  EXPECT_EQ(r.exitCode, 0) << r.err;
  const std::string open = "<pre id=\"selftest-result\">";
  const size_t at = r.out.find(open);
  if (at == std::string::npos) {
    ADD_FAILURE() << "the page's self-test wrote no result; stderr: " << r.err;
    return json();
  }
  const size_t end = r.out.find("</pre>", at);
  std::string text = r.out.substr(at + open.size(), end - at - open.size()), plain;
  for (size_t i = 0; i < text.size(); ++i) {  // the text node's escapes
    if (text.compare(i, 4, "&lt;") == 0)
      plain += '<', i += 3;
    else if (text.compare(i, 4, "&gt;") == 0)
      plain += '>', i += 3;
    else if (text.compare(i, 5, "&amp;") == 0)
      plain += '&', i += 4;
    else if (text.compare(i, 6, "&nbsp;") == 0)
      plain += ' ', i += 5;
    else
      plain += text[i];
  }
  return json::parse(plain);
}

// Console messages Chromium logged for the page (its --enable-logging lines "...:CONSOLE(n)] ...").
std::vector<std::string> consoleLines(const std::string& err) {
  std::vector<std::string> lines;
  size_t start = 0;
  while (start < err.size()) {
    const size_t end = std::min(err.find('\n', start), err.size());
    const std::string line = err.substr(start, end - start);
    if (line.find(":CONSOLE(") != std::string::npos) lines.push_back(line);
    start = end + 1;
  }
  return lines;
}

// Every sample of every view in a snapshot shows the colour of that view's PNG at the sample's pixel (samples on
// a pixel edge, where nearest-neighbour sampling may take either side, are skipped), and all views agree on the
// pixel at each offset. Returns the pixel every view shows at sample k.
void expectViewsInStep(const json& snapshot, const std::map<std::string, Image>& pngs, int mag, const char* step) {
  ASSERT_TRUE(snapshot.is_array()) << step;
  ASSERT_GE(snapshot.size(), 1u);
  const size_t samples = snapshot[0]["samples"].size();
  int checked = 0;
  for (const auto& view : snapshot) {
    EXPECT_EQ(view["zoom"], snapshot[0]["zoom"]) << step << " " << view["view"];
    EXPECT_EQ(view["cx"], snapshot[0]["cx"]) << step << " " << view["view"];
    ASSERT_EQ(view["samples"].size(), samples);
    const auto it = pngs.find(view["view"].get<std::string>());
    ASSERT_NE(it, pngs.end()) << view["view"];
    for (size_t k = 0; k < samples; ++k) {
      const json& s = view["samples"][k];
      EXPECT_EQ(s["x"], snapshot[0]["samples"][k]["x"]) << step;
      EXPECT_EQ(s["y"], snapshot[0]["samples"][k]["y"]) << step;
      const double fx = s["fx"].get<double>(), fy = s["fy"].get<double>();
      const int x = s["x"].get<int>(), y = s["y"].get<int>();
      // Within 1.5 CSS pixels of a pixel edge lie the grid lines and the cursor's outline.
      const double z = view["zoom"].get<double>();
      const auto near = [&](double f) { return std::fabs(f - std::round(f)) * z < 1.5; };
      if (near(fx) || near(fy) || x < 0 || y < 0 || x * mag >= it->second.width) continue;
      const auto want = pngColour(it->second, x * mag + mag / 2, y * mag + mag / 2);
      const std::array<int, 3> got = {s["rgb"][0].get<int>(), s["rgb"][1].get<int>(), s["rgb"][2].get<int>()};
      EXPECT_EQ(got, want) << step << ": view " << view["view"] << " at pixel (" << x << ", " << y << ")";
      ++checked;
    }
  }
  EXPECT_GT(checked, 0) << step;
}

}  // namespace

// The default range is the 99th percentile of the valid pixels' |error|: the legend's top, report.json's
// maps.*.range, and the colours follow it, the one outlier is drawn in the clip colour; --map-range max and a
// fixed value change it, and bad values are refused.
TEST(CliReport, ErrorMapsOnTheNinetyNinthPercentileWithClippedPixelsMarked) {
  const std::string dir = test::makeTempDir("cli-report");
  const int W = 40, H = 30;
  const Pair p = makePair(W, H);
  const std::string inputs = writePair(dir, p);
  const std::string bin = test::rsmrefBinary() + " compare " + inputs;
  auto r = test::runCommand(bin + " -o " + q(dir + "/p99") + " --flip off");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::vector<double> e = absErrors(p);
  const double p99 = analysis::percentile(e, 99.0);
  const int64_t above = std::count_if(e.begin(), e.end(), [&](double v) { return v > p99; });
  auto j = json::parse(test::readFileBytes(dir + "/p99/report.json"));
  const json range = j["maps"]["error_abs.png"]["range"];
  EXPECT_NEAR(range["top"].get<double>(), p99, 1e-12);
  EXPECT_NEAR(range["max"].get<double>(), 5.0, 1e-5);
  EXPECT_EQ(range["how"], "p99");
  EXPECT_EQ(range["clippedPixels"].get<int64_t>(), above);
  EXPECT_GE(above, 1);  // the outlier at least
  EXPECT_NEAR(range["clippedFraction"].get<double>(), double(above) / (W * H), 1e-12);
  EXPECT_EQ(j["parameters"]["mapRange"], "p99");

  // The picture: magnified by 256 / 40 = 6; a pixel of error v is magma(v / p99), the outlier the clip colour.
  const int mag = j["maps"]["error_abs.png"]["magnification"].get<int>();
  ASSERT_EQ(mag, 6);
  const Image png = readAnyImage(dir + "/p99/error_abs.png");
  EXPECT_EQ(pngColour(png, p.outlierX * mag + 1, p.outlierY * mag + 1),
            (std::array<int, 3>{analysis::kClipMagma[0], analysis::kClipMagma[1], analysis::kClipMagma[2]}));
  for (const int x : {0, 10, 25}) {
    const double v = e[5 * W + x];
    ASSERT_LE(v, p99);
    EXPECT_EQ(pngColour(png, x * mag + 2, 5 * mag + 2), bytes(analysis::magma(v / p99))) << x;
  }
  // Under the old 0 .. max range the same pixels were all but black: what the default avoids.
  EXPECT_LT(e[5 * W + 25] / 5.0, 0.01);

  r = test::runCommand(bin + " -o " + q(dir + "/max") + " --flip off --map-range max");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  j = json::parse(test::readFileBytes(dir + "/max/report.json"));
  EXPECT_NEAR(j["maps"]["error_abs.png"]["range"]["top"].get<double>(), 5.0, 1e-5);
  EXPECT_EQ(j["maps"]["error_abs.png"]["range"]["clippedPixels"].get<int>(), 0);
  EXPECT_EQ(j["maps"]["diff_signed.png"]["range"]["clippedPixels"].get<int>(), 0);

  r = test::runCommand(bin + " -o " + q(dir + "/fixed") + " --flip off --map-range 0.02");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  j = json::parse(test::readFileBytes(dir + "/fixed/report.json"));
  EXPECT_EQ(j["maps"]["error_abs.png"]["range"]["top"].get<double>(), 0.02);
  EXPECT_EQ(j["maps"]["error_abs.png"]["range"]["clippedPixels"].get<int64_t>(),
            std::count_if(e.begin(), e.end(), [](double v) { return v > 0.02; }));
  EXPECT_EQ(j["maps"]["error_rel.png"]["range"]["how"], "p99");  // a value in W/m² does not apply to a ratio

  for (const char* bad : {"p100", "p0", "abc", "-1", "0", "pp9"}) {  // (an empty value: the CLI's own rule)
    r = test::runCommand(bin + " -o " + q(dir + "/bad") + " --flip off --map-range " + q(bad));
    EXPECT_EQ(r.exitCode, 1) << bad;
    EXPECT_NE(r.err.find("--map-range must be"), std::string::npos) << bad << ": " << r.err;
  }
  EXPECT_FALSE(fs::exists(dir + "/bad/report.json"));
}

// report.html in headless Chromium: the self-test zooms (click), pans (drag) and hovers through the page's
// handlers; every view shows the same pixel at the same place, with the colour of its own PNG; the readout of
// pixel (13, 7) equals the EXR values; the page logs no console error and nothing overflows 1280 pixels.
TEST(CliReport, ViewerZoomPanAndReadoutInHeadlessChromium) {
  if (!fs::exists(kChromium))
    GTEST_SKIP() << kChromium << " is absent (Debian package 'chromium'; scripts/test installs it when apt can): "
                 << "skipping the headless checks of report.html";
  const std::string dir = test::makeTempDir("cli-report");
  const int W = 64, H = 48, X = 13, Y = 7;
  const Pair p = makePair(W, H);
  auto r = test::runCommand(test::rsmrefBinary() + " compare " + writePair(dir, p) + " -o " + q(dir + "/out"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::string err;
  const json st =
      runSelfTest(dir, dir + "/out/report.html", "#selftest=" + std::to_string(X) + "," + std::to_string(Y), err);
  ASSERT_TRUE(st.is_object());
  EXPECT_TRUE(st["errors"].empty()) << st["errors"];
  EXPECT_TRUE(consoleLines(err).empty()) << consoleLines(err)[0];
  EXPECT_EQ(st["views"], 6);
  const int mag = st["base"].get<int>();
  EXPECT_EQ(mag, 4);  // 256 / 64
  std::map<std::string, Image> pngs;
  for (const char* name :
       {"test.png", "reference.png", "diff_signed.png", "error_abs.png", "error_rel.png", "flip.png"})
    pngs[name] = readAnyImage(dir + "/out/" + name);

  // Zoom: one click doubles the zoom of every view and keeps the clicked pixel under the cursor.
  const json& zoom = st["zoom"];
  expectViewsInStep(zoom["after"], pngs, mag, "after the click");
  // (Events carry whole client pixels: the click lands on (X, Y) or a neighbour at 4 CSS pixels per pixel.)
  const json clicked = zoom["clickedPixel"];
  EXPECT_LE(std::abs(clicked[0].get<int>() - X), 1);
  EXPECT_LE(std::abs(clicked[1].get<int>() - Y), 1);
  for (const auto& view : zoom["after"]) {
    EXPECT_EQ(view["zoom"].get<double>(), 2 * zoom["before"].get<double>());
    EXPECT_EQ(view["samples"][0]["x"], clicked[0]) << view["view"];
    EXPECT_EQ(view["samples"][0]["y"], clicked[1]) << view["view"];
  }
  // Pan: three more zoom steps (to the pixel grid), then a drag by (30, 20) CSS pixels: the pixel follows the
  // cursor in every view.
  const json& pan = st["pan"];
  EXPECT_EQ(pan["zoom"].get<double>(), 16 * zoom["before"].get<double>());
  expectViewsInStep(pan["after"], pngs, mag, "after the drag");
  EXPECT_EQ(pan["startPixel"][0], X);
  EXPECT_EQ(pan["startPixel"][1], Y);
  for (const auto& view : pan["after"]) {
    EXPECT_EQ(view["samples"][0]["x"], X) << view["view"];
    EXPECT_EQ(view["samples"][0]["y"], Y) << view["view"];
  }
  // Readout: the pixel, and each value equal to the EXR's (the planes are float32, as the file).
  const json& ro = st["readout"];
  EXPECT_EQ(ro["x"], X);
  EXPECT_EQ(ro["y"], Y);
  std::map<std::string, double> exact;
  for (const auto& v : ro["values"]) exact[v["label"].get<std::string>()] = std::stod(v["exact"].get<std::string>());
  const Image test = readAnyImage(dir + "/test.exr"), ref = readAnyImage(dir + "/ref.exr");
  for (const char* c : {"E_ind.R", "E_ind.G", "E_ind.B"}) {
    ASSERT_TRUE(exact.count(std::string("test ") + c)) << c;
    EXPECT_EQ(exact["test " + std::string(c)], double(test.at(X, Y, test.requireChannel(c)))) << c;
    EXPECT_EQ(exact["reference " + std::string(c)], double(ref.at(X, Y, ref.requireChannel(c)))) << c;
  }
  EXPECT_NEAR(exact["|error| (lum.)"], absErrors(p)[Y * W + X], 1e-7);
  EXPECT_NEAR(exact["signed difference (lum.)"], absErrors(p)[Y * W + X], 1e-7);  // the test is brighter
  EXPECT_EQ(exact["valid"], 1.0);
  ASSERT_TRUE(exact.count("FLIP"));
  EXPECT_GE(exact["FLIP"], 0.0);
  // Layout at 1280 pixels.
  EXPECT_TRUE(st["overflow"]["elements"].empty()) << st["overflow"]["elements"];
  EXPECT_LE(st["overflow"]["scrollWidth"].get<int>(), st["overflow"]["clientWidth"].get<int>());
}

// The summary page of a sweep: one page (no iframe), the table with the best RMSE marked on the run whose RMSE is
// lowest, every run's maps in the viewer, links to each run's full report; in Chromium the grid zooms and pans in
// step, logs no error and fits 1280 pixels.
TEST(CliReport, SweepSummaryIsOnePageWithAGridAtOneScale) {
  const std::string dir = test::makeTempDir("cli-report");
  const std::string bin = test::rsmrefBinary(), size = " --resolution 32x32 --rsm-size 32";
  auto r = test::runCommand(bin + " reference" + size + " -q -o " + q(dir + "/ref.exr"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::runCommand(bin + " sweep --reference " + q(dir + "/ref.exr") + " --param slots=1,5 --param paths=4" +
                       " --estimate-args " + q(size) + " -o " + q(dir + "/sweep"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string html = test::readFileBytes(dir + "/sweep/sweep.html");
  EXPECT_EQ(html.find("<iframe"), std::string::npos);
  const auto sj = json::parse(test::readFileBytes(dir + "/sweep/sweep.json"));
  const int best =
      sj["runs"][0]["metrics"]["rmse"].get<double>() <= sj["runs"][1]["metrics"]["rmse"].get<double>() ? 0 : 1;
  for (int i = 0; i < 2; ++i) {
    const std::string rep = "runs/run_000" + std::to_string(i) + "/report.html";
    EXPECT_TRUE(fs::exists(dir + "/sweep/" + rep)) << rep;
    EXPECT_NE(html.find("href=\"" + rep + "\""), std::string::npos) << rep;
    const auto rj = json::parse(test::readFileBytes(dir + "/sweep/runs/run_000" + std::to_string(i) + "/report.json"));
    EXPECT_EQ(rj["metrics"]["rmse"], sj["runs"][i]["metrics"]["rmse"]);
  }
  // The first data row's RMSE cell carries the mark exactly when it is the best.
  const size_t row = html.find("<tr><th><a href=\"runs/run_000" + std::to_string(best));
  ASSERT_NE(row, std::string::npos);
  auto firstCell = [&](size_t from) {
    const size_t cell = html.find("<td", from);
    return html.substr(cell, html.find('>', cell) - cell);
  };
  EXPECT_EQ(firstCell(row), "<td class=\"n best\" title=\"best\"");
  EXPECT_EQ(firstCell(html.find("<tr><th><a href=\"runs/run_000" + std::to_string(1 - best))), "<td class=\"n\"");

  if (!fs::exists(kChromium))
    GTEST_SKIP() << kChromium << " is absent (Debian package 'chromium'): skipping the headless check of sweep.html";
  std::string err;
  const json st = runSelfTest(dir, dir + "/sweep/sweep.html", "#selftest=20,9", err);
  ASSERT_TRUE(st.is_object());
  EXPECT_TRUE(st["errors"].empty()) << st["errors"];
  EXPECT_TRUE(consoleLines(err).empty()) << consoleLines(err)[0];
  EXPECT_EQ(st["views"], 8);  // two runs × (test, signed, absolute, FLIP)
  EXPECT_EQ(st["zoom"]["after"][0]["samples"][0]["x"], st["zoom"]["clickedPixel"][0]);
  for (const auto& view : st["pan"]["after"]) EXPECT_EQ(view["samples"][0]["x"], 20) << view["view"];
  EXPECT_EQ(st["readout"]["x"], 20);
  EXPECT_EQ(st["readout"]["values"].size(), 4u);  // |error| and FLIP of each run
  EXPECT_TRUE(st["overflow"]["elements"].empty()) << st["overflow"]["elements"];
}

// report.html's exposure slider and layer picker, in headless Chromium through the page's self-test: at EV +1 the
// test view shows sRGB(clamp(v · scale · 2)) of the test's compared layer, where scale puts the reference's 99th
// percentile luminance at white; on the picker's last layer (E_dir, a layer both files share but not compared) it
// shows that layer's values (stored as half floats: within one byte); a channel only the test has is no layer.
// The summary table has the metrics with their units and keeps every key of report.json in a folded table.
TEST(CliReport, ExposureSliderAndLayerPickerInHeadlessChromium) {
  const std::string dir = test::makeTempDir("cli-report");
  const int W = 48, H = 32;
  const std::vector<std::string> chans = {"E_ind.R", "E_ind.G", "E_ind.B", "E_dir.R", "E_dir.G", "E_dir.B"};
  Image t(W, H, chans), ref(W, H, chans);
  t.addChannel("only_test", 1.0f);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) {
        ref.at(x, y, c) = float(0.2 + 0.01 * x + 0.1 * c);
        t.at(x, y, c) = ref.at(x, y, c) * 1.1f;
        ref.at(x, y, 3 + c) = float(2.0 + 0.05 * y);
        t.at(x, y, 3 + c) = float(1.0 + 0.07 * (x + y) + 0.2 * c);
      }
  writeExr(dir + "/test.exr", t);
  writeExr(dir + "/ref.exr", ref);
  auto r = test::runCommand(test::rsmrefBinary() + " compare " + q(dir + "/test.exr") + " " + q(dir + "/ref.exr") +
                            " --channels E_ind -o " + q(dir + "/out"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string html = test::readFileBytes(dir + "/out/report.html");
  const size_t summary = html.find("<table id=\"summary-metrics\">");
  ASSERT_NE(summary, std::string::npos);
  EXPECT_NE(html.find("<td>RMSE</td><td class=\"n\">", summary), std::string::npos);
  EXPECT_NE(html.find("W/m²", summary), std::string::npos);  // the unit of E_ind
  EXPECT_NE(html.find("<details id=\"all-metrics\">"), std::string::npos);
  EXPECT_NE(html.find("<td>ssimDynamicRange</td>"), std::string::npos);  // the full list, folded
  EXPECT_EQ(html.find("only_test</option>"), std::string::npos);

  if (!fs::exists(kChromium)) GTEST_SKIP() << kChromium << " is absent: skipping the headless exposure checks";
  std::string err;
  const json st = runSelfTest(dir, dir + "/out/report.html", "#selftest=10,5", err);
  ASSERT_TRUE(st.is_object());
  EXPECT_TRUE(st["errors"].empty()) << st["errors"];
  EXPECT_TRUE(consoleLines(err).empty()) << consoleLines(err)[0];
  const json& d = st["display"];
  ASSERT_TRUE(d.is_object()) << st.dump();
  EXPECT_EQ(d["layers"], json::array({"E_ind", "E_dir"}));
  EXPECT_EQ(d["ev"], 1);
  // The scale: 1 / the 99th percentile of the reference's luminance (all pixels valid).
  std::vector<double> lum;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      lum.push_back(0.2126 * ref.at(x, y, 0) + 0.7152 * ref.at(x, y, 1) + 0.0722 * ref.at(x, y, 2));
  const double scale = 1.0 / analysis::percentile(lum, 99.0);
  EXPECT_NEAR(d["scale"].get<double>(), scale, 1e-9 * scale);
  const auto expectShows = [&](const json& shown, int firstChannel, int tolerance, const char* what) {
    ASSERT_EQ(shown["samples"].size(), 3u) << what;
    for (const json& s : shown["samples"]) {
      const int x = s["x"].get<int>(), y = s["y"].get<int>();
      for (int c = 0; c < 3; ++c) {
        const double v = t.at(x, y, firstChannel + c) * scale * 2.0;
        const int want = int(std::lround(255 * linearToSrgb(v)));
        EXPECT_NEAR(s["rgb"][c].get<int>(), want, tolerance) << what << " pixel (" << x << ", " << y << ") " << c;
      }
    }
  };
  expectShows(d["evShown"], 0, 1, "EV +1, E_ind");
  expectShows(d["layerShown"], 3, 1, "EV +1, E_dir");
  EXPECT_NE(d["evText"].get<std::string>().find("EV +1"), std::string::npos) << d["evText"];
  // The readout's layer row: the test's E_dir at the hovered pixel (10, 5), three values (half floats).
  const std::string row = d["readoutLayer"].get<std::string>();
  EXPECT_NE(row.find(", "), std::string::npos) << row;
  EXPECT_NEAR(std::stod(row), t.at(10, 5, 3), 1e-3 * t.at(10, 5, 3)) << row;
  EXPECT_TRUE(st["overflow"]["elements"].empty()) << st["overflow"]["elements"];
}
