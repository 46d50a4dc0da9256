// NIfTI-1/NIfTI-2 (.nii, .nii.gz, .hdr/.img): round trips, sform/qform/pixdim geometry, RAS to
// LPS, byte order, scaling, malformed inputs; and agreement of the three encodings in world space.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>

#include "formats/volume_io/volume_io.hpp"
#include "formats/zlib_codec.hpp"
#include "tests/formats/volume_fixtures.hpp"

using namespace endoproto;
using namespace endoproto::test;

namespace {

// Builds NIfTI headers field by field, in either version and byte order, independently of the
// reader: offsets from the NIfTI-1 and NIfTI-2 definitions (nifti1.h, nifti2.h).
class NiftiBuilder {
 public:
  NiftiBuilder(int version, bool big_endian)
      : version_(version), big_(big_endian), bytes_(version == 1 ? 352 : 544, '\0') {
    put<std::int32_t>(0, version == 1 ? 348 : 540);
    if (version == 1) std::memcpy(bytes_.data() + 344, "n+1\0", 4);
    else std::memcpy(bytes_.data() + 4, "n+2\0\r\n\032\n", 8);
    vox_offset(version == 1 ? 352 : 544);
    pixdim(1, 1, 1, 1);
  }
  template <class T>
  void put(size_t offset, T value) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &value, sizeof(T));
    if (big_ != (std::endian::native == std::endian::big)) std::reverse(b, b + sizeof(T));
    std::memcpy(bytes_.data() + offset, b, sizeof(T));
  }
  void magic(const std::string& m) { std::memcpy(bytes_.data() + (version_ == 1 ? 344 : 4), m.data(), m.size()); }
  void dim(std::initializer_list<std::int64_t> d) {
    int n = 0;
    for (const auto x : d) {
      if (version_ == 1) put<std::int16_t>(40 + 2 * n, static_cast<std::int16_t>(x));
      else put<std::int64_t>(16 + 8 * n, x);
      ++n;
    }
  }
  void datatype(int code, int bits) {
    put<std::int16_t>(version_ == 1 ? 70 : 12, static_cast<std::int16_t>(code));
    put<std::int16_t>(version_ == 1 ? 72 : 14, static_cast<std::int16_t>(bits));
  }
  void pixdim(double q, double x, double y, double z) {
    const double p[4] = {q, x, y, z};
    for (int n = 0; n < 4; ++n) {
      if (version_ == 1) put<float>(76 + 4 * n, static_cast<float>(p[n]));
      else put<double>(104 + 8 * n, p[n]);
    }
  }
  void vox_offset(std::int64_t o) {
    if (version_ == 1) put<float>(108, static_cast<float>(o));
    else put<std::int64_t>(168, o);
  }
  void scaling(double slope, double inter) {
    if (version_ == 1) {
      put<float>(112, static_cast<float>(slope));
      put<float>(116, static_cast<float>(inter));
    } else {
      put<double>(176, slope);
      put<double>(184, inter);
    }
  }
  void codes(int qform, int sform) {
    if (version_ == 1) {
      put<std::int16_t>(252, static_cast<std::int16_t>(qform));
      put<std::int16_t>(254, static_cast<std::int16_t>(sform));
    } else {
      put<std::int32_t>(344, qform);
      put<std::int32_t>(348, sform);
    }
  }
  void quatern(double b, double c, double d, const Eigen::Vector3d& offset) {
    const double q[6] = {b, c, d, offset[0], offset[1], offset[2]};
    for (int n = 0; n < 6; ++n) {
      if (version_ == 1) put<float>(256 + 4 * n, static_cast<float>(q[n]));
      else put<double>(352 + 8 * n, q[n]);
    }
  }
  // 3x4 RAS affine, rows srow_x, srow_y, srow_z.
  void sform(const Eigen::Matrix<double, 3, 4>& a) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) {
        if (version_ == 1) put<float>(280 + 16 * r + 4 * c, static_cast<float>(a(r, c)));
        else put<double>(400 + 32 * r + 8 * c, a(r, c));
      }
  }
  void units(int xyzt) {
    if (version_ == 1) bytes_[123] = static_cast<char>(xyzt);
    else put<std::int32_t>(500, xyzt);
  }
  template <class T>
  void append_data(std::initializer_list<T> values) {
    for (const T v : values) {
      const size_t at = bytes_.size();
      bytes_.resize(at + sizeof(T));
      put<T>(at, v);
    }
  }
  std::string& bytes() { return bytes_; }

 private:
  int version_;
  bool big_;
  std::string bytes_;
};

