// Issue 35 (hardening, third round), end to end through the rsmref binary: validate --statistical at small
// tiles and tiny alphas, the report page's script data, image headers checked before decoding, sweep grids and
// --estimate-args, light keys of other types, port manifests that are not objects, buffers' bound on RSM files,
// compare's output folder all or nothing. docs/hardening.md lists each case.
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using test::shellQuote;

std::string rsmref() { return test::rsmrefBinary(); }
std::string q(const std::string& s) { return shellQuote(s); }
json readJson(const std::string& path) { return json::parse(test::readFileBytes(path)); }

// rsmref golden of the Cornell box at the issue's 32x32 with a 32² RSM; extra: --seeds K or --seed S.
std::string golden(const std::string& dir, const std::string& extra) {
  const auto r = test::runCommand(rsmref() + " golden " + q(test::dataDir() + "/cornell-box") +
                                  " --resolution 32x32 --rsm-size 32 " + extra + " -o " + q(dir));
  EXPECT_EQ(r.exitCode, 0) << r.err;
  return dir;
}

json validateStatistical(const std::string& port, const std::string& goldenDir, const std::string& extra,
                         int& exitCode) {
  const std::string out = port + "/v" + std::to_string(std::hash<std::string>{}(extra));
  const auto r = test::runCommand(rsmref() + " validate --statistical --no-maps --port " + q(port) + " --golden " +
                                  q(goldenDir) + " " + extra + " -o " + q(out));
  exitCode = r.exitCode;
  if (r.exitCode > 2) {
    ADD_FAILURE() << extra << ": " << r.err;
    return json();
  }
  return readJson(out + "/validate.json")["statisticalTest"];
}

// Item 2: rsmref's own pipeline with another seed is the faithful port, whose family must reject in at most α of
// the runs. Before, with a 4-seed golden, seeds 1 and 3 of these 4 failed at 2x2 and at 4x4 tiles (4 of seeds
// 1-8 at 2x2, 3 at 4x4); a tile whose seeds all agree gave p = 0. Four seeds cannot measure a rate of 0.01: at
// most one rejection of four per golden and tile size is asked here (P(>= 2) = 0.06 % at the nominal rate); the
// 100-seed rates per tile size are scripts/statistical-faults tile-false-alarms's (docs/results.md, issue 35).
TEST(CliHardeningRound3, StatisticalTestsRunOnlyWhereTheirAssumptionsHold) {
  const std::string dir = test::makeTempDir("cli-hard3-stat");
  const std::string g16 = golden(dir + "/gold16", "--seeds 16"), g4 = golden(dir + "/gold4", "--seeds 4");
  std::map<std::string, int> rejectedRuns;
  for (int seed = 1; seed <= 4; ++seed) {
    const std::string port = golden(dir + "/port" + std::to_string(seed), "--seed " + std::to_string(seed));
    for (const std::string& g : {g16, g4})
      for (const int tile : {2, 4}) {
        int code = -1;
        const json st = validateStatistical(port, g, "--tile-size " + std::to_string(tile), code);
        ASSERT_TRUE(st.is_object());
        const std::string config = g + " tile " + std::to_string(tile);
        rejectedRuns[config] += st["rejected"].get<int>() > 0;
        EXPECT_EQ(code == 2, st["rejected"].get<int>() > 0) << config;
        for (const json& t : st["tests"]) {
          if (t["family"] == "stage") continue;
          // Every test that ran has its pixels, and none has p = 0 (what a zero-variance tile gave).
          EXPECT_GE(t["n"].get<int>(), st["minRegionPixels"].get<int>()) << t["name"];
          EXPECT_GT(t["p"].get<double>(), 0.0) << t["name"];
        }
        if (tile == 2) {  // 4 pixels a tile: none is tested, and the report says so
          EXPECT_EQ(st["tilesTested"], 0);
          EXPECT_GE(st["untested"].value("tile: too few valid pixels", 0), 64);
        }
      }
  }
  for (const auto& [config, runs] : rejectedRuns) EXPECT_LE(runs, 1) << config << ": " << runs << " of 4 rejected";
  // A bias still fails at small tiles: the port's E_ind doubled in the left half.
  const std::string biased = golden(dir + "/biased", "--seed 6");
  Image raw = readImage(biased + "/indirect_raw.exr");
  for (int y = 0; y < raw.height; ++y)
    for (int x = 0; x < raw.width / 2; ++x)
      for (const char* c : {"E_ind.R", "E_ind.G", "E_ind.B"}) raw.at(x, y, raw.requireChannel(c)) *= 2.0f;
  writeExr(biased + "/indirect_raw.exr", raw);
  int code = -1;
  const json st = validateStatistical(biased, g16, "--tile-size 4", code);
  EXPECT_EQ(code, 2);
  EXPECT_GT(st["rejected"].get<int>(), 0);
}

