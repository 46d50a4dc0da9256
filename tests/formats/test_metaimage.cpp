// MetaImage (.mha/.mhd): round trips, ITK's TransformMatrix convention, hand-written headers,
// the real VMTK aorta, malformed inputs; and the read_volume/write_volume dispatch.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <set>

#include "formats/volume_io/raw_voxels.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "formats/zlib_codec.hpp"
#include "tests/formats/volume_fixtures.hpp"

using namespace endoproto;
using namespace endoproto::test;

namespace {

// Header text of a written file: everything up to and including the ElementDataFile line.
std::string header_of(const fs::path& p) {
  const std::string all = read_all(p);
  const size_t at = all.find("ElementDataFile");
  return all.substr(0, all.find('\n', at) + 1);
}

std::string field_value(const std::string& header, const std::string& key) {
  const size_t at = header.find(key + " = ");
  if (at == std::string::npos) return {};
  const size_t start = at + key.size() + 3;
  return header.substr(start, header.find('\n', start) - start);
}

std::string le16(std::uint16_t x) { return {char(x & 0xff), char(x >> 8)}; }

}  // namespace

// Truth: the volume written. Values bit-exact; geometry written as shortest round-trip decimals,
// so it reads back exactly (tolerance 0).
TEST(MetaImage, RoundTripEveryTypeAttachedAndDetachedCompressedOrNot) {
  ScratchDir dir("mha");
  for (const PixelType t : kAllPixelTypes) {
    for (const char* ext : {".mha", ".mhd"}) {
      for (const bool compress : {true, false}) {
        SCOPED_TRACE(std::string(pixel_type_name(t)) + ext + (compress ? " zlib" : " raw"));
        const Volume v = pattern_volume(t);
        const fs::path p = dir / (std::string("v_") + pixel_type_name(t) + (compress ? "_z" : "_r") + ext);
        write_metaimage(p, v, compress);
        const Volume r = read_metaimage(p);
        expect_same_voxels(v, r);
        expect_geometry_near(v.geometry, r.geometry, 0.0, 0.0);
      }
    }
  }
  // Every write went through a temporary name: only the files themselves remain, and each .mhd
  // has exactly its own sibling data file.
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir.path())) names.insert(e.path().filename().string());
  EXPECT_EQ(names.size(), 4u * (2 + 2 * 2));
  EXPECT_TRUE(names.count("v_int16_z.zraw"));
  EXPECT_TRUE(names.count("v_int16_r.raw"));
  for (const auto& n : names) EXPECT_EQ(n.find(".tmp"), std::string::npos) << n;
}

// Truth: ITK's MetaImageIO writes TransformMatrix[a * 3 + r] = direction(r, a), i.e. one index
// axis (one direction column) after another, and reads it back the same way.
TEST(MetaImage, TransformMatrixListsOneDirectionColumnPerAxis) {
  ScratchDir dir("mha");
  const fs::path p = dir / "t.mha";
  write_all(p,
            "ObjectType = Image\nNDims = 3\nDimSize = 2 1 1\nElementType = MET_UCHAR\n"
            "TransformMatrix = 0 1 0 -1 0 0 0 0 1\nElementDataFile = LOCAL\n\x01\x02");
  const Volume v = read_metaimage(p);
  EXPECT_EQ(v.geometry.direction.col(0), Eigen::Vector3d(0, 1, 0));   // axis i runs along +y
  EXPECT_EQ(v.geometry.direction.col(1), Eigen::Vector3d(-1, 0, 0));  // axis j along -x

  // The writer follows the same order for a non-symmetric rotation.
  const Volume rot = pattern_volume(PixelType::UInt8);
  write_metaimage(dir / "rot.mha", rot, false);
  const std::string matrix_text = field_value(header_of(dir / "rot.mha"), "TransformMatrix");
  const auto m = split_whitespace(matrix_text);
  ASSERT_EQ(m.size(), 9u);
  for (int a = 0; a < 3; ++a)
    for (int r = 0; r < 3; ++r) EXPECT_EQ(*parse_double(m[3 * a + r]), rot.geometry.direction(r, a));
}

