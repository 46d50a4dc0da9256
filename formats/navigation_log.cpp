#include "formats/navigation_log.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/json_fields.hpp"

namespace endoproto {

using nlohmann::json;
using json_fields::Fields;
using json_fields::num;

const char* nav_controller_name(NavController c) {
  switch (c) {
    case NavController::Passive: return "passive";
    case NavController::Follow: return "follow";
    case NavController::Agents: return "agents";
    case NavController::Manual: return "manual";
  }
  return "passive";
}

std::optional<NavController> parse_nav_controller(std::string_view name) {
  for (NavController c : {NavController::Passive, NavController::Follow, NavController::Agents, NavController::Manual})
    if (name == nav_controller_name(c)) return c;
  return std::nullopt;
}

const char* nav_command_type(NavCommand::Kind kind) {
  switch (kind) {
    case NavCommand::Kind::Push: return "push";
    case NavCommand::Kind::Pause: return "pause";
    case NavCommand::Kind::Resume: return "resume";
    case NavCommand::Kind::Reset: return "reset";
    case NavCommand::Kind::Controller: return "controller";
    case NavCommand::Kind::Bend: return "bend";
  }
  return "push";
}

static std::optional<NavCommand::Kind> parse_kind(std::string_view type) {
  using K = NavCommand::Kind;
  for (K k : {K::Push, K::Pause, K::Resume, K::Reset, K::Controller, K::Bend})
    if (type == nav_command_type(k)) return k;
  return std::nullopt;
}

// A number in [lo, hi]; NaN and infinities cannot come from JSON text (nlohmann refuses them) but
// may from a caller's value, so the range test is written to refuse them too.
static double number_in(Fields& f, const char* key, double lo, double hi, const char* unit) {
  const json* v = f.find(key);
  if (!v) fail(f.where(), f.path_of(key), "missing");
  const double x = f.as_number(*v, f.path_of(key));
  if (!(x >= lo && x <= hi))
    fail(f.where(), f.path_of(key), num(x) + " is out of range [" + num(lo) + ", " + num(hi) + "]" + unit);
  return x;
}

static std::uint64_t seq_of(Fields& f) {
  const json* v = f.find("seq");
  if (!v) return 0;
  const std::string field = f.path_of("seq");
  if (v->is_number_unsigned()) {
    const auto n = v->get<std::uint64_t>();
    if (n > kMaxNavSeq) fail(f.where(), field, "must be below 2^53");
    return n;
  }
  if (v->is_number_integer()) fail(f.where(), field, "must not be negative");
  if (v->is_number_float()) {
    const double x = v->get<double>();
    if (x != std::floor(x)) fail(f.where(), field, "expected an integer (got " + num(x) + ")");
    if (!(x >= 0.0 && x <= static_cast<double>(kMaxNavSeq))) fail(f.where(), field, "must be in [0, 2^53)");
    return static_cast<std::uint64_t>(x);
  }
  fail(f.where(), field, "expected an integer");
}

static NavCommand command_from(const json& j, const std::string& path, std::string_view where, double max_speed) {
  Fields f(j, path, where);
  const json* type = f.find("type");
  if (!type) fail(where, f.path_of("type"), "missing");
  if (!type->is_string()) fail(where, f.path_of("type"), "expected a string");
  const std::optional<NavCommand::Kind> kind = parse_kind(type->get<std::string>());
  if (!kind)
    fail(where, f.path_of("type"),
         "unknown type " + type->dump() + " (push, pause, resume, reset, controller, bend)");
  NavCommand c;
  c.kind = *kind;
  c.seq = seq_of(f);
  switch (c.kind) {
    case NavCommand::Kind::Push: c.speed_mm_s = number_in(f, "speed_mm_s", -max_speed, max_speed, " mm/s"); break;
    case NavCommand::Kind::Bend:
      c.bend_x = number_in(f, "x", -1.0, 1.0, "");
      c.bend_y = number_in(f, "y", -1.0, 1.0, "");
      break;
    case NavCommand::Kind::Controller: {
      const json* name = f.find("name");
      if (!name) fail(where, f.path_of("name"), "missing");
      if (!name->is_string()) fail(where, f.path_of("name"), "expected a string");
      const std::optional<NavController> ctl = parse_nav_controller(name->get<std::string>());
      if (!ctl) fail(where, f.path_of("name"), "unknown controller " + name->dump() + " (passive, follow, agents, manual)");
      c.controller = *ctl;
      break;
    }
    default: break;
  }
  f.finish();
  return c;
}

NavCommand parse_nav_command_text(std::string_view json_text, std::string_view where, double max_speed_mm_s) {
  const json root = json_fields::parse_object(json_text, where);
  return command_from(root, "", where, max_speed_mm_s);
}

static json command_json(const NavCommand& c) {
  json j;
  j["type"] = nav_command_type(c.kind);
  switch (c.kind) {
    case NavCommand::Kind::Push: j["speed_mm_s"] = c.speed_mm_s; break;
    case NavCommand::Kind::Bend:
      j["x"] = c.bend_x;
      j["y"] = c.bend_y;
      break;
    case NavCommand::Kind::Controller: j["name"] = nav_controller_name(c.controller); break;
    default: break;
  }
  if (c.seq != 0) j["seq"] = c.seq;
  return j;
}

std::string nav_command_json_text(const NavCommand& c) { return command_json(c).dump(); }

void validate_navigation_options(const NavigationOptions& o, std::string_view where) {
  auto check = [&](const char* field, double v, double lo, double hi, bool lo_open) {
    const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
    if (!ok)
      fail(where, std::string("options.") + field,
           num(v) + " is out of range " + (lo_open ? "(" : "[") + num(lo) + ", " + num(hi) + "]");
  };
  check("max_speed_mm_s", o.max_speed_mm_s, 0.0, 1000.0, true);
  check("warn_force_N", o.warn_force_N, 0.0, 1000.0, false);
  check("sample_period_s", o.sample_period_s, 0.0, 10.0, true);
  check("dt_s", o.dt_s, 0.0, 0.01, false);
  check("control_period_s", o.control_period_s, 0.0, 10.0, true);
  check("insertion_ramp_s", o.insertion_ramp_s, 0.0, 10.0, false);
  check("bend_rate_per_s", o.bend_rate_per_s, 0.0, 1000.0, true);
}

static json options_json(const NavigationOptions& o) {
  return json{{"max_speed_mm_s", o.max_speed_mm_s},     {"warn_force_N", o.warn_force_N},
              {"sample_period_s", o.sample_period_s},   {"dt_s", o.dt_s},
              {"control_period_s", o.control_period_s}, {"insertion_ramp_s", o.insertion_ramp_s},
              {"bend_rate_per_s", o.bend_rate_per_s}};
}

static NavigationOptions options_from(const json& j, std::string_view where) {
  Fields f(j, "options", where);
  NavigationOptions o;
  auto req = [&](const char* key) {
    const json* v = f.find(key);
    if (!v) fail(where, f.path_of(key), "missing");
    return f.as_number(*v, f.path_of(key));
  };
  o.max_speed_mm_s = req("max_speed_mm_s");
  o.warn_force_N = req("warn_force_N");
  o.sample_period_s = req("sample_period_s");
  o.dt_s = req("dt_s");
  o.control_period_s = req("control_period_s");
  o.insertion_ramp_s = req("insertion_ramp_s");
  o.bend_rate_per_s = req("bend_rate_per_s");
  f.finish();
  validate_navigation_options(o, where);
  return o;
}

static const char* kFormat = "endoproto-navigation-log";
static constexpr int kVersion = 1;

std::string navigation_settings_line(const NavigationSettings& s) {
  json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["grid"] = s.grid.string();
  j["centreline"] = s.centreline.string();
  j["centreline_frame"] = s.centreline_frame;
  j["duct_motion"] = s.duct_motion ? json(s.duct_motion->string()) : json(nullptr);
  j["design_path"] = s.design_path.string();
  j["design"] = json::parse(to_json_text(s.design));
  j["target_mm"] = s.target_mm ? json{(*s.target_mm)[0], (*s.target_mm)[1], (*s.target_mm)[2]} : json(nullptr);
  j["target_radius_mm"] = s.target_radius_mm;
  j["options"] = options_json(s.options);
  return j.dump();
}

std::string navigation_command_line(const NavLoggedCommand& c) {
  json j;
  j["step"] = c.step;
  j["time_s"] = c.time_s;
  j["command"] = command_json(c.command);
  return j.dump();
}

std::string navigation_end_line(long end_step, double time_s) {
  return json{{"end_step", end_step}, {"time_s", time_s}}.dump();
}

static std::string text_field(Fields& f, const char* key) {
  const json* v = f.find(key);
  if (!v) fail(f.where(), f.path_of(key), "missing");
  if (!v->is_string()) fail(f.where(), f.path_of(key), "expected a string");
  return v->get<std::string>();
}

static long step_field(Fields& f, const char* key) {
  const json* v = f.find(key);
  if (!v) fail(f.where(), f.path_of(key), "missing");
  if (!v->is_number_unsigned() || v->get<std::uint64_t>() > (std::uint64_t{1} << 40))
    fail(f.where(), f.path_of(key), "expected a step index in [0, 2^40]");
  return static_cast<long>(v->get<std::uint64_t>());
}

static NavigationSettings settings_from(const json& j, std::string_view where) {
  Fields f(j, "", where);
  json_fields::check_format_and_version(f, kFormat, kVersion);
  NavigationSettings s;
  s.grid = text_field(f, "grid");
  s.centreline = text_field(f, "centreline");
  s.centreline_frame = text_field(f, "centreline_frame");
  if (s.centreline_frame != "lps" && s.centreline_frame != "ras")
    fail(where, "centreline_frame", "expected \"lps\" or \"ras\"");
  const json* motion = f.find("duct_motion");
  if (!motion) fail(where, "duct_motion", "missing (null when the duct stands still)");
  if (!motion->is_null()) {
    if (!motion->is_string()) fail(where, "duct_motion", "expected a string or null");
    s.duct_motion = motion->get<std::string>();
  }
  s.design_path = text_field(f, "design_path");
  const json* design = f.object("design");
  if (!design) fail(where, "design", "missing");
  s.design = parse_chain_design(design->dump(), std::string(where) + ": design");
  const json* target = f.find("target_mm");
  if (!target) fail(where, "target_mm", "missing (null without a target)");
  if (!target->is_null()) {
    if (!target->is_array() || target->size() != 3) fail(where, "target_mm", "expected [x, y, z] (LPS mm) or null");
    Eigen::Vector3d t;
    for (int i = 0; i < 3; ++i) t[i] = f.as_number((*target)[static_cast<std::size_t>(i)], "target_mm[" + std::to_string(i) + "]");
    s.target_mm = t;
  }
  s.target_radius_mm = f.number("target_radius_mm", 2.0);
  if (!(s.target_radius_mm > 0.0) || !std::isfinite(s.target_radius_mm))
    fail(where, "target_radius_mm", "must be a finite positive distance in mm");
  const json* options = f.object("options");
  if (!options) fail(where, "options", "missing");
  s.options = options_from(*options, where);
  f.finish();
  return s;
}

NavigationLog parse_navigation_log(std::string_view text, std::string_view where) {
  NavigationLog log;
  std::size_t pos = 0;
  long line_no = 0;
  bool have_settings = false;
  long last_step = 0;
  bool reset_before = false;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    const std::string at = std::string(where) + ": line " + std::to_string(line_no);
    if (line.empty() || line == "\r") {
      // The last line ends in a newline; a blank line within the log is a damaged file.
      if (pos >= text.size()) break;
      fail(at, "", "empty line");
    }
    if (log.end_step) fail(at, "", "text after the end line");
    const json j = json_fields::parse_object(line, at);
    if (!have_settings) {
      log.settings = settings_from(j, at);
      have_settings = true;
      continue;
    }
    Fields f(j, "", at);
    if (j.contains("end_step")) {
      const long end_step = step_field(f, "end_step");
      f.number("time_s", 0.0);
      f.finish();
      if (end_step < last_step) fail(at, "end_step", "lies before the last command's step " + std::to_string(last_step));
      log.end_step = end_step;
      continue;
    }
    NavLoggedCommand c;
    c.step = step_field(f, "step");
    const json* t = f.find("time_s");
    if (!t) fail(at, "time_s", "missing");
    c.time_s = f.as_number(*t, "time_s");
    const json* cmd = f.object("command");
    if (!cmd) fail(at, "command", "missing");
    c.command = command_from(*cmd, "command", at, log.settings.options.max_speed_mm_s);
    f.finish();
    if (c.step < last_step && !reset_before)
      fail(at, "step", std::to_string(c.step) + " lies before the previous command's " + std::to_string(last_step) +
                           " with no reset between");
    reset_before = c.command.kind == NavCommand::Kind::Reset;
    last_step = reset_before ? 0 : c.step;
    log.commands.push_back(c);
  }
  if (!have_settings) fail(where, "line 1", "missing: the log is empty");
  return log;
}