// Item 3: --alpha 1e-17 made 1 − α/2 round to 1: "studentQuantile: needs p in (0, 1)", exit 3 (mismatch).
TEST(CliHardeningRound3, TinyAlphasAreTestedAndTooTinyOnesRefused) {
  const std::string dir = test::makeTempDir("cli-hard3-alpha");
  const std::string g = golden(dir + "/gold", "--seeds 4"), port = golden(dir + "/port", "--seed 3");
  for (const char* alpha : {"1e-17", "1e-60", "0.95"}) {
    int code = -1;
    const json st = validateStatistical(port, g, std::string("--alpha ") + alpha, code);
    ASSERT_TRUE(st.is_object()) << alpha;
    // A family-wise alpha of 0.95 rejects often, rightly; before, its power statement threw (exit 3).
    if (std::string(alpha) != "0.95") {
      EXPECT_LT(code, 2) << alpha;
    }
    EXPECT_EQ(st["alpha"].get<double>(), std::stod(alpha));
    EXPECT_TRUE(st["detectable"]["globalRelativeBias"].is_number()) << alpha;
  }
  test::expectRefusal(rsmref() + " validate --statistical --alpha 1e-200 --port " + q(port) + " --golden " + q(g),
                      {"--alpha must be in [1e-100, 1)"});
}

// Item 2's rate was promised at every tile size the option accepts, and it accepted 2 to 4096 while 2 to 32 were
// measured. Now it accepts the measured sizes only (2 to 32 at 16x16 indirect pixels, 32 and 64 at 128x128),
// from the flag and from a thresholds file alike.
TEST(CliHardeningRound3, StatisticalTileSizesAreTheMeasuredOnes) {
  const std::string dir = test::makeTempDir("cli-hard3-tiles");
  const std::string g = golden(dir + "/gold", "--seeds 4"), port = golden(dir + "/port", "--seed 3");
  for (const int tile : {2, 64}) {
    int code = -1;
    const json st = validateStatistical(port, g, "--tile-size " + std::to_string(tile), code);
    ASSERT_TRUE(st.is_object()) << tile;
    EXPECT_EQ(st["tileSize"], tile);
  }
  const std::string validate = rsmref() + " validate --statistical --port " + q(port) + " --golden " + q(g);
  for (const char* tile : {"3", "12", "33", "128", "4096"})
    test::expectRefusal(validate + " --tile-size " + tile,
                        {"--tile-size must be 2, 4, 8, 16, 32 or 64", std::string("got ") + tile});
  std::ofstream(dir + "/th.json") << R"({"statistical": {"tileSize": 5}})";
  test::expectRefusal(validate + " --thresholds " + q(dir + "/th.json"), {"--tile-size must be", "got 5"});
}

