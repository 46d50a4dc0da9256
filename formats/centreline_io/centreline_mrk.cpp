// Centreline as 3D Slicer markups JSON (.mrk.json, schema markups-schema-v1.0.3): one open
// "Curve" markup per branch, its points as control points, named "Branch <b>". The radius travels
// as the per-point measurement "Radius" (measurements[].controlPointValues, the form Slicer's
// VMTK extension writes and Slicer 5 reads back). Nodes, arcs and tangents are not stored; the
// reader rebuilds them with build_nodes.
#include <nlohmann/json.hpp>

#include <limits>
#include <string>

#include "formats/centreline_io/centreline_codecs.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/markups_json.hpp"

namespace endoproto::centreline_codec {

namespace {

using nlohmann::json;

constexpr const char* kSchema =
    "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/"
    "markups-schema-v1.0.3.json#";

std::string index(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

}  // namespace

void write_mrk(const std::filesystem::path& path, const Centreline& c, Frame file_frame) {
  std::string out;
  out.reserve(c.point_count() * 180 + c.branches.size() * 400 + 256);
  out += "{\n  \"@schema\": \"";
  out += kSchema;
  out += "\",\n  \"markups\": [";
  for (std::size_t b = 0; b < c.branches.size(); ++b) {
    const auto& pts = c.branches[b].points;
    const std::string bs = std::to_string(b);
    out += b ? ",\n    {\n" : "\n    {\n";
    out += "      \"type\": \"Curve\",\n";
    out += "      \"coordinateSystem\": \"" + std::string(frame_name(file_frame)) + "\",\n";
    out += "      \"coordinateUnits\": \"mm\",\n";
    out += "      \"name\": \"Branch " + bs + "\",\n";
    out += "      \"labelFormat\": \"B" + bs + "-%d\",\n";
    out += "      \"lastUsedControlPointNumber\": " + std::to_string(pts.size()) + ",\n";
    out += "      \"controlPoints\": [";
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const std::string id = std::to_string(i + 1);
      const auto& p = pts[i].position_mm;
      out += i ? ",\n        " : "\n        ";
      out += "{\"id\": \"" + id + "\", \"label\": \"B" + bs + "-" + id + "\", \"position\": [" +
             format_double(p.x()) + ", " + format_double(p.y()) + ", " + format_double(p.z()) +
             "], \"positionStatus\": \"defined\"}";
    }
    out += "\n      ],\n";
    out += "      \"measurements\": [\n        {\"name\": \"Radius\", \"enabled\": true, \"units\": \"mm\", "
           "\"description\": \"maximum inscribed sphere radius\", \"controlPointValues\": [";
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (i) out += ", ";
      out += format_double(pts[i].radius_mm);
    }
    out += "]}\n      ]\n    }";
  }
  out += "\n  ]\n}\n";
  write_file_atomic(path, out);
}

// Reads the open curves of a markups file; other markup types (fiducials, planes, ...) are
// skipped. Control points whose positionStatus is "undefined" carry no position and are skipped.
Centreline read_mrk(const std::filesystem::path& path, const CentrelineReadOptions& options) {
  const std::string where = path.string();
  const std::string bytes = read_file_bytes(path, options.limits.max_bytes);
  const json markups = parse_markups(bytes, where);

  const std::int64_t max = options.limits.max_elements;
  std::int64_t total = 0;
  Centreline c;
  for (std::size_t m = 0; m < markups.size(); ++m) {
    const json& mk = markups[m];
    const std::string mp = index("markups", m);
    if (!mk.is_object()) fail(where, mp, "expected an object");
    const auto type = mk.find("type");
    if (type == mk.end() || !type->is_string()) fail(where, mp + ".type", "missing or not a string");
    if (type->get<std::string>() != "Curve") continue;

    const MarkupPlacement placement = markup_placement(mk, where, mp);
    const Frame frame = placement.frame;
    const double scale = placement.to_mm;
    const auto cps = mk.find("controlPoints");
    if (cps == mk.end() || !cps->is_array()) fail(where, mp + ".controlPoints", "missing or not an array");
    total += static_cast<std::int64_t>(cps->size());
    if (total > max) fail(where, mp + ".controlPoints", "the point count exceeds the limit of " + std::to_string(max));

    // Radii: the "Radius" measurement, when it has one value per control point.
    const json* radii = nullptr;
    if (const auto ms = mk.find("measurements"); ms != mk.end() && ms->is_array())
      for (const json& me : *ms)
        if (me.is_object() && me.value("name", json()) == "Radius") {
          const auto v = me.find("controlPointValues");
          if (v != me.end() && v->is_array() && v->size() == cps->size()) radii = &*v;
        }

    CentrelineBranch br;
    br.points.reserve(cps->size());
    for (std::size_t i = 0; i < cps->size(); ++i) {
      const json& cp = (*cps)[i];
      const std::string cpp = index(mp + ".controlPoints", i);
      const auto position = control_point_position(cp, where, cpp);
      if (!position) continue;
      CentrelinePoint p;
      p.position_mm = *position * scale;
      if (radii) {
        const json& r = (*radii)[i];
        if (!r.is_number()) fail(where, mp + ".measurements.Radius.controlPointValues[" + std::to_string(i) + "]", "expected a number");
        p.radius_mm = r.get<double>();
      }
      br.points.push_back(p);
    }
    if (br.points.size() < 2)
      fail(where, mp + ".controlPoints", std::to_string(br.points.size()) + " defined points, a branch needs at least 2");
    if (frame != Frame::LPS)
      for (auto& p : br.points) p.position_mm = convert_point(p.position_mm, frame, Frame::LPS);
    c.branches.push_back(std::move(br));
  }
  if (c.branches.empty()) fail(where, "markups", "no Curve markup");
  build_nodes(c);
  return c;
}

}  // namespace endoproto::centreline_codec
