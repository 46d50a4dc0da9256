// Slice stacks: PNG/TIFF slices written with OpenCV are read back bit-exact (truth: the values
// written; tolerance 0), in natural order, with the caller's spacing and origin; malformed stacks
// give errors naming the file and the field.
#include <gtest/gtest.h>
#include <unistd.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/volume_io/slice_header.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "formats/zlib_codec.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;

namespace {

// prefix + n + suffix, built by appending (GCC 12 warns falsely on "literal" + std::string&&).
std::string numbered(const char* prefix, long n, const char* suffix) {
  std::string s = prefix;
  s += std::to_string(n);
  s += suffix;
  return s;
}

const endoproto::testing::ScratchFolder kScratch("slice-stack");

// A fresh, empty folder per test.
fs::path scratch_dir() { return kScratch.test_dir(); }

constexpr int kWidth = 7, kHeight = 5;  // unequal, so a transposed read cannot pass

// Known value of voxel (i, j, k) for a given element type; spans most of the type's range.
double truth(int cv_depth, int i, int j, int k) {
  switch (cv_depth) {
    case CV_8U: return (37 * i + 11 * j + 50 * k) % 256;
    case CV_16U: return (9001 * i + 1237 * j + 20011 * k) % 65536;
    case CV_16S: return (9001 * i + 1237 * j + 20011 * k) % 65536 - 32768;
    default: return 0.25 * i - 1.5 * j + 1000.125 * k - 3.0e4;  // exact in float32
  }
}

cv::Mat slice(int cv_depth, int k) {
  cv::Mat m(kHeight, kWidth, CV_MAKETYPE(cv_depth, 1));
  for (int j = 0; j < kHeight; ++j)
    for (int i = 0; i < kWidth; ++i) {
      const double v = truth(cv_depth, i, j, k);
      switch (cv_depth) {
        case CV_8U: m.at<std::uint8_t>(j, i) = static_cast<std::uint8_t>(v); break;
        case CV_16U: m.at<std::uint16_t>(j, i) = static_cast<std::uint16_t>(v); break;
        case CV_16S: m.at<std::int16_t>(j, i) = static_cast<std::int16_t>(v); break;
        default: m.at<float>(j, i) = static_cast<float>(v); break;
      }
    }
  return m;
}

void write_image(const fs::path& p, const cv::Mat& m) { ASSERT_TRUE(cv::imwrite(p.string(), m)) << p; }

// Asserts that `read` throws a FormatError whose message contains every one of `parts`.
void expect_error(const std::function<void()>& read, const std::vector<std::string>& parts) {
  try {
    read();
    ADD_FAILURE() << "expected a FormatError";
  } catch (const FormatError& e) {
    const std::string msg = e.what();
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
  }
}

VolumeReadOptions options_with_geometry() {
  VolumeReadOptions o;
  o.slice_spacing_mm = {0.5, 0.75, 2.5};
  o.slice_origin_mm = {-12.5, 30.0, 101.25};
  return o;
}

// Every voxel equals truth() exactly; geometry is the one requested.
void expect_stack(const Volume& v, int cv_depth, int slices, PixelType type, const VolumeReadOptions& o) {
  ASSERT_EQ(v.pixel_type(), type);
  ASSERT_EQ(v.geometry.size, (std::array<std::int64_t, 3>{kWidth, kHeight, slices}));
  EXPECT_EQ(v.geometry.spacing_mm, o.slice_spacing_mm);
  EXPECT_EQ(v.geometry.origin_mm, o.slice_origin_mm);
  EXPECT_EQ(v.geometry.direction, Eigen::Matrix3d::Identity());
  for (int k = 0; k < slices; ++k)
    for (int j = 0; j < kHeight; ++j)
      for (int i = 0; i < kWidth; ++i)
        ASSERT_EQ(v.value(i, j, k), truth(cv_depth, i, j, k)) << i << "," << j << "," << k;
}

// A grey, non-interlaced PNG decoded from the specification alone (chunks, zlib, the five row
// filters, big-endian 16-bit samples), as a reader independent of OpenCV.
struct GreyPng {
  std::uint32_t width = 0, height = 0;
  int bit_depth = 0, colour_type = -1;
  std::vector<std::uint32_t> samples;
};

GreyPng decode_grey_png(const std::string& file) {
  GreyPng png;
  const auto be32 = [&](size_t at) {
    return std::uint32_t(std::uint8_t(file[at])) << 24 | std::uint32_t(std::uint8_t(file[at + 1])) << 16 |
           std::uint32_t(std::uint8_t(file[at + 2])) << 8 | std::uint32_t(std::uint8_t(file[at + 3]));
  };
  EXPECT_EQ(file.compare(0, 8, "\x89PNG\r\n\x1a\n"), 0);
  std::string idat;
  int interlace = -1;
  for (size_t at = 8; at + 12 <= file.size();) {
    const std::uint32_t length = be32(at);
    const std::string type = file.substr(at + 4, 4);
    if (type == "IHDR") {
      png.width = be32(at + 8);
      png.height = be32(at + 12);
      png.bit_depth = std::uint8_t(file[at + 16]);
      png.colour_type = std::uint8_t(file[at + 17]);
      interlace = std::uint8_t(file[at + 20]);
    } else if (type == "IDAT") {
      idat += file.substr(at + 8, length);
    }
    at += 12 + length;
  }
  EXPECT_EQ(interlace, 0);
  const size_t bpp = png.bit_depth / 8, stride = png.width * bpp;
  const std::string raw = inflate_bytes(idat, std::int64_t(png.height * (stride + 1)), 1 << 24, "png", "IDAT");
  std::vector<std::uint8_t> prev(stride, 0), row(stride);
  for (size_t r = 0; r < png.height; ++r) {
    const int filter = std::uint8_t(raw[r * (stride + 1)]);
    for (size_t c = 0; c < stride; ++c) {
      const int x = std::uint8_t(raw[r * (stride + 1) + 1 + c]);
      const int a = c >= bpp ? row[c - bpp] : 0, b = prev[c], d = c >= bpp ? prev[c - bpp] : 0;
      int pred = 0;
      if (filter == 1) pred = a;
      else if (filter == 2) pred = b;
      else if (filter == 3) pred = (a + b) / 2;
      else if (filter == 4) {
        const int p = a + b - d, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - d);
        pred = pa <= pb && pa <= pc ? a : pb <= pc ? b : d;
      }
      row[c] = static_cast<std::uint8_t>(x + pred);
    }
    for (size_t c = 0; c < png.width; ++c)
      png.samples.push_back(bpp == 2 ? std::uint32_t(row[2 * c]) << 8 | row[2 * c + 1] : row[c]);
    prev = row;
  }
  return png;
}


