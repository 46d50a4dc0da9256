// Centreline as JSON: the whole graph, exactly.
//
//   {"format": "endoproto-centreline", "version": 1, "frame": "LPS", "units": "mm",
//    "nodes": [{"id": 0, "kind": "source", "position": [x, y, z]}, ...],
//    "branches": [{"start_node": 0, "end_node": 1,
//                  "points": [[x, y, z, radius, arc, tx, ty, tz], ...]}, ...]}
//
// Node ids equal their index in "nodes"; kinds are "source", "bifurcation", "end". Numbers are
// written as the shortest text that reads back to the same double, so a round trip is exact.
#include <nlohmann/json.hpp>

#include <string>

#include "formats/centreline_io/centreline_codecs.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"

namespace endoproto::centreline_codec {

namespace {

using nlohmann::json;

constexpr const char* kFormat = "endoproto-centreline";
constexpr int kVersion = 1;

const char* kind_name(NodeKind k) {
  switch (k) {
    case NodeKind::Source: return "source";
    case NodeKind::Bifurcation: return "bifurcation";
    case NodeKind::End: return "end";
  }
  return "end";
}

// Field access that names the JSON path of whatever is missing or mistyped.
class JsonFields {
 public:
  explicit JsonFields(std::string where) : where_(std::move(where)) {}

