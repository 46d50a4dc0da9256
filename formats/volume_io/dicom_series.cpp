// DICOM series: a folder of single-frame slices (GDCM), placed in 3D by ImagePositionPatient and
// ImageOrientationPatient. DICOM's patient frame is LPS in mm, the project frame, so positions and
// cosines are taken as they are.
#include <gdcmDataSet.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmMediaStorage.h>
#include <gdcmReader.h>
#include <gdcmTag.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "formats/error.hpp"
#include "formats/image_geometry.hpp"
#include "formats/volume_io/dicom_layout.hpp"
#include "formats/volume_io/volume_io.hpp"

namespace endoproto {

namespace fs = std::filesystem;

namespace {

const gdcm::Tag kSeriesInstanceUid(0x0020, 0x000e);
const gdcm::Tag kImagePosition(0x0020, 0x0032);
const gdcm::Tag kImageOrientation(0x0020, 0x0037);
const gdcm::Tag kSamplesPerPixel(0x0028, 0x0002);
const gdcm::Tag kNumberOfFrames(0x0028, 0x0008);
const gdcm::Tag kRows(0x0028, 0x0010);
const gdcm::Tag kColumns(0x0028, 0x0011);
const gdcm::Tag kPixelSpacing(0x0028, 0x0030);
const gdcm::Tag kBitsAllocated(0x0028, 0x0100);
const gdcm::Tag kBitsStored(0x0028, 0x0101);
const gdcm::Tag kPixelRepresentation(0x0028, 0x0103);
const gdcm::Tag kRescaleIntercept(0x0028, 0x1052);
const gdcm::Tag kRescaleSlope(0x0028, 0x1053);
const gdcm::Tag kSliceThickness(0x0018, 0x0050);
const gdcm::Tag kSpacingBetweenSlices(0x0018, 0x0088);
const gdcm::Tag kPixelData(0x7fe0, 0x0010);

// Raw value bytes of an element, or nullopt when absent, empty or not a plain value (a sequence).
std::optional<std::string> raw_value(const gdcm::DataSet& ds, const gdcm::Tag& tag) {
  if (!ds.FindDataElement(tag)) return std::nullopt;
  const gdcm::DataElement& de = ds.GetDataElement(tag);
  const gdcm::ByteValue* bv = de.GetByteValue();
  if (de.IsEmpty() || !bv || bv->GetLength() == 0) return std::nullopt;
  return std::string(bv->GetPointer(), bv->GetLength());
}

std::string trimmed(std::string s) {
  const auto pad = [](char c) { return c == ' ' || c == '\0'; };
  while (!s.empty() && pad(s.back())) s.pop_back();
  size_t b = 0;
  while (b < s.size() && pad(s[b])) ++b;
  return s.substr(b);
}

// Corrupt values can hold any byte; error messages stay one line of plain text.
std::string printable(std::string s) {
  for (char& c : s)
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) c = '?';
  return s;
}

std::string text_value(const gdcm::DataSet& ds, const gdcm::Tag& tag) {
  const auto raw = raw_value(ds, tag);
  return raw ? trimmed(*raw) : std::string();
}

// US element. GDCM hands value bytes over in host order, whatever the file's byte order.
std::optional<unsigned> us_value(const gdcm::DataSet& ds, const gdcm::Tag& tag, const std::string& where,
                                 const char* field) {
  const auto raw = raw_value(ds, tag);
  if (!raw) return std::nullopt;
  if (raw->size() != 2) fail(where, field, "holds " + std::to_string(raw->size()) + " bytes, expected 2 (US)");
  std::uint16_t v;
  std::memcpy(&v, raw->data(), 2);
  return v;
}

// DS or IS element with exactly `count` backslash-separated finite numbers (nullopt when absent).
std::optional<std::vector<double>> numbers(const gdcm::DataSet& ds, const gdcm::Tag& tag, size_t count,
                                           const std::string& where, const char* field) {
  const auto raw = raw_value(ds, tag);
  if (!raw) return std::nullopt;
  std::vector<double> out;
  size_t start = 0;
  while (start <= raw->size()) {
    size_t end = raw->find('\\', start);
    if (end == std::string::npos) end = raw->size();
    const std::string item = trimmed(raw->substr(start, end - start));
    char* stop = nullptr;
    const double x = std::strtod(item.c_str(), &stop);
    if (item.empty() || stop != item.c_str() + item.size() || !std::isfinite(x))
      fail(where, field, "value \"" + printable(item.substr(0, 40)) + "\" is not a finite number");
    out.push_back(x);
    if (out.size() > count) break;
    start = end + 1;
  }
  if (out.size() != count)
    fail(where, field, "holds " + std::string(out.size() > count ? "more than " : "") + std::to_string(out.size()) +
                           " values, expected " + std::to_string(count));
  return out;
}

std::string mm(double x) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}

