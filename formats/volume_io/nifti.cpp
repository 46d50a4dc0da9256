// NIfTI-1 (348-byte header) and NIfTI-2 (540-byte header): .nii, .nii.gz, and .hdr/.img pairs.
//
// Frames: NIfTI world coordinates are RAS+; the project frame is LPS, so the affine's x and y rows
// are negated on reading and on writing. The geometry comes from the sform when sform_code > 0,
// else from the qform (quaternion, qfac = pixdim[0], qoffset) when qform_code > 0, else from
// pixdim alone (NIfTI "method 1": RAS axes, origin 0). A sform whose columns are not orthogonal
// (shear) is refused: ImageGeometry needs orthonormal directions.
// Units: xyzt_units metres and micrometres are converted to mm; unknown units are taken as mm.
// Written files are NIfTI-1, little-endian, vox_offset 352, with qform and sform (both code 1,
// scanner) describing the same geometry. They store the affine in float32, so a read-back
// geometry is exact to float32 precision (about 1e-7 relative), not bit-exact.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/volume_io/raw_voxels.hpp"
#include "formats/volume_io/volume_io.hpp"
#include "formats/zlib_codec.hpp"

namespace endoproto {

namespace fs = std::filesystem;

namespace {

constexpr int kNifti1HeaderBytes = 348;
constexpr int kNifti2HeaderBytes = 540;

// Reads fields of a header in its own byte order.
class HeaderView {
 public:
  HeaderView(std::string_view bytes, bool swap) : bytes_(bytes), swap_(swap) {}
  template <class T>
  T get(size_t offset) const {
    unsigned char b[sizeof(T)];
    std::memcpy(b, bytes_.data() + offset, sizeof(T));
    if (swap_) std::reverse(b, b + sizeof(T));
    T t;
    std::memcpy(&t, b, sizeof(T));
    return t;
  }

 private:
  std::string_view bytes_;
  bool swap_;
};

struct NiftiHeader {
  int version = 1;
  bool swapped = false;   // file byte order differs from the host's
  bool single_file = true;
  std::int64_t dim[8] = {};
  int datatype = 0;
  double pixdim[8] = {};
  double vox_offset = 0;
  double scl_slope = 0, scl_inter = 0;
  int xyzt_units = 0;
  int qform_code = 0, sform_code = 0;
  double quatern[3] = {}, qoffset[3] = {};
  double srow[3][4] = {};
};

std::int32_t bswap32(std::int32_t x) {
  return static_cast<std::int32_t>(__builtin_bswap32(static_cast<std::uint32_t>(x)));
}

NiftiHeader parse_header(std::string_view bytes, const std::string& where) {
  NiftiHeader h;
  if (bytes.size() < 4) require_bytes(where, "header", kNifti1HeaderBytes, static_cast<std::int64_t>(bytes.size()));
  std::int32_t sizeof_hdr;
  std::memcpy(&sizeof_hdr, bytes.data(), 4);
  if (sizeof_hdr == kNifti1HeaderBytes || sizeof_hdr == kNifti2HeaderBytes) {
    h.swapped = false;
  } else if (bswap32(sizeof_hdr) == kNifti1HeaderBytes || bswap32(sizeof_hdr) == kNifti2HeaderBytes) {
    h.swapped = true;
    sizeof_hdr = bswap32(sizeof_hdr);
  } else {
    fail(where, "sizeof_hdr", "is neither 348 (NIfTI-1) nor 540 (NIfTI-2) in either byte order: not a NIfTI file");
  }
  h.version = sizeof_hdr == kNifti1HeaderBytes ? 1 : 2;
  require_bytes(where, "header", sizeof_hdr, static_cast<std::int64_t>(bytes.size()));
  const HeaderView v(bytes, h.swapped);

  if (h.version == 1) {
    const std::string_view magic = bytes.substr(344, 4);
    if (magic == std::string_view("n+1\0", 4)) h.single_file = true;
    else if (magic == std::string_view("ni1\0", 4)) h.single_file = false;
    else fail(where, "magic", "is not 'n+1' or 'ni1' (an Analyze 7.5 header is not supported)");
    for (int d = 0; d < 8; ++d) h.dim[d] = v.get<std::int16_t>(40 + 2 * d);
    h.datatype = v.get<std::int16_t>(70);
    for (int d = 0; d < 8; ++d) h.pixdim[d] = v.get<float>(76 + 4 * d);
    h.vox_offset = v.get<float>(108);
    h.scl_slope = v.get<float>(112);
    h.scl_inter = v.get<float>(116);
    h.xyzt_units = static_cast<unsigned char>(bytes[123]);
    h.qform_code = v.get<std::int16_t>(252);
    h.sform_code = v.get<std::int16_t>(254);
    for (int q = 0; q < 3; ++q) {
      h.quatern[q] = v.get<float>(256 + 4 * q);
      h.qoffset[q] = v.get<float>(268 + 4 * q);
    }
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) h.srow[r][c] = v.get<float>(280 + 16 * r + 4 * c);
  } else {
    const std::string_view magic = bytes.substr(4, 8);
    if (magic == std::string_view("n+2\0\r\n\032\n", 8)) h.single_file = true;
    else if (magic == std::string_view("ni2\0\r\n\032\n", 8)) h.single_file = false;
    else fail(where, "magic", "is not the NIfTI-2 magic 'n+2\\0\\r\\n\\032\\n' (or 'ni2...')");
    h.datatype = v.get<std::int16_t>(12);
    for (int d = 0; d < 8; ++d) h.dim[d] = v.get<std::int64_t>(16 + 8 * d);
    for (int d = 0; d < 8; ++d) h.pixdim[d] = v.get<double>(104 + 8 * d);
    h.vox_offset = static_cast<double>(v.get<std::int64_t>(168));
    h.scl_slope = v.get<double>(176);
    h.scl_inter = v.get<double>(184);
    h.qform_code = v.get<std::int32_t>(344);
    h.sform_code = v.get<std::int32_t>(348);
    for (int q = 0; q < 3; ++q) {
      h.quatern[q] = v.get<double>(352 + 8 * q);
      h.qoffset[q] = v.get<double>(376 + 8 * q);
    }
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) h.srow[r][c] = v.get<double>(400 + 32 * r + 8 * c);
    h.xyzt_units = v.get<std::int32_t>(500);
  }
  return h;
}

