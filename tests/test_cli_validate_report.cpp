// `rsmref validate --report DIR` (contract/validate_page.h): on a port with a planted fault (indirect_raw doubled
// in a block of pixels) the page names the verdict, the first failing stage and every stage; the stage page shows
// the port, the golden, the replay and both differences in the compare report's viewer; in headless Chromium its
// readout at a planted pixel equals the EXR values and the relative error the fault gives (1: doubled); the
// folder is written all or nothing beside other files, and a report path that is a file is refused.
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/core/image.h"
#include "tests/support.h"

namespace rsmref::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kArgs = " --resolution 32x32 --rsm-size 32";
const std::string kChromium = "/usr/bin/chromium";
constexpr int kX = 5, kY = 10;  // inside the planted block, a lit pixel

struct Fixture {
  std::string root, golden, port, page;
  CommandResult validate;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    Fixture x;
    x.root = makeTempDir("cli-validate-report");
    x.golden = x.root + "/golden";
    x.port = x.root + "/port";
    x.page = x.root + "/page";
    for (const std::string& d : {x.golden, x.port}) {
      const CommandResult r = runCommand(rsmrefBinary() + " golden " + dataDir() + "/cornell-box" + kArgs + " -o " + d);
      EXPECT_EQ(r.exitCode, 0) << r.err;
    }
    Image raw = readImage(x.port + "/indirect_raw.exr");
    for (const char* c : {"E_ind.R", "E_ind.G", "E_ind.B", "E_ind_novis.R", "E_ind_novis.G", "E_ind_novis.B"})
      for (int y = 8; y < 14; ++y)
        for (int xx = 3; xx < 9; ++xx) raw.at(xx, y, raw.requireChannel(c)) *= 2.0f;
    writeExr(x.port + "/indirect_raw.exr", raw);
    x.validate = runCommand(rsmrefBinary() + " validate --no-maps --port " + x.port + " --golden " + x.golden + " -o " +
                            x.root + "/v --report " + x.page);
    return x;
  }();
  return f;
}

// The JSON of <script type="application/json" id="viewer-config"> in a page.
json viewerConfig(const std::string& html) {
  const std::string open = "<script type=\"application/json\" id=\"viewer-config\">";
  const size_t at = html.find(open);
  if (at == std::string::npos) return json();
  const size_t end = html.find("</script>", at);
  return json::parse(html.substr(at + open.size(), end - at - open.size()));
}

TEST(CliValidateReport, IndexNamesTheVerdictAndEveryStage) {
  const Fixture& f = fixture();
  EXPECT_EQ(f.validate.exitCode, 2) << f.validate.out << f.validate.err;
  EXPECT_NE(f.validate.out.find("page: " + f.page + "/index.html"), std::string::npos) << f.validate.out;
  const std::string index = readFileBytes(f.page + "/index.html");
  EXPECT_NE(index.find("id=\"verdict\">FAIL<"), std::string::npos);
  EXPECT_NE(index.find("first failing stage: <b>indirect_raw</b>"), std::string::npos);
  for (const char* stage : {"rsm", "gbuffer", "indirect_raw", "indirect", "final"}) {
    EXPECT_NE(index.find("id=\"stage-" + std::string(stage) + "\""), std::string::npos) << stage;
    EXPECT_NE(index.find("<iframe src=\"" + std::string(stage) + ".html#embedded\""), std::string::npos) << stage;
    EXPECT_TRUE(fs::exists(f.page + "/" + stage + ".html")) << stage;
  }
  // The verdict rows beside: indirect_raw's samples fail against the golden and against the replay.
  EXPECT_NE(index.find("<td>samples</td><td>golden</td>"), std::string::npos);
  EXPECT_NE(index.find("<td>samples</td><td>replay</td>"), std::string::npos);

  const json cfg = viewerConfig(readFileBytes(f.page + "/indirect_raw.html"));
  ASSERT_TRUE(cfg.is_object());
  std::vector<std::string> views;
  for (const json& v : cfg.at("views")) views.push_back(v.at("id").get<std::string>());
  EXPECT_EQ(views, (std::vector<std::string>{"port", "golden", "replay", "diff-golden", "diff-replay"}));
  const Image raw = readImage(f.golden + "/indirect_raw.exr");
  EXPECT_EQ(cfg.at("width").get<int>(), raw.width);
  EXPECT_EQ(cfg.at("height").get<int>(), raw.height);
  // rsm and gbuffer have no replay: port, golden and their difference.
  EXPECT_EQ(viewerConfig(readFileBytes(f.page + "/rsm.html")).at("views").size(), 3u);
}