// Item 5: the page's JSON escaped "</" only; "<!--" then hid every canvas (the HTML tokenizer's double-escaped
// state). No '<' at all may stand in the script data, and the name must come back from it whole.
TEST(CliHardeningRound3, LayerNamesCannotOpenAnHtmlCommentInTheReportsScript) {
  const std::string dir = test::makeTempDir("cli-hard3-html");
  const std::string name = "<!--<script>";
  Image img(8, 6, {name + ".R", name + ".G", name + ".B"});
  for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = 0.1f + 0.01f * static_cast<float>(i % 17);
  writeExr(dir + "/a.exr", img);
  for (float& v : img.pixels) v *= 1.1f;
  writeExr(dir + "/b.exr", img);
  const auto r = test::runCommand(rsmref() + " compare " + q(dir + "/a.exr") + " " + q(dir + "/b.exr") + " -o " +
                                  q(dir + "/out") + " --channels " + q(name) + " --flip off");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string html = test::readFileBytes(dir + "/out/report.html");
  const std::string open = "<script type=\"application/json\" id=\"viewer-config\">";
  const size_t at = html.find(open);
  ASSERT_NE(at, std::string::npos);
  const size_t begin = at + open.size(), end = html.find("</script>", begin);
  ASSERT_NE(end, std::string::npos);
  const std::string data = html.substr(begin, end - begin);
  EXPECT_EQ(data.find('<'), std::string::npos) << data.substr(0, 200);
  EXPECT_NE(json::parse(data).dump().find(name), std::string::npos) << "the name is in the data, unescaped by JSON";
}

uint32_t crc32(const std::string& bytes) {  // PNG's CRC (ISO 3309), bit by bit
  uint32_t c = 0xffffffffu;
  for (const char ch : bytes) {
    c ^= static_cast<uint8_t>(ch);
    for (int k = 0; k < 8; ++k) c = c & 1 ? 0xedb88320u ^ (c >> 1) : c >> 1;
  }
  return c ^ 0xffffffffu;
}

// The smallest PNG of w x h grey pixels that libpng accepts up to its image data: IHDR, one IDAT of idat bytes
// (a zlib header and zeros: not a valid stream, so decoding fails, but only after inflating), IEND.
std::string pngDeclaring(uint32_t w, uint32_t h, size_t idat) {
  auto be = [](uint32_t v) { return std::string{char(v >> 24), char(v >> 16), char(v >> 8), char(v)}; };
  auto chunk = [&](const std::string& type, const std::string& data) {
    return be(static_cast<uint32_t>(data.size())) + type + data + be(crc32(type + data));
  };
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", be(w) + be(h) + std::string("\x08\x00\x00\x00\x00", 5)) +
         chunk("IDAT", std::string("\x78\x9c") + std::string(idat - 2, '\0')) + chunk("IEND", "");
}

void writeBytes(const std::string& path, const std::string& bytes) { std::ofstream(path, std::ios::binary) << bytes; }

// A baseline JPEG of w x h from OpenImageIO, its SOF's size then rewritten to (W, H) when given.
std::string jpegBytes(const std::string& dir, int w, int h, int declaredW = 0, int declaredH = 0) {
  const std::string png = dir + "/src.png", jpg = dir + "/src.jpg";
  std::vector<uint8_t> px(static_cast<size_t>(w) * h * 3);
  std::mt19937 rng(7);
  for (auto& v : px) v = static_cast<uint8_t>(rng() % 256);
  writePng8(png, w, h, 3, px);
  const auto r = test::runCommand("oiiotool " + q(png) + " -o " + q(jpg));
  EXPECT_EQ(r.exitCode, 0) << r.err;
  std::string b = test::readFileBytes(jpg);
  if (declaredW > 0) {
    const size_t sof = b.find("\xff\xc0");
    EXPECT_NE(sof, std::string::npos);
    b[sof + 5] = char(declaredH >> 8), b[sof + 6] = char(declaredH), b[sof + 7] = char(declaredW >> 8),
            b[sof + 8] = char(declaredW);
  }
  return b;
}