// An uncompressed 8-bit grey TIFF built from the specification (classic or BigTIFF, little
// endian, one strip), as a writer independent of OpenCV; `extra` entries (tag, value) are
// appended to the directory as written, so a test can make its header lie.
std::string grey_tiff(int width, int height, const std::vector<std::uint8_t>& pixels, bool big,
                      std::uint32_t rows_per_strip, const std::vector<std::pair<int, std::uint32_t>>& extra = {}) {
  std::string out;
  const auto put = [&](std::uint64_t v, int bytes) {
    for (int b = 0; b < bytes; ++b) out.push_back(static_cast<char>((v >> (8 * b)) & 0xff));
  };
  const int offset_bytes = big ? 8 : 4, header = big ? 16 : 8;
  std::vector<std::pair<int, std::uint32_t>> tags = {
      {256, std::uint32_t(width)}, {257, std::uint32_t(height)}, {258, 8}, {259, 1}, {262, 1}, {273, 0},
      {277, 1}, {278, rows_per_strip}, {279, std::uint32_t(pixels.size())}};
  tags.insert(tags.end(), extra.begin(), extra.end());
  const std::size_t ifd_bytes = (big ? 8 : 2) + tags.size() * (big ? 20 : 12) + offset_bytes;
  const std::uint64_t pixel_offset = header + ifd_bytes;
  out += "II";
  put(big ? 43 : 42, 2);
  if (big) {
    put(8, 2);
    put(0, 2);
  }
  put(header, offset_bytes);  // the directory follows the header
  put(tags.size(), big ? 8 : 2);
  for (auto [tag, value] : tags) {
    if (tag == 273) value = static_cast<std::uint32_t>(pixel_offset);
    put(tag, 2);
    put(4, 2);  // LONG
    put(1, big ? 8 : 4);
    put(value, offset_bytes);
  }
  put(0, offset_bytes);  // no next directory
  out.append(pixels.begin(), pixels.end());
  return out;
}

