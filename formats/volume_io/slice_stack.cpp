// Slice stacks: one 2D image per k (PNG or TIFF, multipage TIFF pages in order), decoded with
// OpenCV. A stack carries no geometry: spacing and origin come from VolumeReadOptions, the
// direction is the identity (i = image column, j = image row, k = slice index).
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/image_geometry.hpp"
#include "formats/volume_io/slice_header.hpp"
#include "formats/volume_io/volume_io.hpp"

namespace endoproto {

namespace fs = std::filesystem;

namespace {

bool is_digit(char c) { return c >= '0' && c <= '9'; }

// Natural order: runs of digits compare by numeric value ("s2" < "s10"), everything else by
// character; names equal under that order (e.g. "s01" and "s1") fall back to plain order, so the
// result is a strict total order and the sort is deterministic.
bool natural_less(const std::string& a, const std::string& b) {
  size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (is_digit(a[i]) && is_digit(b[j])) {
      size_t ie = i, je = j;
      while (ie < a.size() && is_digit(a[ie])) ++ie;
      while (je < b.size() && is_digit(b[je])) ++je;
      // Compare without converting, so runs longer than any integer type cannot overflow.
      size_t is = i, js = j;
      while (is + 1 < ie && a[is] == '0') ++is;
      while (js + 1 < je && b[js] == '0') ++js;
      const size_t la = ie - is, lb = je - js;
      if (la != lb) return la < lb;
      const int c = a.compare(is, la, b, js, lb);
      if (c != 0) return c < 0;
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return static_cast<unsigned char>(a[i]) < static_cast<unsigned char>(b[j]);
      ++i;
      ++j;
    }
  }
  if ((i < a.size()) != (j < b.size())) return i >= a.size();
  return a < b;
}

// Shell-style match of a file name: '*' any run of characters, '?' exactly one.
bool glob_match(const std::string& pattern, const std::string& name) {
  size_t p = 0, n = 0, star = std::string::npos, resume = 0;
  while (n < name.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || pattern[p] == name[n])) {
      ++p;
      ++n;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      resume = n;
    } else if (star != std::string::npos) {
      p = star + 1;
      n = ++resume;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

bool has_wildcard(const std::string& s) { return s.find_first_of("*?") != std::string::npos; }

bool is_tiff(const fs::path& p) {
  const std::string e = file_extension(p);
  return e == ".tif" || e == ".tiff";
}

bool is_slice_image(const fs::path& p) { return file_extension(p) == ".png" || is_tiff(p); }

std::vector<fs::path> list_slice_files(const fs::path& pattern) {
  const std::string where = pattern.string();
  std::error_code ec;
  fs::path folder;
  std::string name_pattern;
  const bool folder_mode = fs::is_directory(pattern, ec);
  if (folder_mode) {
    folder = pattern;
  } else {
    folder = pattern.parent_path();
    name_pattern = pattern.filename().string();
    if (has_wildcard(folder.string()))
      fail(where, "pattern", "wildcards are accepted in the file name only, not in the folder");
    if (name_pattern.empty()) fail(where, "pattern", "names no file or folder");
    if (folder.empty()) folder = ".";
    if (!fs::is_directory(folder, ec)) fail(where, "pattern", "folder " + folder.string() + " does not exist");
  }

  std::vector<std::pair<std::string, fs::path>> found;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code ec2;
    if (!it->is_regular_file(ec2)) continue;
    const std::string name = it->path().filename().string();
    const bool take = is_slice_image(it->path()) && (folder_mode || glob_match(name_pattern, name));
    if (take) found.emplace_back(name, it->path());
  }
  if (ec) fail(where, "pattern", "cannot list folder " + folder.string() + ": " + ec.message());
  if (found.empty())
    fail(where, "pattern",
         folder_mode ? "folder holds no .png, .tif or .tiff file" : "no .png, .tif or .tiff file matches the pattern");
  std::sort(found.begin(), found.end(),
            [](const auto& a, const auto& b) { return natural_less(a.first, b.first); });
  std::vector<fs::path> files;
  files.reserve(found.size());
  for (auto& f : found) files.push_back(std::move(f.second));
  return files;
}

// Pages [page, page + count) of one file: a PNG has one, a TIFF's pages come from one decoder
// walk (one call per page would walk its directory chain from the start each time).
std::vector<cv::Mat> decode_slices(const fs::path& path, int page, int count) {
  std::vector<cv::Mat> pages;
  try {
    if (is_tiff(path)) {
      if (!cv::imreadmulti(path.string(), pages, page, count, cv::IMREAD_UNCHANGED)) pages.clear();
    } else if (page == 0 && count == 1) {
      pages.push_back(cv::imread(path.string(), cv::IMREAD_UNCHANGED));
    }
  } catch (const cv::Exception& e) {
    fail(path.string(), "image", std::string("cannot be decoded: ") + e.what());
  }
  for (int q = 0; q < count; ++q) {
    const size_t at = static_cast<size_t>(q);
    if (at >= pages.size() || pages[at].empty() || pages[at].dims != 2)
      fail(path.string(), "image",
           (page + q > 0 ? "page " + std::to_string(page + q) + " " : std::string()) +
               "cannot be decoded (unsupported, corrupt or truncated image)");
  }
  return pages;
}

std::string page_label(const fs::path& path, int page, std::int64_t pages) {
  std::string s = path.filename().string();
  if (pages > 1) s += " page " + std::to_string(page);
  return s;
}

std::string describe_type(int cv_type) {
  const int depth = CV_MAT_DEPTH(cv_type), channels = CV_MAT_CN(cv_type);
  static const char* names[] = {"8-bit unsigned", "8-bit signed", "16-bit unsigned", "16-bit signed",
                                "32-bit signed", "32-bit float", "64-bit float", "16-bit float"};
  const std::string base = depth >= 0 && depth < 8 ? names[depth] : "unknown";
  return base + (channels == 1 ? std::string(" grey") : ", " + std::to_string(channels) + " channels");
}

// The volume element type for an accepted single-channel OpenCV depth (see volume.hpp for the
// mapping of wider types).
std::optional<PixelType> pixel_type_of(int depth) {
  switch (depth) {
    case CV_8U: return PixelType::UInt8;
    case CV_8S: return PixelType::Int16;
    case CV_16U: return PixelType::UInt16;
    case CV_16S: return PixelType::Int16;
    case CV_32S:
    case CV_32F:
    case CV_64F: return PixelType::Float32;
    default: return std::nullopt;
  }
}

// Reduces a 3-channel 8-bit image whose channels agree everywhere (a grey image saved as RGB) to
// one channel; any real colour is refused rather than silently mixed into a scalar.
cv::Mat grey_from_equal_channels(const cv::Mat& m, const fs::path& path) {
  cv::Mat grey(m.rows, m.cols, CV_8UC1);
  for (int r = 0; r < m.rows; ++r) {
    const cv::Vec3b* src = m.ptr<cv::Vec3b>(r);
    std::uint8_t* dst = grey.ptr<std::uint8_t>(r);
    for (int c = 0; c < m.cols; ++c) {
      if (src[c][0] != src[c][1] || src[c][0] != src[c][2])
        fail(path.string(), "channels",
             "colour image (pixel at column " + std::to_string(c) + ", row " + std::to_string(r) +
                 " has differing channels); slices must be grey");
      dst[c] = src[c][0];
    }
  }
  return grey;
}

template <class T, class S>
void copy_slice(const cv::Mat& m, std::vector<T>& dst, std::int64_t k) {
  const size_t w = static_cast<size_t>(m.cols), h = static_cast<size_t>(m.rows);
  T* out = dst.data() + static_cast<size_t>(k) * w * h;
  for (size_t r = 0; r < h; ++r) {
    const S* row = m.ptr<S>(static_cast<int>(r));
    for (size_t c = 0; c < w; ++c) out[r * w + c] = static_cast<T>(row[c]);
  }
}

void store_slice(const cv::Mat& m, Volume& v, std::int64_t k) {
  switch (m.depth()) {
    case CV_8U: copy_slice<std::uint8_t, std::uint8_t>(m, v.as<std::uint8_t>(), k); break;
    case CV_8S: copy_slice<std::int16_t, std::int8_t>(m, v.as<std::int16_t>(), k); break;
    case CV_16U: copy_slice<std::uint16_t, std::uint16_t>(m, v.as<std::uint16_t>(), k); break;
    case CV_16S: copy_slice<std::int16_t, std::int16_t>(m, v.as<std::int16_t>(), k); break;
    case CV_32S: copy_slice<float, std::int32_t>(m, v.as<float>(), k); break;
    case CV_32F: copy_slice<float, float>(m, v.as<float>(), k); break;
    case CV_64F: copy_slice<float, double>(m, v.as<float>(), k); break;
    default: break;  // refused earlier by pixel_type_of
  }
}

}  // namespace

