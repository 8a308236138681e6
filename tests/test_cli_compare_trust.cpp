// Comparisons that say when they cannot be trusted (issue 29), on real outputs of rsmref and on captures another
// tool (oiiotool) wrote: inputs of another scene, light set, camera, kernel or quantity are named (and refused
// with --strict); --scale auto fits K by the ratio of sums and names the common factor; a mirrored capture is
// diagnosed with the option to use; the leak measures follow --channels; the error split with the estimator's
// window adds up and matches an independent computation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>

#include <nlohmann/json.hpp>
#include <glm/gtc/constants.hpp>

#include "common/core/channels.h"
#include "common/core/image.h"
#include "tests/support.h"

using namespace rsmref;
using test::shellQuote;

namespace {

namespace fs = std::filesystem;

const std::string kSize = " --resolution 32x32 --rsm-size 32";

std::string cli(const std::string& args) { return test::rsmrefBinary() + " " + args; }

void run(const std::string& args) {
  const auto r = test::runCommand(cli(args));
  ASSERT_EQ(r.exitCode, 0) << args << "\n" << r.err;
}

nlohmann::json compareJson(const std::string& test, const std::string& ref, const std::string& out,
                           const std::string& extra = "") {
  const auto r = test::runCommand(cli("compare " + shellQuote(test) + " " + shellQuote(ref) + " -o " + shellQuote(out) +
                                      " --json-only --flip off" + extra));
  EXPECT_EQ(r.exitCode, 0) << r.err;
  return nlohmann::json::parse(test::readFileBytes(out + "/report.json"));
}

// The mismatch lines of a report ("what" → line).
std::map<std::string, std::string> mismatches(const nlohmann::json& report) {
  std::map<std::string, std::string> m;
  for (const auto& d : report["sameness"]["mismatches"]) m[d["what"].get<std::string>()] = d["line"].get<std::string>();
  return m;
}

bool haveOiiotool() { return std::system("oiiotool --help > /dev/null 2>&1") == 0; }

// A capture another tool wrote: oiiotool takes the channels of src, renames them R,G,B and applies ops.
void capture(const std::string& src, const std::string& channels, const std::string& ops, const std::string& out) {
  const std::string cmd = "oiiotool " + shellQuote(src) + " --ch " + channels + " --chnames R,G,B " + ops +
                          " --eraseattrib 'rsmref:.*' -o " + shellQuote(out);
  const auto r = test::runCommand(cmd);
  ASSERT_EQ(r.exitCode, 0) << cmd << "\n" << r.err;
}

const std::string kEind = "E_ind.R,E_ind.G,E_ind.B";

}  // namespace

// The same inputs give no mismatch; every other case is named with both values, and --strict refuses it (exit 3).
TEST(CliCompareTrust, SamenessNamesEveryMismatchAndStrictRefusesIt) {
  const std::string d = test::makeTempDir("cmp-trust");
  run("reference" + kSize + " -q -o " + d + "/ref.exr");
  run("estimate" + kSize + " -o " + d + "/est.exr");
  const auto same = compareJson(d + "/est.exr", d + "/ref.exr", d + "/same");
  EXPECT_TRUE(same["sameness"]["mismatches"].empty()) << same["sameness"].dump();
  EXPECT_TRUE(same["sameness"]["notes"].empty()) << same["sameness"].dump();

  // Another scene, another light, another camera, another kernel: one line each, naming both values.
  run("estimate " + test::dataDir() + "/leak-wall" + kSize + " -o " + d + "/scene.exr");
  run("estimate" + kSize + " --light-intensity 7 -o " + d + "/light.exr");
  run("estimate" + kSize + " --yfov 50 -o " + d + "/camera.exr");
  run("estimate" + kSize + " --kernel thesis -o " + d + "/kernel.exr");
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"scene", {"scene: ", "leak-wall", "cornell-box"}},
      {"light", {"lights: ", "1 light (spot 7", "1 light (spot "}},
      {"camera", {"camera: ", "yfov 50", "yfov "}},
      {"kernel", {"kernel: ", "thesis", "physical"}}};
  for (const auto& [name, needles] : cases) {
    const auto j = compareJson(d + "/" + name + ".exr", d + "/ref.exr", d + "/out-" + name);
    const auto m = mismatches(j);
    const std::string what = needles[0].substr(0, needles[0].size() - 2);
    ASSERT_TRUE(m.count(what)) << name << ": " << j["sameness"].dump();
    for (const auto& n : needles) EXPECT_NE(m.at(what).find(n), std::string::npos) << m.at(what);
    bool warned = false;
    for (const auto& w : j["warnings"]) warned = warned || w.get<std::string>() == m.at(what);
    EXPECT_TRUE(warned) << name;
    test::expectRefusal(cli("compare " + d + "/" + name + ".exr " + d + "/ref.exr -o " + d + "/strict-" + name +
                            " --strict --json-only"),
                        {"--strict", needles[0]});
    const auto r = test::runCommand(cli("compare " + d + "/" + name + ".exr " + d + "/ref.exr -o " + d + "/strict-" +
                                        name + " --strict --json-only"));
    EXPECT_EQ(r.exitCode, 3);
    EXPECT_FALSE(fs::exists(d + "/strict-" + name + "/report.json"));
  }
}