std::vector<std::uint8_t> ramp(int n) {
  std::vector<std::uint8_t> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(37 * i + 5);
  return v;
}

}  // namespace

TEST(SliceStack, Png16BitFolderIsBitExactWithGivenGeometry) {
  const fs::path d = scratch_dir();
  for (int k = 0; k < 3; ++k) write_image(d / numbered("slice_", k, ".png"), slice(CV_16U, k));
  const auto o = options_with_geometry();
  expect_stack(read_slice_stack(d, o), CV_16U, 3, PixelType::UInt16, o);
}

TEST(SliceStack, Png8BitGlobIsBitExact) {
  const fs::path d = scratch_dir();
  for (int k = 0; k < 4; ++k) write_image(d / numbered("img", k, ".png"), slice(CV_8U, k));
  const auto o = options_with_geometry();
  expect_stack(read_slice_stack(d / "img*.png", o), CV_8U, 4, PixelType::UInt8, o);
}

TEST(SliceStack, TiffDepthsAreBitExact) {
  const struct { int depth; PixelType type; } cases[] = {
      {CV_8U, PixelType::UInt8}, {CV_16U, PixelType::UInt16}, {CV_16S, PixelType::Int16},
      {CV_32F, PixelType::Float32}};
  const fs::path base = scratch_dir();
  for (const auto& c : cases) {
    const fs::path d = base / std::to_string(c.depth);
    fs::create_directories(d);
    for (int k = 0; k < 3; ++k) write_image(d / numbered("t", k, ".tif"), slice(c.depth, k));
    const auto o = options_with_geometry();
    SCOPED_TRACE(pixel_type_name(c.type));
    expect_stack(read_slice_stack(d, o), c.depth, 3, c.type, o);
  }
}

TEST(SliceStack, NaturalSortOrdersNumbersByValue) {
  const fs::path d = scratch_dir();
  // Written out of order; plain string order would be s1, s10, s2.
  for (int n : {10, 1, 2}) write_image(d / numbered("s", n, ".png"), cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(n)));
  const Volume v = read_slice_stack(d);
  ASSERT_EQ(v.geometry.size[2], 3);
  EXPECT_EQ(v.value(3, 2, 0), 1);
  EXPECT_EQ(v.value(3, 2, 1), 2);
  EXPECT_EQ(v.value(3, 2, 2), 10);
}

TEST(SliceStack, FolderTakesImageExtensionsCaseInsensitively) {
  const fs::path d = scratch_dir();
  write_image(d / "a1.PNG", cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(11)));
  write_image(d / "a2.tif", cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(22)));
  write_image(d / "a3.TIFF", cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(33)));
  write_file_atomic(d / "notes.txt", "not a slice");
  const Volume v = read_slice_stack(d);
  ASSERT_EQ(v.geometry.size[2], 3);
  EXPECT_EQ(v.value(0, 0, 0), 11);
  EXPECT_EQ(v.value(0, 0, 1), 22);
  EXPECT_EQ(v.value(0, 0, 2), 33);
}