struct NiftiType {
  int code;
  ElementType type;
};
constexpr NiftiType kNiftiTypes[] = {
    {2, ElementType::UInt8},    {256, ElementType::Int8},    {4, ElementType::Int16},
    {512, ElementType::UInt16}, {8, ElementType::Int32},     {768, ElementType::UInt32},
    {16, ElementType::Float32}, {64, ElementType::Float64},
};

int nifti_code(PixelType t) {
  for (const auto& n : kNiftiTypes)
    if (n.type == element_type_of(t)) return n.code;
  return 0;
}

// Fills the direction of an axis the file leaves undefined (a 2D image's k axis) with a unit
// vector orthogonal to the defined ones, so a single slice still has a valid geometry.
void complete_direction(Eigen::Matrix3d& d, int defined_axes) {
  for (int a = defined_axes; a < 3; ++a) {
    Eigen::Vector3d best = Eigen::Vector3d::UnitX();
    double best_overlap = INFINITY;
    for (int e = 0; e < 3; ++e) {
      Eigen::Vector3d v = Eigen::Vector3d::Unit(e);
      double overlap = 0;
      for (int b = 0; b < a; ++b) overlap += std::abs(v.dot(d.col(b)));
      if (overlap < best_overlap) {
        best_overlap = overlap;
        best = v;
      }
    }
    for (int b = 0; b < a; ++b) best -= best.dot(d.col(b)) * d.col(b);
    d.col(a) = best.normalized();
  }
}