// The page shows the mismatches at its top and the error split (or why it is unavailable).
TEST(CliCompareTrust, ReportPageShowsWarningsAndTheSplit) {
  const std::string d = test::makeTempDir("cmp-trust");
  run("reference" + kSize + " -q -o " + d + "/ref.exr");
  run("estimate" + kSize + " --kernel thesis -o " + d + "/kernel.exr");
  run("compare " + d + "/kernel.exr " + d + "/ref.exr -o " + d + "/page");
  const std::string html = test::readFileBytes(d + "/page/report.html");
  const size_t warnings = html.find("id=\"warnings\""), viewer = html.find("Images and error maps");
  ASSERT_NE(warnings, std::string::npos);
  EXPECT_LT(warnings, viewer);  // above the pictures
  EXPECT_NE(html.find("kernel: ", warnings), std::string::npos);
  EXPECT_NE(html.find("id=\"error-split\">Unavailable: no reference over the estimator's window"), std::string::npos);
  run("reference" + kSize + " -q --window-of " + d + "/kernel.exr --kernel thesis -o " + d + "/win.exr");
  run("compare " + d + "/kernel.exr " + d + "/ref.exr --window " + d + "/win.exr -o " + d + "/page2");
  EXPECT_NE(test::readFileBytes(d + "/page2/report.html").find("<table id=\"error-split\">"), std::string::npos);
}

// A 2-light estimate against a 3-light reference; an L_ind file and a light's layer against E_ind; a capture
// without a header is compared as before, with a note.
TEST(CliCompareTrust, SamenessNamesLightSetsQuantitiesAndCaptures) {
  const std::string d = test::makeTempDir("cmp-trust");
  run("reference " + test::dataDir() + "/several-lights" + kSize + " --per-light-layers -q -o " + d + "/ref3.exr");
  run("estimate " + test::dataDir() + "/several-lights" + kSize + " --method rsm --light key --light fill -o " + d +
      "/est2.exr");
  auto m = mismatches(compareJson(d + "/est2.exr", d + "/ref3.exr", d + "/lights"));
  ASSERT_TRUE(m.count("lights"));
  EXPECT_NE(m["lights"].find("2 lights (key"), std::string::npos) << m["lights"];
  EXPECT_NE(m["lights"].find("3 lights (key"), std::string::npos) << m["lights"];
  EXPECT_NE(m["lights"].find("bulb"), std::string::npos) << m["lights"];

  // L_ind only (auto takes its one RGB layer) and light 0's layer, each with the estimate's header.
  run("estimate " + test::dataDir() + "/several-lights" + kSize + " --method rsm --per-light-layers -o " + d +
      "/est3.exr");
  const Image est = readExr(d + "/est3.exr");
  for (const std::string& base : {channels::kRadianceIndirect, channels::perLight(0, channels::kIndirect)}) {
    std::vector<std::string> names;
    for (const auto& c : channels::rgb(base)) names.push_back(c);
    names.push_back(channels::kMask);
    Image only(est.width, est.height, names);
    only.strings = est.strings;
    for (int y = 0; y < est.height; ++y)
      for (int x = 0; x < est.width; ++x)
        for (size_t c = 0; c < names.size(); ++c) only.at(x, y, c) = est.at(x, y, est.requireChannel(names[c]));
    writeExr(d + "/only.exr", only);
    const auto j = compareJson(d + "/only.exr", d + "/ref3.exr", d + "/quantity");
    m = mismatches(j);
    ASSERT_TRUE(m.count("quantity")) << base << ": " << j["sameness"].dump();
    EXPECT_NE(m["quantity"].find("of " + base), std::string::npos) << m["quantity"];
    EXPECT_NE(m["quantity"].find("ref3.exr of E_ind"), std::string::npos) << m["quantity"];
    EXPECT_EQ(mismatches(j).count("lights"), 0u);
  }
  if (!haveOiiotool()) GTEST_SKIP() << "oiiotool (Debian openimageio-tools) is absent: the capture case is skipped";
  capture(d + "/est3.exr", kEind, "", d + "/capture.exr");
  const auto j = compareJson(d + "/capture.exr", d + "/ref3.exr", d + "/capture");
  EXPECT_TRUE(j["sameness"]["mismatches"].empty());
  const std::string notes = j["sameness"]["notes"].dump();
  EXPECT_NE(notes.find("no rsmref header"), std::string::npos) << notes;
  EXPECT_NE(notes.find("taken as the reference's E_ind"), std::string::npos) << notes;
}

