// NRRD (.nrrd/.nhdr): round trips, space conversion (RAS/LAS to LPS), hand-written headers
// (ascii, big endian, skips, type aliases), malformed inputs.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>

#include "formats/volume_io/volume_io.hpp"
#include "formats/zlib_codec.hpp"
#include "tests/formats/volume_fixtures.hpp"

using namespace endoproto;
using namespace endoproto::test;

namespace {

const std::string kHead = "NRRD0004\ndimension: 3\nspace: left-posterior-superior\n";

std::string header_of(const fs::path& p) {
  const std::string all = read_all(p);
  return all.substr(0, all.find("\n\n") + 1);
}

template <class T>
std::string bytes_of(std::initializer_list<T> values) {
  std::string s;
  for (const T v : values) s.append(reinterpret_cast<const char*>(&v), sizeof v);
  return s;
}

}  // namespace

// Truth: the volume written. Values bit-exact; "space directions" holds spacing * direction in
// shortest round-trip decimals, so the geometry comes back within rounding of the norm (1e-12).
TEST(Nrrd, RoundTripEveryTypeAttachedAndDetachedCompressedOrNot) {
  ScratchDir dir("nrrd");
  for (const PixelType t : kAllPixelTypes) {
    for (const char* ext : {".nrrd", ".nhdr"}) {
      for (const bool compress : {true, false}) {
        SCOPED_TRACE(std::string(pixel_type_name(t)) + ext + (compress ? " gzip" : " raw"));
        const Volume v = pattern_volume(t);
        const fs::path p = dir / (std::string("v_") + pixel_type_name(t) + (compress ? "_z" : "_r") + ext);
        write_nrrd(p, v, compress);
        const Volume r = read_nrrd(p);
        expect_same_voxels(v, r);
        expect_geometry_near(v.geometry, r.geometry, 1e-12, 1e-12);
      }
    }
  }
  EXPECT_TRUE(fs::exists(dir / "v_float32_z.raw.gz"));
  EXPECT_TRUE(fs::exists(dir / "v_float32_r.raw"));
  const std::string h = header_of(dir / "v_uint16_z.nrrd");
  for (const char* line : {"NRRD0004\n", "type: uint16\n", "dimension: 3\n", "space: left-posterior-superior\n",
                           "sizes: 7 5 3\n", "kinds: domain domain domain\n", "endian: little\n", "encoding: gzip\n",
                           "space origin: (12.3,-45.6,78.9)\n"})
    EXPECT_NE(h.find(line), std::string::npos) << line << " missing from\n" << h;
}

// Truth: hand computation. In RAS space, voxel (i,j,k) sits at o + i*v0 + j*v1 + k*v2 (RAS);
// in LPS that point is (-x, -y, z). The directions are a non-symmetric rotation, scaled.
TEST(Nrrd, ConvertsRasAndLasSpacesToLps) {
  ScratchDir dir("nrrd");
  const Eigen::Matrix3d rot = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d spacing(0.5, 0.8, 1.7), origin(10, -20, 30);
  const auto vec = [](const Eigen::Vector3d& x) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "(%.17g,%.17g,%.17g)", x[0], x[1], x[2]);
    return std::string(buf);
  };
  for (const auto& [space, flip] : {std::pair{"right-anterior-superior", Eigen::Vector3d(-1, -1, 1)},
                                    std::pair{"RAS", Eigen::Vector3d(-1, -1, 1)},
                                    std::pair{"left-anterior-superior", Eigen::Vector3d(1, -1, 1)},
                                    std::pair{"scanner-xyz", Eigen::Vector3d(1, 1, 1)}}) {
    SCOPED_TRACE(space);
    std::string h = std::string("NRRD0005\n# a comment\ntype: unsigned char\ndimension: 3\nspace: ") + space +
                    "\nsizes: 2 3 4\nspace directions: " + vec(rot.col(0) * spacing[0]) + " " +
                    vec(rot.col(1) * spacing[1]) + " " + vec(rot.col(2) * spacing[2]) +
                    "\nmodality:=MR\nencoding: raw\nspace origin: " + vec(origin) + "\n\n" + std::string(24, '\x05');
    write_all(dir / "s.nrrd", h);
    const Volume v = read_nrrd(dir / "s.nrrd");
    for (const Eigen::Vector3d& ijk : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(1, 0, 2)}) {
      const Eigen::Vector3d file_point = origin + rot * spacing.cwiseProduct(ijk);
      EXPECT_LT((v.geometry.world_from_index(ijk) - flip.cwiseProduct(file_point)).norm(), 1e-12);
    }
    EXPECT_LT((v.geometry.spacing_mm - spacing).norm(), 1e-12);
  }
}