Eigen::Matrix3d test_rotation() {
  return Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
}

}  // namespace

// Truth: the volume written. Values bit-exact. The file holds the affine in float32: for
// coordinates below 100 mm that is within 1e-5 mm, and directions within 1e-6.
TEST(Nifti, RoundTripEveryTypePlainAndGzip) {
  ScratchDir dir("nii");
  for (const PixelType t : kAllPixelTypes) {
    for (const char* ext : {".nii", ".nii.gz"}) {
      SCOPED_TRACE(std::string(pixel_type_name(t)) + ext);
      const Volume v = pattern_volume(t);
      const fs::path p = dir / (std::string("v_") + pixel_type_name(t) + ext);
      write_nifti(p, v);
      const Volume r = read_nifti(p);
      expect_same_voxels(v, r);
      expect_geometry_near(v.geometry, r.geometry, 1e-5, 1e-6);
    }
  }
  const std::string gz = read_all(dir / "v_uint8.nii.gz");
  ASSERT_GE(gz.size(), 2u);
  EXPECT_EQ(static_cast<unsigned char>(gz[0]), 0x1f);  // gzip magic
  EXPECT_EQ(static_cast<unsigned char>(gz[1]), 0x8b);
}

// Truth: the NIfTI-1 definition of each header field, and the analytic RAS affine of the
// geometry: RAS = diag(-1,-1,1) * (origin + direction * diag(spacing) * ijk). Tolerance: float32.
TEST(Nifti, WrittenHeaderHoldsRasSformAndQformAsDefined) {
  ScratchDir dir("nii");
  const Volume v = pattern_volume(PixelType::UInt16);
  write_nifti(dir / "h.nii", v);
  const std::string b = read_all(dir / "h.nii");
  ASSERT_EQ(b.size(), 352u + 2u * 7 * 5 * 3);
  const auto get = [&](auto zero, size_t off) {
    decltype(zero) x;
    std::memcpy(&x, b.data() + off, sizeof x);
    return x;
  };
  EXPECT_EQ(get(std::int32_t{}, 0), 348);
  EXPECT_EQ(b.substr(344, 4), std::string("n+1\0", 4));
  EXPECT_EQ(get(std::int16_t{}, 40), 3);
  EXPECT_EQ(get(std::int16_t{}, 42), 7);
  EXPECT_EQ(get(std::int16_t{}, 44), 5);
  EXPECT_EQ(get(std::int16_t{}, 46), 3);
  EXPECT_EQ(get(std::int16_t{}, 70), 512);  // DT_UINT16
  EXPECT_EQ(get(std::int16_t{}, 72), 16);
  EXPECT_EQ(get(float{}, 108), 352.0f);
  EXPECT_EQ(b[123], 2);  // NIFTI_UNITS_MM
  EXPECT_EQ(get(std::int16_t{}, 252), 1);
  EXPECT_EQ(get(std::int16_t{}, 254), 1);
  const Eigen::Vector3d flip(-1, -1, 1);
  const Eigen::Matrix3d lin = flip.asDiagonal() * v.geometry.world_from_index_linear();
  const Eigen::Vector3d off = flip.cwiseProduct(v.geometry.origin_mm);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(get(float{}, 280 + 16 * r + 4 * c), lin(r, c), 1e-6);
    EXPECT_NEAR(get(float{}, 280 + 16 * r + 12), off[r], 1e-5);
    EXPECT_NEAR(get(float{}, 268 + 4 * r), off[r], 1e-5);  // qoffset
  }
  // The voxel data starts at 352, i fastest.
  std::uint16_t last;
  std::memcpy(&last, b.data() + b.size() - 2, 2);
  EXPECT_EQ(last, 65535);
}

