// DICOM files as scanners write them: enhanced multi-frame volumes (one file, geometry in the
// functional groups) and compressed transfer syntaxes, on the real files of
// ../shared/data/dicom-samples/ (pydicom's test data). Truths: the attribute values written in the
// files (quoted from them), GDCM's own image model (gdcm::ImageReader: its decoded buffer, its
// spacing and direction), the uncompressed pixel bytes of the data set for the other encodings of
// the same image, and the DICOM placement rule (PS3.3 C.7.6.2.1.1) for geometry the test writes.
#include <gtest/gtest.h>

#include <gdcmDataSet.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmReader.h>
#include <gdcmTag.h>
#include <gdcmWriter.h>

#include <Eigen/Geometry>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "formats/error.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "tests/formats/volume_fixtures.hpp"
#include "tests/support/dicom_elements.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;

namespace {

const endoproto::testing::ScratchFolder kScratch("dicom-multiframe");

fs::path samples_dir() { return fs::path(ENDOPROTO_SHARED_DATA) / "dicom-samples"; }

#define REQUIRE_SAMPLES()                                                                   \
  do {                                                                                      \
    if (!fs::exists(samples_dir() / "emri_small.dcm")) {                                    \
      if (std::getenv("CI")) FAIL() << "real data missing: " << samples_dir();              \
      GTEST_SKIP() << "real data missing: " << samples_dir();                               \
    }                                                                                       \
  } while (0)

// The FormatError `read` throws holds every one of `parts`, on one line.
void expect_error(const std::function<void()>& read, const std::vector<std::string>& parts) {
  const std::string msg = endoproto::test::format_error_of(read);
  for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
}

// GDCM's own decode of a file: dimensions and the host-order buffer of every frame.
struct GdcmImage {
  unsigned columns = 0, rows = 0, frames = 1;
  std::vector<char> buffer;
  std::vector<double> spacing_mm, direction;  // GDCM's spacing (x, y, z) and six cosines
  std::uint16_t at(unsigned i, unsigned j, unsigned frame) const {
    std::uint16_t v;
    std::memcpy(&v, buffer.data() + 2 * ((size_t(frame) * rows + j) * columns + i), 2);
    return v;
  }
};

GdcmImage gdcm_image(const fs::path& path) {
  gdcm::ImageReader reader;
  reader.SetFileName(path.c_str());
  EXPECT_TRUE(reader.Read()) << path;
  const gdcm::Image& image = reader.GetImage();
  GdcmImage g;
  g.columns = image.GetDimension(0);
  g.rows = image.GetDimension(1);
  g.frames = image.GetNumberOfDimensions() > 2 ? image.GetDimension(2) : 1;
  g.buffer.resize(image.GetBufferLength());
  EXPECT_TRUE(image.GetBuffer(g.buffer.data())) << path;
  g.spacing_mm.assign(image.GetSpacing(), image.GetSpacing() + 3);
  g.direction.assign(image.GetDirectionCosines(), image.GetDirectionCosines() + 6);
  return g;
}

using endoproto::testing::dicom_sequence;
using endoproto::testing::dicom_text;

// One functional group: a sequence of one item holding `elements`.
gdcm::DataElement group(std::uint16_t g, std::uint16_t e, const std::vector<gdcm::DataElement>& elements) {
  gdcm::DataSet item;
  for (const auto& de : elements) item.Insert(de);
  return dicom_sequence(g, e, {item});
}

std::string decimal(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

std::string ds3(const Eigen::Vector3d& v) { return decimal(v[0]) + "\\" + decimal(v[1]) + "\\" + decimal(v[2]); }

// Geometry the test gives the emri_small files, which carry none: a rotated orientation whose
// cosines are exact short decimals, frames 1.2 mm apart (the file's SpacingBetweenSlices) written
// in shuffled order, so that only the positions can give the stack order.
const Eigen::Vector3d kRow(0.6, 0.8, 0.0), kColumn(-0.48, 0.36, 0.8), kNormal(0.64, -0.48, 0.6);
const Eigen::Vector3d kOrigin(-20.5, 11.25, 40.0);
constexpr double kFrameGap = 1.2, kRowSpacing = 0.9, kColumnSpacing = 0.7;
const unsigned kStackPosition[10] = {4, 9, 0, 7, 2, 5, 1, 8, 3, 6};  // of frame n

// Copies `source` to `target` with shared Plane Orientation and Pixel Measures and per-frame Plane
// Positions, its pixels (in whatever transfer syntax) untouched. `per_frame_rescale`: frame n also
// gets a Pixel Value Transformation of slope n + 1 and intercept -n.
void write_with_geometry(const fs::path& source, const fs::path& target, unsigned frames,
                         bool per_frame_rescale = false) {
  gdcm::Reader reader;
  reader.SetFileName(source.c_str());
  ASSERT_TRUE(reader.Read()) << source;
  gdcm::DataSet& ds = reader.GetFile().GetDataSet();
  gdcm::DataSet shared;
  shared.Insert(group(0x0020, 0x9116, {dicom_text(0x0020, 0x0037, gdcm::VR::DS, ds3(kRow) + "\\" + ds3(kColumn))}));
  shared.Insert(group(0x0028, 0x9110, {dicom_text(0x0028, 0x0030, gdcm::VR::DS,
                                                    decimal(kRowSpacing) + "\\" + decimal(kColumnSpacing)),
                                       dicom_text(0x0018, 0x0088, gdcm::VR::DS, decimal(kFrameGap))}));
  std::vector<gdcm::DataSet> per_frame(frames);
  for (unsigned n = 0; n < frames; ++n) {
    per_frame[n].Insert(group(0x0020, 0x9113, {dicom_text(0x0020, 0x0032, gdcm::VR::DS,
                                                          ds3(kOrigin + kStackPosition[n] * kFrameGap * kNormal))}));
    if (per_frame_rescale)
      per_frame[n].Insert(group(0x0028, 0x9145, {dicom_text(0x0028, 0x1053, gdcm::VR::DS, std::to_string(n + 1)),
                                                 dicom_text(0x0028, 0x1052, gdcm::VR::DS, "-" + std::to_string(n))}));
  }
  ds.Replace(dicom_sequence(0x5200, 0x9229, {shared}));
  ds.Replace(dicom_sequence(0x5200, 0x9230, per_frame));
  gdcm::Writer writer;
  writer.SetFile(reader.GetFile());
  writer.SetFileName(target.c_str());
  ASSERT_TRUE(writer.Write()) << target;
}

// The native little-endian pixel bytes of emri_small.dcm, read from the data set (no decoder).
std::vector<std::uint16_t> native_pixels(const fs::path& path) {
  gdcm::Reader reader;
  reader.SetFileName(path.c_str());
  EXPECT_TRUE(reader.Read());
  const gdcm::ByteValue* bv = reader.GetFile().GetDataSet().GetDataElement(gdcm::Tag(0x7fe0, 0x0010)).GetByteValue();
  std::vector<std::uint16_t> out(bv ? bv->GetLength() / 2 : 0);
  if (bv) std::memcpy(out.data(), bv->GetPointer(), out.size() * 2);
  return out;
}

}  // namespace

// eCT_Supplemental.dcm, as its data set says (quoted): 2 frames of 512 x 512, shared Plane
// Orientation "-1\0\0\0\1\0", Pixel Measures "0.388672\0.388672" and SliceThickness 10, Pixel
// Value Transformation intercept -1024 slope 1; per-frame positions "99.5\-301.5\-159" (frame 1)
// and "99.5\-301.5\-149" (frame 2). The normal (row x column) is (0, 0, -1): frame 2 comes first.
TEST(DicomMultiframe, EnhancedCtIsPlacedByItsFunctionalGroups) {
  REQUIRE_SAMPLES();
  const fs::path file = samples_dir() / "eCT_Supplemental.dcm";
  const Volume v = read_volume(file);
  const ImageGeometry& g = v.geometry;
  ASSERT_EQ(g.size, (std::array<std::int64_t, 3>{512, 512, 2}));
  EXPECT_EQ(v.pixel_type(), PixelType::Float32);
  EXPECT_NEAR(g.spacing_mm[0], 0.388672, 1e-9);
  EXPECT_NEAR(g.spacing_mm[1], 0.388672, 1e-9);
  EXPECT_NEAR(g.spacing_mm[2], 10.0, 1e-9);  // from the positions: 159 - 149
  EXPECT_LT((g.origin_mm - Eigen::Vector3d(99.5, -301.5, -149.0)).norm(), 1e-9);
  EXPECT_LT((g.direction.col(0) - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-12);
  EXPECT_LT((g.direction.col(1) - Eigen::Vector3d(0, 1, 0)).norm(), 1e-12);
  EXPECT_LT((g.direction.col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  // GDCM's image model reads the same in-plane spacing and cosines from the functional groups.
  const GdcmImage ref = gdcm_image(file);
  ASSERT_EQ(ref.frames, 2u);
  EXPECT_NEAR(ref.spacing_mm[0], g.spacing_mm[0], 1e-9);
  EXPECT_NEAR(ref.spacing_mm[1], g.spacing_mm[1], 1e-9);
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(ref.direction[c], g.direction(c, 0), 1e-12);
    EXPECT_NEAR(ref.direction[3 + c], g.direction(c, 1), 1e-12);
  }
  // Voxel slice k = 0 is frame 2; values are stored - 1024 (exact in float32).
  std::int64_t nonzero = 0;
  for (unsigned k = 0; k < 2; ++k)
    for (unsigned j = 0; j < 512; ++j)
      for (unsigned i = 0; i < 512; ++i) {
        const double stored = ref.at(i, j, 1 - k);
        nonzero += stored != 0;
        ASSERT_EQ(v.value(i, j, k), stored - 1024.0) << i << "," << j << "," << k;
      }
  EXPECT_GT(nonzero, 10000);  // the frames are not blank
}

// emri_small.dcm holds 10 frames of an enhanced MR whose functional groups were stripped: the
// reader refuses it on one line naming the file and the missing sequence.
TEST(DicomMultiframe, MultiframeWithoutGeometryIsRefused) {
  REQUIRE_SAMPLES();
  const fs::path file = samples_dir() / "emri_small.dcm";
  expect_error([&] { read_volume(file); }, {file.string(), ": PerFrameFunctionalGroupsSequence: missing", "10 frames"});
}

// Geometry removed by the test: eCT_Supplemental.dcm without its frames' Plane Position.
TEST(DicomMultiframe, FrameWithoutPositionIsRefused) {
  REQUIRE_SAMPLES();
  const fs::path target = kScratch.test_dir() / "no-position.dcm";
  gdcm::Reader reader;
  reader.SetFileName((samples_dir() / "eCT_Supplemental.dcm").c_str());
  ASSERT_TRUE(reader.Read());
  gdcm::DataSet& ds = reader.GetFile().GetDataSet();
  gdcm::DataElement per_frame = ds.GetDataElement(gdcm::Tag(0x5200, 0x9230));
  gdcm::SmartPointer<gdcm::SequenceOfItems> items = per_frame.GetValueAsSQ();
  ASSERT_EQ(items->GetNumberOfItems(), 2u);
  for (unsigned n = 1; n <= 2; ++n) items->GetItem(n).GetNestedDataSet().Remove(gdcm::Tag(0x0020, 0x9113));
  per_frame.SetValue(*items);
  ds.Replace(per_frame);
  gdcm::Writer writer;
  writer.SetFile(reader.GetFile());
  writer.SetFileName(target.c_str());
  ASSERT_TRUE(writer.Write());
  expect_error([&] { read_volume(target); },
               {target.string(), ": PlanePositionSequence: frame 1: ImagePositionPatient missing"});
}

// Every encoding of emri_small (explicit little endian, big endian, RLE, JPEG 2000 lossless,
// JPEG-LS lossless), given the same geometry, reads the same voxels: the native pixel bytes of
// emri_small.dcm (12 bits stored), frames in stack order.
TEST(DicomMultiframe, EveryEncodingOfOneImageReadsTheSameVoxels) {
  REQUIRE_SAMPLES();
  const std::vector<std::uint16_t> truth = native_pixels(samples_dir() / "emri_small.dcm");
  ASSERT_EQ(truth.size(), 64u * 64u * 10u);
  const fs::path d = kScratch.test_dir();
  for (const char* name : {"emri_small.dcm", "emri_small_big_endian.dcm", "emri_small_RLE.dcm",
                           "emri_small_jpeg_2k_lossless.dcm", "emri_small_jpeg_ls_lossless.dcm"}) {
    SCOPED_TRACE(name);
    write_with_geometry(samples_dir() / name, d / name, 10);
    const Volume v = read_volume(d / name);
    ASSERT_EQ(v.pixel_type(), PixelType::UInt16);
    const ImageGeometry& g = v.geometry;
    ASSERT_EQ(g.size, (std::array<std::int64_t, 3>{64, 64, 10}));
    EXPECT_NEAR(g.spacing_mm[0], kColumnSpacing, 1e-9);
    EXPECT_NEAR(g.spacing_mm[1], kRowSpacing, 1e-9);
    EXPECT_NEAR(g.spacing_mm[2], kFrameGap, 1e-9);
    EXPECT_LT((g.origin_mm - kOrigin).norm(), 1e-9);
    EXPECT_LT((g.direction.col(2) - kNormal).norm(), 1e-9);
    // The placement rule at a corner of the last slice.
    const Eigen::Vector3d corner = kOrigin + 9 * kFrameGap * kNormal + 63 * kColumnSpacing * kRow + 63 * kRowSpacing * kColumn;
    EXPECT_LT((g.world_from_index(Eigen::Vector3d(63, 63, 9)) - corner).norm(), 1e-9);
    std::int64_t differ = 0;
    for (unsigned frame = 0; frame < 10; ++frame)
      for (unsigned j = 0; j < 64; ++j)
        for (unsigned i = 0; i < 64; ++i)
          differ += v.value(i, j, kStackPosition[frame]) != (truth[(frame * 64 + j) * 64 + i] & 0x0fff);
    EXPECT_EQ(differ, 0);
  }
}

// Each frame's own Pixel Value Transformation applies to that frame (float32 modality values,
// exact: stored values below 4096 times small integers).
TEST(DicomMultiframe, PerFrameRescaleAppliesFrameByFrame) {
  REQUIRE_SAMPLES();
  const std::vector<std::uint16_t> truth = native_pixels(samples_dir() / "emri_small.dcm");
  const fs::path file = kScratch.test_dir() / "rescaled.dcm";
  write_with_geometry(samples_dir() / "emri_small_jpeg_ls_lossless.dcm", file, 10, true);
  const Volume v = read_volume(file);
  ASSERT_EQ(v.pixel_type(), PixelType::Float32);
  std::int64_t differ = 0;
  for (unsigned frame = 0; frame < 10; ++frame)
    for (unsigned j = 0; j < 64; ++j)
      for (unsigned i = 0; i < 64; ++i)
        differ += v.value(i, j, kStackPosition[frame]) !=
                  double(truth[(frame * 64 + j) * 64 + i] & 0x0fff) * (frame + 1) - double(frame);
  EXPECT_EQ(differ, 0);
}

// The voxel limit is applied to the frames the header declares, before anything is decoded; a
// header whose frame count disagrees with its functional groups is refused.
TEST(DicomMultiframe, LimitsAndFrameCountAreCheckedBeforeDecoding) {
  REQUIRE_SAMPLES();
  const fs::path d = kScratch.test_dir();
  write_with_geometry(samples_dir() / "emri_small_RLE.dcm", d / "a.dcm", 10);
  ReadLimits limits;
  limits.max_voxels = 64 * 64 * 10 - 1;
  expect_error([&] { read_dicom_file(d / "a.dcm", limits); }, {"a.dcm", "exceeds"});
  limits.max_voxels = 64 * 64 * 10;
  EXPECT_EQ(read_dicom_file(d / "a.dcm", limits).geometry.size[2], 10);
  gdcm::Reader reader;
  reader.SetFileName((d / "a.dcm").c_str());
  ASSERT_TRUE(reader.Read());
  reader.GetFile().GetDataSet().Replace(dicom_text(0x0028, 0x0008, gdcm::VR::IS, "60000"));
  gdcm::Writer writer;
  writer.SetFile(reader.GetFile());
  writer.SetFileName((d / "b.dcm").c_str());
  ASSERT_TRUE(writer.Write());
  expect_error([&] { read_volume(d / "b.dcm"); },
               {"b.dcm: PerFrameFunctionalGroupsSequence: 10 items for 60000 frames (NumberOfFrames)"});
}

// MR2_J2KR.dcm: one 1024 x 1024 MR slice in JPEG 2000 lossless, as a file. Its data set (quoted):
// ImagePositionPatient "-180.058222\-97.147766\112.827990", ImageOrientationPatient
// "0.569486\0.822001\0\-0\0\-1", PixelSpacing "0.195313\0.195313", SpacingBetweenSlices 6.6 (the
// one-slice volume's spacing; SliceThickness 6), rescale
// slope 3.774114 intercept 0.000061.
TEST(DicomMultiframe, Jpeg2000SliceFileDecodes) {
  REQUIRE_SAMPLES();
  const fs::path file = samples_dir() / "MR2_J2KR.dcm";
  const Volume v = read_volume(file);
  const ImageGeometry& g = v.geometry;
  ASSERT_EQ(g.size, (std::array<std::int64_t, 3>{1024, 1024, 1}));
  EXPECT_NEAR(g.spacing_mm[0], 0.195313, 1e-9);
  EXPECT_NEAR(g.spacing_mm[2], 6.6, 1e-9);
  EXPECT_LT((g.origin_mm - Eigen::Vector3d(-180.058222, -97.147766, 112.827990)).norm(), 1e-9);
  const Eigen::Vector3d row = Eigen::Vector3d(0.569486, 0.822001, 0).normalized();
  EXPECT_LT((g.direction.col(0) - row).norm(), 1e-12);
  EXPECT_LT((g.direction.col(1) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  const GdcmImage ref = gdcm_image(file);
  std::int64_t differ = 0, nonzero = 0;
  for (unsigned j = 0; j < 1024; ++j)
    for (unsigned i = 0; i < 1024; ++i) {
      const float expected = static_cast<float>(ref.at(i, j, 0) * 3.774114 + 0.000061);
      differ += v.value(i, j, 0) != expected;
      nonzero += ref.at(i, j, 0) != 0;
    }
  EXPECT_EQ(differ, 0);
  EXPECT_GT(nonzero, 100000);
}

// A series of JPEG 2000 slices: MR2_J2KR.dcm twice, the copy moved 6.6 mm along the normal (its
// pixels untouched), reads both slices as GDCM decodes them.
TEST(DicomMultiframe, Jpeg2000SeriesDecodes) {
  REQUIRE_SAMPLES();
  const fs::path d = kScratch.test_dir();
  const fs::path source = samples_dir() / "MR2_J2KR.dcm";
  fs::copy_file(source, d / "a.dcm");
  const Eigen::Vector3d origin(-180.058222, -97.147766, 112.827990);
  const Eigen::Vector3d normal = Eigen::Vector3d(0.569486, 0.822001, 0).normalized().cross(Eigen::Vector3d(0, 0, -1));
  {
    gdcm::Reader reader;
    reader.SetFileName(source.c_str());
    ASSERT_TRUE(reader.Read());
    gdcm::DataSet& ds = reader.GetFile().GetDataSet();
    ds.Replace(dicom_text(0x0020, 0x0032, gdcm::VR::DS, ds3(origin + 6.6 * normal)));
    ds.Replace(dicom_text(0x0008, 0x0018, gdcm::VR::UI, "1.2.826.0.1.3680043.2.1125.77.99"));
    gdcm::Writer writer;
    writer.SetFile(reader.GetFile());
    writer.SetFileName((d / "b.dcm").c_str());
    ASSERT_TRUE(writer.Write());
  }
  const Volume v = read_volume(d);
  ASSERT_EQ(v.geometry.size, (std::array<std::int64_t, 3>{1024, 1024, 2}));
  EXPECT_NEAR(v.geometry.spacing_mm[2], 6.6, 1e-5);  // positions written with 10 digits
  EXPECT_LT((v.geometry.origin_mm - origin).norm(), 1e-9);
  const GdcmImage ref = gdcm_image(source);
  std::int64_t differ = 0;
  for (unsigned k = 0; k < 2; ++k)
    for (unsigned j = 0; j < 1024; ++j)
      for (unsigned i = 0; i < 1024; ++i)
        differ += v.value(i, j, k) != static_cast<float>(ref.at(i, j, 0) * 3.774114 + 0.000061);
  EXPECT_EQ(differ, 0);
}

// A multi-frame file beside a series in one folder is a series of its own, chosen by --series.
TEST(DicomMultiframe, MultiframeFileInAFolderIsChosenBySeries) {
  REQUIRE_SAMPLES();
  const fs::path d = kScratch.test_dir();
  write_with_geometry(samples_dir() / "emri_small_RLE.dcm", d / "enhanced.dcm", 10);
  fs::copy_file(samples_dir() / "eCT_Supplemental.dcm", d / "ct.dcm");
  expect_error([&] { read_volume(d); }, {d.string(), ": SeriesInstanceUID: 2 series in one folder", "--series"});
  VolumeReadOptions o;
  o.dicom_series = "301";  // emri's SeriesNumber
  const Volume v = read_volume(d, o);
  EXPECT_EQ(v.geometry.size, (std::array<std::int64_t, 3>{64, 64, 10}));
  o.dicom_series = "3";  // eCT's
  EXPECT_EQ(read_volume(d, o).geometry.size, (std::array<std::int64_t, 3>{512, 512, 2}));
}