// Truth: values and geometry hand-encoded in the test.
TEST(Nrrd, ReadsHandWrittenVariants) {
  ScratchDir dir("nrrd");
  {  // No space: "spacings", identity axes at the origin; ascii data with commas and newlines.
    write_all(dir / "a.nrrd",
              "NRRD0001\ntype: signed char\ndimension: 3\nsizes: 2 2 1\nspacings: 0.5 2 3\nencoding: ascii\n\n"
              "-128, 5\n 7 127\n");
    const Volume v = read_nrrd(dir / "a.nrrd");
    ASSERT_EQ(v.pixel_type(), PixelType::Int16);
    EXPECT_EQ(v.value(0), -128.0);
    EXPECT_EQ(v.value(3), 127.0);
    EXPECT_EQ(v.geometry.spacing_mm, Eigen::Vector3d(0.5, 2, 3));
    EXPECT_EQ(v.geometry.origin_mm, Eigen::Vector3d::Zero());
    EXPECT_EQ(v.geometry.direction, Eigen::Matrix3d::Identity());
  }
  {  // Big-endian 32-bit int widened to float32; CRLF line ends.
    write_all(dir / "b.nrrd",
              std::string("NRRD0004\r\ntype: int\r\ndimension: 3\r\nsizes: 2 1 1\r\nendian: big\r\nencoding: raw\r\n\r\n") +
                  std::string("\xff\xff\xff\xfe\x00\x01\x00\x00", 8));
    const Volume v = read_nrrd(dir / "b.nrrd");
    ASSERT_EQ(v.pixel_type(), PixelType::Float32);
    EXPECT_EQ(v.value(0), -2.0);
    EXPECT_EQ(v.value(1), 65536.0);
  }
  {  // Detached header, data after a two-line text preamble and 2 more bytes (line + byte skip).
    write_all(dir / "c.raw", "preamble one\npreamble two\nxx" + bytes_of<std::uint16_t>({1000, 2000}));
    write_all(dir / "c.nhdr", kHead + "type: unsigned short\nsizes: 2 1 1\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n"
                                      "endian: little\nencoding: raw\ndata file: ./c.raw\nline skip: 2\nbyte skip: 2\n");
    const Volume v = read_nrrd(dir / "c.nhdr");
    EXPECT_EQ(v.value(0), 1000.0);
    EXPECT_EQ(v.value(1), 2000.0);
    // "byte skip: -1": the data is the last bytes of the file.
    write_all(dir / "d.nhdr", kHead + "type: uint16\nsizes: 1 1 1\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n"
                                      "endian: little\nencoding: raw\ndata file: c.raw\nbyte skip: -1\n");
    EXPECT_EQ(read_nrrd(dir / "d.nhdr").value(0), 2000.0);
  }
  {  // gzip, double, "space dimension" instead of "space".
    const std::string raw = bytes_of<double>({0.25, -1e30, 3.0});
    write_all(dir / "e.nrrd", "NRRD0004\ntype: double\ndimension: 3\nspace dimension: 3\nsizes: 3 1 1\n"
                              "space directions: (0,2,0) (2,0,0) (0,0,-2)\nendian: little\nencoding: gz\n\n" +
                                  deflate_gzip(raw));
    const Volume v = read_nrrd(dir / "e.nrrd");
    EXPECT_EQ(v.value(0), 0.25f);
    EXPECT_EQ(v.value(1), double(-1e30f));  // float64 is narrowed to float32
    EXPECT_EQ(v.geometry.direction.col(0), Eigen::Vector3d(0, 1, 0));
    EXPECT_EQ(v.geometry.direction.col(2), Eigen::Vector3d(0, 0, -1));
    EXPECT_EQ(v.geometry.spacing_mm, Eigen::Vector3d(2, 2, 2));
  }
}