TEST(SliceStack, GlobMatchesStarAndQuestionMarkInFileNameOnly) {
  const fs::path d = scratch_dir();
  write_image(d / "a_1.png", cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(1)));
  write_image(d / "a_2.png", cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(2)));
  write_image(d / "b_1.png", cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(3)));
  write_image(d / "a_10x.png", cv::Mat(kHeight, kWidth, CV_8UC1, cv::Scalar(4)));
  const Volume a = read_slice_stack(d / "a_?.png");
  ASSERT_EQ(a.geometry.size[2], 2);
  EXPECT_EQ(a.value(0, 0, 0), 1);
  EXPECT_EQ(a.value(0, 0, 1), 2);
  const Volume ones = read_slice_stack(d / "?_1.png");
  ASSERT_EQ(ones.geometry.size[2], 2);
  EXPECT_EQ(ones.value(0, 0, 0), 1);
  EXPECT_EQ(ones.value(0, 0, 1), 3);
  const Volume all_a = read_slice_stack(d / "a*");
  ASSERT_EQ(all_a.geometry.size[2], 3);
  EXPECT_EQ(all_a.value(0, 0, 2), 4);  // a_10x sorts after a_2
  expect_error([&] { read_slice_stack(d / "c_*.png"); }, {(d / "c_*.png").string(), "pattern"});
  expect_error([&] { read_slice_stack(d / "*" / "a_1.png"); }, {"pattern", "folder"});
}

TEST(SliceStack, MultipageTiffPagesAreSlicesInOrder) {
  const fs::path d = scratch_dir();
  std::vector<cv::Mat> pages;
  for (int k = 0; k < 4; ++k) pages.push_back(slice(CV_16U, k));
  ASSERT_TRUE(cv::imwritemulti((d / "stack.tif").string(), pages));
  const auto o = options_with_geometry();
  expect_stack(read_slice_stack(d / "stack.tif", o), CV_16U, 4, PixelType::UInt16, o);
  expect_stack(read_slice_stack(d, o), CV_16U, 4, PixelType::UInt16, o);
}

// Pages are decoded in batches of up to 64 MiB of decoder memory: 2 MiB pages, 70 of them, take
// three batches (32, 32, 6). Truth: each page's own value pattern, k by k, across the batches.
TEST(SliceStack, ManyPagesOfAMultipageTiffKeepTheirOrderAcrossBatches) {
  const fs::path d = scratch_dir();
  constexpr int kPages = 70, kSide = 1024;
  std::vector<cv::Mat> pages;
  for (int k = 0; k < kPages; ++k) {
    cv::Mat m(kSide, kSide, CV_16U);
    for (int j = 0; j < kSide; ++j)
      for (int i = 0; i < kSide; ++i) m.at<std::uint16_t>(j, i) = static_cast<std::uint16_t>(k * 900 + (i ^ j) % 64);
    pages.push_back(m);
  }
  ASSERT_TRUE(cv::imwritemulti((d / "many.tif").string(), pages));
  pages.clear();
  const Volume v = read_slice_stack(d / "many.tif");
  ASSERT_EQ(v.geometry.size, (std::array<std::int64_t, 3>{kSide, kSide, kPages}));
  for (const int k : {0, 1, 31, 32, 33, 63, 64, 65, 69})
    for (const auto& [i, j] : {std::pair{0, 0}, std::pair{17, 900}, std::pair{1023, 5}})
      EXPECT_EQ(v.value(i, j, k), k * 900 + (i ^ j) % 64) << "page " << k << " at " << i << ", " << j;
}

TEST(SliceStack, MultipageTiffFollowedByPngContinuesK) {
  const fs::path d = scratch_dir();
  ASSERT_TRUE(cv::imwritemulti((d / "a.tif").string(), std::vector<cv::Mat>{slice(CV_8U, 0), slice(CV_8U, 1)}));
  write_image(d / "b.png", slice(CV_8U, 2));
  const auto o = options_with_geometry();
  expect_stack(read_slice_stack(d, o), CV_8U, 3, PixelType::UInt8, o);
}

TEST(SliceStack, GreyStoredAsRgbIsAccepted) {
  const fs::path d = scratch_dir();
  cv::Mat bgr;
  cv::Mat channels[] = {slice(CV_8U, 0), slice(CV_8U, 0), slice(CV_8U, 0)};
  cv::merge(channels, 3, bgr);
  write_image(d / "rgb.png", bgr);
  const auto o = options_with_geometry();
  expect_stack(read_slice_stack(d, o), CV_8U, 1, PixelType::UInt8, o);
}

