// DICOM volumes: a folder of single-frame slices (one series), one enhanced multi-frame file, or a
// folder holding several series of either kind, of which the caller picks one.
#include <gdcmDataSet.h>
#include <gdcmMediaStorage.h>
#include <gdcmReader.h>
#include <gdcmTag.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "formats/error.hpp"
#include "formats/volume_io/dicom_gdcm_guard.hpp"
#include "formats/volume_io/dicom_layout.hpp"
#include "formats/volume_io/dicom_multiframe.hpp"
#include "formats/volume_io/dicom_stack.hpp"
#include "formats/volume_io/dicom_values.hpp"
#include "formats/volume_io/volume_io.hpp"

namespace endoproto {

namespace fs = std::filesystem;
using namespace dicom;

namespace {

const gdcm::Tag kSeriesInstanceUid(0x0020, 0x000e);
const gdcm::Tag kSeriesNumber(0x0020, 0x0011);
const gdcm::Tag kSeriesDescription(0x0008, 0x103e);

// One image file of a folder, after its header pass.
struct DicomFile {
  fs::path path;
  std::string series_uid, series_number, series_description;
  PixelFormat format;
  bool multiframe = false;
  std::vector<Plane> planes;         // one per slice or frame; empty when `fault` is set
  std::optional<FormatError> fault;  // the file cannot be placed: an error only if its series is read
};

// The single-frame plane of a slice file: its geometry from the top-level attributes.
Plane slice_plane(const gdcm::DataSet& ds, const fs::path& path, const PixelFormat& format) {
  const std::string where = path.string();
  Plane p;
  p.path = path;
  p.name = path.filename().string();
  p.format = format;
  if (!read_position(ds, where, "", p))
    fail(where, "ImagePositionPatient", "missing: the slice cannot be placed in the series");
  if (!read_orientation(ds, where, "", p))
    fail(where, "ImageOrientationPatient", "missing: the slice cannot be placed in the series");
  if (!read_pixel_spacing(ds, where, "", p)) fail(where, "PixelSpacing", "missing");
  read_rescale(ds, where, "", p);
  return p;
}

// Header pass over one file: nullopt when it is not a DICOM image (not DICOM at all, or DICOM
// without pixels such as a DICOMDIR); FormatError when it is an image whose series cannot be told.
std::optional<DicomFile> read_header(const fs::path& path, const ReadLimits& limits) {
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
  if (!ds.FindDataElement(kRows) || !ds.FindDataElement(kColumns)) {
    gdcm::MediaStorage storage;
    storage.SetFromFile(reader.GetFile());
    if (!gdcm::MediaStorage::IsImage(storage)) return std::nullopt;  // DICOM without pixels, such as a DICOMDIR
  }
  DicomFile f;
  f.path = path;
  f.format = read_pixel_format(ds, where);
  f.series_uid = text_value(ds, kSeriesInstanceUid);
  f.series_number = text_value(ds, kSeriesNumber);
  f.series_description = text_value(ds, kSeriesDescription);
  f.multiframe = is_multiframe(ds, f.format);
  try {
    if (f.multiframe) f.planes = multiframe_planes(ds, path, f.format);
    else f.planes.push_back(slice_plane(ds, path, f.format));
  } catch (const FormatError& e) {
    f.fault = e;
  }
  return f;
}

struct Series {
  std::string uid, number, description;
  std::vector<const DicomFile*> files;
};

std::vector<Series> group_by_series(const std::vector<DicomFile>& files) {
  std::map<std::string, Series> by_uid;
  for (const DicomFile& f : files) {
    Series& s = by_uid[f.series_uid];
    if (s.files.empty()) s = Series{f.series_uid, f.series_number, f.series_description, {}};
    s.files.push_back(&f);
  }
  std::vector<Series> out;
  for (auto& [uid, s] : by_uid) out.push_back(std::move(s));
  // In the order a scanner numbers them.
  std::stable_sort(out.begin(), out.end(), [](const Series& a, const Series& b) {
    const long na = std::strtol(a.number.c_str(), nullptr, 10), nb = std::strtol(b.number.c_str(), nullptr, 10);
    return na < nb;
  });
  return out;
}

// "  series 3 "CTA 0.6 mm": 512 x 512 x 134, spacing 0.7 x 0.7 x 0.6 mm, 134 files, UID 1.2...\n"
std::string describe(const Series& s) {
  std::string line = "  series " + (s.number.empty() ? std::string("(no number)") : printable(s.number)) + " \"" +
                     printable(s.description) + "\": ";
  std::vector<const Plane*> planes;
  for (const DicomFile* f : s.files) {
    if (f->fault) return line + "cannot be placed (" + f->path.filename().string() + ": " + f->fault->field() + ")\n";
    for (const Plane& p : f->planes) planes.push_back(&p);
  }
  const Plane& a = *planes[0];
  const Eigen::Vector3d normal = a.row_cosine.cross(a.column_cosine).normalized();
  double lo = INFINITY, hi = -INFINITY;
  for (const Plane* p : planes) {
    lo = std::min(lo, p->position.dot(normal));
    hi = std::max(hi, p->position.dot(normal));
  }
  const double gap = planes.size() > 1 ? (hi - lo) / double(planes.size() - 1) : a.spacing_hint;
  line += std::to_string(a.format.columns) + " x " + std::to_string(a.format.rows) + " x " +
          std::to_string(planes.size()) + ", spacing " + mm(a.column_spacing) + " x " + mm(a.row_spacing) + " x " +
          mm(gap) + " mm, " + std::to_string(s.files.size()) + (s.files.size() == 1 ? " file" : " files") +
          ", UID " + (s.uid.empty() ? std::string("(none)") : printable(s.uid)) + "\n";
  return line;
}

std::string listing(const std::vector<const Series*>& all) {
  constexpr size_t kMaxListed = 50;
  std::string text;
  for (size_t n = 0; n < all.size() && n < kMaxListed; ++n) text += describe(*all[n]);
  if (all.size() > kMaxListed) text += "  ... and " + std::to_string(all.size() - kMaxListed) + " more\n";
  return text;
}

bool same_text(const std::string& a, const std::string& b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

// The series `wanted` names: by SeriesInstanceUID, else by SeriesNumber, else by SeriesDescription
// (letter case ignored). Without `wanted`, the only series.
const Series& choose_series(const std::vector<Series>& all, const std::string& wanted, const std::string& where) {
  std::vector<const Series*> every;
  for (const Series& s : all) every.push_back(&s);
  const std::string how = "choose one with --series and its SeriesInstanceUID, SeriesNumber or SeriesDescription:";
  if (wanted.empty()) {
    if (all.size() == 1) return all[0];
    throw FormatError(where, "SeriesInstanceUID", std::to_string(all.size()) + " series in one folder; " + how,
                      listing(every));
  }
  std::vector<const Series*> matches;
  for (const auto& key : {&Series::uid, &Series::number, &Series::description}) {
    for (const Series& s : all)
      if (key == &Series::description ? same_text(s.*key, wanted) : s.*key == wanted) matches.push_back(&s);
    if (!matches.empty()) break;
  }
  const std::string quoted = "\"" + printable(wanted) + "\"";
  if (matches.empty())
    throw FormatError(where, "--series",
                      "no series is " + quoted + " (by SeriesInstanceUID, SeriesNumber or SeriesDescription); " +
                          (all.size() == 1 ? "the one here:" : "the " + std::to_string(all.size()) + " here:"),
                      listing(every));
  if (matches.size() > 1)
    throw FormatError(where, "--series",
                      quoted + " names " + std::to_string(matches.size()) + " series; choose one by its SeriesInstanceUID:",
                      listing(matches));
  return *matches[0];
}

Volume read_series(const Series& s, const std::string& where, const ReadLimits& limits) {
  std::vector<Plane> planes;
  for (const DicomFile* f : s.files) {
    if (f->multiframe && s.files.size() > 1)
      fail(f->path.string(), "NumberOfFrames",
           std::to_string(f->format.frames) + " frames in one of the " + std::to_string(s.files.size()) +
               " files of its series: a multi-frame file is a volume of its own (read the file itself)");
  }
  for (const DicomFile* f : s.files) {
    if (f->fault) throw *f->fault;
    planes.insert(planes.end(), f->planes.begin(), f->planes.end());
    if (static_cast<std::int64_t>(planes.size()) > limits.max_axis)
      fail(where, "files", "more than " + std::to_string(limits.max_axis) + " slices");
  }
  const Stack stack = stack_planes(std::move(planes), where, limits);
  std::vector<fs::path> paths;
  for (const DicomFile* f : s.files) paths.push_back(f->path);
  check_gdcm_survives(paths, limits, GdcmCheck::Pixels);
  return read_stack_voxels(stack);
}

}  // namespace

Volume read_dicom_series(const fs::path& folder, const ReadLimits& limits, const std::string& series) {
  const QuietGdcm quiet;
  const std::string where = folder.string();
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) fail(where, "", "is not a folder (a DICOM series is read from a folder)");
  std::vector<fs::path> paths;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code ec2;
    if (it->is_regular_file(ec2)) paths.push_back(it->path());
  }
  if (ec) fail(where, "", "cannot list folder: " + ec.message());
  std::sort(paths.begin(), paths.end());
  const std::size_t listed = paths.size();
  // GDCM only sees files whose every element fits in the file: it would allocate what a corrupt
  // length declares, and it takes a file cut inside its pixels as whole. A file with a faulty
  // layout is damaged when it says it is DICOM, and foreign otherwise.
  std::erase_if(paths, [](const fs::path& f) {
    const auto fault = dicom_layout_fault(f);
    if (fault && has_dicm_magic(f)) fail(f.string(), fault->field, fault->message);
    return fault.has_value();
  });
  check_gdcm_survives(paths, limits, GdcmCheck::Headers);