TEST(CliValidateReport, StagePageReadoutInHeadlessChromium) {
  if (!fs::exists(kChromium))
    GTEST_SKIP() << kChromium << " is absent (Debian package 'chromium'; scripts/test installs it when apt can): "
                 << "skipping the headless check of validate's page";
  const Fixture& f = fixture();
  const CommandResult r = runCommand(
      "timeout 120 " + kChromium +
      " --headless=new --no-sandbox --disable-gpu --disable-dev-shm-usage --no-first-run"
      " --user-data-dir=" +
      shellQuote(f.root + "/profile") + " --window-size=1280,900 --virtual-time-budget=10000 --dump-dom " +
      shellQuote("file://" + f.page + "/indirect_raw.html#selftest=" + std::to_string(kX) + "," + std::to_string(kY)));
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string open = "<pre id=\"selftest-result\">";
  const size_t at = r.out.find(open);
  ASSERT_NE(at, std::string::npos) << "no self-test result: " << r.err;
  std::string text = r.out.substr(at + open.size(), r.out.find("</pre>", at) - at - open.size());
  for (size_t p; (p = text.find("&amp;")) != std::string::npos;) text.replace(p, 5, "&");
  const json st = json::parse(text);
  EXPECT_TRUE(st.at("errors").empty()) << st.at("errors");
  EXPECT_EQ(st.at("views"), 5);
  const json& ro = st.at("readout");
  ASSERT_EQ(ro.at("x"), kX);
  ASSERT_EQ(ro.at("y"), kY);
  std::map<std::string, double> v;
  for (const json& e : ro.at("values"))
    v[e.at("label").get<std::string>()] = std::stod(e.at("exact").get<std::string>());
  const Image port = readImage(f.port + "/indirect_raw.exr"), golden = readImage(f.golden + "/indirect_raw.exr");
  EXPECT_EQ(v["port E_ind.R"], double(port.at(kX, kY, port.requireChannel("E_ind.R"))));
  EXPECT_EQ(v["golden E_ind.R"], double(golden.at(kX, kY, golden.requireChannel("E_ind.R"))));
  ASSERT_GT(v["golden E_ind.R"], 0.0) << "the planted pixel must be lit";
  // Doubled: |2g − g| / g = 1 against the golden, and against the replay (the port's rsm and gbuffer are the
  // golden's, so the replay is the golden's indirect_raw).
  EXPECT_NEAR(v["error vs golden"], 1.0, 1e-5);
  EXPECT_NEAR(v["error vs replay"], 1.0, 1e-5);
  EXPECT_EQ(v["compared"], 1.0);
}

TEST(CliValidateReport, FolderWrittenWholeBesideOtherFilesAndAFileRefused) {
  const Fixture& f = fixture();
  const std::string dir = f.root + "/page-again";
  fs::create_directories(dir);
  {
    std::ofstream(dir + "/keep.txt") << "mine";
    std::ofstream(dir + "/index.html") << "old";
  }
  CommandResult r = runCommand(rsmrefBinary() + " validate --no-maps --port " + f.port + " --golden " + f.golden +
                               " -o " + f.root + "/v2 --report " + dir);
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_EQ(readFileBytes(dir + "/keep.txt"), "mine");
  EXPECT_NE(readFileBytes(dir + "/index.html").find("rsmref validate"), std::string::npos);
  for (const auto& e : fs::directory_iterator(dir))  // no staging folder or temporary left
    EXPECT_TRUE(e.path().extension() == ".html" || e.path().filename() == "keep.txt") << e.path();

  const std::string file = f.root + "/a-file";
  std::ofstream(file) << "x";
  r = runCommand(rsmrefBinary() + " validate --no-maps --port " + f.port + " --golden " + f.golden + " -o " + f.root +
                 "/v3 --report " + file);
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.err.find(file), std::string::npos) << r.err;
  EXPECT_EQ(readFileBytes(file), "x");
}

}  // namespace
}  // namespace rsmref::test