TEST(SliceStack, WriteReadRoundTripUnsigned) {
  const fs::path d = scratch_dir();
  for (PixelType t : {PixelType::UInt8, PixelType::UInt16}) {
    SCOPED_TRACE(pixel_type_name(t));
    ImageGeometry g;
    g.size = {kWidth, kHeight, 3};
    Volume v = make_volume(g, t);
    for (std::int64_t n = 0; n < v.voxel_count(); ++n) {
      if (t == PixelType::UInt8) v.as<std::uint8_t>()[n] = static_cast<std::uint8_t>(n * 7);
      else v.as<std::uint16_t>()[n] = static_cast<std::uint16_t>(n * 613);
    }
    const fs::path out = d / pixel_type_name(t);
    write_slice_stack(out, v);
    EXPECT_TRUE(fs::exists(out / "slice_0000.png"));
    EXPECT_TRUE(fs::exists(out / "slice_0002.png"));
    const Volume back = read_slice_stack(out);
    ASSERT_EQ(back.pixel_type(), t);
    ASSERT_TRUE(back.geometry.same_grid(v.geometry));
    for (std::int64_t n = 0; n < v.voxel_count(); ++n) ASSERT_EQ(back.value(n), v.value(n)) << n;
  }
}

TEST(SliceStack, Int16IsWrittenWithOffsetAndReadBackAsUInt16) {
  const fs::path d = scratch_dir();
  ImageGeometry g;
  g.size = {kWidth, kHeight, 2};
  Volume v = make_volume(g, PixelType::Int16);
  for (std::int64_t n = 0; n < v.voxel_count(); ++n)
    v.as<std::int16_t>()[n] = static_cast<std::int16_t>(n * 997 - 32768);
  write_slice_stack(d, v);
  const Volume back = read_slice_stack(d);
  ASSERT_EQ(back.pixel_type(), PixelType::UInt16);
  for (std::int64_t n = 0; n < v.voxel_count(); ++n) ASSERT_EQ(back.value(n), v.value(n) + 32768) << n;
}

TEST(SliceStack, WrittenPngsAreGreyOfTheRightDepthForAnIndependentDecoder) {
  const fs::path d = scratch_dir();
  ImageGeometry g;
  g.size = {kWidth, kHeight, 2};
  Volume v16 = make_volume(g, PixelType::UInt16);
  for (std::int64_t n = 0; n < v16.voxel_count(); ++n) v16.as<std::uint16_t>()[n] = static_cast<std::uint16_t>(n * 1543 + 7);
  write_slice_stack(d / "u16", v16);
  Volume v8 = make_volume(g, PixelType::UInt8);
  for (std::int64_t n = 0; n < v8.voxel_count(); ++n) v8.as<std::uint8_t>()[n] = static_cast<std::uint8_t>(n * 29 + 3);
  write_slice_stack(d / "u8", v8);
  for (const auto& [folder, v, depth] : {std::tuple{d / "u16", &v16, 16}, std::tuple{d / "u8", &v8, 8}}) {
    for (int k = 0; k < 2; ++k) {
      SCOPED_TRACE(numbered("slice ", k, ""));
      const GreyPng png = decode_grey_png(read_file_bytes(folder / numbered("slice_000", k, ".png"), 1 << 20));
      EXPECT_EQ(png.width, std::uint32_t(kWidth));
      EXPECT_EQ(png.height, std::uint32_t(kHeight));
      EXPECT_EQ(png.bit_depth, depth);
      EXPECT_EQ(png.colour_type, 0);
      ASSERT_EQ(png.samples.size(), size_t(kWidth * kHeight));
      for (int j = 0; j < kHeight; ++j)
        for (int i = 0; i < kWidth; ++i) ASSERT_EQ(png.samples[j * kWidth + i], v->value(i, j, k)) << i << "," << j;
    }
  }
}