// Truth: the same geometry through the other route. With sform_code set to 0 the reader must use
// the quaternion, qfac and pixdim; both describe the grid written (float32: 1e-5 mm, 1e-6).
// A left-handed grid (one axis mirrored) needs qfac = -1.
TEST(Nifti, QformAloneGivesTheSameGeometryRightOrLeftHanded) {
  ScratchDir dir("nii");
  for (const bool left_handed : {false, true}) {
    SCOPED_TRACE(left_handed ? "left-handed" : "right-handed");
    Volume v = pattern_volume(PixelType::Int16);
    if (left_handed) v.geometry.direction.col(1) *= -1.0;
    write_nifti(dir / "q.nii", v);
    std::string b = read_all(dir / "q.nii");
    const std::int16_t zero = 0;
    std::memcpy(b.data() + 254, &zero, 2);
    write_all(dir / "qonly.nii", b);
    expect_geometry_near(v.geometry, read_nifti(dir / "qonly.nii").geometry, 1e-5, 1e-6);
    float qfac;
    std::memcpy(&qfac, b.data() + 76, 4);
    EXPECT_EQ(qfac, left_handed ? -1.0f : 1.0f);
  }
}

// Truth: hand-built headers of both versions and byte orders, with the analytic RAS affine; the
// LPS geometry must be the affine with x and y negated. Tolerance 1e-12 for NIfTI-2 (float64
// fields), 1e-5 for NIfTI-1 (float32).
TEST(Nifti, ReadsHandBuiltHeadersOfBothVersionsAndByteOrders) {
  ScratchDir dir("nii");
  const Eigen::Matrix3d rot = test_rotation();
  const Eigen::Vector3d spacing(0.5, 0.8, 1.7), origin(-30.5, 12.25, 7.0);
  Eigen::Matrix<double, 3, 4> affine;
  affine.leftCols<3>() = rot * spacing.asDiagonal();
  affine.col(3) = origin;
  for (const int version : {1, 2}) {
    for (const bool big : {false, true}) {
      SCOPED_TRACE("NIfTI-" + std::to_string(version) + (big ? " big-endian" : " little-endian"));
      NiftiBuilder nb(version, big);
      nb.dim({3, 3, 2, 1, 1, 1, 1, 1});
      nb.datatype(4, 16);  // DT_INT16
      nb.codes(0, 2);      // sform only, aligned to another scan
      nb.sform(affine);
      nb.units(2);
      nb.append_data<std::int16_t>({-32768, -1, 0, 1, 300, 32767});
      write_all(dir / "h.nii", nb.bytes());
      const Volume v = read_nifti(dir / "h.nii");
      ASSERT_EQ(v.pixel_type(), PixelType::Int16);
      EXPECT_EQ(v.value(0), -32768.0);
      EXPECT_EQ(v.value(2, 1, 0), 32767.0);
      EXPECT_EQ(v.value(1, 1, 0), 300.0);
      const double tol = version == 2 ? 1e-12 : 1e-5;
      const Eigen::Vector3d flip(-1, -1, 1);
      for (const Eigen::Vector3d& ijk : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(2, 1, 0), Eigen::Vector3d(1, 3, 5)}) {
        const Eigen::Vector3d ras = affine.leftCols<3>() * ijk + affine.col(3);
        EXPECT_LT((v.geometry.world_from_index(ijk) - flip.cwiseProduct(ras)).norm(), tol);
      }
    }
  }
  // Quaternion: 90 degrees about +z (b = c = 0, d = sin 45), qoffset, pixdim; big-endian NIfTI-1.
  NiftiBuilder nb(1, true);
  nb.dim({3, 2, 1, 1, 1, 1, 1, 1});
  nb.datatype(2, 8);
  nb.codes(1, 0);
  nb.pixdim(1, 2, 3, 4);
  nb.quatern(0, 0, std::sqrt(0.5), Eigen::Vector3d(10, 20, 30));
  nb.append_data<std::uint8_t>({7, 9});
  write_all(dir / "q.nii", nb.bytes());
  const Volume q = read_nifti(dir / "q.nii");
  // RAS axes: i along +y, j along -x, k along +z. In LPS: i along -y, j along +x.
  EXPECT_LT((q.geometry.direction.col(0) - Eigen::Vector3d(0, -1, 0)).norm(), 1e-6);
  EXPECT_LT((q.geometry.direction.col(1) - Eigen::Vector3d(1, 0, 0)).norm(), 1e-6);
  EXPECT_LT((q.geometry.direction.col(2) - Eigen::Vector3d(0, 0, 1)).norm(), 1e-6);
  EXPECT_LT((q.geometry.spacing_mm - Eigen::Vector3d(2, 3, 4)).norm(), 1e-12);
  EXPECT_LT((q.geometry.origin_mm - Eigen::Vector3d(-10, -20, 30)).norm(), 1e-12);
  EXPECT_EQ(q.value(1), 9.0);
}