ImageGeometry geometry_from_header(const NiftiHeader& h, const std::string& where, const ReadLimits& limits) {
  const std::int64_t nd = h.dim[0];
  if (nd < 1 || nd > 7) fail(where, "dim", "dim[0] = " + std::to_string(nd) + " is outside 1..7");
  for (int d = 4; d <= nd; ++d)
    if (h.dim[d] != 1) {
      if (h.dim[d] > 1) fail(where, "dim", "4D volumes are not supported (dim[" + std::to_string(d) + "] = " + std::to_string(h.dim[d]) + ")");
      fail(where, "dim", "dim[" + std::to_string(d) + "] = " + std::to_string(h.dim[d]) + " is not a size");
    }
  const int defined = static_cast<int>(std::min<std::int64_t>(nd, 3));

  ImageGeometry g;
  for (int a = 0; a < 3; ++a) g.size[a] = a < defined ? h.dim[a + 1] : 1;

  double to_mm = 1.0;
  switch (h.xyzt_units & 7) {
    case 1: to_mm = 1000.0; break;  // metres
    case 3: to_mm = 0.001; break;   // micrometres
    default: break;                 // mm, or unknown
  }

  Eigen::Matrix3d ras_dir = Eigen::Matrix3d::Identity();
  Eigen::Vector3d ras_origin = Eigen::Vector3d::Zero();
  std::string spacing_field = "pixdim", origin_field = "qoffset", direction_field = "quatern";
  if (h.sform_code > 0) {
    spacing_field = origin_field = direction_field = "sform";
    for (int a = 0; a < 3; ++a) {
      const Eigen::Vector3d col(h.srow[0][a], h.srow[1][a], h.srow[2][a]);
      const double norm = col.norm();
      if (a >= defined && !(std::isfinite(norm) && norm > 0)) {
        g.spacing_mm[a] = 1.0;
        complete_direction(ras_dir, a);
        continue;
      }
      if (!std::isfinite(norm) || norm <= 0) fail(where, "sform", "column " + std::to_string(a) + " is zero or not finite");
      g.spacing_mm[a] = norm;
      ras_dir.col(a) = col / norm;
    }
    for (int a = 0; a < 3; ++a)
      for (int b = a + 1; b < 3; ++b)
        if (std::abs(ras_dir.col(a).dot(ras_dir.col(b))) > 1e-4)
          fail(where, "sform", "not orthogonal (columns " + std::to_string(a) + " and " + std::to_string(b) +
                                   " are skewed; sheared grids are not supported)");
    ras_origin = Eigen::Vector3d(h.srow[0][3], h.srow[1][3], h.srow[2][3]);
  } else if (h.qform_code > 0) {
    // The quaternion (b, c, d) has a = sqrt(1 - b^2 - c^2 - d^2); a tiny negative radicand is
    // rounding of a 180-degree rotation, as the NIfTI reference library treats it.
    double qb = h.quatern[0], qc = h.quatern[1], qd = h.quatern[2];
    double qa = 1.0 - (qb * qb + qc * qc + qd * qd);
    if (qa < 1e-7) {
      const double s = 1.0 / std::sqrt(qb * qb + qc * qc + qd * qd);
      qb *= s;
      qc *= s;
      qd *= s;
      qa = 0.0;
    } else {
      qa = std::sqrt(qa);
    }
    const Eigen::Quaterniond q(qa, qb, qc, qd);
    if (!q.coeffs().allFinite()) fail(where, "quatern", "is not finite");
    ras_dir = q.toRotationMatrix();
    const double qfac = h.pixdim[0] < 0 ? -1.0 : 1.0;
    ras_dir.col(2) *= qfac;
    for (int a = 0; a < 3; ++a) g.spacing_mm[a] = std::abs(h.pixdim[a + 1]);
    ras_origin = Eigen::Vector3d(h.qoffset[0], h.qoffset[1], h.qoffset[2]);
  } else {
    for (int a = 0; a < 3; ++a) g.spacing_mm[a] = std::abs(h.pixdim[a + 1]);
    origin_field = direction_field = "pixdim";
  }
  // Axes the file does not define may carry pixdim 0; a unit spacing places the slice anyway.
  for (int a = defined; a < 3; ++a)
    if (!(std::isfinite(g.spacing_mm[a]) && g.spacing_mm[a] > 0)) g.spacing_mm[a] = 1.0;

  g.spacing_mm *= to_mm;
  const Eigen::Vector3d flip(-1, -1, 1);  // RAS <-> LPS
  g.direction = flip.asDiagonal() * ras_dir;
  g.origin_mm = flip.cwiseProduct(ras_origin) * to_mm;
  validate_geometry(g, where, limits, {"dim", spacing_field, origin_field, direction_field});
  return g;
}