struct SliceHeader {
  fs::path path;
  std::string series;
  Eigen::Vector3d position;             // ImagePositionPatient: LPS mm of the first pixel's centre
  Eigen::Vector3d row_cosine, column_cosine;  // LPS unit vectors along a row (i) and a column (j)
  double row_spacing = 0, column_spacing = 0;  // PixelSpacing: between rows (j), between columns (i)
  unsigned rows = 0, columns = 0, bits_allocated = 0, bits_stored = 0, pixel_representation = 0;
  double slope = 1.0, intercept = 0.0;
  double spacing_hint = 0.0;  // SpacingBetweenSlices or SliceThickness, for one-slice series
  double along_normal = 0.0;
};

// Header pass over one file: nullopt when it is not a DICOM image (not DICOM at all, or DICOM
// without pixels such as a DICOMDIR); FormatError when it is an image that cannot be placed.
std::optional<SliceHeader> read_header(const fs::path& path, const ReadLimits& limits) {
  const std::string where = path.string();
  std::error_code ec;
  const auto bytes = fs::file_size(path, ec);
  if (ec) return std::nullopt;
  if (static_cast<std::int64_t>(bytes) > limits.max_bytes)
    fail(where, "", "file of " + std::to_string(bytes) + " bytes exceeds the limit of " +
                        std::to_string(limits.max_bytes) + " bytes");
  gdcm::Reader reader;
  reader.SetFileName(path.c_str());
  bool ok = false;
  try {
    // Stop before the pixels: the header pass must not hold every slice's pixels at once.
    ok = reader.ReadUpToTag(kPixelData);
  } catch (const std::exception&) {
    ok = false;
  }
  // A file that announces itself as DICOM but does not parse is damaged, not foreign.
  if (!ok) {
    if (has_dicm_magic(path)) fail(where, "DataSet", "GDCM cannot parse it (truncated or corrupt DICOM)");
    return std::nullopt;
  }
  const gdcm::DataSet& ds = reader.GetFile().GetDataSet();
  SliceHeader h;
  h.path = path;
  const auto rows = us_value(ds, kRows, where, "Rows");
  const auto columns = us_value(ds, kColumns, where, "Columns");
  if (!rows || !columns) {
    gdcm::MediaStorage storage;
    storage.SetFromFile(reader.GetFile());
    if (gdcm::MediaStorage::IsImage(storage))
      fail(where, rows ? "Columns" : "Rows", "missing from an image (truncated or corrupt DICOM?)");
    return std::nullopt;  // DICOM without pixels, such as a DICOMDIR
  }
  h.rows = *rows;
  h.columns = *columns;
  if (h.rows == 0 || h.columns == 0) fail(where, "Rows", "image of " + std::to_string(h.rows) + " x " +
                                                             std::to_string(h.columns) + " pixels");

  const auto frames = numbers(ds, kNumberOfFrames, 1, where, "NumberOfFrames");
  if (frames && (*frames)[0] != 1.0)
    fail(where, "NumberOfFrames", mm((*frames)[0]) + " frames: only single-frame slices are supported");
  const auto samples = us_value(ds, kSamplesPerPixel, where, "SamplesPerPixel");
  if (samples && *samples != 1)
    fail(where, "SamplesPerPixel", std::to_string(*samples) + " samples per pixel: only grey images are supported");

  const auto bits = us_value(ds, kBitsAllocated, where, "BitsAllocated");
  if (!bits) fail(where, "BitsAllocated", "missing");
  if (*bits != 8 && *bits != 16 && *bits != 32)
    fail(where, "BitsAllocated", std::to_string(*bits) + " bits: accepted are 8, 16 and 32");
  h.bits_allocated = *bits;
  h.bits_stored = us_value(ds, kBitsStored, where, "BitsStored").value_or(h.bits_allocated);
  if (h.bits_stored < 1 || h.bits_stored > h.bits_allocated)
    fail(where, "BitsStored", std::to_string(h.bits_stored) + " bits stored in " +
                                  std::to_string(h.bits_allocated) + " allocated");
  h.pixel_representation = us_value(ds, kPixelRepresentation, where, "PixelRepresentation").value_or(0);
  if (h.pixel_representation > 1)
    fail(where, "PixelRepresentation", std::to_string(h.pixel_representation) + " is neither 0 nor 1");

  const auto ipp = numbers(ds, kImagePosition, 3, where, "ImagePositionPatient");
  if (!ipp) fail(where, "ImagePositionPatient", "missing: the slice cannot be placed in the series");
  h.position = Eigen::Vector3d((*ipp)[0], (*ipp)[1], (*ipp)[2]);
  const auto iop = numbers(ds, kImageOrientation, 6, where, "ImageOrientationPatient");
  if (!iop) fail(where, "ImageOrientationPatient", "missing: the slice cannot be placed in the series");
  h.row_cosine = Eigen::Vector3d((*iop)[0], (*iop)[1], (*iop)[2]);
  h.column_cosine = Eigen::Vector3d((*iop)[3], (*iop)[4], (*iop)[5]);
  // Cosines are written with a few decimals; renormalise, but refuse what is not a rotation.
  const double nr = h.row_cosine.norm(), nc = h.column_cosine.norm();
  if (std::abs(nr - 1.0) > 1e-3 || std::abs(nc - 1.0) > 1e-3)
    fail(where, "ImageOrientationPatient", "direction cosines are not unit vectors");
  h.row_cosine /= nr;
  h.column_cosine /= nc;
  if (std::abs(h.row_cosine.dot(h.column_cosine)) > 1e-3)
    fail(where, "ImageOrientationPatient", "row and column cosines are not orthogonal");

  const auto ps = numbers(ds, kPixelSpacing, 2, where, "PixelSpacing");
  if (!ps) fail(where, "PixelSpacing", "missing");
  h.row_spacing = (*ps)[0];
  h.column_spacing = (*ps)[1];
  if (h.row_spacing <= 0 || h.column_spacing <= 0)
    fail(where, "PixelSpacing", mm(h.row_spacing) + "\\" + mm(h.column_spacing) + " is not positive");

  if (const auto s = numbers(ds, kRescaleSlope, 1, where, "RescaleSlope")) h.slope = (*s)[0];
  if (const auto i = numbers(ds, kRescaleIntercept, 1, where, "RescaleIntercept")) h.intercept = (*i)[0];
  if (h.slope == 0.0) fail(where, "RescaleSlope", "is zero");
  if (const auto s = numbers(ds, kSpacingBetweenSlices, 1, where, "SpacingBetweenSlices"); s && (*s)[0] > 0)
    h.spacing_hint = (*s)[0];
  else if (const auto t = numbers(ds, kSliceThickness, 1, where, "SliceThickness"); t && (*t)[0] > 0)
    h.spacing_hint = (*t)[0];
  h.series = text_value(ds, kSeriesInstanceUid);
  return h;
}

