// DICOM series: synthetic series are written element by element with gdcm::Writer (so the test,
// not GDCM's image model, decides every attribute), then read back. Truths: the pixel values
// written (exact), the DICOM placement rule of PS3.3 C.7.6.2.1.1
//   world = ImagePositionPatient + i * column spacing * row cosine + j * row spacing * column cosine
// (within 1e-6 mm; all written decimals are exact), and the malformed series' error messages.
#include <gtest/gtest.h>
#include <unistd.h>

#include <gdcmDataElement.h>
#include <gdcmDataSet.h>
#include <gdcmFile.h>
#include <gdcmImageChangeTransferSyntax.h>
#include <gdcmImageReader.h>
#include <gdcmImageWriter.h>
#include <gdcmItem.h>
#include <gdcmReader.h>
#include <gdcmSequenceOfItems.h>
#include <gdcmTag.h>
#include <gdcmTransferSyntax.h>
#include <gdcmVR.h>
#include <gdcmWriter.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/volume_io/dicom_layout.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "tests/support/scratch.hpp"

namespace fs = std::filesystem;
using namespace endoproto;

namespace {

// prefix + n, built by appending (GCC 12 warns falsely on "literal" + std::string&&).
std::string numbered(const char* prefix, long n) {
  std::string s = prefix;
  s += std::to_string(n);
  return s;
}

const endoproto::testing::ScratchFolder kScratch("dicom-series");

// A fresh, empty folder per test.
fs::path scratch_dir() { return kScratch.test_dir(); }

constexpr int kRows = 4, kColumns = 6, kSlices = 6;
constexpr double kSliceSpacing = 1.25;

// A rotated orientation whose cosines are exact short decimals: row x column = (0.64, -0.48, 0.6).
const Eigen::Vector3d kRowCosine(0.6, 0.8, 0.0);
const Eigen::Vector3d kColumnCosine(-0.48, 0.36, 0.8);
const Eigen::Vector3d kNormal(0.64, -0.48, 0.6);
const Eigen::Vector3d kOrigin(-102.5, 37.25, 12.0);
// PixelSpacing "0.7\0.9": 0.7 mm between rows (along j), 0.9 mm between columns (along i).
constexpr double kRowSpacing = 0.7, kColumnSpacing = 0.9;

struct SliceSpec {
  Eigen::Vector3d position;
  int rows = kRows, columns = kColumns;
  int pixel_representation = 0;
  int bits_stored = 16;
  std::string series_uid = "1.2.826.0.1.3680043.2.1125.77.1";
  std::string series_number, series_description;  // written when not empty
  std::string slope, intercept;  // written when not empty
  std::string frames;            // NumberOfFrames, written when not empty
  int instance_number = 1;
  bool truncate_pixels = false;
  gdcm::TransferSyntax::TSType syntax = gdcm::TransferSyntax::ExplicitVRLittleEndian;
  bool with_sequence = false;  // a ReferencedImageSequence of two items, of undefined length
  std::function<std::uint16_t(int i, int j)> pixel;
};

std::string decimal(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

std::string ds3(const Eigen::Vector3d& v) { return decimal(v[0]) + "\\" + decimal(v[1]) + "\\" + decimal(v[2]); }

void put(gdcm::DataSet& ds, std::uint16_t group, std::uint16_t element, gdcm::VR vr, std::string value) {
  if (value.size() % 2) value += (vr == gdcm::VR::UI ? '\0' : ' ');  // DICOM values have even length
  gdcm::DataElement de(gdcm::Tag(group, element));
  de.SetVR(vr);
  de.SetByteValue(value.data(), static_cast<std::uint32_t>(value.size()));
  ds.Insert(de);
}

void put_us(gdcm::DataSet& ds, std::uint16_t group, std::uint16_t element, int value) {
  const std::uint16_t v = static_cast<std::uint16_t>(value);
  const char bytes[2] = {static_cast<char>(v & 0xff), static_cast<char>(v >> 8)};
  gdcm::DataElement de(gdcm::Tag(group, element));
  de.SetVR(gdcm::VR::US);
  de.SetByteValue(bytes, 2);
  ds.Insert(de);
}

void write_slice(const fs::path& path, const SliceSpec& s, int index) {
  gdcm::Writer w;
  gdcm::File& file = w.GetFile();
  file.GetHeader().SetDataSetTransferSyntax(s.syntax);
  gdcm::DataSet& ds = file.GetDataSet();
  if (s.with_sequence) {
    gdcm::SmartPointer<gdcm::SequenceOfItems> items = new gdcm::SequenceOfItems;
    items->SetLengthToUndefined();
    for (int n = 0; n < 2; ++n) {
      gdcm::Item item;
      item.SetVLToUndefined();
      put(item.GetNestedDataSet(), 0x0008, 0x1150, gdcm::VR::UI, "1.2.840.10008.5.1.4.1.1.4");
      put(item.GetNestedDataSet(), 0x0008, 0x1155, gdcm::VR::UI, numbered("1.2.826.0.1.3680043.2.1125.77.9.", n));
      items->AddItem(item);
    }
    gdcm::DataElement sq(gdcm::Tag(0x0008, 0x1140));
    sq.SetVR(gdcm::VR::SQ);
    sq.SetValue(*items);
    sq.SetVLToUndefined();
    ds.Insert(sq);
  }
  put(ds, 0x0008, 0x0016, gdcm::VR::UI, "1.2.840.10008.5.1.4.1.1.4");  // MR Image Storage
  put(ds, 0x0008, 0x0018, gdcm::VR::UI, numbered("1.2.826.0.1.3680043.2.1125.77.2.", index));
  put(ds, 0x0008, 0x0060, gdcm::VR::CS, "MR");
  put(ds, 0x0010, 0x0010, gdcm::VR::PN, "Phantom^Synthetic");
  put(ds, 0x0020, 0x000d, gdcm::VR::UI, "1.2.826.0.1.3680043.2.1125.77.3");
  put(ds, 0x0020, 0x000e, gdcm::VR::UI, s.series_uid);
  if (!s.series_number.empty()) put(ds, 0x0020, 0x0011, gdcm::VR::IS, s.series_number);
  if (!s.series_description.empty()) put(ds, 0x0008, 0x103e, gdcm::VR::LO, s.series_description);
  put(ds, 0x0020, 0x0013, gdcm::VR::IS, std::to_string(s.instance_number));
  put(ds, 0x0020, 0x0032, gdcm::VR::DS, ds3(s.position));
  put(ds, 0x0020, 0x0037, gdcm::VR::DS, ds3(kRowCosine) + "\\" + ds3(kColumnCosine));
  put_us(ds, 0x0028, 0x0002, 1);
  put(ds, 0x0028, 0x0004, gdcm::VR::CS, "MONOCHROME2");
  if (!s.frames.empty()) put(ds, 0x0028, 0x0008, gdcm::VR::IS, s.frames);
  put_us(ds, 0x0028, 0x0010, s.rows);
  put_us(ds, 0x0028, 0x0011, s.columns);
  put(ds, 0x0028, 0x0030, gdcm::VR::DS, decimal(kRowSpacing) + "\\" + decimal(kColumnSpacing));
  put_us(ds, 0x0028, 0x0100, 16);
  put_us(ds, 0x0028, 0x0101, s.bits_stored);
  put_us(ds, 0x0028, 0x0102, s.bits_stored - 1);
  put_us(ds, 0x0028, 0x0103, s.pixel_representation);
  if (!s.intercept.empty()) put(ds, 0x0028, 0x1052, gdcm::VR::DS, s.intercept);
  if (!s.slope.empty()) put(ds, 0x0028, 0x1053, gdcm::VR::DS, s.slope);
  std::string pixels;
  for (int j = 0; j < s.rows; ++j)
    for (int i = 0; i < s.columns; ++i) {
      const std::uint16_t v = s.pixel(i, j);
      pixels += static_cast<char>(v & 0xff);
      pixels += static_cast<char>(v >> 8);
    }
  if (s.truncate_pixels) pixels.resize(pixels.size() / 2);
  gdcm::DataElement pd(gdcm::Tag(0x7fe0, 0x0010));
  pd.SetVR(gdcm::VR::OW);
  pd.SetByteValue(pixels.data(), static_cast<std::uint32_t>(pixels.size()));
  ds.Insert(pd);
  w.SetFileName(path.c_str());
  ASSERT_TRUE(w.Write()) << path;
}

// Stored value written at (i, j) of the slice at stack position k (k = 0 lowest along the normal).
std::uint16_t stored(int i, int j, int k) { return static_cast<std::uint16_t>((31 * i + 1009 * j + 7919 * k) % 65536); }

// File names in no relation to the position order, and InstanceNumber reversed, so only
// ImagePositionPatient can give the right order.
const int kFileOrder[kSlices] = {3, 0, 5, 1, 4, 2};

std::vector<SliceSpec> regular_series() {
  std::vector<SliceSpec> s(kSlices);
  for (int k = 0; k < kSlices; ++k) {
    s[k].position = kOrigin + k * kSliceSpacing * kNormal;
    s[k].instance_number = kSlices - k;
    s[k].pixel = [k](int i, int j) { return stored(i, j, k); };
  }
  return s;
}

void write_series(const fs::path& d, const std::vector<SliceSpec>& s) {
  for (size_t k = 0; k < s.size(); ++k)
    write_slice(d / numbered("IM", kFileOrder[k % kSlices] + 10 * long(k / kSlices)), s[k], int(k));
}

void expect_error(const std::function<void()>& read, const std::vector<std::string>& parts) {
  try {
    read();
    ADD_FAILURE() << "expected a FormatError";
  } catch (const FormatError& e) {
    const std::string msg = e.what();
    for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
  }
}

void expect_geometry(const Volume& v) {
  const ImageGeometry& g = v.geometry;
  ASSERT_EQ(g.size, (std::array<std::int64_t, 3>{kColumns, kRows, kSlices}));
  EXPECT_NEAR(g.spacing_mm[0], kColumnSpacing, 1e-9);
  EXPECT_NEAR(g.spacing_mm[1], kRowSpacing, 1e-9);
  EXPECT_NEAR(g.spacing_mm[2], kSliceSpacing, 1e-9);
  EXPECT_LT((g.origin_mm - kOrigin).norm(), 1e-6);
  EXPECT_LT((g.direction.col(0) - kRowCosine).norm(), 1e-6);
  EXPECT_LT((g.direction.col(1) - kColumnCosine).norm(), 1e-6);
  EXPECT_LT((g.direction.col(2) - kNormal).norm(), 1e-6);
  // The DICOM placement of pixel (i, j) of slice k, against the volume's index-to-world map.
  for (int k = 0; k < kSlices; ++k)
    for (int j : {0, kRows - 1})
      for (int i : {0, kColumns - 1}) {
        const Eigen::Vector3d dicom = kOrigin + k * kSliceSpacing * kNormal + i * kColumnSpacing * kRowCosine +
                                      j * kRowSpacing * kColumnCosine;
        EXPECT_LT((g.world_from_index(Eigen::Vector3d(i, j, k)) - dicom).norm(), 1e-6) << i << "," << j << "," << k;
      }
}

}  // namespace

TEST(DicomSeries, ShuffledRotatedUInt16SeriesIsPlacedByPosition) {
  const fs::path d = scratch_dir();
  write_series(d, regular_series());
  const Volume v = read_dicom_series(d);
  ASSERT_EQ(v.pixel_type(), PixelType::UInt16);
  expect_geometry(v);
  for (int k = 0; k < kSlices; ++k)
    for (int j = 0; j < kRows; ++j)
      for (int i = 0; i < kColumns; ++i) ASSERT_EQ(v.value(i, j, k), stored(i, j, k)) << i << "," << j << "," << k;
}

TEST(DicomSeries, SignedPixelsGiveInt16) {
  const fs::path d = scratch_dir();
  auto s = regular_series();
  for (auto& slice : s) slice.pixel_representation = 1;
  write_series(d, s);
  const Volume v = read_dicom_series(d);
  ASSERT_EQ(v.pixel_type(), PixelType::Int16);
  expect_geometry(v);
  for (int k = 0; k < kSlices; ++k)
    for (int j = 0; j < kRows; ++j)
      for (int i = 0; i < kColumns; ++i)
        ASSERT_EQ(v.value(i, j, k), static_cast<std::int16_t>(stored(i, j, k))) << i << "," << j << "," << k;
}

TEST(DicomSeries, BitsAboveBitsStoredAreIgnoredAndSignExtended) {
  // 12 stored bits, signed: 0xFFB is -5; the top nibble holds unrelated bits (as overlays did).
  const fs::path d = scratch_dir();
  auto s = regular_series();
  for (auto& slice : s) {
    slice.pixel_representation = 1;
    slice.bits_stored = 12;
    slice.pixel = [](int i, int) { return static_cast<std::uint16_t>(i % 2 ? 0xAFFB : 0x5123); };
  }
  write_series(d, s);
  const Volume v = read_dicom_series(d);
  ASSERT_EQ(v.pixel_type(), PixelType::Int16);
  EXPECT_EQ(v.value(1, 0, 0), -5);
  EXPECT_EQ(v.value(0, 2, 3), 0x123);
}

TEST(DicomSeries, RescaleGivesFloat32ModalityValues) {
  const fs::path d = scratch_dir();
  auto s = regular_series();
  for (auto& slice : s) {
    slice.slope = "2";
    slice.intercept = "-1000";
  }
  write_series(d, s);
  const Volume v = read_dicom_series(d);
  ASSERT_EQ(v.pixel_type(), PixelType::Float32);
  expect_geometry(v);
  for (int k = 0; k < kSlices; ++k)
    for (int j = 0; j < kRows; ++j)
      for (int i = 0; i < kColumns; ++i)
        ASSERT_EQ(v.value(i, j, k), 2.0 * stored(i, j, k) - 1000.0) << i << "," << j << "," << k;
}

TEST(DicomSeries, NonDicomFilesBesideTheSeriesAreSkipped) {
  const fs::path d = scratch_dir();
  write_series(d, regular_series());
  write_file_atomic(d / "README.txt", "acquired on a phantom\n");
  write_file_atomic(d / "DICOMDIR-like.bin", std::string(300, '\x01'));
  const Volume v = read_dicom_series(d);
  EXPECT_EQ(v.geometry.size[2], kSlices);
  EXPECT_EQ(v.value(2, 1, 4), stored(2, 1, 4));
}

TEST(DicomSeries, SingleSliceUsesUnitSpacingWithoutHints) {
  const fs::path d = scratch_dir();
  write_slice(d / "only", regular_series()[2], 0);
  const Volume v = read_dicom_series(d);
  EXPECT_EQ(v.geometry.size[2], 1);
  EXPECT_LT((v.geometry.origin_mm - (kOrigin + 2 * kSliceSpacing * kNormal)).norm(), 1e-6);
  EXPECT_EQ(v.geometry.spacing_mm[2], 1.0);
  EXPECT_EQ(v.value(5, 3, 0), stored(5, 3, 2));
}

TEST(DicomSeries, UnevenSpacingIsRefused) {
  const fs::path d = scratch_dir();
  auto s = regular_series();
  s[5].position += 0.5 * kNormal;  // last gap 1.75 mm
  write_series(d, s);
  expect_error([&] { read_dicom_series(d); },
               {d.string(), "ImagePositionPatient: uneven slice spacing (min 1.25 mm, max 1.75 mm)"});
}

TEST(DicomSeries, MissingSliceIsUnevenSpacing) {
  const fs::path d = scratch_dir();
  auto s = regular_series();
  s.erase(s.begin() + 3);
  write_series(d, s);
  expect_error([&] { read_dicom_series(d); }, {"ImagePositionPatient: uneven slice spacing (min 1.25 mm, max 2.5 mm)"});
}

TEST(DicomSeries, TiltedStackIsRefused) {
  const fs::path d = scratch_dir();
  auto s = regular_series();
  for (int k = 0; k < kSlices; ++k) s[k].position += k * 0.2 * kRowCosine;  // sheared along the rows
  write_series(d, s);
  expect_error([&] { read_dicom_series(d); },
               {d.string(), "ImagePositionPatient: slices not stacked along the normal (gantry tilt?)"});
}

TEST(DicomSeries, DuplicatePositionIsRefused) {
  const fs::path d = scratch_dir();
  auto s = regular_series();
  s[4].position = s[3].position;
  write_series(d, s);
  expect_error([&] { read_dicom_series(d); }, {"ImagePositionPatient", "duplicate slice"});
}

TEST(DicomSeries, MixedSizesNameTheFileAndField) {
  const fs::path d = scratch_dir();
  auto s = regular_series();
  s[2].rows = kRows + 1;
  write_series(d, s);
  const std::string odd = (d / numbered("IM", kFileOrder[2])).string();
  expect_error([&] { read_dicom_series(d); }, {odd, ": Rows:", "5 rows"});
}

// A scanner's export: the angiogram beside a localiser of three 8 x 5 slices 10 mm apart.
std::vector<SliceSpec> export_folder() {
  auto s = regular_series();
  for (auto& slice : s) {
    slice.series_number = "5";
    slice.series_description = "CTA Thorax 1.25mm";
  }
  for (int k = 0; k < 3; ++k) {
    SliceSpec l;
    l.position = kOrigin + k * 10.0 * kNormal;
    l.rows = 5;
    l.columns = 8;
    l.series_uid = "1.2.826.0.1.3680043.2.1125.77.9";
    l.series_number = "1";
    l.series_description = "Localiser";
    l.pixel = [](int, int) { return std::uint16_t(7); };
    s.push_back(l);
  }
  return s;
}

TEST(DicomSeries, SeveralSeriesAreRefusedWithTheirListing) {
  const fs::path d = scratch_dir();
  write_series(d, export_folder());
  try {
    read_dicom_series(d);
    ADD_FAILURE() << "expected a FormatError";
  } catch (const FormatError& e) {
    EXPECT_EQ(std::string(e.what()), d.string() + ": SeriesInstanceUID: 2 series in one folder; choose one with "
                                                  "--series and its SeriesInstanceUID, SeriesNumber or SeriesDescription:");
    // The lines printed after it: one per series, by series number, with its size (columns x
    // rows x slices) and spacing (i x j x k).
    EXPECT_EQ(e.detail(),
              "  series 1 \"Localiser\": 8 x 5 x 3, spacing 0.9 x 0.7 x 10 mm, 3 files, UID "
              "1.2.826.0.1.3680043.2.1125.77.9\n"
              "  series 5 \"CTA Thorax 1.25mm\": 6 x 4 x 6, spacing 0.9 x 0.7 x 1.25 mm, 6 files, UID "
              "1.2.826.0.1.3680043.2.1125.77.1\n");
  }
}

TEST(DicomSeries, SeriesIsChosenByUidNumberOrDescription) {
  const fs::path d = scratch_dir();
  write_series(d, export_folder());
  for (const char* name : {"1.2.826.0.1.3680043.2.1125.77.1", "5", "CTA Thorax 1.25mm", "cta thorax 1.25MM"}) {
    SCOPED_TRACE(name);
    VolumeReadOptions o;
    o.dicom_series = name;
    const Volume v = read_volume(d, o);
    expect_geometry(v);
    EXPECT_EQ(v.value(3, 2, 5), stored(3, 2, 5));
  }
  for (const char* name : {"1.2.826.0.1.3680043.2.1125.77.9", "1", "Localiser"}) {
    const Volume v = read_dicom_series(d, default_limits(), name);
    EXPECT_EQ(v.geometry.size, (std::array<std::int64_t, 3>{8, 5, 3})) << name;
    EXPECT_NEAR(v.geometry.spacing_mm[2], 10.0, 1e-9);
  }
}

TEST(DicomSeries, UnknownSeriesIsRefusedNamingIt) {
  const fs::path d = scratch_dir();
  write_series(d, export_folder());
  try {
    read_dicom_series(d, default_limits(), "Arterial phase");
    ADD_FAILURE() << "expected a FormatError";
  } catch (const FormatError& e) {
    EXPECT_EQ(std::string(e.what()), d.string() + ": --series: no series is \"Arterial phase\" (by SeriesInstanceUID, "
                                                  "SeriesNumber or SeriesDescription); the 2 here:");
    EXPECT_EQ(e.detail().rfind("  series 1 \"Localiser\": ", 0), 0u) << e.detail();
    EXPECT_NE(e.detail().find("\n  series 5 \"CTA Thorax 1.25mm\": "), std::string::npos) << e.detail();
  }
  // A folder of one series, and a value that is not its own.
  const fs::path one = d / "one";
  fs::create_directories(one);
  write_series(one, regular_series());
  expect_error([&] { read_dicom_series(one, default_limits(), "7"); }, {one.string(), "--series", "\"7\""});
  // On an input that is not DICOM.
  VolumeReadOptions o;
  o.dicom_series = "5";
  expect_error([&] { read_volume(one / "scan.mha", o); }, {"scan.mha: --series:", "not DICOM"});
  // A file named .dcm that is not DICOM.
  write_file_atomic(one / "notes.dcm", std::string(300, 'x'));
  expect_error([&] { read_volume(one / "notes.dcm"); }, {"notes.dcm: DataSet: is not a DICOM file"});
}

// A multi-frame file is a volume of its own, not a slice of the series it names.
TEST(DicomSeries, MultiFrameFileAmongTheSlicesOfItsSeriesIsRefused) {
  const fs::path d = scratch_dir();
  auto s = regular_series();
  s[0].frames = "3";
  write_series(d, s);
  expect_error([&] { read_dicom_series(d); }, {(d / numbered("IM", kFileOrder[0])).string(), "NumberOfFrames"});
}

TEST(DicomSeries, TruncatedPixelDataNamesTheFile) {
  const fs::path d = scratch_dir();
  auto s = regular_series();
  s[1].truncate_pixels = true;
  write_series(d, s);
  expect_error([&] { read_dicom_series(d); }, {(d / numbered("IM", kFileOrder[1])).string(), "PixelData"});
}

TEST(DicomSeries, JunkOnlyFolderSaysNoDicom) {
  const fs::path d = scratch_dir();
  write_file_atomic(d / "notes.txt", "not an image\n");
  std::string noise(4096, '\0');
  for (size_t n = 0; n < noise.size(); ++n) noise[n] = static_cast<char>((n * 2654435761u) >> 13);
  write_file_atomic(d / "noise.dcm", noise);
  expect_error([&] { read_dicom_series(d); }, {d.string(), "files", "no DICOM image"});
}

TEST(DicomSeries, OversizedSeriesIsRefusedBeforePixelsAreRead) {
  const fs::path d = scratch_dir();
  auto s = regular_series();
  s[0].truncate_pixels = true;  // would fail if pixels were read
  write_series(d, s);
  ReadLimits limits;
  limits.max_voxels = kRows * kColumns * (kSlices - 1);
  expect_error([&] { read_dicom_series(d, limits); }, {d.string(), ": size:", "exceeds the limit"});
}

TEST(DicomSeries, TruncatedFileNeverCrashesAndNamesTheFile) {
  // GDCM as packaged aborts on many of these cuts; the reader must turn each into an error.
  const fs::path d = scratch_dir();
  write_series(d, regular_series());
  const fs::path victim = d / numbered("IM", kFileOrder[4]);
  const std::string whole = read_file_bytes(victim, 1 << 20);
  for (size_t cut = 132; cut < whole.size(); cut += 23) {
    SCOPED_TRACE(numbered("cut at byte ", long(cut)));
    write_file_atomic(victim, whole.substr(0, cut));
    expect_error([&] { read_dicom_series(d); }, {victim.string() + ": "});
  }
  write_file_atomic(victim, whole);
  EXPECT_EQ(read_dicom_series(d).value(1, 1, 4), stored(1, 1, 4));
}

// Every layout the reader walks before GDCM (explicit and implicit VR, sequences and items of
// undefined length) reads the same voxels.
TEST(DicomSeries, ImplicitVrAndSequencesReadTheSame) {
  for (const auto syntax : {gdcm::TransferSyntax::ExplicitVRLittleEndian, gdcm::TransferSyntax::ImplicitVRLittleEndian}) {
    const fs::path d = scratch_dir() / numbered("syntax-", long(syntax));
    fs::create_directories(d);
    auto s = regular_series();
    for (auto& slice : s) {
      slice.syntax = syntax;
      slice.with_sequence = true;
    }
    write_series(d, s);
    // The data set is written as asked: in implicit VR, no VR follows the tag.
    const std::string bytes = read_file_bytes(d / numbered("IM", kFileOrder[0]), 1 << 20);
    const bool explicit_vr = bytes.find(std::string("\x20\x00\x32\x00" "DS", 6)) != std::string::npos;
    EXPECT_EQ(explicit_vr, syntax == gdcm::TransferSyntax::ExplicitVRLittleEndian);
    const Volume v = read_dicom_series(d);
    expect_geometry(v);
    EXPECT_EQ(v.value(3, 2, 5), stored(3, 2, 5)) << syntax;
  }
}

// GDCM re-encodes each slice of a series in one transfer syntax; the series reads the same voxels
// in every one. (GDCM's JPEG 2000 encoder fails on these 6 x 4 slices: a JPEG 2000 series is made
// from a real file in test_dicom_multiframe.)
void transcode(const fs::path& source, const fs::path& target, gdcm::TransferSyntax::TSType syntax) {
  gdcm::ImageReader reader;
  reader.SetFileName(source.c_str());
  ASSERT_TRUE(reader.Read()) << source;
  gdcm::ImageChangeTransferSyntax change;
  change.SetTransferSyntax(syntax);
  change.SetInput(reader.GetImage());
  ASSERT_TRUE(change.Change()) << gdcm::TransferSyntax::GetTSString(syntax);
  gdcm::ImageWriter writer;
  writer.SetFile(reader.GetFile());
  writer.SetImage(change.GetOutput());
  writer.SetFileName(target.c_str());
  ASSERT_TRUE(writer.Write()) << target;
}

TEST(DicomSeries, EveryTransferSyntaxReadsTheSameVoxels) {
  const fs::path root = scratch_dir();
  const fs::path plain = root / "plain";
  fs::create_directories(plain);
  write_series(plain, regular_series());
  for (const auto syntax : {gdcm::TransferSyntax::ExplicitVRBigEndian, gdcm::TransferSyntax::DeflatedExplicitVRLittleEndian,
                            gdcm::TransferSyntax::RLELossless, gdcm::TransferSyntax::JPEGLosslessProcess14_1,
                            gdcm::TransferSyntax::JPEGLSLossless}) {
    const std::string uid = gdcm::TransferSyntax::GetTSString(syntax);
    SCOPED_TRACE(uid);
    const fs::path d = root / numbered("syntax-", long(syntax));
    fs::create_directories(d);
    for (const auto& entry : fs::directory_iterator(plain)) transcode(entry.path(), d / entry.path().filename(), syntax);
    gdcm::Reader check;
    check.SetFileName((d / numbered("IM", kFileOrder[0])).c_str());
    ASSERT_TRUE(check.Read());
    EXPECT_EQ(check.GetFile().GetHeader().GetDataSetTransferSyntax(), gdcm::TransferSyntax(syntax));
    const Volume v = read_dicom_series(d);
    ASSERT_EQ(v.pixel_type(), PixelType::UInt16);
    expect_geometry(v);
    std::int64_t differ = 0;
    for (int k = 0; k < kSlices; ++k)
      for (int j = 0; j < kRows; ++j)
        for (int i = 0; i < kColumns; ++i) differ += v.value(i, j, k) != stored(i, j, k);
    EXPECT_EQ(differ, 0);
  }
}

// A length past the end of the file is found by the reader's own walk, before GDCM would allocate
// it: the message names the element and its declared length.
TEST(DicomSeries, ElementLongerThanTheFileIsRefusedBeforeGdcm) {
  const fs::path d = scratch_dir();
  write_series(d, regular_series());
  const fs::path victim = d / numbered("IM", kFileOrder[2]);
  std::string bytes = read_file_bytes(victim, 1 << 20);
  const std::size_t at = bytes.find(std::string("\x20\x00\x32\x00" "DS", 6));  // ImagePositionPatient
  ASSERT_NE(at, std::string::npos);
  bytes.replace(at + 6, 2, std::string("\xf0\xff", 2));
  write_file_atomic(victim, bytes);
  expect_error([&] { read_dicom_series(d); }, {victim.string(), "element (0020,0032)", "declares 65520 bytes"});
  // An element inside an item of the sequence.
  auto s = regular_series();
  for (auto& slice : s) slice.with_sequence = true;
  write_series(d, s);
  bytes = read_file_bytes(victim, 1 << 20);
  const std::size_t uid = bytes.find(std::string("\x08\x00\x55\x11" "UI", 6));  // ReferencedSOPInstanceUID
  ASSERT_NE(uid, std::string::npos);
  bytes.replace(uid + 6, 2, std::string("\xf0\xff", 2));
  write_file_atomic(victim, bytes);
  expect_error([&] { read_dicom_series(d); }, {victim.string(), "element (0008,1155)", "declares 65520 bytes"});
}

// The real contrast CT of ../shared/data/tcia-pancreas-ct (134 single-frame files, implicit VR),
// against its README: 512 x 512 x 134, pixel spacing 1.07421875 mm, slices 3 mm apart from
// z = 85.91 to 484.91 mm, axial (identity direction), HU = stored - 1000; the file names run in
// descending z. The top and bottom slices' voxels against GDCM's decode of their files.
TEST(DicomSeries, RealCtSeriesReadsAsItsReadmeSays) {
  const fs::path d = fs::path(ENDOPROTO_SHARED_DATA) / "tcia-pancreas-ct" / "dicom";
  if (!fs::exists(d / "1-001.dcm")) {
    if (std::getenv("CI")) FAIL() << "real data missing: " << d;
    GTEST_SKIP() << "real data missing: " << d;
  }
  const Volume v = read_volume(d);
  const ImageGeometry& g = v.geometry;
  ASSERT_EQ(g.size, (std::array<std::int64_t, 3>{512, 512, 134}));
  ASSERT_EQ(v.pixel_type(), PixelType::Float32);
  EXPECT_EQ(g.spacing_mm[0], 1.07421875);
  EXPECT_EQ(g.spacing_mm[1], 1.07421875);
  EXPECT_NEAR(g.spacing_mm[2], 3.0, 1e-9);
  EXPECT_NEAR(g.origin_mm[2], 85.91, 1e-9);
  EXPECT_NEAR(g.world_from_index(Eigen::Vector3d(0, 0, 133))[2], 484.91, 1e-9);
  EXPECT_LT((g.direction - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  for (const auto& [file, k] : {std::pair<const char*, int>{"1-001.dcm", 133}, {"1-134.dcm", 0}}) {
    gdcm::ImageReader reader;
    reader.SetFileName((d / file).c_str());
    ASSERT_TRUE(reader.Read());
    std::vector<char> buffer(reader.GetImage().GetBufferLength());
    ASSERT_EQ(buffer.size(), 512u * 512u * 2u);
    ASSERT_TRUE(reader.GetImage().GetBuffer(buffer.data()));
    std::int64_t differ = 0;
    for (int j = 0; j < 512; ++j)
      for (int i = 0; i < 512; ++i) {
        std::uint16_t stored;
        std::memcpy(&stored, buffer.data() + 2 * (j * 512 + i), 2);
        differ += v.value(i, j, k) != double(stored) - 1000.0;
      }
    EXPECT_EQ(differ, 0) << file;
  }
}

// Files from real scanners (Siemens MR with private CSA headers, sequences of undefined length,
// an icon's encapsulated pixels inside a sequence, JPEG 2000 pixel data), shipped as test data by
// nibabel and as an example by GDCM (both installed by scripts/install-deps): the reader's
// layout walk finds nothing wrong in any of them.
TEST(DicomSeries, LayoutWalkAcceptsRealScannerFiles) {
  std::vector<fs::path> files;
  for (const char* dir : {"/usr/lib/python3/dist-packages/nibabel/tests/data",
                          "/usr/lib/python3/dist-packages/nibabel/nicom/tests/data", "/usr/share/doc/libgdcm3.0/examples"}) {
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
      if (it->path().extension() == ".dcm") files.push_back(it->path());
  }
  if (files.empty()) GTEST_SKIP() << "neither nibabel's test data nor GDCM's examples are installed";
  for (const fs::path& f : files) {
    const auto fault = dicom_layout_fault(f);
    EXPECT_FALSE(fault) << f << ": " << fault->field << ": " << fault->message;
  }
  EXPECT_GE(files.size(), 5u);
}