// Truth: the NIfTI definitions of scl_slope/scl_inter, method 1, units, .hdr/.img pairs and
// trailing unit dimensions, applied by hand.
TEST(Nifti, ScalingMethodOneUnitsPairsAndUnitDimensions) {
  ScratchDir dir("nii");
  {  // scl_slope 2, scl_inter -1 on uint8: values 2x - 1 as float32.
    NiftiBuilder nb(1, false);
    nb.dim({3, 3, 1, 1, 1, 1, 1, 1});
    nb.datatype(2, 8);
    nb.scaling(2.0, -1.0);
    nb.append_data<std::uint8_t>({0, 10, 255});
    write_all(dir / "s.nii", nb.bytes());
    const Volume v = read_nifti(dir / "s.nii");
    ASSERT_EQ(v.pixel_type(), PixelType::Float32);
    EXPECT_EQ(v.value(0), -1.0);
    EXPECT_EQ(v.value(1), 19.0);
    EXPECT_EQ(v.value(2), 509.0);
  }
  {  // Method 1 (no qform, no sform), units in metres, dim[0] = 5 with unit dims 4 and 5.
    NiftiBuilder nb(2, false);
    nb.dim({5, 2, 1, 1, 1, 1, 1, 1});
    nb.datatype(16, 32);
    nb.pixdim(0, 0.002, 0.003, 0.004);
    nb.units(1);
    nb.append_data<float>({1.5f, -2.5f});
    write_all(dir / "m.nii", nb.bytes());
    const Volume v = read_nifti(dir / "m.nii");
    EXPECT_LT((v.geometry.spacing_mm - Eigen::Vector3d(2, 3, 4)).norm(), 1e-12);
    EXPECT_EQ(v.geometry.direction, Eigen::Matrix3d(Eigen::Vector3d(-1, -1, 1).asDiagonal()));  // RAS axes
    EXPECT_EQ(v.geometry.origin_mm, Eigen::Vector3d::Zero());
    EXPECT_EQ(v.value(1), -2.5);
  }
  {  // A .hdr/.img pair ("ni1"), data at offset 0 of the .img; a 2D image (dim[0] = 2).
    NiftiBuilder nb(1, false);
    nb.magic(std::string("ni1\0", 4));
    nb.dim({2, 2, 2, 0, 0, 0, 0, 0});
    nb.datatype(512, 16);
    nb.pixdim(1, 0.5, 0.5, 0);
    nb.vox_offset(0);
    std::string hdr = nb.bytes().substr(0, 348);
    write_all(dir / "p.hdr", hdr);
    const std::uint16_t img[4] = {1, 2, 3, 65535};
    write_all(dir / "p.img", std::string(reinterpret_cast<const char*>(img), sizeof img));
    const Volume v = read_volume(dir / "p.hdr");
    EXPECT_EQ(v.geometry.size, (std::array<std::int64_t, 3>{2, 2, 1}));
    EXPECT_EQ(v.geometry.spacing_mm, Eigen::Vector3d(0.5, 0.5, 1.0));
    EXPECT_EQ(v.value(1, 1, 0), 65535.0);
    fs::remove(dir / "p.img");
    EXPECT_NAMES(format_error_of([&] { read_nifti(dir / "p.hdr"); }), "p.hdr", "data");
  }
}