// Truth: ITK's codes, the side each axis comes FROM: identity in LPS is "RAI", and the VMTK
// aorta's diag(-1, -1, 1) is written "LPI" in its own header.
TEST(MetaImage, WriterStatesAnatomicalOrientationAsItkDoes) {
  ScratchDir dir("mha");
  Volume v = make_volume(ImageGeometry{{2, 2, 2}}, PixelType::UInt8);
  write_metaimage(dir / "a.mha", v, false);
  const std::string h = header_of(dir / "a.mha");
  EXPECT_EQ(field_value(h, "AnatomicalOrientation"), "RAI");
  EXPECT_EQ(field_value(h, "ObjectType"), "Image");
  EXPECT_EQ(field_value(h, "CenterOfRotation"), "0 0 0");
  EXPECT_EQ(field_value(h, "ElementDataFile"), "LOCAL");
  v.geometry.direction = Eigen::Vector3d(-1, -1, 1).asDiagonal();
  write_metaimage(dir / "b.mha", v, true);
  EXPECT_EQ(field_value(header_of(dir / "b.mha"), "AnatomicalOrientation"), "LPI");
  // An axis permutation: i along S, j along R->L, k along A->P.
  v.geometry.direction << 0, 1, 0, 0, 0, 1, 1, 0, 0;
  write_metaimage(dir / "c.mha", v, true);
  EXPECT_EQ(field_value(header_of(dir / "c.mha"), "AnatomicalOrientation"), "IRA");
}

