// rsmref estimate end to end: every method writes the reference's channels; Algorithms 3 and 5+6 give the same
// bits through the CLI; mlb's no-visibility channel is the radial estimate; thread-count determinism; the
// estimator and the reference evaluate the same kernel for the same flags (independent check: with visibility
// off and enough samples over the whole RSM, the estimate converges to the reference's all-texel sum).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <cstring>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "common/contract/golden.h"
#include "common/core/channels.h"
#include "common/core/error.h"
#include "common/core/image.h"
#include "common/estimate/post_process.h"
#include "tests/support.h"

namespace rsmref {
namespace {

const std::string kSmall = " --rsm-size 32 --resolution 32x32";

std::string estimate(const std::string& args) { return test::rsmrefBinary() + " estimate" + kSmall + " " + args; }

bool samePlane(const Image& a, const std::string& ca, const Image& b, const std::string& cb) {
  const auto pa = a.plane(ca), pb = b.plane(cb);
  return pa.size() == pb.size() && std::memcmp(pa.data(), pb.data(), pa.size() * sizeof(float)) == 0;
}

bool samePixels(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height || a.channels.size() != b.channels.size()) return false;
  for (const auto& c : a.channels)
    if (!b.hasChannel(c) || !samePlane(a, c, b, c)) return false;
  return true;
}

// Mean of one channel over the pixels whose mask is 1.
double maskedMean(const Image& img, const std::string& channel) {
  const auto v = img.plane(channel), m = img.plane(channels::kMask);
  double sum = 0.0;
  int n = 0;
  for (size_t i = 0; i < v.size(); ++i)
    if (m[i] > 0.5f) sum += v[i], ++n;
  return n ? sum / n : 0.0;
}

TEST(CliEstimate, EveryMethodWritesTheReferenceChannelsAndItsParameters) {
  const std::string dir = test::makeTempDir("cliest");
  for (const std::string method : {"rsm", "radial", "mlb"}) {
    const std::string out = dir + "/" + method + ".exr";
    const auto r = test::runCommand(estimate("--method " + method + " -o " + out));
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const Image img = readImage(out);
    EXPECT_EQ(img.width, 32);
    EXPECT_EQ(img.height, 32);
    for (const auto& base : {channels::kIndirect, channels::kIndirectRaw, channels::kRadianceIndirect,
                             channels::kRadianceDirect, channels::kFinal, channels::kDirect})
      for (const auto& c : channels::rgb(base)) EXPECT_TRUE(img.hasChannel(c)) << method << " lacks " << c;
    EXPECT_TRUE(img.hasChannel(channels::kMask));
    const auto params = nlohmann::json::parse(img.strings.at(channels::kAttrParams));
    EXPECT_EQ(params.at("method"), method);
    EXPECT_EQ(params.at("kernel"), "physical");
    EXPECT_EQ(params.at("kernelDiscTerm"), true);
    EXPECT_EQ(params.at("rsmSize"), 32);
    // Energy is there: the Cornell box's lit floor lights the walls.
    EXPECT_GT(maskedMean(img, "E_ind.R"), 0.0) << method;
  }
}

// The estimator's flags are registered once (reference/cli/estimator_options.h) for estimate, golden and the
// ports: --no-blur is --blur off in both commands, and golden's folder is -o / --output as elsewhere (--out kept).
TEST(CliEstimate, BlurSwitchesAndOutputNamesAreTheSameInEstimateAndGolden) {
  const std::string dir = test::makeTempDir("cliest");
  for (const std::string flag : {"--blur off", "--no-blur", ""}) {
    const std::string name = flag.empty() ? "blurred" : flag.substr(2, 2) == "no" ? "noblur" : "bluroff";
    const auto r = test::runCommand(estimate(flag + " -o " + dir + "/" + name + ".exr"));
    ASSERT_EQ(r.exitCode, 0) << flag << ": " << r.err;
  }
  const Image off = readImage(dir + "/bluroff.exr"), no = readImage(dir + "/noblur.exr"),
              blurred = readImage(dir + "/blurred.exr");
  EXPECT_TRUE(samePixels(off, no));
  EXPECT_TRUE(samePlane(off, "E_ind.R", off, "E_ind_raw.R"));   // not blurred: E_ind is the raw estimate
  EXPECT_FALSE(samePlane(blurred, "E_ind.R", off, "E_ind.R"));  // and the default blurs
  EXPECT_EQ(nlohmann::json::parse(no.strings.at(channels::kAttrParams)).at("blur"), false);

  const std::string golden = test::rsmrefBinary() + " golden" + kSmall;
  for (const std::string& args :
       {" --blur off --output " + dir + "/g1", " --no-blur --out " + dir + "/g2", " -o " + dir + "/g3"}) {
    const auto r = test::runCommand(golden + args);
    ASSERT_EQ(r.exitCode, 0) << args << ": " << r.err;
  }
  auto blurOf = [&](const std::string& folder) {
    std::ifstream f(dir + "/" + folder + "/manifest.json");
    return nlohmann::json::parse(f).at("params").at("blur").get<bool>();
  };
  EXPECT_FALSE(blurOf("g1"));
  EXPECT_FALSE(blurOf("g2"));
  EXPECT_TRUE(blurOf("g3"));
}

TEST(CliEstimate, ImprovedAndBranchlessMlbAreBitIdenticalAndTheNoVisibilityHalfIsRadial) {
  const std::string dir = test::makeTempDir("cliest");
  ASSERT_EQ(test::runCommand(estimate("--method mlb --mlb-variant improved -o " + dir + "/i.exr")).exitCode, 0);
  ASSERT_EQ(test::runCommand(estimate("--method mlb --mlb-variant branchless -o " + dir + "/b.exr")).exitCode, 0);
  ASSERT_EQ(test::runCommand(estimate("--method radial -o " + dir + "/r.exr")).exitCode, 0);
  const Image improved = readImage(dir + "/i.exr"), branchless = readImage(dir + "/b.exr");
  const Image radial = readImage(dir + "/r.exr");
  for (const auto& c : improved.channels) EXPECT_TRUE(samePlane(improved, c, branchless, c)) << c;
  for (int i = 0; i < 3; ++i)
    EXPECT_TRUE(
        samePlane(improved, channels::rgb(channels::kIndirectNoVis)[i], radial, channels::rgb(channels::kIndirect)[i]));
  // The buffer does occlude something on the Cornell box (the boxes and the walls are in the RSM).
  EXPECT_LT(maskedMean(improved, "E_ind.R"), maskedMean(radial, "E_ind.R"));
}

TEST(CliEstimate, SameBitsForOneAndTwoThreads) {
  const std::string dir = test::makeTempDir("cliest");
  ASSERT_EQ(test::runCommand(estimate("--threads 1 -o " + dir + "/t1.exr")).exitCode, 0);
  ASSERT_EQ(test::runCommand(estimate("--threads 2 -o " + dir + "/t2.exr")).exitCode, 0);
  EXPECT_TRUE(samePixels(readImage(dir + "/t1.exr"), readImage(dir + "/t2.exr")));
}

// -q, as reference's and buffers': nothing on success, the same file; a failure still says why.
TEST(CliEstimate, QuietPrintsNothingOnSuccessAndWritesTheSameFile) {
  const std::string dir = test::makeTempDir("cliest");
  const auto loud = test::runCommand(estimate("-o " + dir + "/loud.exr"));
  ASSERT_EQ(loud.exitCode, 0) << loud.err;
  EXPECT_EQ(loud.out.rfind(dir + "/loud.exr: ", 0), 0u) << loud.out;
  EXPECT_NE(loud.out.find(" estimate of "), std::string::npos) << loud.out;
  for (const char* flag : {"-q", "--quiet"}) {
    const std::string out = dir + "/quiet" + flag + ".exr";
    const auto quiet = test::runCommand(estimate(std::string(flag) + " -o " + out));
    ASSERT_EQ(quiet.exitCode, 0) << quiet.err;
    EXPECT_EQ(quiet.out, "") << flag;
    EXPECT_EQ(quiet.err, "") << flag;
    EXPECT_TRUE(samePixels(readImage(out), readImage(dir + "/loud.exr"))) << flag;
  }
  const auto failed = test::runCommand(estimate("-q --method nope -o " + dir + "/x.exr"));
  EXPECT_NE(failed.exitCode, 0);
  EXPECT_NE(failed.err.find("nope"), std::string::npos) << failed.err;
}

// With visibility off, a radius covering the whole RSM, no blur, full indirect resolution and many samples, the
// radial estimate converges to the reference's all-texel sum — for either kernel, given the same flags. The
// reference's near field (texels as patches, split at creases) is what an estimator's point sum leaves out:
// --near-field 0 gives the point sum the estimator samples.
TEST(CliEstimate, ConvergesToTheReferenceWithoutVisibilityForTheSameKernelFlags) {
  const std::string dir = test::makeTempDir("cliest");
  const std::string converge =
      " --method radial --paths 96 --samples-per-path 48 --rmax 1.5 --blur off --indirect-scale 1";
  for (const std::string kernel :
       {"--kernel physical", "--kernel thesis --thesis-min-distance 0.05", "--kernel physical --no-disc-term"}) {
    const auto e = test::runCommand(estimate(kernel + converge + " -o " + dir + "/e.exr"));
    ASSERT_EQ(e.exitCode, 0) << e.err;
    const auto r = test::runCommand(test::rsmrefBinary() + " reference" + kSmall +
                                    " --quiet --visibility off --near-field 0 " + kernel + " -o " + dir + "/r.exr");
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const Image est = readImage(dir + "/e.exr"), ref = readImage(dir + "/r.exr");
    for (const auto& c : channels::rgb(channels::kIndirect)) {
      const double m = maskedMean(est, c), mr = maskedMean(ref, channels::kIndirectNoVis + c.substr(5));
      ASSERT_GT(mr, 0.0);
      EXPECT_NEAR(m / mr, 1.0, 0.01) << kernel << " " << c << ": estimate " << m << " reference " << mr;
    }
  }
}

// A negative, infinite or NaN blur exponent or tolerance made the blur's weights non-finite (NaN pixels, exit 0).
TEST(CliEstimate, BlurWeightsMustBeFiniteAndNonNegative) {
  const std::string dir = test::makeTempDir("cliest");
  for (const std::string flag : {"--blur-normal-exponent", "--blur-depth-tolerance"})
    for (const std::string v : {"-1", "inf", "nan", "1e400"}) {
      const auto r = test::runCommand(estimate(flag + " " + v + " -o " + dir + "/e.exr"));
      EXPECT_NE(r.exitCode, 0) << flag << " " << v;
      // The schema's range: τ_d > 0 (the blur divides by it), e >= 0; 1e400 is refused before, as no float.
      const std::string range = v == "1e400" ? "" : flag == "--blur-depth-tolerance" ? " > 0" : " >= 0";
      EXPECT_NE(r.err.find("must be a finite number" + range), std::string::npos) << flag << " " << v << ": " << r.err;
      EXPECT_FALSE(std::filesystem::exists(dir + "/e.exr")) << flag << " " << v;
    }
}

// One limit, one message: 129 taps per axis (radius 64, what the GL port's blur.comp holds) for estimate's
// --blur-size and a golden set's blurSize alike (the golden reader once allowed 255, which the blur then refused).
TEST(CliEstimate, BlurSizeHasOneLimitForEstimateAndGoldenParameters) {
  for (int size : {1, 17, 129}) EXPECT_EQ(blurSizeProblem(size), "") << size;
  for (int size : {-1, 0, 2, 128, 131, 255}) EXPECT_EQ(blurSizeProblem(size), "must be odd and in [1, 129]") << size;
  const std::string dir = test::makeTempDir("cliest");
  const auto over = test::runCommand(estimate("--blur-size 131 -o " + dir + "/e.exr"));
  EXPECT_EQ(over.exitCode, 105) << over.err;  // refused by the flag's range check (CLI11's ValidationError)
  EXPECT_NE(over.err.find("--blur-size: must be odd and in [1, 129]"), std::string::npos) << over.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/e.exr"));
  const auto largest = test::runCommand(estimate("--blur-size 129 -o " + dir + "/e.exr"));
  EXPECT_EQ(largest.exitCode, 0) << largest.err;
  for (int size : {131, 255}) {
    try {
      goldenParamsFromJson(nlohmann::json{{"blurSize", size}}, "params.json");
      ADD_FAILURE() << "blurSize " << size << " was accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.problem(), "parameter 'blurSize' must be odd and in [1, 129]") << size;
    }
  }
  EXPECT_EQ(goldenParamsFromJson(nlohmann::json{{"blurSize", 129}}, "params.json").blur.size, 129);
}

TEST(CliEstimate, BadInputsAreOneLineErrors) {
  const std::string dir = test::makeTempDir("cliest");
  const auto missing = test::runCommand(estimate(dir + "/nothing.gltf -o " + dir + "/o.exr"));
  EXPECT_EQ(missing.exitCode, 1);
  EXPECT_NE(missing.err.find(dir + "/nothing.gltf"), std::string::npos) << missing.err;
  EXPECT_EQ(std::count(missing.err.begin(), missing.err.end(), '\n'), 1) << missing.err;
  const auto method = test::runCommand(estimate("--method nope -o " + dir + "/o.exr"));
  EXPECT_NE(method.exitCode, 0);
  EXPECT_FALSE(std::filesystem::exists(dir + "/o.exr"));
}

}  // namespace
}  // namespace rsmref