// Checks that every slice agrees with the first on what a regular grid needs.
void check_consistent(const std::vector<SliceHeader>& slices) {
  const SliceHeader& a = slices[0];
  const std::string first = a.path.filename().string();
  for (const SliceHeader& b : slices) {
    const std::string where = b.path.string();
    if (b.rows != a.rows)
      fail(where, "Rows", std::to_string(b.rows) + " rows, " + first + " has " + std::to_string(a.rows));
    if (b.columns != a.columns)
      fail(where, "Columns", std::to_string(b.columns) + " columns, " + first + " has " + std::to_string(a.columns));
    if (b.bits_allocated != a.bits_allocated)
      fail(where, "BitsAllocated", std::to_string(b.bits_allocated) + ", " + first + " has " +
                                       std::to_string(a.bits_allocated));
    if (b.pixel_representation != a.pixel_representation)
      fail(where, "PixelRepresentation", std::to_string(b.pixel_representation) + ", " + first + " has " +
                                             std::to_string(a.pixel_representation));
    if ((b.row_cosine - a.row_cosine).cwiseAbs().maxCoeff() > 1e-4 ||
        (b.column_cosine - a.column_cosine).cwiseAbs().maxCoeff() > 1e-4)
      fail(where, "ImageOrientationPatient", "differs from " + first + ": slices of one stack share an orientation");
    if (std::abs(b.row_spacing - a.row_spacing) > 1e-4 * a.row_spacing ||
        std::abs(b.column_spacing - a.column_spacing) > 1e-4 * a.column_spacing)
      fail(where, "PixelSpacing", mm(b.row_spacing) + "\\" + mm(b.column_spacing) + " differs from " + first +
                                      " (" + mm(a.row_spacing) + "\\" + mm(a.column_spacing) + ")");
  }
}

