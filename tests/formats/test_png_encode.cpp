// formats/png_encode: PNG bytes that an independent decoder (libpng, through OpenCV's imdecode)
// reads back bit-exact, for grey, RGB and RGBA images of odd sizes and contents that make every
// row filter win somewhere (flat, gradients, noise); libpng also checks every chunk's CRC and the
// zlib stream's Adler-32. Bad sizes and channel counts are refused.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

#include "formats/png_encode.hpp"

using namespace endoproto;

namespace {

std::vector<std::uint8_t> test_image(int w, int h, int channels, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<std::uint8_t> px(static_cast<size_t>(w) * h * channels);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < channels; ++c) {
        const size_t at = (static_cast<size_t>(y) * w + x) * channels + c;
        // Bands: flat, a horizontal gradient, a vertical one, noise.
        switch ((y / 3) % 4) {
          case 0: px[at] = static_cast<std::uint8_t>(40 * c + 7); break;
          case 1: px[at] = static_cast<std::uint8_t>(x * 3 + c); break;
          case 2: px[at] = static_cast<std::uint8_t>(y * 5 + 11 * c); break;
          default: px[at] = static_cast<std::uint8_t>(rng()); break;
        }
      }
  return px;
}

}  // namespace

TEST(PngEncode, AnIndependentDecoderReadsItBackBitExact) {
  int cases = 0;
  for (const int channels : {1, 3, 4})
    for (const auto& [w, h] : {std::pair{1, 1}, std::pair{7, 5}, std::pair{300, 41}, std::pair{640, 480}}) {
      SCOPED_TRACE(std::to_string(channels) + " channels, " + std::to_string(w) + " x " + std::to_string(h));
      const std::vector<std::uint8_t> px = test_image(w, h, channels, static_cast<unsigned>(w * 31 + channels));
      const bool fast = (w + channels) % 2 == 0;  // both compressions, across the cases
      const std::string png = encode_png(px.data(), w, h, channels, static_cast<size_t>(w) * channels, fast);
      const std::vector<std::uint8_t> bytes(png.begin(), png.end());
      const cv::Mat m = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(m.empty());
      ASSERT_EQ(m.cols, w);
      ASSERT_EQ(m.rows, h);
      ASSERT_EQ(m.channels(), channels);
      ASSERT_EQ(m.depth(), CV_8U);
      int differ = 0;
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          for (int c = 0; c < channels; ++c) {
            // OpenCV holds colour as BGR(A).
            const int oc = channels >= 3 && c < 3 ? 2 - c : c;
            differ += m.ptr<std::uint8_t>(y)[x * channels + oc] != px[(static_cast<size_t>(y) * w + x) * channels + c];
          }
      EXPECT_EQ(differ, 0);
      ++cases;
    }
  EXPECT_EQ(cases, 12);
}

TEST(PngEncode, RowsAreReadThroughTheStride) {
  // A 5 x 3 RGB view into a wider buffer: the padding bytes must not leak into the image.
  std::vector<std::uint8_t> buffer(3 * 64, 0xEE);
  for (int y = 0; y < 3; ++y)
    for (int i = 0; i < 15; ++i) buffer[static_cast<size_t>(y) * 64 + i] = static_cast<std::uint8_t>(y * 20 + i);
  const std::string png = encode_png(buffer.data(), 5, 3, 3, 64);
  const cv::Mat m = cv::imdecode(std::vector<std::uint8_t>(png.begin(), png.end()), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(m.cols, 5);
  ASSERT_EQ(m.rows, 3);
  EXPECT_EQ(m.at<cv::Vec3b>(2, 4)[2], 2 * 20 + 12);  // R of the last pixel
  EXPECT_EQ(m.at<cv::Vec3b>(0, 0)[0], 2);            // B of the first
}

TEST(PngEncode, RefusesWhatPngCannotHold) {
  const std::uint8_t px[4] = {0, 0, 0, 0};
  EXPECT_THROW(encode_png(px, 0, 1, 1, 1), std::invalid_argument);
  EXPECT_THROW(encode_png(px, 1, -2, 1, 1), std::invalid_argument);
  EXPECT_THROW(encode_png(px, 1, 1, 2, 2), std::invalid_argument);
}
