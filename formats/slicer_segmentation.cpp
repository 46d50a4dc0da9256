#include "formats/slicer_segmentation.hpp"

#include <cctype>
#include <map>
#include <optional>

#include "formats/error.hpp"
#include "formats/volume_io/raw_voxels.hpp"
#include "formats/volume_io/volume_io.hpp"

namespace endoproto {

namespace {

constexpr int kMaxSegments = 10000;

// "Segment12_LabelValue" -> (12, "LabelValue"); nullopt for any other key.
std::optional<std::pair<int, std::string>> segment_key(std::string_view key) {
  key = trim(key);
  if (key.substr(0, 7) != "Segment") return std::nullopt;
  std::size_t pos = 7;
  int k = 0;
  while (pos < key.size() && std::isdigit(static_cast<unsigned char>(key[pos])) && k <= kMaxSegments)
    k = k * 10 + (key[pos++] - '0');
  if (pos == 7 || pos >= key.size() || key[pos] != '_') return std::nullopt;
  return std::pair{k, std::string(key.substr(pos + 1))};
}

std::int64_t integer_field(const std::string& text, const std::string& where, const std::string& field) {
  const auto v = parse_int(trim(text));
  if (!v) fail(where, field, "'" + text.substr(0, 40) + "' is not an integer");
  return *v;
}

}  // namespace

LabelSegmentation read_slicer_segmentation(const std::filesystem::path& path, const ReadLimits& limits) {
  const std::string where = path.string();
  NrrdLayers file = read_nrrd_layers(path, limits);
  if (file.layers.front().pixel_type() == PixelType::Float32)
    fail(where, "type", "a segmentation holds integer labels, not floating-point values");

  std::map<int, std::map<std::string, std::string>> fields;  // K -> field -> value
  for (const auto& [key, value] : file.key_values)
    if (const auto sk = segment_key(key)) {
      if (sk->first >= kMaxSegments) fail(where, key, "more than " + std::to_string(kMaxSegments) + " segments");
      fields[sk->first][sk->second] = std::string(trim(value));
    }
  if (fields.empty()) fail(where, "Segment0_Name", "missing: the file names no segment (not a 3D Slicer segmentation?)");

  const bool legacy_layers = file.layers.size() > 1;  // no Layer keys: one layer per segment
  const double max_label = file.layers.front().pixel_type() == PixelType::UInt8 ? 255.0
                           : file.layers.front().pixel_type() == PixelType::Int16 ? 32767.0 : 65535.0;
  LabelSegmentation out;
  for (const auto& [k, f] : fields) {
    const std::string prefix = "Segment" + std::to_string(k) + "_";
    SegmentInfo s;
    const auto name = f.find("Name");
    if (name == f.end() || name->second.empty()) fail(where, prefix + "Name", "missing or empty");
    s.name = name->second;
    if (const auto id = f.find("ID"); id != f.end()) s.id = id->second;
    if (const auto lv = f.find("LabelValue"); lv != f.end()) {
      s.label_value = integer_field(lv->second, where, prefix + "LabelValue");
      if (s.label_value < 1 || s.label_value > max_label)
        fail(where, prefix + "LabelValue", std::to_string(s.label_value) + " is not in 1.." + std::to_string(int(max_label)));
    }
    std::int64_t layer = legacy_layers ? k : 0;
    if (const auto ly = f.find("Layer"); ly != f.end()) layer = integer_field(ly->second, where, prefix + "Layer");
    if (layer < 0 || layer >= static_cast<std::int64_t>(file.layers.size()))
      fail(where, prefix + "Layer", std::to_string(layer) + " is not one of the file's " +
                                        std::to_string(file.layers.size()) + " layers");
    s.layer = static_cast<int>(layer);
    out.segments.push_back(std::move(s));
  }
  out.layers = std::move(file.layers);
  return out;
}

}  // namespace endoproto