// Captures of the reference times 3, π and 1/π (written by oiiotool, no header): K = Σr/Σt within 1 % (exactly up
// to rounding here), 1/K and the least-squares K printed, the common factor named only where it is one.
TEST(CliCompareTrust, ScaleAutoFindsTheFactorAndNamesOnlyCommonOnes) {
  if (!haveOiiotool()) GTEST_SKIP() << "oiiotool (Debian openimageio-tools) is absent: it writes the captures";
  const std::string d = test::makeTempDir("cmp-trust");
  run("reference" + kSize + " -q -o " + d + "/ref.exr");
  const double pi = glm::pi<double>();
  struct Case {
    std::string mul;
    double k;
    std::string factor;  // "" = none within 2 %
  };
  for (const Case& c :
       {Case{"3", 1.0 / 3.0, ""}, Case{"3.14159265", 1.0 / pi, "1/pi"}, Case{"0.318309886", pi, "pi"}}) {
    capture(d + "/ref.exr", kEind + ",mask", "--mulc " + c.mul + "," + c.mul + "," + c.mul + ",1", d + "/cap.exr");
    // Without --scale: the energy ratio is named with the hint.
    const auto plain =
        test::runCommand(cli("compare " + d + "/cap.exr " + d + "/ref.exr -o " + d + "/plain --json-only --flip off"));
    ASSERT_EQ(plain.exitCode, 0) << plain.err;
    EXPECT_NE(plain.out.find("outside [0.8, 1.25]"), std::string::npos) << plain.out;
    EXPECT_NE(plain.out.find("try --scale auto"), std::string::npos) << plain.out;
    const auto r = test::runCommand(
        cli("compare " + d + "/cap.exr " + d + "/ref.exr -o " + d + "/fit --json-only --flip off --scale auto"));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const auto j = nlohmann::json::parse(test::readFileBytes(d + "/fit/report.json"));
    const double k = j["scale"]["k"].get<double>();
    EXPECT_NEAR(k / c.k, 1.0, 0.01) << c.mul;
    EXPECT_NEAR(j["scale"]["inverse"].get<double>() * c.k, 1.0, 0.01);
    EXPECT_NEAR(j["scale"]["leastSquares"].get<double>() / c.k, 1.0, 0.01);  // no noise: both agree
    const auto& f = j["scale"]["nearestCommonFactor"];
    EXPECT_EQ(f["within"].get<bool>(), !c.factor.empty()) << c.mul << " " << f.dump();
    if (!c.factor.empty()) {
      EXPECT_EQ(f["name"], c.factor);
    }
    if (c.factor.empty()) {  // ×3 is not ×π: the nearest, 1/π, is 4.5 % off and not suggested
      EXPECT_EQ(f["name"], "1/pi");
      EXPECT_GT(f["off"].get<double>(), 0.04);
    }
    EXPECT_LT(j["metrics"]["rmse"].get<double>(), 1e-3 * j["metrics"]["sumRef"].get<double>());
    EXPECT_NE(r.out.find("1/K"), std::string::npos);
  }
}

