// Helpers shared by the volume encodings (MetaImage, NRRD, NIfTI): file element types and their
// mapping onto the four Volume pixel types, byte order, bounded size checks, header text parsing.
// Nothing here knows a file format; every function takes the `where`/`field` to name in errors.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/image_geometry.hpp"
#include "formats/limits.hpp"
#include "formats/volume.hpp"

namespace endoproto {

// Scalar element types found in volume files. Volume holds only four types, so readers widen:
// Int8 -> Int16, Int32/UInt32/Float64 -> Float32 (see formats/volume.hpp).
enum class ElementType { UInt8, Int8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

int element_bytes(ElementType t);
const char* element_type_name(ElementType t);  // "uint8", "int8", ... "float64"
PixelType pixel_type_for(ElementType t);       // the Volume type a file type is read into
ElementType element_type_of(PixelType t);      // the file type a Volume type is written as

// Names of the header fields that carry each part of the geometry, so that a geometry error
// names the field of the file at fault ("DimSize", "space directions", "pixdim"...).
struct GeometryFields {
  std::string_view size;
  std::string_view spacing;
  std::string_view origin;
  std::string_view direction;
};

// ImageGeometry::validate, with the failing field renamed to the file's own field name.
void validate_geometry(const ImageGeometry& g, std::string_view where, const ReadLimits& limits,
                       const GeometryFields& fields);

// Bytes of voxel data the (validated) geometry needs with elements of `bytes_per_element`; fails
// on `field` when that exceeds limits.max_bytes. Never overflows.
std::int64_t voxel_data_bytes(const ImageGeometry& g, int bytes_per_element, const ReadLimits& limits,
                              std::string_view where, std::string_view field);

// Throws "<where>: <field>: truncated: expected N bytes, found M<suffix>" when found < expected.
void require_bytes(std::string_view where, std::string_view field, std::int64_t expected,
                   std::int64_t found, std::string_view suffix = {});

// Deflate cannot expand data more than 1032-fold, so `compressed_bytes` of zlib/gzip stream
// cannot hold more than about 1032 times as much. Fails (as truncated data) when `expected_bytes`
// is beyond that, before any buffer for the decompressed data is allocated.
void require_inflatable(std::string_view where, std::string_view field, std::int64_t compressed_bytes,
                        std::int64_t expected_bytes);

// Builds a volume from packed voxel data (i fastest). `data` must hold at least voxel_count *
// element_bytes(type) bytes (checked). `big_endian` is the byte order of the file.
Volume decode_voxels(const ImageGeometry& g, std::string_view data, ElementType type, bool big_endian,
                     std::string_view where, std::string_view field);

// True when voxels of `type` stored in that byte order are, byte for byte, the storage of a
// Volume of pixel_type_for(type) on this machine: a reader can then read them straight into it.
bool stored_as_is(ElementType type, bool big_endian);

// The volume whose voxels are the `voxel_count * element_bytes(type)` bytes of `path` that
// follow `skip` bytes after byte `start` (the data's first byte), or with skip = -1 the file's
// last bytes (MetaImage "HeaderSize", NRRD "byte skip"); `file_size` is the file's size. They are
// read straight into the volume's storage (no copy of the file in memory; stored_as_is must
// hold). Too few bytes is reported as truncated "data", a skip past the data on `skip_field`,
// before the volume is allocated. `suffix` ends those messages (" in <data file>").
Volume read_voxels_in_place(const ImageGeometry& g, ElementType type, const std::filesystem::path& path,
                            std::int64_t start, std::int64_t file_size, std::int64_t skip,
                            std::string_view skip_field, std::string_view where, std::string_view suffix = {});

// A header parsed from a file's first bytes (`head`, from read_file_head) when it ends inside
// them, else from the whole file, which then replaces head.bytes. `parse(bytes)` returns the
// header and whether it ended inside `bytes` (not at their very end, where a line may be cut);
// a FormatError from the head alone counts as not ended there.
template <class Header, class Parse>
Header header_from_head(FileHead& head, const std::filesystem::path& path, std::int64_t max_bytes, Parse parse) {
  if (!head.whole()) {
    try {
      auto [h, ended] = parse(std::string_view(head.bytes));
      if (ended) return h;
    } catch (const FormatError&) {
    }
    head.bytes = read_file_bytes(path, max_bytes);
    head.file_size = static_cast<std::int64_t>(head.bytes.size());
  }
  return parse(std::string_view(head.bytes)).first;
}

// Builds a volume from whitespace-separated decimal values (NRRD "encoding: ascii"). Fails when
// fewer than voxel_count values are present, a token is not a number, or an integer value is
// outside the range of `type`.
Volume decode_ascii_voxels(const ImageGeometry& g, std::string_view text, ElementType type,
                           std::string_view where, std::string_view field);

// Replaces every voxel v by v * slope + intercept, as float32 (NIfTI scl_slope / scl_inter).
void apply_linear_scaling(Volume& v, double slope, double intercept);

// The voxels as packed bytes in little-endian order, i fastest.
std::string encode_voxels_le(const Volume& v);

// The same bytes without a copy where the machine is little-endian: a view of v's own storage.
// On a big-endian machine they are encoded into `swapped`, which the view then refers to.
std::string_view voxel_bytes_le(const Volume& v, std::string& swapped);

// Inflates at most `max_out` bytes from the start of a zlib/gzip stream and stops there, so that
// a header can be read before the size of the whole payload is known. Returns fewer bytes when
// the stream ends earlier; throws FormatError(where, field) on a corrupt or cut-short stream.
// The output buffer grows with the data actually inflated, not with `max_out`.
std::string inflate_prefix(std::string_view compressed, std::int64_t max_out, std::string_view where,
                           std::string_view field);

// ---- Header text ----
std::string_view trim(std::string_view s);
bool iequals(std::string_view a, std::string_view b);
std::vector<std::string_view> split_whitespace(std::string_view s);
// Strict whole-token parses ("1.5" yes, "1.5mm" no). Doubles accept nan/inf so that the geometry
// check, not the parser, reports them with the right field.
std::optional<double> parse_double(std::string_view token);
std::optional<std::int64_t> parse_int(std::string_view token);
// Exactly `count` whitespace-separated numbers, else FormatError(where, field).
std::vector<double> parse_doubles(std::string_view text, size_t count, std::string_view where,
                                  std::string_view field);
std::vector<std::int64_t> parse_ints(std::string_view text, size_t count, std::string_view where,
                                     std::string_view field);
// The text in single quotes, for error messages.
std::string quote(std::string_view text);
// Shortest decimal text that reads back as exactly `x`.
std::string format_double(double x);

}  // namespace endoproto