TEST(Nifti, MalformedInputsNameFileAndField) {
  ScratchDir dir("nii");
  const auto bad = [&](const std::string& name, const std::string& bytes) {
    write_all(dir / name, bytes);
    return format_error_of([&] { read_nifti(dir / name); });
  };
  const auto base = [] {
    NiftiBuilder nb(1, false);
    nb.dim({3, 2, 2, 2, 1, 1, 1, 1});
    nb.datatype(2, 8);
    return nb;
  };
  {
    NiftiBuilder nb = base();
    nb.append_data<std::uint8_t>({1, 2, 3});
    const std::string m = bad("trunc.nii", nb.bytes());
    EXPECT_NAMES(m, "trunc.nii", "data");
    EXPECT_NE(m.find("truncated: expected 8 bytes, found 3"), std::string::npos) << m;
  }
  EXPECT_NAMES(bad("short.nii", "n+1"), "short.nii", "header");
  EXPECT_NAMES(bad("png.nii", std::string("\x89PNG\r\n\x1a\n", 8) + std::string(400, '\0')), "png.nii", "sizeof_hdr");
  {
    NiftiBuilder nb = base();
    nb.magic("abc");
    EXPECT_NAMES(bad("magic.nii", nb.bytes()), "magic.nii", "magic");
  }
  {
    NiftiBuilder nb = base();
    nb.dim({3, 32767, 32767, 32767, 1, 1, 1, 1});
    EXPECT_NAMES(bad("huge1.nii", nb.bytes()), "huge1.nii", "dim");
    NiftiBuilder n2(2, false);
    n2.dim({3, 100000, 100000, 100000, 1, 1, 1, 1});
    n2.datatype(2, 8);
    EXPECT_NAMES(bad("huge2.nii", n2.bytes()), "huge2.nii", "dim");
    n2.dim({3, 60000, 60000, 60000, 1, 1, 1, 1});
    EXPECT_NAMES(bad("prod2.nii", n2.bytes()), "prod2.nii", "dim");
    nb.dim({3, 2, -2, 2, 1, 1, 1, 1});
    EXPECT_NAMES(bad("neg.nii", nb.bytes()), "neg.nii", "dim");
  }
  {
    NiftiBuilder nb = base();
    nb.pixdim(1, 1, NAN, 1);
    nb.append_data<std::uint8_t>({1, 2, 3, 4, 5, 6, 7, 8});
    EXPECT_NAMES(bad("nan.nii", nb.bytes()), "nan.nii", "pixdim");
    nb.codes(0, 1);
    Eigen::Matrix<double, 3, 4> a = Eigen::Matrix<double, 3, 4>::Identity();
    a(1, 1) = NAN;
    nb.sform(a);
    EXPECT_NAMES(bad("nansform.nii", nb.bytes()), "nansform.nii", "sform");
    a(1, 1) = 1.0;
    a(0, 1) = 0.5;  // shear
    nb.sform(a);
    const std::string m = bad("shear.nii", nb.bytes());
    EXPECT_NAMES(m, "shear.nii", "sform");
    EXPECT_NE(m.find("not orthogonal"), std::string::npos) << m;
  }
  {
    NiftiBuilder nb = base();
    nb.datatype(128, 24);  // DT_RGB24
    nb.append_data<std::uint8_t>({1, 2, 3, 4, 5, 6, 7, 8});
    EXPECT_NAMES(bad("rgb.nii", nb.bytes()), "rgb.nii", "datatype");
  }
  {
    NiftiBuilder nb = base();
    nb.dim({4, 2, 2, 2, 5, 1, 1, 1});
    const std::string m = bad("4d.nii", nb.bytes());
    EXPECT_NAMES(m, "4d.nii", "dim");
    EXPECT_NE(m.find("4D volumes are not supported"), std::string::npos) << m;
    nb.dim({8, 2, 2, 2, 1, 1, 1, 1});
    EXPECT_NAMES(bad("dim8.nii", nb.bytes()), "dim8.nii", "dim");
  }
  {
    NiftiBuilder nb = base();
    nb.vox_offset(100);
    nb.append_data<std::uint8_t>({1, 2, 3, 4, 5, 6, 7, 8});
    EXPECT_NAMES(bad("offset.nii", nb.bytes()), "offset.nii", "vox_offset");
  }
  {  // A few compressed bytes declaring 4 GiB of voxels: refused before any buffer is allocated.
    NiftiBuilder nb = base();
    nb.dim({3, 1024, 1024, 1024, 1, 1, 1, 1});
    nb.datatype(16, 32);
    const std::string m = bad("bomb.nii.gz", deflate_gzip(nb.bytes() + std::string(1000, '\0')));
    EXPECT_NAMES(m, "bomb.nii.gz", "data");
    EXPECT_NE(m.find("cannot hold"), std::string::npos) << m;
  }
  {  // gzip stream cut short, in the voxel data.
    write_nifti(dir / "z.nii.gz", pattern_volume(PixelType::Float32));
    std::string bytes = read_all(dir / "z.nii.gz");
    bytes.resize(bytes.size() - 40);
    EXPECT_NAMES(bad("zcut.nii.gz", bytes), "zcut.nii.gz", "data");
  }
  {  // A pair header under a single-file name.
    NiftiBuilder nb = base();
    nb.magic(std::string("ni1\0", 4));
    EXPECT_NAMES(bad("pair.nii", nb.bytes()), "pair.nii", "magic");
  }
}