template <class T>
void put_le(std::string& buf, size_t offset, T value) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  if (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
  std::memcpy(buf.data() + offset, b, sizeof(T));
}

bool is_gzip(std::string_view bytes) {
  return bytes.size() >= 2 && static_cast<unsigned char>(bytes[0]) == 0x1f &&
         static_cast<unsigned char>(bytes[1]) == 0x8b;
}

}  // namespace

Volume read_nifti(const fs::path& path, const ReadLimits& limits) {
  const std::string where = path.string();
  const std::string file = read_file_bytes(path, limits.max_bytes);
  const bool gz = is_gzip(file);
  // A compressed file's header is inflated alone first, so that the payload is inflated only up
  // to the size the header declares.
  const std::string header_bytes = gz ? inflate_prefix(file, kNifti2HeaderBytes, where, "header") : std::string();
  const NiftiHeader h = parse_header(gz ? std::string_view(header_bytes) : std::string_view(file), where);

  const ImageGeometry g = geometry_from_header(h, where, limits);
  const NiftiType* type = nullptr;
  for (const auto& t : kNiftiTypes)
    if (t.code == h.datatype) type = &t;
  if (!type)
    fail(where, "datatype", "code " + std::to_string(h.datatype) +
                                " is not supported (uint8, int8, int16, uint16, int32, uint32, float32, float64)");
  const std::int64_t need = voxel_data_bytes(g, element_bytes(type->type), limits, where, "dim");

  if (!std::isfinite(h.vox_offset) || h.vox_offset < 0 || h.vox_offset != std::floor(h.vox_offset) ||
      h.vox_offset > static_cast<double>(limits.max_bytes - need))
    fail(where, "vox_offset", std::to_string(h.vox_offset) + " is not a valid byte offset");
  const std::int64_t offset = static_cast<std::int64_t>(h.vox_offset);
  const int header_size = h.version == 1 ? kNifti1HeaderBytes : kNifti2HeaderBytes;
  if (h.single_file && offset < header_size)
    fail(where, "vox_offset", std::to_string(offset) + " lies inside the " + std::to_string(header_size) + "-byte header");

  // The voxel bytes: after the header in the same file, or in the .img beside a .hdr.
  std::string data_file_bytes;
  std::string_view content;  // the (decompressed) bytes the offset counts in
  std::string inflated;
  std::string in_file;
  if (h.single_file) {
    if (gz) {
      require_inflatable(where, "data", static_cast<std::int64_t>(file.size()), offset + need);
      inflated = inflate_prefix(file, offset + need, where, "data");
      content = inflated;
    } else {
      content = file;
    }
  } else {
    if (file_extension(path) != ".hdr")
      fail(where, "magic", "a header for a separate .img file ('ni1'/'ni2') must be opened by its .hdr name");
    fs::path img = path;
    img.replace_extension(".img");
    std::error_code ec;
    if (!fs::exists(img, ec)) {
      fs::path img_gz = img;
      img_gz += ".gz";
      if (!fs::exists(img_gz, ec)) fail(where, "data", "the image file " + quote(img.string()) + " does not exist");
      img = img_gz;
    }
    try {
      data_file_bytes = read_file_bytes(img, limits.max_bytes);
    } catch (const FormatError& e) {
      fail(where, "data", e.what());
    }
    in_file = " in " + img.string();
    if (is_gzip(data_file_bytes)) {
      require_inflatable(where, "data", static_cast<std::int64_t>(data_file_bytes.size()), offset + need);
      inflated = inflate_prefix(data_file_bytes, offset + need, where, "data");
      content = inflated;
    } else {
      content = data_file_bytes;
    }
  }
  const std::int64_t present = std::max<std::int64_t>(0, static_cast<std::int64_t>(content.size()) - offset);
  require_bytes(where, "data", need, present, in_file);
  const bool file_big_endian = h.swapped != (std::endian::native == std::endian::big);
  Volume v = decode_voxels(g, content.substr(static_cast<size_t>(offset)), type->type, file_big_endian, where, "data");

  double slope = h.scl_slope, inter = h.scl_inter;
  if (!std::isfinite(inter)) inter = 0.0;
  if (std::isfinite(slope) && slope != 0.0 && !(slope == 1.0 && inter == 0.0)) apply_linear_scaling(v, slope, inter);
  return v;
}