Volume read_slice_stack(const fs::path& pattern, const VolumeReadOptions& options) {
  const ReadLimits& limits = options.limits;
  const std::string where = pattern.string();
  const std::vector<fs::path> files = list_slice_files(pattern);
  if (static_cast<std::int64_t>(files.size()) > limits.max_axis)
    fail(where, "size", std::to_string(files.size()) + " slice files exceed the limit of " +
                            std::to_string(limits.max_axis) + " slices");

  // Pass 1, headers only: every page's size and what decoding it costs, so that an oversized
  // stack, or a header that lies, is refused before any pixel is decoded or buffer allocated.
  std::vector<std::vector<SlicePageHeader>> headers(files.size());
  std::int64_t total = 0;
  for (size_t f = 0; f < files.size(); ++f) {
    headers[f] = read_slice_headers(files[f], limits.max_axis - total + 1);
    total += static_cast<std::int64_t>(headers[f].size());
    if (total > limits.max_axis)
      fail(files[f].string(), "size", "the stack reaches " + std::to_string(total) +
                                          " slices, over the limit of " + std::to_string(limits.max_axis));
  }
  const auto pages = [&](size_t f) { return static_cast<std::int64_t>(headers[f].size()); };
  ImageGeometry g;
  g.size = {headers[0][0].width, headers[0][0].height, total};
  g.spacing_mm = options.slice_spacing_mm;
  g.origin_mm = options.slice_origin_mm;
  g.direction.setIdentity();
  g.validate(where, limits);
  const auto check_size = [&](size_t f, std::int64_t w, std::int64_t h, int page) {
    const fs::path& path = files[f];
    if (w != g.size[0] || h != g.size[1])
      fail(path.string(), "size",
           page_label(path, page, pages(f)) + " is " + std::to_string(w) + " x " + std::to_string(h) +
               " pixels, the first slice (" + page_label(files[0], 0, pages(0)) + ") is " +
               std::to_string(g.size[0]) + " x " + std::to_string(g.size[1]));
  };
  for (size_t f = 0; f < files.size(); ++f)
    for (int p = 0; p < pages(f); ++p) {
      const SlicePageHeader& h = headers[f][static_cast<size_t>(p)];
      check_size(f, h.width, h.height, p);
      if (h.decoder_bytes > limits.max_bytes)
        fail(files[f].string(), "size",
             page_label(files[f], p, pages(f)) + " needs " + std::to_string(h.decoder_bytes) +
                 " bytes to decode, over the limit of " + std::to_string(limits.max_bytes) + " bytes");
    }

  // Pass 2: decode one slice at a time into the volume.
  const auto normalise = [&](cv::Mat m, const fs::path& path) {
    if (m.type() == CV_8UC3) return grey_from_equal_channels(m, path);
    if (m.channels() != 1)
      fail(path.string(), "channels",
           "colour image (" + describe_type(m.type()) + "); slices must be single-channel grey");
    return m;
  };
  const cv::Mat first = normalise(decode_slices(files[0], 0, 1)[0], files[0]);
  check_size(0, first.cols, first.rows, 0);
  const int slice_type = first.type();
  const std::optional<PixelType> type = pixel_type_of(first.depth());
  if (!type)
    fail(files[0].string(), "type", "unsupported element type (" + describe_type(slice_type) + ")");
  const std::int64_t bytes = g.voxel_count() * pixel_type_bytes(*type);
  if (bytes > limits.max_bytes)
    fail(where, "size", std::to_string(bytes) + " bytes of voxels exceed the limit of " +
                            std::to_string(limits.max_bytes) + " bytes");

  Volume v = make_volume(g, *type);
  const auto store = [&](const cv::Mat& m, size_t f, int p, std::int64_t k) {
    check_size(f, m.cols, m.rows, p);
    if (m.type() != slice_type)
      fail(files[f].string(), "type",
           page_label(files[f], p, pages(f)) + " is " + describe_type(m.type()) + ", the first slice (" +
               page_label(files[0], 0, pages(0)) + ") is " + describe_type(slice_type));
    store_slice(m, v, k);
  };
  // A multipage file's pages are decoded in batches of up to kBatchBytes of decoder memory.
  constexpr std::int64_t kBatchBytes = std::int64_t{64} << 20;
  std::int64_t k = 0;
  for (size_t f = 0; f < files.size(); ++f) {
    int p = 0;
    if (f == 0) {
      store(first, 0, 0, k++);
      p = 1;
    }
    while (p < pages(f)) {
      int count = 1;
      std::int64_t batch = headers[f][static_cast<size_t>(p)].decoder_bytes;
      while (p + count < pages(f) && batch + headers[f][static_cast<size_t>(p + count)].decoder_bytes <= kBatchBytes)
        batch += headers[f][static_cast<size_t>(p + count++)].decoder_bytes;
      std::vector<cv::Mat> mats = decode_slices(files[f], p, count);
      for (int q = 0; q < count; ++q, ++k) {
        store(normalise(mats[static_cast<size_t>(q)], files[f]), f, p + q, k);
        mats[static_cast<size_t>(q)].release();
      }
      p += count;
    }
  }
  return v;
}