// Truth: values hand-encoded in the test; geometry from the header text.
TEST(MetaImage, ReadsHandWrittenVariants) {
  ScratchDir dir("mha");
  {  // Big-endian shorts, ElementSize fallback, Origin alias, header lines in any order.
    write_all(dir / "be.mha",
              "NDims = 3\nElementType = MET_SHORT\nDimSize = 2 1 1\nElementSize = 2 3 4\n"
              "Origin = 1 2 3\nBinaryDataByteOrderMSB = True\nElementDataFile = LOCAL\n"
              "\x01\x02\xff\xfe");
    const Volume v = read_metaimage(dir / "be.mha");
    ASSERT_EQ(v.pixel_type(), PixelType::Int16);
    EXPECT_EQ(v.as<std::int16_t>()[0], 0x0102);
    EXPECT_EQ(v.as<std::int16_t>()[1], -2);
    EXPECT_EQ(v.geometry.spacing_mm, Eigen::Vector3d(2, 3, 4));
    EXPECT_EQ(v.geometry.origin_mm, Eigen::Vector3d(1, 2, 3));
  }
  {  // 2D image: one slice, unit k spacing; CRLF line ends; Position alias.
    write_all(dir / "flat.mha",
              "ObjectType = Image\r\nNDims = 2\r\nDimSize = 3 2\r\nElementSpacing = 0.5 0.25\r\n"
              "Position = 7 8\r\nElementType = MET_UCHAR\r\nElementDataFile = LOCAL\r\n"
              "\x01\x02\x03\x04\x05\x06");
    const Volume v = read_metaimage(dir / "flat.mha");
    EXPECT_EQ(v.geometry.size, (std::array<std::int64_t, 3>{3, 2, 1}));
    EXPECT_EQ(v.geometry.spacing_mm, Eigen::Vector3d(0.5, 0.25, 1));
    EXPECT_EQ(v.geometry.origin_mm, Eigen::Vector3d(7, 8, 0));
    EXPECT_EQ(v.value(2, 1, 0), 6.0);
  }
  {  // MET_CHAR widens to int16, MET_UINT and MET_DOUBLE to float32.
    write_all(dir / "c.mha", "NDims = 3\nDimSize = 2 1 1\nElementType = MET_CHAR\nElementDataFile = LOCAL\n\xff\x7f");
    const Volume c = read_metaimage(dir / "c.mha");
    ASSERT_EQ(c.pixel_type(), PixelType::Int16);
    EXPECT_EQ(c.value(0), -1.0);
    EXPECT_EQ(c.value(1), 127.0);
    std::string u = "NDims = 3\nDimSize = 1 1 1\nElementType = MET_UINT\nElementDataFile = LOCAL\n";
    const std::uint32_t big = 16777216;  // 2^24: exact in float32
    u.append(reinterpret_cast<const char*>(&big), 4);
    write_all(dir / "u.mha", u);
    const Volume uv = read_metaimage(dir / "u.mha");
    ASSERT_EQ(uv.pixel_type(), PixelType::Float32);
    EXPECT_EQ(uv.value(0), 16777216.0);
    std::string d = "NDims = 3\nDimSize = 1 1 1\nElementType = MET_DOUBLE\nElementDataFile = LOCAL\n";
    const double x = -2.5;
    d.append(reinterpret_cast<const char*>(&x), 8);
    write_all(dir / "d.mha", d);
    EXPECT_EQ(read_metaimage(dir / "d.mha").value(0), -2.5);
  }
  {  // Detached data in a subfolder with a 3-byte preamble skipped by HeaderSize; then the same
     // data at the end of the file (HeaderSize = -1).
    fs::create_directories(dir / "data");
    write_all(dir / "data" / "x.raw", "abc" + le16(500) + le16(65535));
    write_all(dir / "x.mhd",
              "NDims = 3\nDimSize = 2 1 1\nElementType = MET_USHORT\nHeaderSize = 3\nElementDataFile = data/x.raw\n");
    const Volume v = read_metaimage(dir / "x.mhd");
    EXPECT_EQ(v.value(0), 500.0);
    EXPECT_EQ(v.value(1), 65535.0);
    write_all(dir / "y.mhd",
              "NDims = 3\nDimSize = 2 1 1\nElementType = MET_USHORT\nHeaderSize = -1\nElementDataFile = data/x.raw\n");
    EXPECT_EQ(read_metaimage(dir / "y.mhd").value(1), 65535.0);
  }
  {  // Compressed without CompressedDataSize: the stream runs to the end of the file.
    write_all(dir / "z.mha", "NDims = 3\nDimSize = 2 2 1\nElementType = MET_UCHAR\nCompressedData = True\n"
                             "ElementDataFile = LOCAL\n" + deflate_zlib("\x09\x08\x07\x06"));
    EXPECT_EQ(read_metaimage(dir / "z.mha").value(1, 1, 0), 6.0);
  }
}

