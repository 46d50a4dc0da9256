#include "formats/volume_io/dicom_stack.hpp"

#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmTag.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>

#include "formats/error.hpp"
#include "formats/volume_io/dicom_values.hpp"

namespace endoproto::dicom {

namespace fs = std::filesystem;

namespace {

const gdcm::Tag kImagePosition(0x0020, 0x0032);
const gdcm::Tag kImageOrientation(0x0020, 0x0037);
const gdcm::Tag kSamplesPerPixel(0x0028, 0x0002);
const gdcm::Tag kNumberOfFrames(0x0028, 0x0008);
const gdcm::Tag kPixelSpacing(0x0028, 0x0030);
const gdcm::Tag kBitsAllocated(0x0028, 0x0100);
const gdcm::Tag kBitsStored(0x0028, 0x0101);
const gdcm::Tag kPixelRepresentation(0x0028, 0x0103);
const gdcm::Tag kRescaleIntercept(0x0028, 0x1052);
const gdcm::Tag kRescaleSlope(0x0028, 0x1053);
const gdcm::Tag kSliceThickness(0x0018, 0x0050);
const gdcm::Tag kSpacingBetweenSlices(0x0018, 0x0088);

// Checks that every plane agrees with the first on what a regular grid needs.
void check_consistent(const std::vector<Plane>& planes) {
  const Plane& a = planes[0];
  for (const Plane& b : planes) {
    const std::string where = b.path.string();
    const std::string in = b.frame > 0 || b.format.frames > 1 ? b.name + ": " : std::string();
    if (b.format.rows != a.format.rows)
      fail(where, "Rows", std::to_string(b.format.rows) + " rows, " + a.name + " has " + std::to_string(a.format.rows));
    if (b.format.columns != a.format.columns)
      fail(where, "Columns", std::to_string(b.format.columns) + " columns, " + a.name + " has " +
                                 std::to_string(a.format.columns));
    if (b.format.bits_allocated != a.format.bits_allocated)
      fail(where, "BitsAllocated", std::to_string(b.format.bits_allocated) + ", " + a.name + " has " +
                                       std::to_string(a.format.bits_allocated));
    if (b.format.pixel_representation != a.format.pixel_representation)
      fail(where, "PixelRepresentation", std::to_string(b.format.pixel_representation) + ", " + a.name + " has " +
                                             std::to_string(a.format.pixel_representation));
    if ((b.row_cosine - a.row_cosine).cwiseAbs().maxCoeff() > 1e-4 ||
        (b.column_cosine - a.column_cosine).cwiseAbs().maxCoeff() > 1e-4)
      fail(where, "ImageOrientationPatient", in + "differs from " + a.name + ": planes of one stack share an orientation");
    if (std::abs(b.row_spacing - a.row_spacing) > 1e-4 * a.row_spacing ||
        std::abs(b.column_spacing - a.column_spacing) > 1e-4 * a.column_spacing)
      fail(where, "PixelSpacing", in + mm(b.row_spacing) + "\\" + mm(b.column_spacing) + " differs from " + a.name +
                                      " (" + mm(a.row_spacing) + "\\" + mm(a.column_spacing) + ")");
  }
}

// Plane spacing along the normal, after refusing duplicates, uneven gaps and sheared stacks.
// Tolerance: 0.01 mm, or 1% of the spacing when that is larger, so that the rounding of positions
// to a few decimals passes while a missing slice or a gantry tilt does not.
double stack_spacing(const std::vector<Plane>& s, const Eigen::Vector3d& normal, const std::string& where) {
  if (s.size() == 1) return s[0].spacing_hint > 0 ? s[0].spacing_hint : 1.0;
  double min_gap = INFINITY, max_gap = -INFINITY;
  for (size_t n = 1; n < s.size(); ++n) {
    const double gap = s[n].along_normal - s[n - 1].along_normal;
    if (gap < 1e-3)
      fail(s[n].path.string(), "ImagePositionPatient",
           (s[n].frame > 0 || s[n].format.frames > 1 ? s[n].name + ": " : std::string()) + "same position as " +
               s[n - 1].name + " along the normal (duplicate slice?)");
    min_gap = std::min(min_gap, gap);
    max_gap = std::max(max_gap, gap);
  }
  const size_t last = s.size() - 1;
  const double spacing = (s[last].along_normal - s[0].along_normal) / double(last);
  const double tol = std::max(0.01, 0.01 * spacing);
  for (size_t n = 1; n < s.size(); ++n) {
    const Eigen::Vector3d offset = s[n].position - s[0].position;
    const double in_plane = (offset - offset.dot(normal) * normal).norm();
    if (in_plane > tol)
      fail(where, "ImagePositionPatient",
           "slices not stacked along the normal (gantry tilt?): " + s[n].name + " lies " + mm(in_plane) +
               " mm in-plane from " + s[0].name);
  }
  bool even = max_gap - spacing <= tol && spacing - min_gap <= tol;
  for (size_t n = 1; even && n < s.size(); ++n)
    even = std::abs(s[n].along_normal - s[0].along_normal - double(n) * spacing) <= tol;
  if (!even)
    fail(where, "ImagePositionPatient", "uneven slice spacing (min " + mm(min_gap) + " mm, max " + mm(max_gap) + " mm)");
  return spacing;
}

// Stored value of pixel n of a host-order buffer, with bits above BitsStored cleared (they may
// hold overlays) and the sign extended for signed data.
template <class U>
std::int64_t stored_value(const char* buffer, size_t n, unsigned bits_stored, bool is_signed) {
  U u;
  std::memcpy(&u, buffer + n * sizeof(U), sizeof(U));
  std::uint64_t x = u;
  if (bits_stored < 8 * sizeof(U)) x &= (std::uint64_t{1} << bits_stored) - 1;
  std::int64_t v = static_cast<std::int64_t>(x);
  if (is_signed && (x >> (bits_stored - 1)) & 1) v -= std::int64_t{1} << bits_stored;
  return v;
}

std::int64_t pixel_value(const char* buffer, size_t n, const PixelFormat& f) {
  const bool is_signed = f.pixel_representation == 1;
  switch (f.bits_allocated) {
    case 8: return stored_value<std::uint8_t>(buffer, n, f.bits_stored, is_signed);
    case 16: return stored_value<std::uint16_t>(buffer, n, f.bits_stored, is_signed);
    default: return stored_value<std::uint32_t>(buffer, n, f.bits_stored, is_signed);
  }
}

// The decoded pixels of every frame of `path`, in host order, frame after frame. The size was
// validated by stack_planes (the volume's voxel and byte limits) before this allocates it.
std::vector<char> decode_file(const fs::path& path, const PixelFormat& f) {
  const std::string where = path.string();
  gdcm::ImageReader reader;
  reader.SetFileName(path.c_str());
  bool ok = false;
  try {
    ok = reader.Read();
  } catch (const std::exception&) {
    ok = false;
  }
  if (!ok) fail(where, "PixelData", "cannot be read as an image");
  const gdcm::Image& image = reader.GetImage();
  const unsigned* dims = image.GetDimensions();
  const unsigned frames = image.GetNumberOfDimensions() > 2 ? dims[2] : 1;
  if (image.GetNumberOfDimensions() < 2 || dims[0] != f.columns || dims[1] != f.rows || frames != f.frames)
    fail(where, "PixelData", "image dimensions " + std::to_string(dims[0]) + " x " + std::to_string(dims[1]) + " x " +
                                 std::to_string(frames) + " differ from Columns x Rows x NumberOfFrames");
  const gdcm::PixelFormat& pf = image.GetPixelFormat();
  if (pf.GetSamplesPerPixel() != 1 || pf.GetBitsAllocated() != f.bits_allocated)
    fail(where, "PixelData", std::string("decodes to an unexpected pixel format (") + pf.GetScalarTypeAsString() + ")");
  const size_t expected = size_t(f.rows) * f.columns * frames * (f.bits_allocated / 8);
  if (image.GetBufferLength() != expected)
    fail(where, "PixelData", "decoded size " + std::to_string(image.GetBufferLength()) + " bytes, expected " +
                                 std::to_string(expected));
  // GDCM pads short native pixel data and reports success; a truncated file must not pass.
  if (!image.GetTransferSyntax().IsEncapsulated()) {
    const gdcm::ByteValue* bv = image.GetDataElement().GetByteValue();
    const size_t have = bv ? size_t(bv->GetLength()) : 0;
    if (have < expected)
      fail(where, "PixelData", "holds " + std::to_string(have) + " bytes, expected " + std::to_string(expected) +
                                   " (truncated file?)");
  }
  std::vector<char> buffer(expected);
  if (!image.GetBuffer(buffer.data()))
    fail(where, "PixelData", std::string("cannot be decoded (transfer syntax ") +
                                 image.GetTransferSyntax().GetString() + ")");
  return buffer;
}

}  // namespace

PixelFormat read_pixel_format(const gdcm::DataSet& ds, const std::string& where) {
  PixelFormat f;
  const auto rows = us_value(ds, kRows, where, "Rows");
  const auto columns = us_value(ds, kColumns, where, "Columns");
  if (!rows || !columns) fail(where, rows ? "Columns" : "Rows", "missing from an image (truncated or corrupt DICOM?)");
  f.rows = *rows;
  f.columns = *columns;
  if (f.rows == 0 || f.columns == 0)
    fail(where, "Rows", "image of " + std::to_string(f.rows) + " x " + std::to_string(f.columns) + " pixels");
  if (const auto frames = numbers(ds, kNumberOfFrames, 1, where, "NumberOfFrames")) {
    const double n = (*frames)[0];
    if (!(n >= 1 && n <= 65535 && n == std::floor(n)))
      fail(where, "NumberOfFrames", mm(n) + " is not a frame count from 1 to 65535");
    f.frames = static_cast<unsigned>(n);
  }
  const auto samples = us_value(ds, kSamplesPerPixel, where, "SamplesPerPixel");
  if (samples && *samples != 1)
    fail(where, "SamplesPerPixel", std::to_string(*samples) + " samples per pixel: only grey images are supported");
  const auto bits = us_value(ds, kBitsAllocated, where, "BitsAllocated");
  if (!bits) fail(where, "BitsAllocated", "missing");
  if (*bits != 8 && *bits != 16 && *bits != 32)
    fail(where, "BitsAllocated", std::to_string(*bits) + " bits: accepted are 8, 16 and 32");
  f.bits_allocated = *bits;
  f.bits_stored = us_value(ds, kBitsStored, where, "BitsStored").value_or(f.bits_allocated);
  if (f.bits_stored < 1 || f.bits_stored > f.bits_allocated)
    fail(where, "BitsStored", std::to_string(f.bits_stored) + " bits stored in " + std::to_string(f.bits_allocated) +
                                  " allocated");
  f.pixel_representation = us_value(ds, kPixelRepresentation, where, "PixelRepresentation").value_or(0);
  if (f.pixel_representation > 1)
    fail(where, "PixelRepresentation", std::to_string(f.pixel_representation) + " is neither 0 nor 1");
  return f;
}

bool read_position(const gdcm::DataSet& ds, const std::string& where, const std::string& prefix, Plane& p) {
  const auto ipp = numbers(ds, kImagePosition, 3, where, prefix + "ImagePositionPatient");
  if (!ipp) return false;
  p.position = Eigen::Vector3d((*ipp)[0], (*ipp)[1], (*ipp)[2]);
  return true;
}

bool read_orientation(const gdcm::DataSet& ds, const std::string& where, const std::string& prefix, Plane& p) {
  const std::string field = prefix + "ImageOrientationPatient";
  const auto iop = numbers(ds, kImageOrientation, 6, where, field);
  if (!iop) return false;
  p.row_cosine = Eigen::Vector3d((*iop)[0], (*iop)[1], (*iop)[2]);
  p.column_cosine = Eigen::Vector3d((*iop)[3], (*iop)[4], (*iop)[5]);
  // Cosines are written with a few decimals; renormalise, but refuse what is not a rotation.
  const double nr = p.row_cosine.norm(), nc = p.column_cosine.norm();
  if (std::abs(nr - 1.0) > 1e-3 || std::abs(nc - 1.0) > 1e-3) fail(where, field, "direction cosines are not unit vectors");
  p.row_cosine /= nr;
  p.column_cosine /= nc;
  if (std::abs(p.row_cosine.dot(p.column_cosine)) > 1e-3)
    fail(where, field, "row and column cosines are not orthogonal");
  return true;
}

bool read_pixel_spacing(const gdcm::DataSet& ds, const std::string& where, const std::string& prefix, Plane& p) {
  const auto ps = numbers(ds, kPixelSpacing, 2, where, prefix + "PixelSpacing");
  if (!ps) return false;
  p.row_spacing = (*ps)[0];
  p.column_spacing = (*ps)[1];
  if (!(p.row_spacing > 0) || !(p.column_spacing > 0))
    fail(where, prefix + "PixelSpacing", mm(p.row_spacing) + "\\" + mm(p.column_spacing) + " is not positive");
  if (const auto s = numbers(ds, kSpacingBetweenSlices, 1, where, prefix + "SpacingBetweenSlices"); s && (*s)[0] > 0)
    p.spacing_hint = (*s)[0];
  else if (const auto t = numbers(ds, kSliceThickness, 1, where, prefix + "SliceThickness"); t && (*t)[0] > 0)
    p.spacing_hint = (*t)[0];
  return true;
}

void read_rescale(const gdcm::DataSet& ds, const std::string& where, const std::string& prefix, Plane& p) {
  if (const auto s = numbers(ds, kRescaleSlope, 1, where, prefix + "RescaleSlope")) p.slope = (*s)[0];
  if (const auto i = numbers(ds, kRescaleIntercept, 1, where, prefix + "RescaleIntercept")) p.intercept = (*i)[0];
  if (p.slope == 0.0) fail(where, prefix + "RescaleSlope", "is zero");
}

Stack stack_planes(std::vector<Plane> planes, const std::string& where, const ReadLimits& limits) {
  check_consistent(planes);
  const Eigen::Vector3d normal = planes[0].row_cosine.cross(planes[0].column_cosine).normalized();
  for (Plane& p : planes) p.along_normal = p.position.dot(normal);
  std::stable_sort(planes.begin(), planes.end(),
                   [](const Plane& a, const Plane& b) { return a.along_normal < b.along_normal; });
  const double spacing = stack_spacing(planes, normal, where);

  Stack s;
  const Plane& first = planes[0];
  ImageGeometry& g = s.geometry;
  g.size = {std::int64_t(first.format.columns), std::int64_t(first.format.rows), std::int64_t(planes.size())};
  // PixelSpacing lists the row spacing (between rows, along j) first, then the column spacing.
  g.spacing_mm = Eigen::Vector3d(first.column_spacing, first.row_spacing, spacing);
  g.origin_mm = first.position;
  g.direction.col(0) = first.row_cosine;
  g.direction.col(1) = first.column_cosine;
  g.direction.col(2) = normal;
  g.validate(where, limits);

  const bool rescaled =
      std::any_of(planes.begin(), planes.end(), [](const Plane& p) { return p.slope != 1.0 || p.intercept != 0.0; });
  const PixelFormat& f = first.format;
  s.type = PixelType::Float32;
  if (!rescaled) {
    if (f.bits_allocated == 8) s.type = f.pixel_representation ? PixelType::Int16 : PixelType::UInt8;
    else if (f.bits_allocated == 16) s.type = f.pixel_representation ? PixelType::Int16 : PixelType::UInt16;
  }
  // The voxels, and while one file is decoded its frames' stored values (a whole multi-frame
  // file at once).
  std::int64_t bytes = g.voxel_count() * pixel_type_bytes(s.type);
  std::map<fs::path, std::int64_t> per_file;
  for (const Plane& p : planes) per_file[p.path] = std::int64_t(p.format.frames) * f.rows * f.columns * (f.bits_allocated / 8);
  std::int64_t largest = 0;
  for (const auto& [path, b] : per_file) largest = std::max(largest, b);
  if (bytes + largest > limits.max_bytes)
    fail(where, "size", std::to_string(bytes + largest) + " bytes of voxels exceed the limit of " +
                            std::to_string(limits.max_bytes) + " bytes");
  s.planes = std::move(planes);
  return s;
}

Volume read_stack_voxels(const Stack& s) {
  Volume v = make_volume(s.geometry, s.type);
  std::map<fs::path, std::vector<std::size_t>> by_file;  // plane indices k of each file
  for (std::size_t k = 0; k < s.planes.size(); ++k) by_file[s.planes[k].path].push_back(k);
  const size_t pixels = size_t(s.geometry.size[0]) * size_t(s.geometry.size[1]);
  for (const auto& [path, ks] : by_file) {
    const PixelFormat& f = s.planes[ks[0]].format;
    const std::vector<char> buffer = decode_file(path, f);
    const size_t frame_bytes = pixels * (f.bits_allocated / 8);
    for (const std::size_t k : ks) {
      const Plane& p = s.planes[k];
      const char* frame = buffer.data() + size_t(p.frame) * frame_bytes;
      std::visit(
          [&](auto& out) {
            using T = typename std::decay_t<decltype(out)>::value_type;
            for (size_t n = 0; n < pixels; ++n) {
              const std::int64_t stored = pixel_value(frame, n, f);
              if constexpr (std::is_floating_point_v<T>)
                out[k * pixels + n] = static_cast<T>(double(stored) * p.slope + p.intercept);
              else
                out[k * pixels + n] = static_cast<T>(stored);
            }
          },
          v.voxels);
    }
  }
  return v;
}

}  // namespace endoproto::dicom