namespace {

template <class T>
cv::Mat slice_mat(const std::vector<T>& data, const ImageGeometry& g, std::int64_t k, int cv_type,
                  int offset) {
  const int w = static_cast<int>(g.size[0]), h = static_cast<int>(g.size[1]);
  cv::Mat m(h, w, cv_type);
  const T* src = data.data() + static_cast<size_t>(k) * size_t(w) * size_t(h);
  for (int r = 0; r < h; ++r) {
    if (cv_type == CV_8UC1) {
      std::uint8_t* row = m.ptr<std::uint8_t>(r);
      for (int c = 0; c < w; ++c) row[c] = static_cast<std::uint8_t>(src[size_t(r) * w + c]);
    } else {
      std::uint16_t* row = m.ptr<std::uint16_t>(r);
      for (int c = 0; c < w; ++c) row[c] = static_cast<std::uint16_t>(int(src[size_t(r) * w + c]) + offset);
    }
  }
  return m;
}

std::string slice_name(std::int64_t k, int digits) {
  std::string n = std::to_string(k);
  if (static_cast<int>(n.size()) < digits) n.insert(0, size_t(digits) - n.size(), '0');
  return "slice_" + n + ".png";
}

// True for names this writer produces, "slice_" + at least four digits + ".png"; returns the index.
std::optional<std::int64_t> own_slice_index(const std::string& name) {
  if (name.size() < 14 || name.compare(0, 6, "slice_") != 0 || name.compare(name.size() - 4, 4, ".png") != 0)
    return std::nullopt;
  const std::string digits = name.substr(6, name.size() - 10);
  if (digits.size() > 18 || !std::all_of(digits.begin(), digits.end(), is_digit)) return std::nullopt;
  return std::stoll(digits);
}

}  // namespace