// Truth: a header laid out as SimpleITK 2.x writes a NIfTI it converted (sitk.WriteImage of an
// image read from .nii.gz): ITK's MetaIO keys, then the metadata dictionary copied as further
// "Key = Value" lines whose names hold brackets, digits and underscores and whose values are
// free text or empty. ITK reads such a file and ignores the unknown keys; so must we, with the
// geometry and voxels from the keys we use (tolerance 0: decimals and bytes written here).
TEST(MetaImage, IgnoresTheExtraKeysSimpleItkWrites) {
  ScratchDir dir("mha");
  const std::string header =
      "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
      "CompressedData = False\nTransformMatrix = -1 0 0 0 -1 0 0 0 1\nOffset = 120.5 -80.25 -30\n"
      "CenterOfRotation = 0 0 0\nAnatomicalOrientation = LPI\nElementSpacing = 0.29 0.29 0.6\n"
      "DimSize = 2 2 1\n"
      "ITK_FileNotes = converted from scan.nii.gz by a = b script; see notes (v2.1)\n"
      "ITK_InputFilterName = NiftiImageIO\n"
      "ITK_original_direction = [UNKNOWN_PRINT_CHARACTERISTICS]\n"
      "aux_file = \ndescrip = \nbitpix = 16\ncal_max = 0\ndatatype = 4\n"
      "dim[0] = 3\ndim[1] = 2\ndim[2] = 2\ndim[3] = 1\n"
      "pixdim[0] = 1\npixdim[1] = 0.29\npixdim[2] = 0.29\npixdim[3] = 0.6\n"
      "qform_code_name = NIFTI_XFORM_SCANNER_ANAT\nqoffset_x = -120.5\nquatern_b = 0\n"
      "srow_x = -0.29 0 0 -120.5\nsrow_y = 0 -0.29 0 80.25\nsrow_z = 0 0 0.6 -30\n"
      "xyzt_units = 10\nITK.meta.data-with.dots = 1\nSeries Description = CTA (arterial)\n"
      "ElementType = MET_SHORT\nElementDataFile = LOCAL\n";
  write_all(dir / "sitk.mha", header + le16(1) + le16(2) + le16(3) + le16(0xfffe));
  const Volume v = read_metaimage(dir / "sitk.mha");
  ASSERT_EQ(v.pixel_type(), PixelType::Int16);
  EXPECT_EQ(v.geometry.size, (std::array<std::int64_t, 3>{2, 2, 1}));
  EXPECT_EQ(v.geometry.spacing_mm, Eigen::Vector3d(0.29, 0.29, 0.6));
  EXPECT_EQ(v.geometry.origin_mm, Eigen::Vector3d(120.5, -80.25, -30));
  EXPECT_EQ(v.geometry.direction, Eigen::Matrix3d(Eigen::Vector3d(-1, -1, 1).asDiagonal()));
  EXPECT_EQ(v.value(0, 0, 0), 1.0);
  EXPECT_EQ(v.value(1, 1, 0), -2.0);
  // An unknown key given twice is ignored too; a known one twice still is not.
  write_all(dir / "twice.mha", "NDims = 3\ndim[0] = 3\ndim[0] = 3\nDimSize = 1 1 1\nElementType = MET_UCHAR\n"
                               "ElementDataFile = LOCAL\nx");
  EXPECT_EQ(read_metaimage(dir / "twice.mha").value(0), 120.0);
  // A control character in a line is not a header line (binary bytes before ElementDataFile).
  write_all(dir / "ctl.mha", "NDims = 3\nnotes = a\x01" "b\nDimSize = 1 1 1\nElementType = MET_UCHAR\n"
                             "ElementDataFile = LOCAL\nx");
  const std::string m = format_error_of([&] { read_metaimage(dir / "ctl.mha"); });
  EXPECT_NAMES(m, "ctl.mha", "header");
  EXPECT_NE(m.find("line 2"), std::string::npos) << m;
}

// Truth: the data README (header values) and VTK's vtkMetaImageReader (voxel values at four
// voxels, maximum), read independently of this code. Tolerance: exact for the header decimals
// and float32 voxels.
TEST(MetaImage, ReadsTheRealAortaAngiogram) {
  REQUIRE_AORTA_DATA();
  const Volume v = read_volume(aorta_data_dir() / "aorta.mha");
  const ImageGeometry& g = v.geometry;
  EXPECT_EQ(g.size, (std::array<std::int64_t, 3>{157, 393, 34}));
  EXPECT_EQ(g.spacing_mm, Eigen::Vector3d(0.878906, 0.878906, 1.50009));
  EXPECT_EQ(g.origin_mm, Eigen::Vector3d(-156.445, -24.6094, 0));
  EXPECT_EQ(g.direction, Eigen::Matrix3d(Eigen::Vector3d(-1, -1, 1).asDiagonal()));
  ASSERT_EQ(v.pixel_type(), PixelType::Float32);
  EXPECT_EQ(v.value(0, 0, 0), 385.83599853515625);
  EXPECT_EQ(v.value(78, 196, 17), 1846.1519775390625);
  EXPECT_EQ(v.value(10, 300, 5), 231.989990234375);
  EXPECT_EQ(v.value(156, 392, 33), 28.082998275756836);
  const auto range = v.value_range();
  EXPECT_EQ(range.min, 0.0);
  EXPECT_EQ(range.max, 2570.204833984375);
  EXPECT_EQ(range.nan_count, 0);
  // README: p_LPS = (-156.445 - 0.878906 i, -24.6094 - 0.878906 j, 1.50009 k); 1e-9 mm.
  const Eigen::Vector3d p = g.world_from_index(Eigen::Vector3d(10, 20, 30));
  EXPECT_LT((p - Eigen::Vector3d(-156.445 - 8.78906, -24.6094 - 17.57812, 45.0027)).norm(), 1e-9);
}