  static std::string join(const std::string& path, std::string_view key) {
    return path.empty() ? std::string(key) : path + "." + std::string(key);
  }
  static std::string index(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

  void object(const json& j, const std::string& path) const {
    if (!j.is_object()) fail(where_, path.empty() ? "JSON" : path, std::string("expected an object, got ") + j.type_name());
  }
  const json& member(const json& obj, std::string_view key, const std::string& path) const {
    const auto it = obj.find(key);
    if (it == obj.end()) fail(where_, join(path, key), "missing");
    return *it;
  }
  std::string string(const json& j, const std::string& path) const {
    if (!j.is_string()) fail(where_, path, std::string("expected a string, got ") + j.type_name());
    return j.get<std::string>();
  }
  std::int64_t integer(const json& j, const std::string& path) const {
    if (!j.is_number_integer()) fail(where_, path, std::string("expected an integer, got ") + j.type_name());
    if (j.is_number_unsigned() && j.get<std::uint64_t>() > static_cast<std::uint64_t>(INT64_MAX))
      fail(where_, path, "integer out of range");
    return j.get<std::int64_t>();
  }
  const json& array(const json& j, const std::string& path, std::int64_t max_size) const {
    if (!j.is_array()) fail(where_, path, std::string("expected an array, got ") + j.type_name());
    if (static_cast<std::int64_t>(j.size()) > max_size)
      fail(where_, path, std::to_string(j.size()) + " elements exceed the limit of " + std::to_string(max_size));
    return j;
  }
  // An array of exactly n numbers, into out[0..n).
  void numbers(const json& j, const std::string& path, std::size_t n, double* out) const {
    bool ok = j.is_array() && j.size() == n;
    for (std::size_t i = 0; ok && i < n; ++i) ok = j[i].is_number();
    if (!ok) fail(where_, path, "expected " + std::to_string(n) + " numbers");
    for (std::size_t i = 0; i < n; ++i) out[i] = j[i].get<double>();
  }
  const std::string& where() const { return where_; }

 private:
  std::string where_;
};

void append_vector(std::string& out, const double* v, std::size_t n) {
  out += '[';
  for (std::size_t i = 0; i < n; ++i) {
    if (i) out += ", ";
    out += format_double(v[i]);
  }
  out += ']';
}

}  // namespace

Centreline read_json(const std::filesystem::path& path, const CentrelineReadOptions& options) {
  const JsonFields f(path.string());
  const std::string& where = f.where();
  const std::string bytes = read_file_bytes(path, options.limits.max_bytes);
  check_json_depth(bytes, where);
  json root;
  try {
    root = json::parse(bytes);
  } catch (const json::exception& e) {
    fail(where, "JSON", std::string("not valid JSON: ") + e.what());
  }
  f.object(root, "");
  const std::string format = f.string(f.member(root, "format", ""), "format");
  if (format != kFormat) fail(where, "format", quote_text(format) + ", expected " + quote_text(kFormat));
  const std::int64_t version = f.integer(f.member(root, "version", ""), "version");
  if (version != kVersion) fail(where, "version", "unsupported version " + std::to_string(version) + ", expected 1");
  const std::string frame_text = f.string(f.member(root, "frame", ""), "frame");
  const auto frame = parse_frame(frame_text);
  if (!frame) fail(where, "frame", quote_text(frame_text) + ", expected LPS or RAS");
  const std::string units = f.string(f.member(root, "units", ""), "units");
  if (units != "mm") fail(where, "units", quote_text(units) + ", expected mm");

  const std::int64_t max = options.limits.max_elements;
  Centreline c;
  const json& nodes = f.array(f.member(root, "nodes", ""), "nodes", max);
  c.nodes.resize(nodes.size());
  for (std::size_t n = 0; n < nodes.size(); ++n) {
    const std::string p = JsonFields::index("nodes", n);
    f.object(nodes[n], p);
    const std::int64_t id = f.integer(f.member(nodes[n], "id", p), p + ".id");
    if (id != static_cast<std::int64_t>(n))
      fail(where, p + ".id", std::to_string(id) + ", expected " + std::to_string(n) + " (ids are the node's index)");
    const std::string kind = f.string(f.member(nodes[n], "kind", p), p + ".kind");
    if (kind == "source")
      c.nodes[n].kind = NodeKind::Source;
    else if (kind == "bifurcation")
      c.nodes[n].kind = NodeKind::Bifurcation;
    else if (kind == "end")
      c.nodes[n].kind = NodeKind::End;
    else
      fail(where, p + ".kind", quote_text(kind) + ", expected source, bifurcation or end");
    f.numbers(f.member(nodes[n], "position", p), p + ".position", 3, c.nodes[n].position_mm.data());
  }

  const json& branches = f.array(f.member(root, "branches", ""), "branches", max);
  c.branches.resize(branches.size());
  std::int64_t total = 0;
  for (std::size_t b = 0; b < branches.size(); ++b) {
    const std::string p = JsonFields::index("branches", b);
    f.object(branches[b], p);
    auto& br = c.branches[b];
    for (const char* key : {"start_node", "end_node"}) {
      const std::int64_t v = f.integer(f.member(branches[b], key, p), JsonFields::join(p, key));
      if (v < 0 || v >= static_cast<std::int64_t>(c.nodes.size()))
        fail(where, JsonFields::join(p, key),
             std::to_string(v) + " out of range [0, " + std::to_string(c.nodes.size()) + ")");
      (std::string_view(key) == "start_node" ? br.start_node : br.end_node) = static_cast<int>(v);
    }
    const std::string pp = p + ".points";
    const json& points = f.array(f.member(branches[b], "points", p), pp, max);
    total += static_cast<std::int64_t>(points.size());
    if (total > max) fail(where, pp, "the point count exceeds the limit of " + std::to_string(max));
    br.points.resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      double v[8];
      f.numbers(points[i], JsonFields::index(pp, i), 8, v);
      auto& q = br.points[i];
      q.position_mm = {v[0], v[1], v[2]};
      q.radius_mm = v[3];
      q.arc_mm = v[4];
      q.tangent = {v[5], v[6], v[7]};
    }
  }
  convert_centreline_frame(c, *frame != Frame::LPS);
  return c;
}

void write_json(const std::filesystem::path& path, const Centreline& c, Frame file_frame) {
  std::string out;
  out.reserve(c.point_count() * 200 + c.nodes.size() * 100 + 256);
  out += "{\n  \"format\": \"";
  out += kFormat;
  out += "\",\n  \"version\": " + std::to_string(kVersion) + ",\n  \"frame\": \"";
  out += frame_name(file_frame);
  out += "\",\n  \"units\": \"mm\",\n  \"nodes\": [";
  for (std::size_t n = 0; n < c.nodes.size(); ++n) {
    out += n ? ",\n    " : "\n    ";
    out += "{\"id\": " + std::to_string(n) + ", \"kind\": \"" + kind_name(c.nodes[n].kind) + "\", \"position\": ";
    append_vector(out, c.nodes[n].position_mm.data(), 3);
    out += '}';
  }
  out += c.nodes.empty() ? "],\n" : "\n  ],\n";
  out += "  \"branches\": [";
  for (std::size_t b = 0; b < c.branches.size(); ++b) {
    const auto& br = c.branches[b];
    out += b ? ",\n    " : "\n    ";
    out += "{\"start_node\": " + std::to_string(br.start_node) + ", \"end_node\": " + std::to_string(br.end_node) +
           ", \"points\": [";
    for (std::size_t i = 0; i < br.points.size(); ++i) {
      const auto& q = br.points[i];
      const double v[8] = {q.position_mm.x(), q.position_mm.y(), q.position_mm.z(), q.radius_mm,
                           q.arc_mm,          q.tangent.x(),     q.tangent.y(),     q.tangent.z()};
      out += i ? ",\n      " : "\n      ";
      append_vector(out, v, 8);
    }
    out += br.points.empty() ? "]}" : "\n    ]}";
  }
  out += c.branches.empty() ? "]\n}\n" : "\n  ]\n}\n";
  write_file_atomic(path, out);
}

}  // namespace endoproto::centreline_codec