// On a noisy estimate made 3 times brighter, the least-squares K is pulled by the brightest pixels (0.318 in the
// issue: it read as 1/π); the ratio of sums stays at 1/(3 · the estimate's energy ratio).
TEST(CliCompareTrust, RatioOfSumsIsNotPulledByTheBrightestPixels) {
  if (!haveOiiotool()) GTEST_SKIP() << "oiiotool (Debian openimageio-tools) is absent: it writes the capture";
  const std::string d = test::makeTempDir("cmp-trust");
  run("reference" + kSize + " -q -o " + d + "/ref.exr");
  run("estimate" + kSize + " --rmax 1.42 -o " + d + "/est.exr");
  const auto base = compareJson(d + "/est.exr", d + "/ref.exr", d + "/base");
  const double energy = base["metrics"]["energyRatio"].get<double>();
  capture(d + "/est.exr", kEind + ",mask", "--mulc 3,3,3,1", d + "/cap.exr");
  const auto j = compareJson(d + "/cap.exr", d + "/ref.exr", d + "/fit", " --scale auto");
  EXPECT_NEAR(j["scale"]["k"].get<double>() * 3.0 * energy, 1.0, 1e-4);
  std::printf("estimate x3: energy ratio %.4f, K ratio of sums %.4f, least squares %.4f\n", energy,
              j["scale"]["k"].get<double>(), j["scale"]["leastSquares"].get<double>());
}

