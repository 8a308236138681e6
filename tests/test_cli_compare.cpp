#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "common/core/channels.h"
#include "common/core/image.h"
#include "tests/support.h"

using namespace rsmref;
namespace fs = std::filesystem;

namespace {

// A W × H "reference" with E_ind (visibility), E_ind_novis and mask, and a "test" that leaks light into the
// reference's shadow (left half) and is otherwise equal.
struct Pair {
  Image test, ref;
};

Pair makePair(int W, int H) {
  Pair p;
  const std::vector<std::string> names = {"E_ind.R",       "E_ind.G",       "E_ind.B", "E_ind_novis.R",
                                          "E_ind_novis.G", "E_ind_novis.B", "mask"};
  p.ref = Image(W, H, names);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const float novis = 1.0f + 0.02f * x;
      const float vis = x < W / 2 ? 0.2f * novis : novis;  // left half in indirect shadow
      for (int c = 0; c < 3; ++c) {
        p.ref.at(x, y, c) = vis;
        p.ref.at(x, y, 3 + c) = novis;
      }
      p.ref.at(x, y, 6) = 1.0f;
    }
  p.test = p.ref;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W / 2; ++x)
      for (int c = 0; c < 3; ++c) p.test.at(x, y, c) += 0.1f;  // leaks 0.1 per channel into the shadow
  p.ref.strings[channels::kAttrParams] = R"({"kind":"reference","rsmSize":64})";
  p.test.strings[channels::kAttrParams] = R"({"kind":"test","paths":8})";
  return p;
}

std::string q(const std::string& s) { return "'" + s + "'"; }

}  // namespace

TEST(CliCompare, WritesReportWithTheMetricsAndMaps) {
  const std::string dir = test::makeTempDir("cli-compare");
  const int W = 32, H = 24;
  Pair p = makePair(W, H);
  writeExr(dir + "/test.exr", p.test);
  writeExr(dir + "/ref.exr", p.ref);
  const auto r = test::runCommand(test::rsmrefBinary() + " compare " + q(dir + "/test.exr") + " " +
                                  q(dir + "/ref.exr") + " -o " + q(dir + "/out"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("RMSE"), std::string::npos);
  const auto j = nlohmann::json::parse(test::readFileBytes(dir + "/out/report.json"));
  // Half the pixels differ by 0.1 in every channel: MAE = 0.05, MSE = 0.005.
  EXPECT_NEAR(j["metrics"]["mae"].get<double>(), 0.05, 1e-6);
  EXPECT_NEAR(j["metrics"]["mse"].get<double>(), 0.005, 1e-7);
  EXPECT_EQ(j["metrics"]["validPixels"].get<int>(), W * H);
  EXPECT_EQ(j["reference"]["params"]["rsmSize"].get<int>(), 64);
  EXPECT_EQ(j["test"]["params"]["paths"].get<int>(), 8);
  // Leak: 0.1 · 3 channels over the W/2 · H shadow pixels; the shadow darkening there is 0.8 · E_novis.
  double darkening = 0;
  for (int x = 0; x < W / 2; ++x) darkening += 3.0 * 0.8 * (1.0 + 0.02 * x) * H;
  EXPECT_NEAR(j["leak"]["leakEnergy"].get<double>(), 0.3 * (W / 2) * H, 1e-3);
  EXPECT_NEAR(j["leak"]["leakFractionOfDarkening"].get<double>(), 0.3 * (W / 2) * H / darkening, 1e-5);
  EXPECT_EQ(j["leak"]["shadowPixels"].get<int>(), (W / 2) * H);
  EXPECT_NEAR(j["leak"]["overOcclusionEnergy"].get<double>(), 0.0, 1e-9);
  // The test carries its own E_ind_novis (equal to the reference's): sampling error 0, shadow recovery
  // = Σ(t_novis − t) / Σ(r_novis − r) = 1 − leak / darkening.
  EXPECT_NEAR(j["leak"]["split"]["rmseSampling"].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(j["leak"]["shadowRecovery"].get<double>(), 1.0 - 0.3 * (W / 2) * H / darkening, 1e-5);
  EXPECT_GT(j["flip"]["mean"].get<double>(), 0.0);
  EXPECT_TRUE(j["metrics"]["ssim"].get<double>() < 1.0);
  for (const char* f :
       {"report.html", "test.png", "reference.png", "diff_signed.png", "error_abs.png", "error_rel.png", "flip.png"})
    EXPECT_TRUE(fs::exists(dir + "/out/" + f)) << f;
  const std::string html = test::readFileBytes(dir + "/out/report.html");
  EXPECT_NE(html.find("data:image/png;base64,iVBORw0KGgo"), std::string::npos);  // PNG signature
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);                         // nothing external
  EXPECT_NE(html.find("addEventListener('click'"), std::string::npos);           // the A/B toggle
}

TEST(CliCompare, JsonOnlyWritesNoPictures) {
  const std::string dir = test::makeTempDir("cli-compare");
  Pair p = makePair(8, 8);
  writeExr(dir + "/test.exr", p.test);
  writeExr(dir + "/ref.exr", p.ref);
  const auto r = test::runCommand(test::rsmrefBinary() + " compare " + q(dir + "/test.exr") + " " +
                                  q(dir + "/ref.exr") + " -o " + q(dir + "/out") + " --json-only --flip off");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir + "/out/report.json"));
  EXPECT_FALSE(fs::exists(dir + "/out/report.html"));
  EXPECT_FALSE(fs::exists(dir + "/out/flip.png"));
}