TEST(SliceStack, RewritingAShallowerStackRemovesStaleSlices) {
  const fs::path d = scratch_dir();
  ImageGeometry g;
  g.size = {kWidth, kHeight, 5};
  write_slice_stack(d, make_volume(g, PixelType::UInt8));
  write_file_atomic(d / "readme.md", "kept");
  g.size[2] = 2;
  Volume v = make_volume(g, PixelType::UInt8);
  v.as<std::uint8_t>().assign(v.as<std::uint8_t>().size(), 9);
  write_slice_stack(d, v);
  const Volume back = read_slice_stack(d);
  EXPECT_EQ(back.geometry.size[2], 2);
  EXPECT_EQ(back.value_range().min, 9);
  EXPECT_FALSE(fs::exists(d / "slice_0004.png"));
  EXPECT_TRUE(fs::exists(d / "readme.md"));
}

TEST(SliceStack, WriterRefusesFloat32) {
  const fs::path d = scratch_dir();
  ImageGeometry g;
  g.size = {2, 2, 3};
  expect_error([&] { write_slice_stack(d / "f", make_volume(g, PixelType::Float32)); },
               {(d / "f").string(), "pixel type", "float32"});
  EXPECT_FALSE(fs::exists(d / "f" / "slice_0000.png"));
}

TEST(SliceStack, OtherContentUnderAnImageNameIsRefused) {
  const fs::path d = scratch_dir();
  write_image(d / "s1.png", slice(CV_8U, 0));
  write_image(d / "s2.pgm", slice(CV_8U, 1));
  fs::rename(d / "s2.pgm", d / "s2.png");  // decodable by OpenCV, but not a PNG
  expect_error([&] { read_slice_stack(d); }, {(d / "s2.png").string(), ": image:", "not a PNG or TIFF"});
}

TEST(SliceStack, GlobTakesOnlyImageExtensions) {
  const fs::path d = scratch_dir();
  write_image(d / "scan_1.png", slice(CV_8U, 0));
  write_image(d / "scan_2.tiff", slice(CV_8U, 1));
  write_file_atomic(d / "scan_notes.txt", "acquired 2024");
  const auto o = options_with_geometry();
  expect_stack(read_slice_stack(d / "scan_*", o), CV_8U, 2, PixelType::UInt8, o);
}

TEST(SliceStack, EmptyFolderNamesThePattern) {
  const fs::path d = scratch_dir();
  write_file_atomic(d / "notes.txt", "no images here");
  expect_error([&] { read_slice_stack(d); }, {d.string(), "pattern", "no .png"});
  expect_error([&] { read_slice_stack(d / "missing" / "*.png"); }, {"pattern", "does not exist"});
}

TEST(SliceStack, DifferentSizeNamesTheFileAndField) {
  const fs::path d = scratch_dir();
  write_image(d / "s1.png", slice(CV_8U, 0));
  write_image(d / "s2.png", cv::Mat(kHeight + 1, kWidth, CV_8UC1, cv::Scalar(0)));
  expect_error([&] { read_slice_stack(d); }, {(d / "s2.png").string(), ": size:", "7 x 6"});
}

TEST(SliceStack, DifferentSizeInsideMultipageTiffNamesThePage) {
  const fs::path d = scratch_dir();
  ASSERT_TRUE(cv::imwritemulti((d / "m.tif").string(),
                               std::vector<cv::Mat>{slice(CV_8U, 0), cv::Mat(3, 3, CV_8UC1, cv::Scalar(0))}));
  expect_error([&] { read_slice_stack(d); }, {(d / "m.tif").string(), ": size:", "page 1"});
}

TEST(SliceStack, DifferentTypeNamesTheFileAndField) {
  const fs::path d = scratch_dir();
  write_image(d / "s1.png", slice(CV_8U, 0));
  write_image(d / "s2.png", slice(CV_16U, 1));
  expect_error([&] { read_slice_stack(d); }, {(d / "s2.png").string(), ": type:", "16-bit unsigned"});
}