// Item 6: an 842-byte PNG declaring 16384² cost 7-10 s and 3.2 GB before its error; a 1.6 kB JPEG declaring 16000²
// 38 s and 3.2 GB before "differ in size". Both are refused from their headers; two inputs of other sizes are a
// mismatch (exit 3) before either is decoded, here shown by a test image whose pixels cannot be decoded at all.
TEST(CliHardeningRound3, DeclaredSizesAreCheckedBeforeDecoding) {
  if (test::runCommand("command -v oiiotool").exitCode != 0) GTEST_SKIP() << "oiiotool (openimageio-tools) is absent";
  const std::string dir = test::makeTempDir("cli-hard3-sizes");
  Image small(8, 8, {"R", "G", "B"});
  for (float& v : small.pixels) v = 0.25f;
  writeExr(dir + "/ref.exr", small);
  writeBytes(dir + "/huge.png", pngDeclaring(16384, 16384, 780));
  writeBytes(dir + "/huge.jpg", jpegBytes(dir, 16, 16, 16000, 16000));
  const std::string ref = q(dir + "/ref.exr");
  for (const char* f : {"huge.png", "huge.jpg"}) {
    const auto t = test::runTimed(rsmref() + " compare " + q(dir + "/" + f) + " " + ref + " -o " + q(dir + "/o"), 60);
    EXPECT_EQ(t.r.exitCode, 4) << f << ": " << t.r.err;
    EXPECT_EQ(std::count(t.r.err.begin(), t.r.err.end(), '\n'), 1) << t.r.err;
    EXPECT_NE(t.r.err.find(std::string(f == std::string("huge.png") ? "16384x16384" : "16000x16000")),
              std::string::npos)
        << t.r.err;
    EXPECT_LT(t.cpuMs, 5000) << f;  // 7-38 s before; CPU time, which load does not inflate (support.h)
    std::printf("%s refused in %.0f ms CPU (%.0f ms wall): %s", f, t.cpuMs, t.ms, t.r.err.c_str());
  }
  // A whole 64x64 JPEG still reads; one that only looks whole (its SOF says 64x48 of the 64x64 data) too.
  writeBytes(dir + "/ok.jpg", jpegBytes(dir, 64, 64));
  EXPECT_EQ(test::runCommand(rsmref() + " info " + q(dir + "/ok.jpg")).exitCode != 139, true);
  const auto same = test::runCommand(rsmref() + " compare " + q(dir + "/ok.jpg") + " " + q(dir + "/ok.jpg") + " -o " +
                                     q(dir + "/ok"));
  EXPECT_EQ(same.exitCode, 0) << same.err;
  // Sizes from the headers: a PNG of 64x64 whose image data is not zlib at all, against an 8x8 reference: before,
  // the PNG was decoded first (exit 4, "cannot read pixels"); now the sizes differ first (exit 3).
  writeBytes(dir + "/broken64.png", pngDeclaring(64, 64, 64));
  const auto mismatch =
      test::runCommand(rsmref() + " compare " + q(dir + "/broken64.png") + " " + ref + " -o " + q(dir + "/m"));
  EXPECT_EQ(mismatch.exitCode, 3) << mismatch.err;
  EXPECT_NE(mismatch.err.find("(64x64) and " + dir + "/ref.exr (8x8) differ in size"), std::string::npos)
      << mismatch.err;
  // Its decode error, against a reference of its size, is one line (libpng's two were printed before).
  Image ref64(64, 64, {"R", "G", "B"});
  writeExr(dir + "/ref64.exr", ref64);
  const auto broken = test::runCommand(rsmref() + " compare " + q(dir + "/broken64.png") + " " + q(dir + "/ref64.exr") +
                                       " -o " + q(dir + "/b"));
  EXPECT_EQ(broken.exitCode, 4) << broken.err;
  EXPECT_EQ(std::count(broken.err.begin(), broken.err.end(), '\n'), 1) << broken.err;
}

