#include <gtest/gtest.h>

#include <filesystem>

#include <xmmintrin.h>

#include "common/core/error.h"
#include "common/core/image.h"
#include "common/core/parallel.h"
#include "tests/support.h"

using namespace rsmref;

TEST(Image, ExrRoundTripKeepsChannelsByNameAndHeader) {
  Image img(3, 2, {"P.X", "P.Y", "P.Z", "depth", "albedo.R"});
  for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = 0.25f * static_cast<float>(i) - 3.0f;
  img.strings["rsmref:kernel"] = "physical";
  glm::mat4 m(1.0f);
  m[3][0] = 2.5f;
  img.matrices["rsmref:lightFromWorld"] = m;
  const std::string dir = test::makeTempDir("image");
  const std::string path = dir + "/a.exr";
  writeExr(path, img);
  const Image back = readImage(path);
  ASSERT_EQ(back.width, 3);
  ASSERT_EQ(back.height, 2);
  ASSERT_EQ(back.channelCount(), 5);
  for (const auto& name : img.channels)
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 3; ++x)
        EXPECT_EQ(back.at(x, y, back.requireChannel(name)), img.at(x, y, img.requireChannel(name))) << name;
  EXPECT_EQ(back.strings.at("rsmref:kernel"), "physical");
  EXPECT_EQ(back.matrices.at("rsmref:lightFromWorld")[3][0], 2.5f);
  // Nothing but the output is left in the folder (the temporary was renamed).
  int files = 0;
  for (auto& e : std::filesystem::directory_iterator(dir)) (void)e, ++files;
  EXPECT_EQ(files, 1);
}

TEST(Image, HalfQuantizationMatchesIeeeHalf) {
  EXPECT_EQ(quantizeHalf(1.0f), 1.0f);
  EXPECT_EQ(quantizeHalf(65504.0f), 65504.0f);
  // 1 + 2^-11 lies halfway between two halves and rounds to even (1.0); 1 + 3·2^-11 rounds up.
  EXPECT_EQ(quantizeHalf(1.0f + 1.0f / 2048.0f), 1.0f);
  EXPECT_EQ(quantizeHalf(1.0f + 3.0f / 2048.0f), 1.0f + 2.0f / 1024.0f);
}

// Half subnormals (|v| < 2^-14) survive a half EXR round trip even on a thread in flush-to-zero /
// denormals-are-zero mode, which every pipeline thread is in (enableFlushDenormals, for Embree): the fp16 golden
// set holds such values, and a process that had run the pipeline read them back as 0.
TEST(Image, HalfSubnormalsSurviveTheRoundTripUnderFlushToZero) {
  const std::string dir = test::makeTempDir("image-subnormal");
  Image img(2, 1, {"v"});
  img.at(0, 0, 0) = quantizeHalf(-3.0e-5f);  // a half subnormal, a normal float
  img.at(1, 0, 0) = quantizeHalf(6.0e-8f);   // the smallest half subnormal
  ASSERT_NE(img.at(0, 0, 0), 0.0f);
  ASSERT_NE(img.at(1, 0, 0), 0.0f);
  const unsigned saved = _mm_getcsr();
  enableFlushDenormals();
  writeExr(dir + "/s.exr", img, PixelType::Half);
  const Image back = readExr(dir + "/s.exr");
  _mm_setcsr(saved);
  EXPECT_EQ(back.at(0, 0, 0), img.at(0, 0, 0));
  EXPECT_EQ(back.at(1, 0, 0), img.at(1, 0, 0));
}

TEST(Image, UnreadableFileNamesTheFile) {
  const std::string dir = test::makeTempDir("image");
  const std::string path = dir + "/missing.exr";
  try {
    readImage(path);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  }
}