TEST(SliceStack, ColourImageIsRefused) {
  const fs::path d = scratch_dir();
  cv::Mat bgr(kHeight, kWidth, CV_8UC3, cv::Scalar(10, 10, 10));
  bgr.at<cv::Vec3b>(2, 3) = cv::Vec3b(10, 200, 10);
  write_image(d / "s1.png", slice(CV_8U, 0));
  write_image(d / "s2.png", bgr);
  expect_error([&] { read_slice_stack(d); }, {(d / "s2.png").string(), "channels", "colour image"});
}

TEST(SliceStack, TruncatedPngNamesTheFile) {
  const fs::path d = scratch_dir();
  write_image(d / "s1.png", cv::Mat(64, 64, CV_16UC1, cv::Scalar(5)));
  cv::Mat big(64, 64, CV_16UC1);
  cv::randu(big, 0, 65535);  // incompressible, so half the file cuts into the pixel data
  std::vector<unsigned char> png;
  ASSERT_TRUE(cv::imencode(".png", big, png));
  write_file_atomic(d / "s2.png", std::string(reinterpret_cast<const char*>(png.data()), png.size() / 2));
  expect_error([&] { read_slice_stack(d); }, {(d / "s2.png").string(), "image", "cannot be decoded"});
}

TEST(SliceStack, CorruptTiffNamesTheFile) {
  const fs::path d = scratch_dir();
  write_image(d / "s1.png", slice(CV_8U, 0));
  write_file_atomic(d / "s2.tif", std::string("II*\0garbage", 11));
  expect_error([&] { read_slice_stack(d); }, {(d / "s2.tif").string(), "directory 0", "truncated or corrupt"});
}

TEST(SliceStack, OversizedStackIsRefusedBeforeDecoding) {
  const fs::path d = scratch_dir();
  write_image(d / "s1.png", slice(CV_8U, 0));
  write_image(d / "s2.png", slice(CV_8U, 1));
  // A real header (the first 33 bytes: signature and IHDR), then garbage where the pixels go.
  std::vector<unsigned char> png;
  ASSERT_TRUE(cv::imencode(".png", slice(CV_8U, 2), png));
  write_file_atomic(d / "s3.png", std::string(reinterpret_cast<const char*>(png.data()), 33) + " corrupt pixels");
  VolumeReadOptions o;
  o.limits.max_voxels = kWidth * kHeight * 2;  // three slices exceed it
  // The size error, not the corrupt third file, proves the check precedes decoding.
  expect_error([&] { read_slice_stack(d, o); }, {d.string(), ": size:", "exceeds the limit"});
  o.limits.max_voxels = default_limits().max_voxels;
  o.limits.max_axis = 2;
  expect_error([&] { read_slice_stack(d, o); }, {"size", "limit of 2"});
}

TEST(SliceStack, HandBuiltTiffReadsBitExactClassicAndBig) {
  for (const bool big : {false, true}) {
    const fs::path d = scratch_dir() / (big ? "big" : "classic");
    fs::create_directories(d);
    write_file_atomic(d / "s.tif", grey_tiff(kWidth, kHeight, ramp(kWidth * kHeight), big, kHeight));
    const Volume v = read_slice_stack(d);
    ASSERT_EQ(v.geometry.size, (std::array<std::int64_t, 3>{kWidth, kHeight, 1})) << big;
    for (int j = 0; j < kHeight; ++j)
      for (int i = 0; i < kWidth; ++i)
        ASSERT_EQ(v.value(i, j, 0), static_cast<std::uint8_t>(37 * (j * kWidth + i) + 5)) << big << " " << i << "," << j;
  }
}

// A header that lies about the memory its decoding needs is refused from the header alone: the
// decoder is never called (it would ask for the bytes the message names).
TEST(SliceStack, StripLargerThanTheImageIsRefused) {
  const fs::path d = scratch_dir();
  // 4096 x 1 pixels in a strip of 2^20 rows: OpenCV would allocate a 16 GiB strip buffer.
  write_file_atomic(d / "s.tif", grey_tiff(4096, 1, ramp(4096), false, 1u << 20));
  expect_error([&] { read_slice_stack(d); }, {(d / "s.tif").string(), ": RowsPerStrip:", "4096 x 1048576"});
}

