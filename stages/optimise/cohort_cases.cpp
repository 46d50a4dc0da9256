#include "stages/optimise/cohort_cases.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <set>

#include "formats/error.hpp"
#include "formats/file_io.hpp"

namespace endoproto {

namespace {

using json = nlohmann::json;

constexpr std::size_t kMaxCases = 10000;

std::filesystem::path case_file(const std::filesystem::path& cases_path, const json& v, const std::string& field) {
  const std::string where = cases_path.string();
  if (!v.is_string() || v.get<std::string>().empty()) fail(where, field, "expected a file path");
  std::filesystem::path p = v.get<std::string>();
  if (p.is_relative()) p = cases_path.parent_path() / p;
  if (!std::filesystem::is_regular_file(p)) fail(where, field, "file '" + p.string() + "' does not exist");
  return p;
}

CohortCase parse_case(const std::filesystem::path& path, const json& c, std::size_t i) {
  const std::string where = path.string();
  const std::string at = "cases[" + std::to_string(i) + "]";
  if (!c.is_object()) fail(where, at, "expected an object");
  static const std::set<std::string> kKeys = {"name", "centreline", "frame", "grid", "target", "target_branch",
                                              "target_tolerance_mm", "duct_motion"};
  for (const auto& [key, value] : c.items())
    if (!kKeys.count(key)) fail(where, at + "." + key, "unknown key");
  CohortCase k;
  k.name = "case" + std::to_string(i);
  if (c.contains("name")) {
    if (!c["name"].is_string() || c["name"].get<std::string>().empty()) fail(where, at + ".name", "expected a name");
    k.name = c["name"].get<std::string>();
  }
  if (!c.contains("centreline")) fail(where, at + ".centreline", "missing");
  k.centreline = case_file(path, c["centreline"], at + ".centreline");
  if (c.contains("grid")) k.grid = case_file(path, c["grid"], at + ".grid");
  if (c.contains("duct_motion")) k.duct_motion = case_file(path, c["duct_motion"], at + ".duct_motion");
  if (c.contains("frame")) {
    if (!c["frame"].is_string() || (c["frame"] != "lps" && c["frame"] != "ras"))
      fail(where, at + ".frame", "expected \"lps\" or \"ras\"");
    k.frame = c["frame"].get<std::string>();
  }
  if (c.contains("target") && c.contains("target_branch"))
    fail(where, at + ".target", "give target or target_branch, not both");
  if (c.contains("target")) {
    const json& t = c["target"];
    if (!t.is_array() || t.size() != 3) fail(where, at + ".target", "expected [x, y, z] (LPS mm)");
    Eigen::Vector3d p;
    for (int a = 0; a < 3; ++a) {
      if (!t[a].is_number() || !std::isfinite(t[a].get<double>()))
        fail(where, at + ".target", "expected finite numbers (LPS mm)");
      p[a] = t[a].get<double>();
    }
    k.target.point_mm = p;
  }
  if (c.contains("target_branch")) {
    if (!c["target_branch"].is_number_integer() || c["target_branch"].get<long long>() < 0 ||
        c["target_branch"].get<long long>() > 1000000)
      fail(where, at + ".target_branch", "expected a branch index >= 0");
    k.target.branch = c["target_branch"].get<int>();
  }
  if (c.contains("target_tolerance_mm")) {
    const json& t = c["target_tolerance_mm"];
    if (!t.is_number() || !(t.get<double>() > 0.0) || !std::isfinite(t.get<double>()))
      fail(where, at + ".target_tolerance_mm", "expected a finite number > 0 (mm)");
    k.target.max_point_offset_mm = t.get<double>();
  }
  return k;
}

}  // namespace

std::vector<CohortCase> read_cohort_cases(const std::filesystem::path& path) {
  const std::string where = path.string();
  const std::string text = read_file_bytes(path, 16 << 20);
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    fail(where, "json", std::string("not valid JSON: ") + e.what());
  }
  if (!doc.is_object()) fail(where, "cases", "expected an object {\"cases\": [...]}");
  for (const auto& [key, value] : doc.items())
    if (key != "cases") fail(where, key, "unknown key");
  if (!doc.contains("cases")) fail(where, "cases", "missing");
  const json& list = doc["cases"];
  if (!list.is_array()) fail(where, "cases", "expected a list");
  if (list.empty()) fail(where, "cases", "empty list");
  if (list.size() > kMaxCases) fail(where, "cases", "more than " + std::to_string(kMaxCases) + " cases");
  std::vector<CohortCase> cases;
  std::set<std::string> names;
  for (std::size_t i = 0; i < list.size(); ++i) {
    cases.push_back(parse_case(path, list[i], i));
    if (!names.insert(cases.back().name).second)
      fail(where, "cases[" + std::to_string(i) + "].name", "duplicate '" + cases.back().name + "'");
  }
  return cases;
}

}  // namespace endoproto