TEST(Nrrd, MalformedInputsNameFileAndField) {
  ScratchDir dir("nrrd");
  const std::string dirs = "space directions: (1,0,0) (0,1,0) (0,0,1)\n";
  const auto bad = [&](const std::string& name, const std::string& bytes) {
    write_all(dir / name, bytes);
    return format_error_of([&] { read_nrrd(dir / name); });
  };
  {
    const std::string m = bad("trunc.nrrd", kHead + "type: uint8\nsizes: 2 2 2\n" + dirs + "encoding: raw\n\nabc");
    EXPECT_NAMES(m, "trunc.nrrd", "data");
    EXPECT_NE(m.find("truncated: expected 8 bytes, found 3"), std::string::npos) << m;
  }
  EXPECT_NAMES(bad("magic.nrrd", "NRRD0009\ntype: uint8\n"), "magic.nrrd", "magic");
  EXPECT_NAMES(bad("png.nrrd", "\x89PNG\r\n"), "png.nrrd", "magic");
  EXPECT_NAMES(bad("huge.nrrd", kHead + "type: uint8\nsizes: 100000 100000 100000\n" + dirs + "encoding: raw\n\n"),
               "huge.nrrd", "sizes");
  EXPECT_NAMES(bad("prod.nrrd", kHead + "type: uint8\nsizes: 60000 60000 60000\n" + dirs + "encoding: raw\n\n"),
               "prod.nrrd", "sizes");
  EXPECT_NAMES(bad("nan.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 1 1 1\nspacings: 1 NaN 1\nencoding: raw\n\nx"),
               "nan.nrrd", "spacings");
  EXPECT_NAMES(bad("nandir.nrrd", kHead + "type: uint8\nsizes: 1 1 1\nspace directions: (1,0,0) (nan,1,0) (0,0,1)\nencoding: raw\n\nx"),
               "nandir.nrrd", "space directions");
  EXPECT_NAMES(bad("none.nrrd", kHead + "type: uint8\nsizes: 1 1 1\nspace directions: none (0,1,0) (0,0,1)\nencoding: raw\n\nx"),
               "none.nrrd", "space directions");
  EXPECT_NAMES(bad("skew.nrrd", kHead + "type: uint8\nsizes: 1 1 1\nspace directions: (1,0,0) (1,1,0) (0,0,1)\nencoding: raw\n\nx"),
               "skew.nrrd", "space directions");
  EXPECT_NAMES(bad("type.nrrd", kHead + "type: int64\nsizes: 1 1 1\n" + dirs + "endian: little\nencoding: raw\n\nxxxxxxxx"),
               "type.nrrd", "type");
  EXPECT_NAMES(bad("4d.nrrd", "NRRD0004\ntype: uint8\ndimension: 4\nsizes: 1 2 2 2\nencoding: raw\n\n"), "4d.nrrd", "dimension");
  EXPECT_NAMES(bad("bz.nrrd", kHead + "type: uint8\nsizes: 1 1 1\n" + dirs + "encoding: bzip2\n\nBZh9"), "bz.nrrd", "encoding");
  EXPECT_NAMES(bad("endian.nrrd", kHead + "type: short\nsizes: 1 1 1\n" + dirs + "encoding: raw\n\nxx"), "endian.nrrd", "endian");
  {
    const std::string m = bad("space.nrrd", "NRRD0004\ndimension: 3\ntype: uint8\nsizes: 1 1 1\nspace: RAST\n" + dirs +
                                                "encoding: raw\n\nx");
    EXPECT_NAMES(m, "space.nrrd", "space");
    EXPECT_NE(m.find("time axis"), std::string::npos) << m;
  }
  EXPECT_NAMES(bad("twice.nrrd", kHead + "type: uint8\nsizes: 1 1 1\nsizes: 2 1 1\n" + dirs + "encoding: raw\n\nxx"),
               "twice.nrrd", "sizes");
  EXPECT_NAMES(bad("nosizes.nrrd", kHead + "type: uint8\n" + dirs + "encoding: raw\n\nx"), "nosizes.nrrd", "sizes");
  EXPECT_NAMES(bad("ascii.nrrd", kHead + "type: uint8\nsizes: 2 1 1\n" + dirs + "encoding: ascii\n\n3 300\n"),
               "ascii.nrrd", "data");
  EXPECT_NAMES(bad("ascii2.nrrd", kHead + "type: uint8\nsizes: 2 1 1\n" + dirs + "encoding: ascii\n\n3\n"),
               "ascii2.nrrd", "data");
  {  // A few compressed bytes declaring 4 GiB of voxels: refused before any buffer is allocated.
    const std::string m = bad("bomb.nrrd", kHead + "type: float\nsizes: 1024 1024 1024\n" + dirs +
                                               "endian: little\nencoding: gzip\n\n" + deflate_gzip(std::string(1000, '\0')));
    EXPECT_NAMES(m, "bomb.nrrd", "data");
    EXPECT_NE(m.find("cannot hold"), std::string::npos) << m;
  }
  // gzip stream cut short.
  {
    write_nrrd(dir / "z.nrrd", pattern_volume(PixelType::Float32), true);
    std::string bytes = read_all(dir / "z.nrrd");
    bytes.resize(bytes.size() - 30);
    EXPECT_NAMES(bad("zcut.nrrd", bytes), "zcut.nrrd", "data");
  }
  // Detached data missing, and a detached header without "data file".
  {
    write_nrrd(dir / "gone.nhdr", pattern_volume(PixelType::UInt8), true);
    fs::remove(dir / "gone.raw.gz");
    const std::string m = format_error_of([&] { read_nrrd(dir / "gone.nhdr"); });
    EXPECT_NAMES(m, "gone.nhdr", "data file");
    EXPECT_NE(m.find("gone.raw.gz"), std::string::npos) << m;
    EXPECT_NAMES(bad("nofile.nhdr", kHead + "type: uint8\nsizes: 1 1 1\n" + dirs + "encoding: raw\n"), "nofile.nhdr",
                 "data file");
  }
}