NavigationLogWriter::NavigationLogWriter(const std::filesystem::path& path, const NavigationSettings& settings)
    : path_(path) {
  const std::string first = navigation_settings_line(settings);
  // "x": created exclusively, so that a record is never written over.
  file_ = std::fopen(path.c_str(), "wbx");
  if (!file_)
    fail(path.string(), "",
         std::filesystem::exists(path) ? "already exists (a record is never overwritten)" : "cannot be created");
  line(first);
}

NavigationLogWriter::~NavigationLogWriter() {
  if (file_) std::fclose(file_);
}

void NavigationLogWriter::line(const std::string& text) {
  if (!file_) fail(path_.string(), "", "the log was closed by its end line");
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size() || std::fputc('\n', file_) == EOF ||
      std::fflush(file_) != 0)
    fail(path_.string(), "", "write failed");
}

void NavigationLogWriter::command(const NavLoggedCommand& c) { line(navigation_command_line(c)); }

void NavigationLogWriter::end(long end_step, double time_s) {
  line(navigation_end_line(end_step, time_s));
  const int rc = std::fclose(file_);
  file_ = nullptr;
  if (rc != 0) fail(path_.string(), "", "close failed");
}

NavigationLog read_navigation_log(const std::filesystem::path& path, const ReadLimits& limits) {
  const std::string text = read_file_bytes(path, limits.max_bytes);
  return parse_navigation_log(text, path.string());
}

}  // namespace endoproto