// --error-exr: the maps' fields in float, unclipped (a PNG's bar stops at p99), with the valid mask.
TEST(CliCompare, ErrorExrHoldsTheFieldsUnclipped) {
  const std::string dir = test::makeTempDir("cli-compare");
  const int W = 16, H = 12;
  Pair p = makePair(W, H);
  const int maskC = p.ref.requireChannel("mask");
  p.ref.at(W - 1, H - 1, maskC) = 0.0f;                           // one pixel not compared
  for (int c = 0; c < 3; ++c) p.test.at(W - 1, 0, c) += 1000.0f;  // an outlier far above any bar's top
  writeExr(dir + "/test.exr", p.test);
  writeExr(dir + "/ref.exr", p.ref);
  const std::string args = test::rsmrefBinary() + " compare " + q(dir + "/test.exr") + " " + q(dir + "/ref.exr") +
                           " -o " + q(dir + "/out") + " --error-exr";
  const auto r = test::runCommand(args);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const Image e = readExr(dir + "/out/errors.exr");
  ASSERT_EQ(e.width, W);
  ASSERT_EQ(e.height, H);
  const int s = e.requireChannel("error.signed"), a = e.requireChannel("error.abs"),
            rel = e.requireChannel("error.rel"), v = e.requireChannel("valid"), f = e.requireChannel("flip");
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      // The same difference d in R, G and B: luminance weights sum to 1, so signed = abs = d; the relative
      // error is sqrt(mean_c d² / (r² + 0.01)) (docs/compare.md's table).
      const double d = (x == W - 1 && y == 0) ? 1000.0 : x < W / 2 ? 0.1 : 0.0;
      const double refValue = p.ref.at(x, y, 0);
      EXPECT_NEAR(e.at(x, y, s), d, 1e-5 * (1 + d)) << x << "," << y;
      EXPECT_NEAR(e.at(x, y, a), d, 1e-5 * (1 + d)) << x << "," << y;
      EXPECT_NEAR(e.at(x, y, rel), std::sqrt(d * d / (refValue * refValue + 0.01)), 1e-5 * (1 + d));
      EXPECT_EQ(e.at(x, y, v), (x == W - 1 && y == H - 1) ? 0.0f : 1.0f);
      EXPECT_GE(e.at(x, y, f), 0.0f);
      EXPECT_LE(e.at(x, y, f), 1.0f);
    }
  EXPECT_GT(e.at(0, 0, f), 0.0f);  // FLIP sees the leak
  const auto about = nlohmann::json::parse(e.strings.at("rsmref:errorFields"));
  EXPECT_EQ(about["weights"], "luminance");
  EXPECT_EQ(about["reference"][0], "E_ind.R");
  EXPECT_EQ(about["scale"].get<double>(), 1.0);

  // Without maps there are no fields: the two flags are refused together, before anything is written.
  const auto both = test::runCommand(test::rsmrefBinary() + " compare " + q(dir + "/test.exr") + " " +
                                     q(dir + "/ref.exr") + " -o " + q(dir + "/out2") + " --error-exr --json-only");
  EXPECT_NE(both.exitCode, 0);
  EXPECT_NE(both.err.find("--json-only excludes --error-exr"), std::string::npos) << both.err;
  EXPECT_FALSE(fs::exists(dir + "/out2"));
}