// A capture stored bottom-up is diagnosed with the option to use, and --flip-rows then matches it exactly.
TEST(CliCompareTrust, RowFlippedCaptureIsDiagnosed) {
  if (!haveOiiotool()) GTEST_SKIP() << "oiiotool (Debian openimageio-tools) is absent: it writes the capture";
  const std::string d = test::makeTempDir("cmp-trust");
  run("reference" + kSize + " -q -o " + d + "/ref.exr");
  run("estimate" + kSize + " --rmax 1.42 -o " + d + "/est.exr");
  capture(d + "/est.exr", kEind + ",mask", "--flip", d + "/flipped.exr");
  capture(d + "/est.exr", kEind + ",mask", "", d + "/upright.exr");
  const auto r = test::runCommand(cli("compare " + d + "/flipped.exr " + d + "/ref.exr -o " + d + "/f --json-only"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("mirrored top-bottom"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--flip-rows"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(test::readFileBytes(d + "/f/report.json"));
  EXPECT_EQ(j["orientation"]["suggestion"], "--flip-rows");
  const auto upright = compareJson(d + "/upright.exr", d + "/ref.exr", d + "/u");
  EXPECT_EQ(upright["orientation"]["suggestion"], "");
  const auto fixed = compareJson(d + "/flipped.exr", d + "/ref.exr", d + "/fixed", " --flip-rows");
  EXPECT_EQ(fixed["orientation"]["suggestion"], "");
  EXPECT_DOUBLE_EQ(fixed["metrics"]["rmse"].get<double>(), upright["metrics"]["rmse"].get<double>());
  EXPECT_DOUBLE_EQ(j["orientation"]["rmseFlipRows"].get<double>(), upright["metrics"]["rmse"].get<double>());
}

// The leak measures follow --channels: light 0's and light 1's layers give their own numbers (they once gave the
// summed channels' for both); a capture's R,G,B are measured as E_ind; L_ind says why it has none.
TEST(CliCompareTrust, LeakMeasuresFollowTheChannels) {
  const std::string d = test::makeTempDir("cmp-trust");
  run("reference " + test::dataDir() + "/several-lights" + kSize + " --per-light-layers -q -o " + d + "/ref.exr");
  run("estimate " + test::dataDir() + "/several-lights" + kSize + " --method rsm --rmax 1.42 --per-light-layers -o " +
      d + "/est.exr");
  const auto sum = compareJson(d + "/est.exr", d + "/ref.exr", d + "/sum");
  const auto l0 = compareJson(d + "/est.exr", d + "/ref.exr", d + "/l0", " --channels light0.E_ind");
  const auto l1 = compareJson(d + "/est.exr", d + "/ref.exr", d + "/l1", " --channels light1.E_ind");
  for (const auto* j : {&sum, &l0, &l1}) ASSERT_FALSE((*j)["leak"].contains("unavailable")) << (*j)["leak"].dump();
  EXPECT_EQ(l0["leak"]["channels"].get<std::string>().rfind("light0.E_ind, light0.E_ind_novis", 0), 0u);
  const double a = l0["leak"]["leakEnergy"].get<double>(), b = l1["leak"]["leakEnergy"].get<double>(),
               s = sum["leak"]["leakEnergy"].get<double>();
  std::printf("leak energy: sum %.6g, light0 %.6g, light1 %.6g; shadow pixels %d / %d / %d\n", s, a, b,
              sum["leak"]["shadowPixels"].get<int>(), l0["leak"]["shadowPixels"].get<int>(),
              l1["leak"]["shadowPixels"].get<int>());
  EXPECT_GT(std::fabs(a - b), 1e-3 * std::max(a, b));
  EXPECT_NE(l0["leak"]["shadowPixels"], l1["leak"]["shadowPixels"]);
  EXPECT_NE(l0["leak"]["leakFractionOfDarkening"], l1["leak"]["leakFractionOfDarkening"]);
  // The estimate (rsm: no visibility) has its own E_ind_novis: recovery of 0 for each light.
  EXPECT_NEAR(l1["leak"]["shadowRecovery"].get<double>(), 0.0, 1e-6);
  const auto lind = compareJson(d + "/est.exr", d + "/ref.exr", d + "/lind", " --channels L_ind");
  EXPECT_NE(lind["leak"]["unavailable"].get<std::string>().find("no without-visibility twin"), std::string::npos);
  if (!haveOiiotool()) GTEST_SKIP() << "oiiotool (Debian openimageio-tools) is absent: the capture case is skipped";
  capture(d + "/est.exr", kEind, "", d + "/capture.exr");
  const auto cap = compareJson(d + "/capture.exr", d + "/ref.exr", d + "/cap");
  ASSERT_FALSE(cap["leak"].contains("unavailable")) << cap["leak"].dump();
  EXPECT_DOUBLE_EQ(cap["leak"]["leakEnergy"].get<double>(), s);  // the same values as the estimate's E_ind
}

namespace {

// Σ over the pixels valid in every image and the three channels of base, in column-major order (another order
// than compare's row-major sums), in long double.
long double channelSum(const Image& img, const std::string& base, const std::vector<const Image*>& masks) {
  long double s = 0;
  const auto names = channels::rgb(base);
  for (int x = 0; x < img.width; ++x)
    for (int y = 0; y < img.height; ++y) {
      bool valid = true;
      for (const Image* m : masks) valid = valid && m->at(x, y, m->requireChannel(channels::kMask)) >= 0.5f;
      if (!valid) continue;
      for (const auto& n : names) s += img.at(x, y, img.requireChannel(n));
    }
  return s;
}

}  // namespace

// The bundled Cornell box at rmax 0.25 (the default) and 1.42: the reference over the estimator's window
// (`reference --window-of`), then compare's split. Truncation + sampling + visibility = total (sums, within
// rounding), each part equal to the same sums taken independently from the EXRs, and the window's sum without
// visibility equal to what a converged radial estimate of the same window gathers (another algorithm: Monte Carlo
// over the disc, not a texel loop).
TEST(CliCompareTrust, ErrorSplitWithTruncationAddsUpAndMatchesIndependentSums) {
  const std::string d = test::makeTempDir("cmp-trust");
  const std::string size = " --resolution 48x48 --rsm-size 48";
  run("reference" + size + " -q -o " + d + "/ref.exr");
  const Image ref = readExr(d + "/ref.exr");
  for (const std::string rmax : {"0.25", "1.42"}) {
    const std::string est = d + "/est-" + rmax + ".exr", win = d + "/win-" + rmax + ".exr";
    run("estimate" + size + " --rmax " + rmax + " -o " + est);
    run("reference" + size + " -q --window-of " + est + " -o " + win);
    const auto j = compareJson(est, d + "/ref.exr", d + "/split-" + rmax, " --window " + win);
    ASSERT_TRUE(j["errorSplit"].contains("total")) << j["errorSplit"].dump();
    const auto& s = j["errorSplit"];
    EXPECT_NEAR(s["windowRmax"].get<double>(), std::stod(rmax), 1e-6);
    const double total = s["total"]["sum"].get<double>(), truncation = s["truncation"]["sum"].get<double>(),
                 sampling = s["sampling"]["sum"].get<double>(), visibility = s["visibility"]["sum"].get<double>();
    const double sumRef = s["sumRef"].get<double>();
    EXPECT_NEAR(truncation + sampling + visibility, total, 1e-9 * sumRef);
    EXPECT_NEAR(s["total"]["mean"].get<double>(),
                s["truncation"]["mean"].get<double>() + s["sampling"]["mean"].get<double>() +
                    s["visibility"]["mean"].get<double>(),
                1e-12 * sumRef);
    EXPECT_LT(s["residual"].get<double>(), 1e-6);
    const double mse = std::pow(s["total"]["rmse"].get<double>(), 2),
                 parts = std::pow(s["truncation"]["rmse"].get<double>(), 2) +
                         std::pow(s["sampling"]["rmse"].get<double>(), 2) +
                         std::pow(s["visibility"]["rmse"].get<double>(), 2) + s["crossTerms"].get<double>();
    EXPECT_NEAR(parts, mse, 1e-9 * mse);
    // Independent: the four images' sums.
    const Image t = readExr(est), w = readExr(win);
    const std::vector<const Image*> masks = {&t, &ref};
    const long double st = channelSum(t, "E_ind", masks), stn = channelSum(t, "E_ind_novis", masks),
                      sr = channelSum(ref, "E_ind", masks), sw = channelSum(w, "E_ind_window", masks),
                      swn = channelSum(w, "E_ind_window_novis", masks);
    EXPECT_NEAR(sumRef, double(sr), 1e-6 * double(sr));
    EXPECT_NEAR(total, double(st - sr), 1e-6 * double(sr));
    EXPECT_NEAR(truncation, double(sw - sr), 1e-6 * double(sr));
    EXPECT_NEAR(sampling, double(stn - swn), 1e-6 * double(sr));
    EXPECT_NEAR(visibility, double((st - stn) - (sw - swn)), 1e-6 * double(sr));
    // The window holds part of the light: never more than the full reference, pixel by pixel.
    int above = 0;
    for (int y = 0; y < ref.height; ++y)
      for (int x = 0; x < ref.width; ++x)
        for (int c = 0; c < 3; ++c)
          above += w.at(x, y, w.requireChannel(channels::rgb("E_ind_window_novis")[c])) >
                   ref.at(x, y, ref.requireChannel(channels::rgb("E_ind_novis")[c])) * (1 + 1e-6f) + 1e-9f;
    EXPECT_EQ(above, 0);
    // A converged radial estimate of the same window, no visibility, at full resolution, no blur, against the
    // window gathered with the estimator's point kernel everywhere (--near-field 0: the reference's near-field
    // patches are exact polygon irradiance, which the estimator does not have; that difference is printed).
    const std::string radial = d + "/radial-" + rmax + ".exr", point = d + "/win-point-" + rmax + ".exr";
    run("estimate" + size + " --method radial --paths 64 --samples-per-path 64 --indirect-scale 1 --blur off --rmax " +
        rmax + " -o " + radial);
    run("reference" + size + " -q --near-field 0 --window-of " + est + " -o " + point);
    const Image rad = readExr(radial), wp = readExr(point);
    const long double srad = channelSum(rad, "E_ind", masks), srn = channelSum(ref, "E_ind_novis", masks),
                      swp = channelSum(wp, "E_ind_window_novis", masks);
    std::printf(
        "rmax %s: total %+.4f, truncation %+.4f, sampling %+.4f, visibility %+.4f of the reference's energy; "
        "converged radial / window (no visibility) %.4f, / window without near field %.5f, / full %.4f\n",
        rmax.c_str(), total / sumRef, truncation / sumRef, sampling / sumRef, visibility / sumRef, double(srad / swn),
        double(srad / swp), double(srad / srn));
    EXPECT_NEAR(double(srad / swp), 1.0, 0.003) << rmax;
    if (rmax == "0.25") {
      EXPECT_LT(truncation, 0.5 * total);  // most of the (negative) error is the window's truncation
      EXPECT_LT(double(srad / srn), 0.9);  // and the full reference is not what the estimator converges to
    }
  }
  // Without a window reference the split says why it is unavailable.
  const auto j = compareJson(d + "/est-0.25.exr", d + "/ref.exr", d + "/nosplit");
  EXPECT_NE(j["errorSplit"]["unavailable"].get<std::string>().find("--window-of"), std::string::npos);
  // A window of another r_max than the estimate's is named.
  const auto other = compareJson(d + "/est-0.25.exr", d + "/ref.exr", d + "/other", " --window " + d + "/win-1.42.exr");
  EXPECT_TRUE(mismatches(other).count("window")) << other["sameness"].dump();
}

// A window leaves many tiles with one partly filled packet of rays; Embree (Debian's, with its assertions) once
// aborted on the garbage in its unused lanes (the 128² Cornell box at the default rmax).
TEST(CliCompareTrust, WindowReferenceWithPartlyFilledPackets) {
  const std::string d = test::makeTempDir("cmp-trust");
  run("reference --resolution 128x128 --rsm-size 128 --window-rmax 0.25 -q -o " + d + "/win.exr");
  const Image w = readExr(d + "/win.exr");
  EXPECT_GE(w.channelIndex("E_ind_window.R"), 0);
  EXPECT_LT(w.channelIndex("E_ind.R"), 0);  // nothing in it passes for the full reference
}

// sweep checks every run against the reference as compare does: the warning in sweep.json, once on sweep.html
// with the runs it concerns, and --strict stops the sweep (exit 3).
TEST(CliCompareTrust, SweepNamesRunsOfOtherInputsAndStrictStopsIt) {
  const std::string d = test::makeTempDir("cmp-trust");
  run("reference " + test::dataDir() + "/leak-wall" + kSize + " -q -o " + d + "/ref.exr");
  const std::string sweep = "sweep --reference " + d + "/ref.exr --param method=rsm,mlb --estimate-args '" + kSize +
                            "' --flip off -o " + d + "/sweep";
  run(sweep);
  const auto j = nlohmann::json::parse(test::readFileBytes(d + "/sweep/sweep.json"));
  for (const auto& r : j["runs"]) {
    bool scene = false;
    for (const auto& w : r["warnings"]) scene = scene || w.get<std::string>().rfind("scene: ", 0) == 0;
    EXPECT_TRUE(scene) << r["warnings"].dump();
  }
  const std::string html = test::readFileBytes(d + "/sweep/sweep.html");
  EXPECT_NE(html.find("class=\"warnings\""), std::string::npos);
  EXPECT_NE(html.find("(2 of 2 runs)"), std::string::npos);
  const auto r = test::runCommand(cli(sweep + "-strict --strict"));
  EXPECT_EQ(r.exitCode, 3) << r.err;
  EXPECT_NE(r.err.find("scene: "), std::string::npos) << r.err;
}

// The window's options refuse what they cannot do, in one line each, before any rendering.
TEST(CliCompareTrust, WindowOptionsRefuseWhatTheyCannotDo) {
  const std::string d = test::makeTempDir("cmp-trust");
  run("reference" + kSize + " -q -o " + d + "/ref.exr");
  run("estimate" + kSize + " -o " + d + "/est.exr");
  test::expectRefusal(cli("reference" + kSize + " --window-of " + d + "/est.exr --window-rmax 0.3 -o " + d + "/w.exr"),
                      {"not both"});
  test::expectRefusal(cli("reference" + kSize + " --window-rmax 0.3 --tile 0/2 -o " + d + "/w.exr"), {"--tile"});
  test::expectRefusal(cli("reference" + kSize + " --window-of " + d + "/ref.exr -o " + d + "/w.exr"),
                      {"ref.exr", "no rmax", "--window-rmax"});
  test::expectRefusal(cli("reference" + kSize + " --window-of " + d + "/est.exr -o " + d + "/est.exr"), {"est.exr"});
  EXPECT_FALSE(fs::exists(d + "/w.exr"));
  // A window of another size than the reference is a mismatch (exit 3).
  run("reference --resolution 16x16 --rsm-size 32 -q --window-rmax 0.25 -o " + d + "/small.exr");
  const auto r = test::runCommand(
      cli("compare " + d + "/est.exr " + d + "/ref.exr --window " + d + "/small.exr -o " + d + "/c --json-only"));
  EXPECT_EQ(r.exitCode, 3) << r.err;
  EXPECT_NE(r.err.find("differ in size"), std::string::npos) << r.err;
}