void write_nifti(const fs::path& path, const Volume& v) {
  const std::string where = path.string();
  validate_volume(v, where);
  const ImageGeometry& g = v.geometry;

  const Eigen::Vector3d flip(-1, -1, 1);  // LPS <-> RAS
  const Eigen::Matrix3d ras_dir = flip.asDiagonal() * g.direction;
  const Eigen::Vector3d ras_origin = flip.cwiseProduct(g.origin_mm);
  // The quaternion encodes a proper rotation; a left-handed grid is carried by qfac = -1 (third
  // column negated), as the NIfTI-1 definition prescribes.
  const double qfac = ras_dir.determinant() < 0 ? -1.0 : 1.0;
  Eigen::Matrix3d rotation = ras_dir;
  rotation.col(2) *= qfac;
  Eigen::Quaterniond q(rotation);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0;  // the file stores b, c, d and implies a >= 0
  const Eigen::Matrix3d affine = ras_dir * g.spacing_mm.asDiagonal();

  const int bytes_per_voxel = pixel_type_bytes(v.pixel_type());
  for (int a = 0; a < 3; ++a)
    if (g.size[a] > 32767) fail(where, "dim", "NIfTI-1 cannot hold " + std::to_string(g.size[a]) + " voxels along an axis");
  std::string out(352, '\0');
  put_le<std::int32_t>(out, 0, kNifti1HeaderBytes);
  out[38] = 'r';  // "regular", an Analyze 7.5 field some readers still check
  const std::int16_t dim[8] = {3, static_cast<std::int16_t>(g.size[0]), static_cast<std::int16_t>(g.size[1]),
                               static_cast<std::int16_t>(g.size[2]), 1, 1, 1, 1};
  for (int d = 0; d < 8; ++d) put_le<std::int16_t>(out, 40 + 2 * d, dim[d]);
  put_le<std::int16_t>(out, 70, static_cast<std::int16_t>(nifti_code(v.pixel_type())));
  put_le<std::int16_t>(out, 72, static_cast<std::int16_t>(8 * bytes_per_voxel));
  const float pixdim[8] = {static_cast<float>(qfac), static_cast<float>(g.spacing_mm[0]),
                           static_cast<float>(g.spacing_mm[1]), static_cast<float>(g.spacing_mm[2]), 1, 1, 1, 1};
  for (int d = 0; d < 8; ++d) put_le<float>(out, 76 + 4 * d, pixdim[d]);
  put_le<float>(out, 108, 352.0f);
  put_le<float>(out, 112, 1.0f);  // scl_slope 1, scl_inter 0: values are stored unscaled
  put_le<float>(out, 116, 0.0f);
  out[123] = 2;  // xyzt_units: NIFTI_UNITS_MM
  std::memcpy(out.data() + 148, "endoproto", 9);
  put_le<std::int16_t>(out, 252, 1);  // qform_code: NIFTI_XFORM_SCANNER_ANAT
  put_le<std::int16_t>(out, 254, 1);  // sform_code: NIFTI_XFORM_SCANNER_ANAT
  put_le<float>(out, 256, static_cast<float>(q.x()));
  put_le<float>(out, 260, static_cast<float>(q.y()));
  put_le<float>(out, 264, static_cast<float>(q.z()));
  for (int r = 0; r < 3; ++r) put_le<float>(out, 268 + 4 * r, static_cast<float>(ras_origin[r]));
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) put_le<float>(out, 280 + 16 * r + 4 * c, static_cast<float>(affine(r, c)));
    put_le<float>(out, 280 + 16 * r + 12, static_cast<float>(ras_origin[r]));
  }
  std::memcpy(out.data() + 344, "n+1\0", 4);
  // Bytes 348..351: the extension flag, all zero (no extensions).
  std::string swapped;
  const std::string_view voxels = voxel_bytes_le(v, swapped);
  if (file_extension(path) == ".nii.gz") {
    out += voxels;
    write_file_atomic(path, deflate_gzip(out));
  } else {
    write_file_atomic(path, {out, voxels});
  }
}

}  // namespace endoproto