// A test image with nothing valid in it (mask 0 everywhere, or NaN masks) once scored MAE 0, SSIM 1, FLIP 0 and
// exit 0: now it is an error naming both files, and no report is written.
TEST(CliCompare, NoValidPixelsIsAnErrorNotAPerfectScore) {
  const std::string dir = test::makeTempDir("cli-compare");
  Pair p = makePair(8, 8);
  writeExr(dir + "/ref.exr", p.ref);
  for (const float maskValue : {0.0f, std::nanf("")}) {
    Image blank = p.test;
    for (int y = 0; y < 8; ++y)
      for (int x = 0; x < 8; ++x) {
        blank.at(x, y, 6) = maskValue;
        for (int c = 0; c < 6; ++c) blank.at(x, y, c) = std::nanf("");
      }
    writeExr(dir + "/blank.exr", blank);
    const auto r = test::runCommand(test::rsmrefBinary() + " compare " + q(dir + "/blank.exr") + " " +
                                    q(dir + "/ref.exr") + " -o " + q(dir + "/out"));
    EXPECT_EQ(r.exitCode, 4) << r.err;
    EXPECT_NE(r.err.find("no pixel is valid"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("blank.exr"), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(dir + "/out/report.json"));
  }
}

TEST(CliCompare, MismatchesAndUnreadableInputsHaveTheirExitCodes) {
  const std::string dir = test::makeTempDir("cli-compare");
  Pair p = makePair(8, 8);
  writeExr(dir + "/ref.exr", p.ref);
  writeExr(dir + "/small.exr", makePair(8, 4).test);
  Image noE(8, 8, {"L_ind.R", "L_ind.G", "L_ind.B"});
  writeExr(dir + "/noE.exr", noE);
  const std::string bin = test::rsmrefBinary() + " compare ";

  auto r = test::runCommand(bin + q(dir + "/small.exr") + " " + q(dir + "/ref.exr") + " -o " + q(dir + "/o1"));
  EXPECT_EQ(r.exitCode, 3);
  EXPECT_NE(r.err.find("small.exr (8x4)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("ref.exr (8x8)"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;

  r = test::runCommand(bin + q(dir + "/noE.exr") + " " + q(dir + "/ref.exr") + " -o " + q(dir + "/o2") +
                       " --channels E_ind");
  EXPECT_EQ(r.exitCode, 3);
  EXPECT_NE(r.err.find("noE.exr has no channel 'E_ind.R'"), std::string::npos) << r.err;
  // With the default --channels auto each image gives its own RGB set, and the summary names both.
  r = test::runCommand(bin + q(dir + "/noE.exr") + " " + q(dir + "/ref.exr") + " -o " + q(dir + "/o2a") +
                       " --json-only --flip off");
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("channels E_ind.R,E_ind.G,E_ind.B (test: L_ind.R,L_ind.G,L_ind.B)"), std::string::npos) << r.out;

  r = test::runCommand(bin + q(dir + "/missing.exr") + " " + q(dir + "/ref.exr") + " -o " + q(dir + "/o3"));
  EXPECT_EQ(r.exitCode, 4);
  EXPECT_NE(r.err.find("missing.exr"), std::string::npos) << r.err;

  std::ofstream(dir + "/garbage.exr") << "not an image";
  r = test::runCommand(bin + q(dir + "/ref.exr") + " " + q(dir + "/garbage.exr") + " -o " + q(dir + "/o4"));
  EXPECT_EQ(r.exitCode, 4);
  EXPECT_NE(r.err.find("garbage.exr"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/o4/report.json"));
}

TEST(CliCompare, RefusesToWriteOverAnInput) {
  const std::string dir = test::makeTempDir("cli-compare");
  Pair p = makePair(8, 8);
  writeExr(dir + "/ref.exr", p.ref);
  fs::create_directories(dir + "/out");
  writeExr(dir + "/out/flip.png.exr", p.test);
  fs::rename(dir + "/out/flip.png.exr", dir + "/out/flip.png");  // an input named like an output
  const std::string before = test::readFileBytes(dir + "/out/flip.png");
  const auto r = test::runCommand(test::rsmrefBinary() + " compare " + q(dir + "/out/flip.png") + " " +
                                  q(dir + "/ref.exr") + " -o " + q(dir + "/out"));
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("refusing to overwrite an input"), std::string::npos) << r.err;
  EXPECT_EQ(test::readFileBytes(dir + "/out/flip.png"), before);
}

// Opens report.html in headless Chromium and checks that every embedded image decoded: the page records
// "data-images-loaded=N/M" on <body> at load.
TEST(CliCompare, ReportRendersInHeadlessChromium) {
  const std::string chromium = "/usr/bin/chromium";
  if (!fs::exists(chromium))
    GTEST_SKIP()
        << "/usr/bin/chromium is absent (Debian package 'chromium', ~150 MB; scripts/test installs it when apt can): "
           "skipping the headless rendering check of report.html";
  const std::string dir = test::makeTempDir("cli-compare");
  Pair p = makePair(16, 12);
  writeExr(dir + "/test.exr", p.test);
  writeExr(dir + "/ref.exr", p.ref);
  auto r = test::runCommand(test::rsmrefBinary() + " compare " + q(dir + "/test.exr") + " " + q(dir + "/ref.exr") +
                            " -o " + q(dir + "/out"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::runCommand("timeout 120 " + chromium +
                       " --headless --no-sandbox --disable-gpu --disable-dev-shm-usage --no-first-run"
                       " --user-data-dir=" +
                       q(dir + "/profile") + " --virtual-time-budget=5000 --dump-dom " +
                       q("file://" + dir + "/out/report.html"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string key = "data-images-loaded=\"";
  const size_t at = r.out.find(key);
  ASSERT_NE(at, std::string::npos) << "the page's load script did not run; stderr: " << r.err;
  const std::string value = r.out.substr(at + key.size(), r.out.find('"', at + key.size()) - at - key.size());
  const size_t slash = value.find('/');
  ASSERT_NE(slash, std::string::npos) << value;
  const int loaded = std::stoi(value.substr(0, slash)), total = std::stoi(value.substr(slash + 1));
  EXPECT_EQ(total, 6);  // the six pictures the viewer draws
  EXPECT_EQ(loaded, total);
}

// rsmref sweep over two slot counts on the bundled Cornell box at 32²: one CSV row per run, and each row's
// RMSE equals `rsmref compare` of that run's EXR against the same reference.
TEST(CliSweep, GridRunsAreComparedWithTheReference) {
  const std::string dir = test::makeTempDir("cli-sweep");
  const std::string bin = test::rsmrefBinary();
  const std::string size = " --resolution 32x32 --rsm-size 32";
  auto r = test::runCommand(bin + " reference" + size + " -q -o " + q(dir + "/ref.exr"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::runCommand(bin + " sweep --reference " + q(dir + "/ref.exr") + " --param slots=1,5 --param paths=4" +
                       " --estimate-args " + q(size) + " -o " + q(dir + "/sweep"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::istringstream csv(test::readFileBytes(dir + "/sweep/sweep.csv"));
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("run,slots,paths,seconds_sampling", 0), 0u) << header;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(csv, line)) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    rows.push_back(cells);
  }
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0][1], "1");
  EXPECT_EQ(rows[1][1], "5");
  const auto j = nlohmann::json::parse(test::readFileBytes(dir + "/sweep/sweep.json"));
  for (size_t i = 0; i < rows.size(); ++i) {
    const std::string exr = j["runs"][i]["file"].get<std::string>();
    const auto c = test::runCommand(bin + " compare " + q(exr) + " " + q(dir + "/ref.exr") + " -o " +
                                    q(dir + "/cmp" + std::to_string(i)) + " --json-only");
    ASSERT_EQ(c.exitCode, 0) << c.err;
    const auto rep = nlohmann::json::parse(test::readFileBytes(dir + "/cmp" + std::to_string(i) + "/report.json"));
    EXPECT_NEAR(j["runs"][i]["metrics"]["rmse"].get<double>(), rep["metrics"]["rmse"].get<double>(), 1e-12);
    EXPECT_EQ(j["runs"][i]["params"]["slots"].get<std::string>(), rows[i][1]);
  }
  const std::string html = test::readFileBytes(dir + "/sweep/sweep.html");
  EXPECT_GE(std::count(html.begin(), html.end(), '<'), 10);
  EXPECT_NE(html.find("<svg"), std::string::npos);

  r = test::runCommand(bin + " sweep --reference " + q(dir + "/ref.exr") + " --param colour=1,2 -o " + q(dir + "/bad"));
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("not a sweepable parameter"), std::string::npos) << r.err;
}

// Issue 17 item 9: a file named in --estimate-args (a setup file) that lies where the sweep writes its own
// tables or logs is an input: refused before anything runs, and left as it was.
TEST(CliSweep, FilesNamedInEstimateArgsAreNeverOverwritten) {
  const std::string dir = test::makeTempDir("cli-sweep-inputs");
  std::filesystem::create_directories(dir + "/out/runs");
  const std::string setupText = "{\"camera\": {\"resolution\": [8, 8]}}\n";
  for (const char* name : {"/out/sweep.json", "/out/runs/run_0001.log"}) {
    std::ofstream(dir + name) << setupText;
  }
  std::ofstream(dir + "/ref.exr") << "not read: the refusal comes first";
  for (const std::string& args : {"--setup " + dir + "/out/sweep.json", "--setup=" + dir + "/out/runs/run_0001.log"}) {
    const auto r = test::runCommand(test::rsmrefBinary() + " sweep --reference " + q(dir + "/ref.exr") +
                                    " --param slots=1,5 --estimate-args " + q(args) + " -o " + q(dir + "/out"));
    EXPECT_EQ(r.exitCode, 1) << args << ": " << r.err;
    EXPECT_NE(r.err.find("refusing to overwrite an input"), std::string::npos) << r.err;
  }
  EXPECT_EQ(test::readFileBytes(dir + "/out/sweep.json"), setupText);
  EXPECT_EQ(test::readFileBytes(dir + "/out/runs/run_0001.log"), setupText);
}

// --test-novis FILE: the without-visibility estimate from a separate run (its E_ind) gives the same shadow
// recovery and split as the test's own E_ind_novis.
TEST(CliCompare, SeparateWithoutVisibilityEstimate) {
  const std::string dir = test::makeTempDir("cli-compare");
  const int W = 16, H = 8;
  Pair p = makePair(W, H);
  Image testVisOnly(W, H, {"E_ind.R", "E_ind.G", "E_ind.B"});
  Image noVisRun(W, H, {"E_ind.R", "E_ind.G", "E_ind.B"});
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) {
        testVisOnly.at(x, y, c) = p.test.at(x, y, c);
        noVisRun.at(x, y, c) = p.test.at(x, y, 3 + c);
      }
  writeExr(dir + "/t.exr", testVisOnly);
  writeExr(dir + "/n.exr", noVisRun);
  writeExr(dir + "/both.exr", p.test);
  writeExr(dir + "/ref.exr", p.ref);
  const std::string bin = test::rsmrefBinary() + " compare ";
  auto r = test::runCommand(bin + q(dir + "/t.exr") + " " + q(dir + "/ref.exr") + " --test-novis " + q(dir + "/n.exr") +
                            " -o " + q(dir + "/a") + " --json-only --flip off");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::runCommand(bin + q(dir + "/both.exr") + " " + q(dir + "/ref.exr") + " -o " + q(dir + "/b") +
                       " --json-only --flip off");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto a = nlohmann::json::parse(test::readFileBytes(dir + "/a/report.json"));
  const auto b = nlohmann::json::parse(test::readFileBytes(dir + "/b/report.json"));
  EXPECT_TRUE(a["leak"]["hasTestNoVis"].get<bool>());
  EXPECT_EQ(a["leak"]["shadowRecovery"], b["leak"]["shadowRecovery"]);
  EXPECT_EQ(a["leak"]["split"], b["leak"]["split"]);
  EXPECT_EQ(a["testNoVis"].get<std::string>(), dir + "/n.exr");
  // Without it, the vis-only test has no recovery.
  r = test::runCommand(bin + q(dir + "/t.exr") + " " + q(dir + "/ref.exr") + " -o " + q(dir + "/c") +
                       " --json-only --flip off");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_FALSE(nlohmann::json::parse(test::readFileBytes(dir + "/c/report.json"))["leak"]["hasTestNoVis"].get<bool>());
}