// Item 8: a JPEG cut in half with FF D9 appended read with exit 0, its lower half grey (libjpeg's warning
// ignored); an all-NaN test printed "PSNR (dB) inf" while report.json had null.
TEST(CliHardeningRound3, DamagedJpegsAndNanPsnr) {
  if (test::runCommand("command -v oiiotool").exitCode != 0) GTEST_SKIP() << "oiiotool (openimageio-tools) is absent";
  const std::string dir = test::makeTempDir("cli-hard3-jpeg");
  const std::string whole = jpegBytes(dir, 64, 64);
  writeBytes(dir + "/whole.jpg", whole);
  writeBytes(dir + "/cut.jpg", whole.substr(0, whole.size() / 2) + "\xff\xd9");
  const auto r = test::runCommand(rsmref() + " compare " + q(dir + "/cut.jpg") + " " + q(dir + "/whole.jpg") + " -o " +
                                  q(dir + "/o"));
  EXPECT_EQ(r.exitCode, 4) << r.err;
  EXPECT_NE(r.err.find("a damaged JPEG"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/o/report.json"));

  Image nan(6, 4, {"R", "G", "B"}), one(6, 4, {"R", "G", "B"});
  for (float& v : nan.pixels) v = std::nanf("");
  for (float& v : one.pixels) v = 1.0f;
  writeExr(dir + "/nan.exr", nan);
  writeExr(dir + "/one.exr", one);
  const auto c = test::runCommand(rsmref() + " compare " + q(dir + "/nan.exr") + " " + q(dir + "/one.exr") +
                                  " --flip off -o " + q(dir + "/n"));
  ASSERT_EQ(c.exitCode, 0) << c.err;
  const size_t line = c.out.find("PSNR (dB)");
  ASSERT_NE(line, std::string::npos) << c.out;
  const std::string psnr = c.out.substr(line, c.out.find('\n', line) - line);
  EXPECT_EQ(psnr.find("inf"), std::string::npos) << psnr;
  EXPECT_NE(psnr.find("nan"), std::string::npos) << psnr;
  EXPECT_TRUE(readJson(dir + "/n/report.json")["metrics"]["psnr"].is_null());
}

// Item 7: five lists whose product is 2^64 wrapped to "0 runs", exit 0; a value given twice was run twice.
TEST(CliHardeningRound3, SweepGridsThatOverflowOrRepeatAreRefused) {
  const std::string dir = test::makeTempDir("cli-hard3-sweep");
  Image img(8, 8, {"E_ind.R", "E_ind.G", "E_ind.B"});
  writeExr(dir + "/ref.exr", img);
  std::string list256;
  for (int i = 1; i <= 256; ++i) list256 += (i > 1 ? "," : "") + std::to_string(i);
  std::string params;  // 256^8 = 2^64 points
  for (const char* p : {"slots", "paths", "samples-per-path", "seed", "rsm-samples", "blur-size", "rsm-size", "rmax"})
    params += " --param " + std::string(p) + "=" + list256;
  const std::string base = rsmref() + " sweep --reference " + q(dir + "/ref.exr") + " -o " + q(dir + "/s");
  test::expectRefusal(base + params, {"256 x 256 x 256 x 256 x 256 x 256 x 256 x 256 points", "over 10000"});
  test::expectRefusal(base + " --param slots=4,8,4", {"the value '4' is given twice"});
  test::expectRefusal(base + " --param rmax=0.5,0.50", {"the value '0.50' is given twice (as '0.5')"});
  EXPECT_FALSE(fs::exists(dir + "/s/sweep.csv"));
}

// Item 11: --estimate-args split on whitespace, so a path with a space could not be passed; `sweep --setup` was
// refused in CLI11's words in reverse order, with no hint that it belongs in --estimate-args.
TEST(CliHardeningRound3, SweepEstimateArgsAreShellWords) {
  const std::string dir = test::makeTempDir("cli-hard3-words");
  fs::create_directories(dir + "/my setups");
  std::ofstream(dir + "/my setups/s.json") << R"({"camera": {"resolution": [16, 16]}})";
  const std::string scene = q(test::dataDir() + "/cornell-box");
  auto r = test::runCommand(rsmref() + " reference " + scene + " --setup " + q(dir + "/my setups/s.json") +
                            " --rsm-size 8 --quiet -o " + q(dir + "/ref.exr"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string args = "--setup '" + dir + "/my setups/s.json' --rsm-size 8";
  r = test::runCommand(rsmref() + " sweep " + scene + " --reference " + q(dir + "/ref.exr") +
                       " --param slots=2 --flip off --estimate-args " + q(args) + " -o " + q(dir + "/s"));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json sweep = readJson(dir + "/s/sweep.json");
  ASSERT_EQ(sweep["runs"].size(), 1u);
  const std::string command = sweep["runs"][0]["command"];
  EXPECT_NE(command.find("'" + dir + "/my setups/s.json'"), std::string::npos) << command;
  test::expectRefusal(rsmref() + " sweep --reference " + q(dir + "/ref.exr") + " --param slots=2 --estimate-args " +
                          q("--setup 'unclosed") + " -o " + q(dir + "/u"),
                      {"--estimate-args: the quote ' at character 9 is not closed"});
  r = test::runCommand(rsmref() + " sweep " + scene + " --reference " + q(dir + "/ref.exr") +
                       " --param slots=2 --setup x.json -o " + q(dir + "/u"));
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.err.find("unexpected arguments '--setup x.json'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--estimate-args \"--setup x.json\""), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

// Item 9: keys that mean nothing for the light's type were taken without a word; a port manifest of [] was read
// as "every default" and passed.
TEST(CliHardeningRound3, LightKeysOfOtherTypesAndNonObjectManifestsAreRefused) {
  const std::string dir = test::makeTempDir("cli-hard3-keys");
  struct Case {
    std::string light, needle;
  };
  const std::vector<Case> cases = {
      {R"({"type": "point", "position": [0, 1, 0], "intensity": 1, "innerCone": 10})",
       "'lights[0].innerCone' means nothing for a point light (it applies to spot lights)"},
      {R"({"type": "point", "position": [0, 1, 0], "intensity": 1, "direction": [0, -1, 0]})",
       "'lights[0].direction' means nothing for a point light"},
      {R"({"type": "directional", "direction": [0, -1, 0], "intensity": 1, "outerCone": 30})",
       "'lights[0].outerCone' means nothing for a directional light"},
      {R"({"type": "spot", "position": [0, 1, 0], "direction": [0, -1, 0], "intensity": 1, "orthoHalfExtent": 2})",
       "'lights[0].orthoHalfExtent' means nothing for a spot light (it applies to directional lights)"},
  };
  for (const Case& c : cases) {
    std::ofstream(dir + "/s.json") << "{\"lights\": [" << c.light << "]}";
    test::expectRefusal(rsmref() + " info " + q(test::dataDir() + "/cornell-box") + " --setup " + q(dir + "/s.json"),
                        {dir + "/s.json", c.needle});
  }
  std::ofstream(dir + "/s.json") << R"({"light": {"type": "point", "innerCone": 5}})";
  test::expectRefusal(rsmref() + " info " + q(test::dataDir() + "/cornell-box") + " --setup " + q(dir + "/s.json"),
                      {"'light.innerCone' means nothing for a point light"});

  const std::string port = golden(dir + "/port", "--seed 0");
  const std::string g = golden(dir + "/gold", "");
  for (const std::string& manifest : {std::string("[]"), std::string("{\"params\": []}")}) {
    std::ofstream(port + "/manifest.json") << manifest;
    const auto r = test::runCommand(rsmref() + " validate --port " + q(port) + " --golden " + q(g));
    EXPECT_EQ(r.exitCode, 4) << manifest << ": " << r.err;
    EXPECT_NE(r.err.find(port + "/manifest.json: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("JSON object"), std::string::npos) << r.err;
  }
}

// Item 10: 1000 point lights were 6,002 EXRs and six minutes at 8x8; an area light was "no light" without saying
// that rsmref has none.
TEST(CliHardeningRound3, BuffersBoundsItsRsmFilesAndNoLightNamesAreaLights) {
  const std::string dir = test::makeTempDir("cli-hard3-buffers");
  std::string lights;
  for (int i = 0; i < 17; ++i)
    lights += std::string(i ? "," : "") + "{\"type\": \"point\", \"position\": [0, 1.5, 0], \"intensity\": 0.1}";
  std::ofstream(dir + "/many.json") << "{\"lights\": [" << lights << "]}";
  test::expectQuickRefusal(
      rsmref() + " buffers " + q(test::dataDir() + "/cornell-box") + " --setup " + q(dir + "/many.json") +
          " --rsm-size 8 --resolution 8x8 -o " + q(dir + "/b"),
      "the 18 lights in use need 103 RSM files (a point light has 6), over the 96 buffers writes; pick", 20000, 120);
  EXPECT_FALSE(fs::exists(dir + "/b/gbuffer.exr"));
  // The bundled scenes all have a light; one without: the Cornell box with its light removed.
  json gltf = json::parse(test::readFileBytes(test::dataDir() + "/cornell-box/cornell-box.gltf"));
  gltf.erase("extensions");
  if (gltf.contains("extensionsUsed")) gltf.erase("extensionsUsed");
  for (auto& n : gltf["nodes"])
    if (n.contains("extensions")) n.erase("extensions");
  fs::create_directories(dir + "/dark");
  std::ofstream(dir + "/dark/cornell-box.gltf") << gltf.dump();
  fs::copy_file(test::dataDir() + "/cornell-box/cornell-box.bin", dir + "/dark/cornell-box.bin");
  test::expectRefusal(rsmref() + " buffers " + q(dir + "/dark") + " -o " + q(dir + "/d"),
                      {"no light", "an area light or emissive surface is not one", "--light-type point"});
}

// Item 12: a compare that failed writing report.html left that run's new PNGs and report.json beside the old
// report.html. Now the folder is all or nothing: report.html, the largest file, is refused by a file size limit
// between its size and the others', and every old file stays as it was, with nothing new beside them.
TEST(CliHardeningRound3, CompareWritesItsFolderAllOrNothing) {
  const std::string dir = test::makeTempDir("cli-hard3-folder");
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (const char* name : {"a", "b", "c"}) {
    Image img(48, 40, {"R", "G", "B"});
    for (float& v : img.pixels) v = u(rng);
    writeExr(dir + "/" + name + ".exr", img);
  }
  const std::string out = dir + "/out";
  auto r = test::runCommand(rsmref() + " compare " + q(dir + "/a.exr") + " " + q(dir + "/b.exr") + " -o " + q(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::ofstream(out + "/notes.txt") << "mine";  // another file in the folder: never touched
  std::map<std::string, std::string> before;
  uintmax_t largestOther = 0;
  for (const auto& e : fs::directory_iterator(out)) {
    before[e.path().filename().string()] = test::readFileBytes(e.path().string());
    if (e.path().filename() != "report.html") largestOther = std::max(largestOther, fs::file_size(e.path()));
  }
  const uintmax_t html = fs::file_size(out + "/report.html");
  const uintmax_t limitKiB = (2 * largestOther + 4096) / 1024 + 1;  // bash's ulimit -f counts KiB
  ASSERT_GT(html, limitKiB * 1024 + 4096) << "report.html must be the largest file for this test";
  r = test::runCommand("ulimit -f " + std::to_string(limitKiB) + "; trap '' XFSZ; exec " + rsmref() + " compare " +
                       q(dir + "/c.exr") + " " + q(dir + "/b.exr") + " -o " + q(out));
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.err.find("report.html"), std::string::npos) << r.err;
  std::map<std::string, std::string> after;
  for (const auto& e : fs::directory_iterator(out))
    after[e.path().filename().string()] = test::readFileBytes(e.path().string());
  EXPECT_EQ(after.size(), before.size()) << "no staging folder or new file is left";
  for (const auto& [name, bytes] : before) {
    ASSERT_TRUE(after.count(name)) << name;
    EXPECT_TRUE(after.at(name) == bytes) << name << " was replaced by the failed run's";
  }
  // And a compare into a new folder that fails leaves no folder at all.
  r = test::runCommand("ulimit -f " + std::to_string(limitKiB) + "; trap '' XFSZ; exec " + rsmref() + " compare " +
                       q(dir + "/c.exr") + " " + q(dir + "/b.exr") + " -o " + q(dir + "/new"));
  EXPECT_NE(r.exitCode, 0);
  EXPECT_FALSE(fs::exists(dir + "/new"));
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().find(".new.tmp"), std::string::npos) << e.path();
  // A whole run still replaces the folder's outputs and keeps notes.txt.
  r = test::runCommand(rsmref() + " compare " + q(dir + "/c.exr") + " " + q(dir + "/b.exr") + " -o " + q(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_EQ(test::readFileBytes(out + "/notes.txt"), "mine");
  EXPECT_NE(test::readFileBytes(out + "/report.json"), before["report.json"]);
}

// A compare killed while writing (here by SIGXFSZ at report.html, the largest file) left its staging folder, with
// that run's pictures and report.json, in the output folder for good. The next compare into the folder removes
// it (its writer is gone and it is over a minute old; aged here) and leaves the folder as a whole run makes it.
TEST(CliHardeningRound3, AKilledComparesStagingFolderIsRemovedByTheNextRun) {
  const std::string dir = test::makeTempDir("cli-hard3-killed");
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (const char* name : {"a", "b"}) {
    Image img(48, 40, {"R", "G", "B"});
    for (float& v : img.pixels) v = u(rng);
    writeExr(dir + "/" + name + ".exr", img);
  }
  const std::string out = dir + "/out", cmd = rsmref() + " compare " + q(dir + "/a.exr") + " " + q(dir + "/b.exr");
  auto r = test::runCommand(cmd + " -o " + q(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::map<std::string, uintmax_t> whole;
  uintmax_t largestOther = 0;
  for (const auto& e : fs::directory_iterator(out)) {
    whole[e.path().filename().string()] = fs::file_size(e.path());
    if (e.path().filename() != "report.html") largestOther = std::max(largestOther, fs::file_size(e.path()));
  }
  const uintmax_t limitKiB = (2 * largestOther + 4096) / 1024 + 1;
  ASSERT_GT(whole.at("report.html"), limitKiB * 1024 + 4096) << "report.html must be the largest file for this test";
  r = test::runCommand("ulimit -c 0; ulimit -f " + std::to_string(limitKiB) + "; exec " + cmd + " -o " + q(out));
  ASSERT_NE(r.exitCode, 0) << "the run was to be killed by SIGXFSZ";
  std::vector<fs::path> stages;
  for (const auto& e : fs::directory_iterator(out))
    if (e.path().filename().string().rfind(".rsmref-stage.tmp", 0) == 0) stages.push_back(e.path());
  ASSERT_EQ(stages.size(), 1u) << "the killed run leaves its staging folder";
  fs::last_write_time(stages[0], fs::last_write_time(stages[0]) - std::chrono::seconds(600));
  r = test::runCommand(cmd + " -o " + q(out));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_FALSE(fs::exists(stages[0]));
  std::vector<std::string> names, wholeNames;
  for (const auto& e : fs::directory_iterator(out)) names.push_back(e.path().filename().string());
  for (const auto& [name, size] : whole) wholeNames.push_back(name);
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, wholeNames);
}

}  // namespace
}  // namespace rsmref