// Slice spacing along the normal, after refusing duplicates, uneven gaps and sheared stacks.
// Tolerance: 0.01 mm, or 1% of the spacing when that is larger, so that the rounding of positions
// to a few decimals passes while a missing slice or a gantry tilt does not.
double stack_spacing(const std::vector<SliceHeader>& s, const Eigen::Vector3d& normal, const std::string& where) {
  if (s.size() == 1) return s[0].spacing_hint > 0 ? s[0].spacing_hint : 1.0;
  double min_gap = INFINITY, max_gap = -INFINITY;
  for (size_t n = 1; n < s.size(); ++n) {
    const double gap = s[n].along_normal - s[n - 1].along_normal;
    if (gap < 1e-3)
      fail(s[n].path.string(), "ImagePositionPatient",
           "same position as " + s[n - 1].path.filename().string() + " along the normal (duplicate slice?)");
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
           "slices not stacked along the normal (gantry tilt?): " + s[n].path.filename().string() + " lies " +
               mm(in_plane) + " mm in-plane from " + s[0].path.filename().string());
  }
  bool even = max_gap - spacing <= tol && spacing - min_gap <= tol;
  for (size_t n = 1; even && n < s.size(); ++n)
    even = std::abs(s[n].along_normal - s[0].along_normal - double(n) * spacing) <= tol;
  if (!even)
    fail(where, "ImagePositionPatient",
         "uneven slice spacing (min " + mm(min_gap) + " mm, max " + mm(max_gap) + " mm)");
  return spacing;
}

// Stored value of pixel n of a little-endian (host order) buffer, with bits above BitsStored
// cleared (they may hold overlays) and the sign extended for signed data.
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

std::int64_t pixel_value(const char* buffer, size_t n, const SliceHeader& h) {
  const bool is_signed = h.pixel_representation == 1;
  switch (h.bits_allocated) {
    case 8: return stored_value<std::uint8_t>(buffer, n, h.bits_stored, is_signed);
    case 16: return stored_value<std::uint16_t>(buffer, n, h.bits_stored, is_signed);
    default: return stored_value<std::uint32_t>(buffer, n, h.bits_stored, is_signed);
  }
}

void read_pixels(const SliceHeader& h, std::int64_t k, Volume& v) {
  const std::string where = h.path.string();
  gdcm::ImageReader reader;
  reader.SetFileName(h.path.c_str());
  bool ok = false;
  try {
    ok = reader.Read();
  } catch (const std::exception&) {
    ok = false;
  }
  if (!ok) fail(where, "PixelData", "cannot be read as an image");
  const gdcm::Image& image = reader.GetImage();
  const unsigned* dims = image.GetDimensions();
  if (image.GetNumberOfDimensions() < 2 || dims[0] != h.columns || dims[1] != h.rows ||
      (image.GetNumberOfDimensions() > 2 && dims[2] != 1))
    fail(where, "PixelData", "image dimensions differ from Rows/Columns or hold more than one frame");
  const gdcm::PixelFormat& pf = image.GetPixelFormat();
  if (pf.GetSamplesPerPixel() != 1 || pf.GetBitsAllocated() != h.bits_allocated)
    fail(where, "PixelData", std::string("decodes to an unexpected pixel format (") + pf.GetScalarTypeAsString() + ")");
  const size_t pixels = size_t(h.rows) * size_t(h.columns);
  const size_t expected = pixels * (h.bits_allocated / 8);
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
  const size_t base = static_cast<size_t>(k) * pixels;
  std::visit(
      [&](auto& out) {
        using T = typename std::decay_t<decltype(out)>::value_type;
        for (size_t n = 0; n < pixels; ++n) {
          const std::int64_t s = pixel_value(buffer.data(), n, h);
          if constexpr (std::is_floating_point_v<T>)
            out[base + n] = static_cast<T>(double(s) * h.slope + h.intercept);
          else
            out[base + n] = static_cast<T>(s);
        }
      },
      v.voxels);
}

