#include "formats/markups_json.hpp"

#include "formats/centreline_io/centreline_codecs.hpp"
#include "formats/error.hpp"

namespace endoproto {

using nlohmann::json;

json parse_markups(const std::string& bytes, const std::string& where) {
  centreline_codec::check_json_depth(bytes, where);
  json root;
  try {
    root = json::parse(bytes);
  } catch (const json::exception& e) {
    fail(where, "JSON", std::string("not valid JSON: ") + e.what());
  }
  if (!root.is_object()) fail(where, "JSON", "expected an object");
  const auto markups = root.find("markups");
  if (markups == root.end()) fail(where, "markups", "missing");
  if (!markups->is_array()) fail(where, "markups", "expected an array");
  return std::move(*markups);
}

MarkupPlacement markup_placement(const json& mk, const std::string& where, const std::string& path) {
  MarkupPlacement p;
  if (const auto cs = mk.find("coordinateSystem"); cs != mk.end()) {
    const auto f = cs->is_string() ? parse_frame(cs->get<std::string>()) : std::nullopt;
    if (!f) fail(where, path + ".coordinateSystem", "expected \"LPS\" or \"RAS\"");
    p.frame = *f;
  }
  if (const auto u = mk.find("coordinateUnits"); u != mk.end()) {
    const json& name = u->is_array() && !u->empty() ? (*u)[0] : *u;
    const std::string s = name.is_string() ? name.get<std::string>() : "";
    if (s == "um") p.to_mm = 1e-3;
    else if (s != "mm") fail(where, path + ".coordinateUnits", "expected \"mm\" or \"um\"");
  }
  return p;
}

std::optional<Eigen::Vector3d> control_point_position(const json& cp, const std::string& where, const std::string& path) {
  if (!cp.is_object()) fail(where, path, "expected an object");
  if (cp.value("positionStatus", json("defined")) == "undefined") return std::nullopt;
  const auto pos = cp.find("position");
  bool ok = pos != cp.end() && pos->is_array() && pos->size() == 3;
  for (std::size_t k = 0; ok && k < 3; ++k) ok = (*pos)[k].is_number();
  if (!ok) fail(where, path + ".position", "expected 3 numbers");
  return Eigen::Vector3d((*pos)[0].get<double>(), (*pos)[1].get<double>(), (*pos)[2].get<double>());
}

}  // namespace endoproto