// Truth: the three encodings hold one grid. Each stores the frame differently (MetaImage LPS
// with a column-per-axis matrix, NRRD LPS "space directions", NIfTI RAS affine), so a frame or
// transposition error in any reader or writer moves these points. Tolerance 1e-4 mm (NIfTI's
// float32 affine).
TEST(VolumeCrossFormat, WorldPositionsAgreeAcrossMetaImageNrrdAndNifti) {
  ScratchDir dir("cross");
  const Volume v = pattern_volume(PixelType::Float32);
  write_volume(dir / "v.mha", v);
  write_volume(dir / "v.nrrd", v);
  write_volume(dir / "v.nii.gz", v);
  const Volume a = read_volume(dir / "v.mha");
  const Volume b = read_volume(dir / "v.nrrd");
  const Volume c = read_volume(dir / "v.nii.gz");
  expect_same_voxels(a, b);
  expect_same_voxels(a, c);
  for (const Eigen::Vector3d& ijk : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(6, 0, 0), Eigen::Vector3d(0, 4, 0),
                                    Eigen::Vector3d(0, 0, 2), Eigen::Vector3d(6, 4, 2), Eigen::Vector3d(3, 1, 2)}) {
    const Eigen::Vector3d truth = v.geometry.world_from_index(ijk);
    EXPECT_LT((a.geometry.world_from_index(ijk) - truth).norm(), 1e-4);
    EXPECT_LT((b.geometry.world_from_index(ijk) - truth).norm(), 1e-4);
    EXPECT_LT((c.geometry.world_from_index(ijk) - truth).norm(), 1e-4);
    EXPECT_LT((a.geometry.world_from_index(ijk) - c.geometry.world_from_index(ijk)).norm(), 1e-4);
  }
}