  std::vector<DicomFile> files;
  for (const fs::path& f : paths) {
    if (auto h = read_header(f, limits)) {
      files.push_back(std::move(*h));
      if (static_cast<std::int64_t>(files.size()) > limits.max_axis)
        fail(where, "files", "more than " + std::to_string(limits.max_axis) + " slices");
    }
  }
  if (files.empty())
    fail(where, "files", "no DICOM image among the " + std::to_string(listed) + " files in the folder");
  const std::vector<Series> all = group_by_series(files);
  return read_series(choose_series(all, series, where), where, limits);
}

Volume read_dicom_file(const fs::path& path, const ReadLimits& limits, const std::string& series) {
  const QuietGdcm quiet;
  const std::string where = path.string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) fail(where, "", "is not a file");
  if (const auto fault = dicom_layout_fault(path)) {
    if (!has_dicm_magic(path)) fail(where, "DataSet", "is not a DICOM file (no DICM preamble, no readable data set)");
    fail(where, fault->field, fault->message);
  }
  check_gdcm_survives({path}, limits, GdcmCheck::Headers);
  const auto header = read_header(path, limits);
  if (!header) fail(where, "DataSet", "is not a DICOM image");
  const std::vector<DicomFile> files{*header};
  const std::vector<Series> all = group_by_series(files);
  return read_series(choose_series(all, series, where), where, limits);
}

}  // namespace endoproto