// Truth: the data README: 11,590 voxels below zero, same grid as the angiogram.
TEST(MetaImage, ReadsTheRealAortaLevelSet) {
  REQUIRE_AORTA_DATA();
  const Volume ls = read_volume(aorta_data_dir() / "aorta-final-levelset.mha");
  const Volume mra = read_volume(aorta_data_dir() / "aorta.mha");
  EXPECT_TRUE(ls.geometry.same_grid(mra.geometry, 0.0));
  std::int64_t inside = 0;
  for (const float x : ls.as<float>()) inside += x < 0;
  EXPECT_EQ(inside, 11590);
}

// Each malformed header: FormatError naming the file and the field, no crash, no huge allocation.
TEST(MetaImage, MalformedInputsNameFileAndField) {
  ScratchDir dir("mha");
  const std::string head = "ObjectType = Image\nNDims = 3\n";
  const auto bad = [&](const std::string& name, const std::string& bytes) {
    write_all(dir / name, bytes);
    return format_error_of([&] { read_metaimage(dir / name); });
  };
  // Truncated raw data: 2x2x2 uchar needs 8 bytes.
  {
    const std::string m = bad("trunc.mha", head + "DimSize = 2 2 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\nabc");
    EXPECT_NAMES(m, "trunc.mha", "data");
    EXPECT_NE(m.find("truncated: expected 8 bytes, found 3"), std::string::npos) << m;
  }
  // Not a MetaImage at all (PNG signature).
  EXPECT_NAMES(bad("png.mha", "\x89PNG\r\n\x1a\n\0\0\0\rIHDR"), "png.mha", "header");
  EXPECT_NAMES(bad("empty.mha", ""), "empty.mha", "ElementDataFile");
  // Absurd sizes: per-axis limit, product limit, and an integer that does not fit 64 bits.
  EXPECT_NAMES(bad("huge.mha", head + "DimSize = 100000 100000 100000\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n"),
               "huge.mha", "DimSize");
  EXPECT_NAMES(bad("prod.mha", head + "DimSize = 60000 60000 60000\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n"),
               "prod.mha", "DimSize");
  EXPECT_NAMES(bad("ovf.mha", head + "DimSize = 99999999999999999999 1 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n"),
               "ovf.mha", "DimSize");
  EXPECT_NAMES(bad("zero.mha", head + "DimSize = 4 0 4\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n"),
               "zero.mha", "DimSize");
  EXPECT_NAMES(bad("nan.mha", head + "DimSize = 1 1 1\nElementSpacing = 1 nan 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\nx"),
               "nan.mha", "ElementSpacing");
  EXPECT_NAMES(bad("skew.mha", head + "DimSize = 1 1 1\nTransformMatrix = 1 0 0 0.5 1 0 0 0 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\nx"),
               "skew.mha", "TransformMatrix");
  EXPECT_NAMES(bad("type.mha", head + "DimSize = 1 1 1\nElementType = MET_LONG_LONG\nElementDataFile = LOCAL\nxxxxxxxx"),
               "type.mha", "ElementType");
  EXPECT_NAMES(bad("rgb.mha", head + "DimSize = 1 1 1\nElementNumberOfChannels = 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\nxxx"),
               "rgb.mha", "ElementNumberOfChannels");
  EXPECT_NAMES(bad("4d.mha", "NDims = 4\nDimSize = 2 2 2 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n"),
               "4d.mha", "NDims");
  EXPECT_NAMES(bad("nodims.mha", "NDims = 3\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n"), "nodims.mha", "DimSize");
  EXPECT_NAMES(bad("count.mha", head + "DimSize = 2 2\nElementType = MET_UCHAR\nElementDataFile = LOCAL\n"),
               "count.mha", "DimSize");
  EXPECT_NAMES(bad("list.mhd", head + "DimSize = 2 2 2\nElementType = MET_UCHAR\nElementDataFile = LIST\n"),
               "list.mhd", "ElementDataFile");

  EXPECT_NAMES(bad("twice.mha", head + "DimSize = 1 1 1\nDimSize = 2 1 1\nElementType = MET_UCHAR\nElementDataFile = LOCAL\nxx"),
               "twice.mha", "DimSize");
  // A few compressed bytes declaring 4 GiB of voxels: refused before any buffer is allocated.
  {
    const std::string m = bad("bomb.mha", head + "DimSize = 1024 1024 1024\nElementType = MET_FLOAT\nCompressedData = True\n"
                                                 "ElementDataFile = LOCAL\n" + deflate_zlib(std::string(1000, '\0')));
    EXPECT_NAMES(m, "bomb.mha", "data");
    EXPECT_NE(m.find("cannot hold"), std::string::npos) << m;
  }
  // Compressed stream cut short: CompressedDataSize promises more than the file holds; with the
  // size corrected, the stream itself ends early.
  {
    const Volume v = pattern_volume(PixelType::Float32);
    write_metaimage(dir / "z.mha", v, true);
    std::string bytes = read_all(dir / "z.mha");
    bytes.resize(bytes.size() - 20);
    std::string m = bad("zcut.mha", bytes);
    EXPECT_NAMES(m, "zcut.mha", "data");
    EXPECT_NE(m.find("truncated"), std::string::npos) << m;
    const std::string size_line = "CompressedDataSize = ";
    const size_t at = bytes.find(size_line) + size_line.size();
    const size_t end = bytes.find('\n', at);
    const std::int64_t declared = std::stoll(bytes.substr(at, end - at));
    bytes.replace(at, end - at, std::to_string(declared - 20));
    m = bad("zcut2.mha", bytes);
    EXPECT_NAMES(m, "zcut2.mha", "data");
  }
  // Detached data file missing.
  {
    write_metaimage(dir / "gone.mhd", pattern_volume(PixelType::UInt8), false);
    fs::remove(dir / "gone.raw");
    const std::string m = format_error_of([&] { read_metaimage(dir / "gone.mhd"); });
    EXPECT_NAMES(m, "gone.mhd", "ElementDataFile");
    EXPECT_NE(m.find("gone.raw"), std::string::npos) << m;
  }
}

