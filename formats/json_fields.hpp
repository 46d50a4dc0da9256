// Helpers of the JSON artefacts' readers (chain design, duct motion): a parser callback that
// refuses duplicated keys and bounds the nesting, and a reader of one object's members by name
// that refuses the members nobody asked for. Errors are FormatError(where, JSON path, what).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "formats/error.hpp"

namespace endoproto::json_fields {

using json = nlohmann::json;

inline constexpr std::size_t kMaxDepth = 64;

// Shortest faithful decimal for messages: "45", "0.15", "1e+300".
inline std::string num(double x) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.15g", x);
  return buffer;
}

inline std::string join(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

// nlohmann::json keeps the last of duplicated keys without a word; a duplicated key in a design
// is as much a typo as an unknown one, so the parser callback refuses it with its JSON path. The
// same pass bounds the nesting depth.
class StructureCheck {
 public:
  explicit StructureCheck(std::string_view where) : where_(where) {}

  bool operator()(int /*depth*/, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start: open(true); break;
      case json::parse_event_t::array_start: open(false); break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        if (!stack_.empty()) stack_.pop_back();
        break;
      case json::parse_event_t::key: {
        Frame& top = stack_.back();
        top.key = parsed.get<std::string>();
        if (!top.keys.insert(top.key).second) fail(where_, path(), "duplicate key");
        break;
      }
      case json::parse_event_t::value:
        if (!stack_.empty() && !stack_.back().object) ++stack_.back().index;
        break;
    }
    return true;
  }

 private:
  struct Frame {
    bool object;
    std::string segment;  // ".key" or "[i]" that leads from the parent to this value
    std::set<std::string> keys;
    std::string key;
    std::int64_t index = -1;
  };

  void open(bool object) {
    std::string segment;
    if (!stack_.empty()) {
      Frame& parent = stack_.back();
      if (parent.object) {
        segment = "." + parent.key;
      } else {
        ++parent.index;
        // Appended piecewise: g++ 12 warns falsely (-Wrestrict) on "[" + std::to_string(i).
        segment = "[";
        segment += std::to_string(parent.index);
        segment += ']';
      }
    }
    if (stack_.size() >= kMaxDepth)
      fail(where_, path(), "nesting deeper than " + std::to_string(kMaxDepth) + " levels");
    stack_.push_back(Frame{object, segment, {}, {}, -1});
  }

  // Path of the current key (inside an object) or of the current container.
  std::string path() const {
    std::string s;
    for (const Frame& f : stack_) s += f.segment;
    if (!stack_.empty() && stack_.back().object && !stack_.back().key.empty()) s += "." + stack_.back().key;
    if (!s.empty() && s[0] == '.') s.erase(0, 1);
    return s;
  }

  std::string where_;
  std::vector<Frame> stack_;
};

// Reads the members of one JSON object by name and refuses the ones nobody asked for.
class Fields {
 public:
  Fields(const json& j, std::string path, std::string_view where)
      : j_(j), path_(std::move(path)), where_(where) {
    if (!j_.is_object()) fail(where_, path_, "expected an object");
  }

  std::string path_of(std::string_view key) const { return join(path_, key); }
  std::string_view where() const { return where_; }

  const json* find(const char* key) {
    used_.insert(key);
    const auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }

  double number(const char* key, double fallback) {
    const json* v = find(key);
    if (!v) return fallback;
    return as_number(*v, path_of(key));
  }

  std::optional<double> optional_number(const char* key) {
    const json* v = find(key);
    if (!v || v->is_null()) return std::nullopt;
    return as_number(*v, path_of(key));
  }

  int integer(const char* key, int fallback) {
    const json* v = find(key);
    if (!v) return fallback;
    const std::string field = path_of(key);
    // 3 and 3.0 are the same count; 3.5 is not a count.
    if (v->is_number_integer() || v->is_number_unsigned()) {
      if (v->is_number_unsigned() && v->get<std::uint64_t>() > std::uint64_t{INT32_MAX})
        fail(where_, field, "integer out of range");
      const std::int64_t n = v->get<std::int64_t>();
      if (n < INT32_MIN || n > INT32_MAX) fail(where_, field, "integer out of range");
      return static_cast<int>(n);
    }
    if (!v->is_number_float()) fail(where_, field, "expected an integer");
    const double x = v->get<double>();
    if (x != std::floor(x)) fail(where_, field, "expected an integer (got " + num(x) + ")");
    if (x < double(INT32_MIN) || x > double(INT32_MAX)) fail(where_, field, "integer out of range");
    return static_cast<int>(x);
  }

  std::string text(const char* key, std::string fallback) {
    const json* v = find(key);
    if (!v) return fallback;
    if (!v->is_string()) fail(where_, path_of(key), "expected a string");
    return v->get<std::string>();
  }

  // Nested object, or nullptr when absent.
  const json* object(const char* key) {
    const json* v = find(key);
    if (v && !v->is_object()) fail(where_, path_of(key), "expected an object");
    return v;
  }

  void finish() const {
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!used_.count(it.key())) fail(where_, path_of(it.key()), "unknown key");
  }

  double as_number(const json& v, const std::string& field) const {
    if (!v.is_number()) fail(where_, field, "expected a number");
    return v.get<double>();
  }

 private:
  const json& j_;
  std::string path_;
  std::string where_;
  std::set<std::string> used_;
};

// Parses a JSON object through StructureCheck. Syntax errors, invalid UTF-8 and numbers beyond
// double range fail as field "json" (nlohmann's "[json.exception.parse_error.101] " prefix
// dropped; line and column kept); any other top value as "expected a JSON object".
inline json parse_object(std::string_view text, std::string_view where) {
  json root;
  try {
    root = json::parse(text.begin(), text.end(), StructureCheck(where));
  } catch (const json::exception& e) {
    std::string what = e.what();
    const auto close = what.find("] ");
    if (close != std::string::npos) what.erase(0, close + 2);
    fail(where, "json", what);
  }
  if (!root.is_object()) fail(where, "", "expected a JSON object");
  return root;
}

// The top object's "format" (the artefact's name) and "version" (the one this build reads).
inline void check_format_and_version(Fields& top, const char* format_name, int version_number) {
  const std::string_view where = top.where();
  const json* format = top.find("format");
  if (!format) fail(where, "format", std::string("missing (expected \"") + format_name + "\")");
  if (!format->is_string() || format->get<std::string>() != format_name)
    fail(where, "format", std::string("expected \"") + format_name + "\" (got " + format->dump() + ")");
  const json* version = top.find("version");
  if (!version) fail(where, "version", "missing (expected " + std::to_string(version_number) + ")");
  if (!version->is_number_integer() || version->get<std::int64_t>() != version_number)
    fail(where, "version",
         "unsupported version " + version->dump() + " (this build reads " + std::to_string(version_number) + ")");
}

}  // namespace endoproto::json_fields