// The GDCM calls the reader makes on one file, in the same order: the header up to the pixels,
// then, for an image, the decoded pixels. Failures GDCM reports are left to the real pass.
void exercise_gdcm(const fs::path& path, const ReadLimits& limits) {
  try {
    std::error_code ec;
    const auto size = fs::file_size(path, ec);
    if (ec || static_cast<std::int64_t>(size) > limits.max_bytes) return;
    gdcm::Reader header;
    header.SetFileName(path.c_str());
    if (!header.ReadUpToTag(kPixelData)) return;
    const gdcm::DataSet& ds = header.GetFile().GetDataSet();
    if (!ds.FindDataElement(kRows) || !ds.FindDataElement(kColumns)) return;
    gdcm::ImageReader reader;
    reader.SetFileName(path.c_str());
    if (!reader.Read()) return;
    const gdcm::Image& image = reader.GetImage();
    const unsigned long bytes = image.GetBufferLength();
    if (image.GetNumberOfDimensions() != 2 || bytes == 0 || static_cast<std::int64_t>(bytes) > limits.max_bytes)
      return;
    std::vector<char> buffer(bytes);
    image.GetBuffer(buffer.data());
  } catch (...) {
  }
}

// Debian's GDCM is built with assertions enabled, and truncated or corrupt files trip them: the
// process aborts instead of getting an error code. So every file is first put through the same
// GDCM calls in a forked child; a file on which the child dies (or hangs) becomes a FormatError
// naming it, and the real pass runs only on files GDCM is known to survive. The child only calls
// GDCM and _exit, which stays safe in a multi-threaded parent with glibc's fork-aware malloc.
void check_gdcm_survives(const std::vector<fs::path>& files, const ReadLimits& limits) {
  if (files.empty()) return;
  int fds[2];
  if (::pipe(fds) != 0) fail(files[0].parent_path().string(), "", "cannot create a pipe to check the files");
  std::fflush(nullptr);  // else the child could emit a second copy of buffered output
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    fail(files[0].parent_path().string(), "", "cannot fork to check the files");
  }
  if (pid == 0) {
    ::close(fds[0]);
    const int null_fd = ::open("/dev/null", O_WRONLY);
    if (null_fd >= 0) ::dup2(null_fd, 2);  // GDCM's warnings are printed once, by the real pass
    for (std::uint32_t n = 0; n < files.size(); ++n) {
      if (::write(fds[1], &n, sizeof n) != sizeof n) ::_exit(2);
      exercise_gdcm(files[n], limits);
    }
    const std::uint32_t done = 0xffffffffu;
    if (::write(fds[1], &done, sizeof done) != sizeof done) ::_exit(2);
    ::_exit(0);
  }
  ::close(fds[1]);
  constexpr int kTimeoutMs = 120000;  // per file; a decode of one slice takes milliseconds
  std::int64_t current = -1;
  bool finished = false, timed_out = false;
  for (;;) {
    pollfd p{fds[0], POLLIN, 0};
    const int ready = ::poll(&p, 1, kTimeoutMs);
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) {
      timed_out = true;
      break;
    }
    std::uint32_t n;
    const ssize_t got = ::read(fds[0], &n, sizeof n);
    if (got < 0 && errno == EINTR) continue;
    if (got != static_cast<ssize_t>(sizeof n)) break;
    if (n == 0xffffffffu) {
      finished = true;
      break;
    }
    current = n;
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (finished && WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
  if (current < 0) fail(files[0].parent_path().string(), "", "the DICOM check process failed to start");
  const std::string culprit = files[static_cast<size_t>(current)].string();
  if (timed_out) fail(culprit, "DataSet", "GDCM did not finish parsing it (corrupt DICOM?)");
  fail(culprit, "DataSet",
       WIFSIGNALED(status) ? "GDCM aborts while parsing it (truncated or corrupt DICOM)"
                           : "the DICOM check process stopped unexpectedly on it");
}

}  // namespace