// Truth: the dispatch table in formats/volume_io/volume_io.hpp.
TEST(VolumeDispatch, ChoosesTheEncodingByExtensionAndRefusesOthers) {
  ScratchDir dir("dispatch");
  const Volume v = pattern_volume(PixelType::Int16);
  for (const char* name : {"a.mha", "a.mhd", "a.nrrd", "a.nhdr", "a.nii", "a.NII.GZ"}) {
    SCOPED_TRACE(name);
    write_volume(dir / name, v);
    EXPECT_TRUE(is_volume_path(dir / name));
    const Volume r = read_volume(dir / name);
    expect_same_voxels(v, r);
  }
  // The extension decides, not the content: a NIfTI named .mha is read as MetaImage and refused.
  fs::copy_file(dir / "a.nii", dir / "nifti.mha");
  EXPECT_NAMES(format_error_of([&] { read_volume(dir / "nifti.mha"); }), "nifti.mha", "header");
  EXPECT_NAMES(format_error_of([&] { read_volume(dir / "scan.vtk"); }), "scan.vtk", "extension");
  EXPECT_NAMES(format_error_of([&] { write_volume(dir / "scan.png", v); }), "scan.png", "extension");
  EXPECT_NAMES(format_error_of([&] { write_volume(dir / "scan", v); }), "scan", "extension");
  EXPECT_FALSE(fs::exists(dir / "scan.png"));
  EXPECT_FALSE(is_volume_path(dir / "mesh.stl"));
  EXPECT_TRUE(is_volume_path(dir / "slices_*.png"));
  EXPECT_TRUE(is_volume_path(dir.path()));
}