void write_slice_stack(const fs::path& folder, const Volume& v) {
  const std::string where = folder.string();
  validate_volume(v, where);
  const PixelType t = v.pixel_type();
  if (t == PixelType::Float32)
    fail(where, "pixel type", "float32 volumes cannot be stored as PNG slices; use a volume format");
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec || !fs::is_directory(folder)) fail(where, "", "cannot create folder: " + ec.message());

  const std::int64_t nz = v.geometry.size[2];
  const int digits = std::max<int>(4, static_cast<int>(std::to_string(nz - 1).size()));
  for (std::int64_t k = 0; k < nz; ++k) {
    cv::Mat m;
    switch (t) {
      case PixelType::UInt8: m = slice_mat(v.as<std::uint8_t>(), v.geometry, k, CV_8UC1, 0); break;
      case PixelType::UInt16: m = slice_mat(v.as<std::uint16_t>(), v.geometry, k, CV_16UC1, 0); break;
      case PixelType::Int16: m = slice_mat(v.as<std::int16_t>(), v.geometry, k, CV_16UC1, 32768); break;
      case PixelType::Float32: break;
    }
    const fs::path path = folder / slice_name(k, digits);
    std::vector<unsigned char> png;
    bool ok = false;
    try {
      ok = cv::imencode(".png", m, png);
    } catch (const cv::Exception& e) {
      fail(path.string(), "image", std::string("cannot encode PNG: ") + e.what());
    }
    if (!ok) fail(path.string(), "image", "cannot encode PNG");
    write_file_atomic(path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
  }

  // Slices left over from an earlier, deeper stack written here would be read back as extra k;
  // only names of this writer's own pattern are removed, never other files.
  std::vector<fs::path> stale;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const auto index = own_slice_index(name);
    if (index && (*index >= nz || name != slice_name(*index, digits))) stale.push_back(it->path());
  }
  if (ec) fail(where, "", "cannot list folder: " + ec.message());
  for (const fs::path& p : stale) {
    std::error_code rm;
    fs::remove(p, rm);
    if (rm) fail(p.string(), "", "cannot remove stale slice: " + rm.message());
  }
}

}  // namespace endoproto