Volume read_dicom_series(const fs::path& folder, const ReadLimits& limits) {
  const std::string where = folder.string();
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) fail(where, "", "is not a folder (a DICOM series is read from a folder)");
  std::vector<fs::path> files;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code ec2;
    if (it->is_regular_file(ec2)) files.push_back(it->path());
  }
  if (ec) fail(where, "", "cannot list folder: " + ec.message());
  std::sort(files.begin(), files.end());
  const std::size_t listed = files.size();
  // GDCM only sees files whose every element fits in the file: it would allocate what a corrupt
  // length declares, and it takes a file cut inside its pixels as whole. A file with a faulty
  // layout is damaged when it says it is DICOM, and foreign otherwise.
  std::erase_if(files, [](const fs::path& f) {
    const auto fault = dicom_layout_fault(f);
    if (fault && has_dicm_magic(f)) fail(f.string(), fault->field, fault->message);
    return fault.has_value();
  });
  check_gdcm_survives(files, limits);

  std::vector<SliceHeader> slices;
  for (const fs::path& f : files) {
    if (auto h = read_header(f, limits)) {
      slices.push_back(std::move(*h));
      if (static_cast<std::int64_t>(slices.size()) > limits.max_axis)
        fail(where, "files", "more than " + std::to_string(limits.max_axis) + " slices");
    }
  }
  if (slices.empty())
    fail(where, "files", "no DICOM image among the " + std::to_string(listed) + " files in the folder");

  std::map<std::string, int> series;
  for (const SliceHeader& s : slices) ++series[s.series];
  if (series.size() > 1) {
    std::string list;
    for (const auto& [uid, count] : series) {
      if (list.size() > 200) { list += ", ..."; break; }
      list += (list.empty() ? "" : ", ") + (uid.empty() ? std::string("(none)") : printable(uid)) + " (" +
              std::to_string(count) + " files)";
    }
    fail(where, "SeriesInstanceUID",
         std::to_string(series.size()) + " series in one folder: " + list + "; put each series in its own folder");
  }

  check_consistent(slices);
  const Eigen::Vector3d normal = slices[0].row_cosine.cross(slices[0].column_cosine).normalized();
  for (SliceHeader& s : slices) s.along_normal = s.position.dot(normal);
  std::stable_sort(slices.begin(), slices.end(),
                   [](const SliceHeader& a, const SliceHeader& b) { return a.along_normal < b.along_normal; });
  const double slice_spacing = stack_spacing(slices, normal, where);

  ImageGeometry g;
  g.size = {std::int64_t(slices[0].columns), std::int64_t(slices[0].rows), std::int64_t(slices.size())};
  // PixelSpacing lists the row spacing (between rows, along j) first, then the column spacing.
  g.spacing_mm = Eigen::Vector3d(slices[0].column_spacing, slices[0].row_spacing, slice_spacing);
  g.origin_mm = slices[0].position;
  g.direction.col(0) = slices[0].row_cosine;
  g.direction.col(1) = slices[0].column_cosine;
  g.direction.col(2) = normal;
  g.validate(where, limits);

  const bool rescaled = std::any_of(slices.begin(), slices.end(), [](const SliceHeader& s) {
    return s.slope != 1.0 || s.intercept != 0.0;
  });
  const SliceHeader& h = slices[0];
  PixelType type = PixelType::Float32;
  if (!rescaled) {
    if (h.bits_allocated == 8) type = h.pixel_representation ? PixelType::Int16 : PixelType::UInt8;
    else if (h.bits_allocated == 16) type = h.pixel_representation ? PixelType::Int16 : PixelType::UInt16;
  }
  const std::int64_t bytes = g.voxel_count() * pixel_type_bytes(type);
  if (bytes > limits.max_bytes)
    fail(where, "size", std::to_string(bytes) + " bytes of voxels exceed the limit of " +
                            std::to_string(limits.max_bytes) + " bytes");
  Volume v = make_volume(g, type);
  for (size_t k = 0; k < slices.size(); ++k) read_pixels(slices[k], std::int64_t(k), v);
  return v;
}

}  // namespace endoproto