// Raw LOCAL voxels are read straight into the volume once the header is parsed from the file's
// first 64 KiB; a longer header, or one whose last line is cut at that boundary, falls back to
// the whole file. Truth: the hand-encoded values, for header lengths on both sides of the
// boundary and HeaderSize 0, 3 and -1; then a detached .raw file.
TEST(MetaImage, ReadsRawVoxelsInPlaceWhateverTheHeaderLength) {
  ScratchDir dir("mha");
  std::string voxels;
  for (const std::int16_t x : {std::int16_t{-7}, std::int16_t{300}, std::int16_t{32767}, std::int16_t{-32768}})
    voxels.append(reinterpret_cast<const char*>(&x), sizeof x);
  constexpr std::int64_t kHeadRead = 65536;
  int cases = 0;
  for (const std::int64_t skip : {std::int64_t{0}, std::int64_t{3}, std::int64_t{-1}}) {
    const std::string fields = "ObjectType = Image\nNDims = 3\nDimSize = 2 2 1\nElementType = MET_SHORT\n" +
                               (skip == 0 ? std::string() : "HeaderSize = " + std::to_string(skip) + "\n");
    const std::string tail = "ElementDataFile = LOCAL\n";
    const std::string filler = skip > 0 ? std::string(static_cast<size_t>(skip), 'x') : std::string(skip < 0 ? 5 : 0, 'y');
    for (const std::int64_t header_end : {kHeadRead - 2, kHeadRead - 1, kHeadRead, kHeadRead + 1, std::int64_t{150000},
                                          std::int64_t{200}}) {
      // An unknown field pads the header so that its last line ends at byte header_end.
      const std::int64_t fixed = static_cast<std::int64_t>(fields.size() + tail.size() + std::string("Comment = \n").size());
      const std::string text =
          fields + "Comment = " + std::string(static_cast<size_t>(std::max<std::int64_t>(1, header_end - fixed)), 'c') +
          "\n" + tail;
      SCOPED_TRACE("header of " + std::to_string(text.size()) + " bytes, HeaderSize " + std::to_string(skip));
      write_all(dir / "h.mha", text + filler + voxels);
      const Volume v = read_metaimage(dir / "h.mha");
      ASSERT_EQ(v.pixel_type(), PixelType::Int16);
      EXPECT_EQ(v.value(0), -7.0);
      EXPECT_EQ(v.value(1), 300.0);
      EXPECT_EQ(v.value(2), 32767.0);
      EXPECT_EQ(v.value(3), -32768.0);
      write_all(dir / "t.mha", text + filler + voxels.substr(0, 7));
      if (skip >= 0) {
        EXPECT_EQ(format_error_of([&] { read_metaimage(dir / "t.mha"); }),
                  (dir / "t.mha").string() + ": data: truncated: expected 8 bytes, found 7");
      }
      ++cases;
    }
  }
  EXPECT_EQ(cases, 18);
  write_all(dir / "d.raw", "abc" + voxels);
  write_all(dir / "d.mhd", "NDims = 3\nDimSize = 2 2 1\nElementType = MET_SHORT\nHeaderSize = 3\nElementDataFile = d.raw\n");
  EXPECT_EQ(read_metaimage(dir / "d.mhd").value(3), -32768.0);
  write_all(dir / "d.raw", "abc" + voxels.substr(0, 5));
  EXPECT_EQ(format_error_of([&] { read_metaimage(dir / "d.mhd"); }),
            (dir / "d.mhd").string() + ": data: truncated: expected 8 bytes, found 5 in " + (dir / "d.raw").string());
}