// Raw attached voxels are read straight into the volume once the header is parsed from the
// file's first 64 KiB; a longer header, or one whose blank line is cut at that boundary, falls
// back to the whole file. Truth: the hand-encoded values, for header lengths on both sides of
// the boundary, LF and CRLF line ends, and byte skips 0, 3 and -1.
TEST(Nrrd, ReadsRawVoxelsInPlaceWhateverTheHeaderLength) {
  ScratchDir dir("nrrd");
  const std::string voxels = bytes_of<float>({1.5f, -2.25f, 1e-30f, 7.0f});
  constexpr std::int64_t kHeadRead = 65536;
  int cases = 0;
  for (const bool crlf : {false, true}) {
    const std::string nl = crlf ? "\r\n" : "\n";
    const std::string fields = "NRRD0004" + nl + "type: float" + nl + "dimension: 3" + nl + "sizes: 2 2 1" + nl +
                               "endian: little" + nl + "encoding: raw" + nl;
    for (const std::int64_t skip : {std::int64_t{0}, std::int64_t{3}, std::int64_t{-1}}) {
      const std::string skip_line = skip == 0 ? "" : "byte skip: " + std::to_string(skip) + nl;
      const std::string filler = skip > 0 ? std::string(static_cast<size_t>(skip), 'x') : "";
      const std::string lead = skip < 0 ? "leading bytes" : "";
      for (const std::int64_t header_end : {kHeadRead - 3, kHeadRead - 1, kHeadRead, kHeadRead + 1, kHeadRead + 2,
                                            std::int64_t{200000}, std::int64_t{300}}) {
        // A comment line pads the header so that its blank line ends at byte header_end.
        const std::int64_t fixed = static_cast<std::int64_t>(fields.size() + skip_line.size() + 2 + 2 * nl.size());
        const std::int64_t pad = std::max<std::int64_t>(0, header_end - fixed);
        const std::string text = fields + skip_line + "# " + std::string(static_cast<size_t>(pad), 'c') + nl + nl;
        SCOPED_TRACE("header of " + std::to_string(text.size()) + " bytes, skip " + std::to_string(skip) +
                     (crlf ? ", CRLF" : ""));
        write_all(dir / "h.nrrd", text + filler + lead + voxels);
        const Volume v = read_nrrd(dir / "h.nrrd");
        ASSERT_EQ(v.pixel_type(), PixelType::Float32);
        EXPECT_EQ(v.value(0), 1.5);
        EXPECT_EQ(v.value(1), -2.25);
        EXPECT_EQ(v.value(2), double(1e-30f));
        EXPECT_EQ(v.value(3), 7.0);
        // One byte short: truncated, reported before any allocation, on either path.
        write_all(dir / "t.nrrd", text + filler + lead + voxels.substr(0, voxels.size() - 1));
        if (skip >= 0) {
          EXPECT_EQ(format_error_of([&] { read_nrrd(dir / "t.nrrd"); }),
                    (dir / "t.nrrd").string() + ": data: truncated: expected 16 bytes, found 15");
        }
        ++cases;
      }
    }
  }
  EXPECT_EQ(cases, 42);
  // A detached raw data file is read in place too (byte skip, no line skip).
  write_all(dir / "d.raw", "xy" + voxels);
  write_all(dir / "d.nhdr", kHead + "type: float\nsizes: 2 2 1\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n"
                                    "endian: little\nencoding: raw\ndata file: d.raw\nbyte skip: 2\n");
  EXPECT_EQ(read_nrrd(dir / "d.nhdr").value(1), -2.25);
  write_all(dir / "d.raw", "xy" + voxels.substr(0, 10));
  EXPECT_EQ(format_error_of([&] { read_nrrd(dir / "d.nhdr"); }),
            (dir / "d.nhdr").string() + ": data: truncated: expected 16 bytes, found 10 in " + (dir / "d.raw").string());
}