TEST(SliceStack, ImageLargerThanItsFileCanHoldIsRefused) {
  const fs::path d = scratch_dir();
  // Uncompressed, 60000 x 60000 pixels need 3.6 GB: the 43-byte strip cannot hold them.
  write_file_atomic(d / "s.tif", grey_tiff(60000, 60000, ramp(43), false, 60000));
  expect_error([&] { read_slice_stack(d); }, {(d / "s.tif").string(), ": size:", "cannot be stored"});
  // The same lie in a PNG header: deflate expands at most 1032 times.
  std::vector<unsigned char> png;
  ASSERT_TRUE(cv::imencode(".png", slice(CV_8U, 0), png));
  std::string bytes(png.begin(), png.end());
  for (int at : {16, 20}) bytes.replace(static_cast<std::size_t>(at), 4, std::string("\0\0\xea\x60", 4));
  fs::remove(d / "s.tif");
  write_file_atomic(d / "s.png", bytes);
  expect_error([&] { read_slice_stack(d); }, {(d / "s.png").string(), ": size:", "60000 x 60000", "cannot be stored"});
}

TEST(SliceStack, InconsistentTiffDirectoriesAreRefused) {
  const fs::path d = scratch_dir();
  write_file_atomic(d / "s.tif", grey_tiff(kWidth, kHeight, ramp(kWidth * kHeight), false, kHeight, {{257, 9}}));
  expect_error([&] { read_slice_stack(d); }, {(d / "s.tif").string(), "tag 257", "appears twice, as 5 and 9"});
  // The next-directory offset pointing back at the first directory.
  std::string looped = grey_tiff(kWidth, kHeight, ramp(kWidth * kHeight), false, kHeight);
  const std::size_t next = 8 + 2 + 9 * 12;
  looped.replace(next, 4, std::string("\x08\0\0\0", 4));
  write_file_atomic(d / "s.tif", looped);
  expect_error([&] { read_slice_stack(d); }, {(d / "s.tif").string(), "directory 1", "loops back"});
  std::string seven = grey_tiff(kWidth, kHeight, ramp(kWidth * kHeight), false, kHeight);
  seven.replace(8 + 2 + 6 * 12 + 8, 4, std::string("\x07\0\0\0", 4));  // SamplesPerPixel, the 7th entry
  write_file_atomic(d / "s.tif", seven);
  expect_error([&] { read_slice_stack(d); }, {(d / "s.tif").string(), "SamplesPerPixel"});
}

// PNG and TIFF files from other writers (scikit-image's data: Fiji, tifffile, big-endian 16-bit,
// multipage, palette and bilevel PNGs; installed by scripts/install-deps): the header pass
// accepts each that OpenCV decodes, and its page count and sizes agree with the decoder's.
TEST(SliceStack, HeaderPassAgreesWithTheDecoderOnOtherWritersFiles) {
  const fs::path dir = "/usr/lib/python3/dist-packages/skimage/data";
  std::vector<fs::path> files;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string e = it->path().extension().string();
    if (e == ".png" || e == ".tif") files.push_back(it->path());
  }
  if (files.empty()) GTEST_SKIP() << "scikit-image's data is not installed";
  std::sort(files.begin(), files.end());
  int tiffs = 0;
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    std::vector<cv::Mat> decoded;
    if (!cv::imreadmulti(f.string(), decoded, cv::IMREAD_UNCHANGED)) continue;  // OpenCV cannot read it either
    std::vector<SlicePageHeader> pages;
    ASSERT_NO_THROW(pages = read_slice_headers(f, 1 << 16));
    ASSERT_EQ(pages.size(), decoded.size());
    for (std::size_t p = 0; p < pages.size(); ++p) {
      EXPECT_EQ(pages[p].width, decoded[p].cols) << p;
      EXPECT_EQ(pages[p].height, decoded[p].rows) << p;
      EXPECT_GE(pages[p].decoder_bytes, std::int64_t(decoded[p].total() * decoded[p].elemSize())) << p;
    }
    tiffs += f.extension() == ".tif";
  }
  EXPECT_GE(tiffs, 4);
}
