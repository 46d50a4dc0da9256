#include "formats/duct_motion.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "formats/distance_grid_io.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/json_fields.hpp"

namespace endoproto {

namespace {

using json = nlohmann::json;
using ordered_json = nlohmann::ordered_json;
using json_fields::Fields;
using json_fields::num;

constexpr const char* kFormat = "endoproto-duct-motion";
constexpr int kVersion = 1;
constexpr std::int64_t kMaxFileBytes = std::int64_t{1} << 20;
constexpr double kMaxAmplitudeMm = 1000.0;
constexpr double kMaxPeriodS = 1e6;

constexpr double kTwoPi = 2.0 * std::numbers::pi;

double finite(Fields& f, const char* key, double fallback, bool required) {
  if (required && !f.find(key)) fail(f.where(), f.path_of(key), "missing");
  const double x = f.number(key, fallback);
  if (!std::isfinite(x)) fail(f.where(), f.path_of(key), "must be a finite number (got " + num(x) + ")");
  return x;
}

double period(Fields& f, const char* key) {
  const double p = finite(f, key, 0.0, true);
  if (!(p > 0.0) || p > kMaxPeriodS)
    fail(f.where(), f.path_of(key), "must be > 0 and at most " + num(kMaxPeriodS) + " s (got " + num(p) + ")");
  return p;
}

BreathingMotion read_breathing(const json& j, std::string_view where) {
  Fields f(j, "breathing", where);
  BreathingMotion b;
  const json* axis = f.find("axis");
  const std::string apath = f.path_of("axis");
  if (!axis) fail(where, apath, "missing (an LPS direction [x, y, z])");
  if (!axis->is_array() || axis->size() != 3) fail(where, apath, "expected an array of 3 numbers");
  for (int k = 0; k < 3; ++k) {
    b.axis[k] = f.as_number((*axis)[static_cast<std::size_t>(k)], apath + "[" + std::to_string(k) + "]");
    if (!std::isfinite(b.axis[k])) fail(where, apath, "must be finite");
  }
  if (!(b.axis.norm() > 1e-9)) fail(where, apath, "must be a non-zero direction");
  b.axis.normalize();
  b.amplitude_mm = finite(f, "amplitude_mm", 0.0, true);
  if (!(b.amplitude_mm >= 0.0) || b.amplitude_mm > kMaxAmplitudeMm)
    fail(where, f.path_of("amplitude_mm"), "must be in [0, " + num(kMaxAmplitudeMm) + "] mm (got " + num(b.amplitude_mm) + ")");
  b.period_s = period(f, "period_s");
  b.phase_rad = finite(f, "phase_rad", 0.0, false);
  b.drift_mm_s = finite(f, "drift_mm_s", 0.0, false);
  if (std::abs(b.drift_mm_s) > kMaxAmplitudeMm)
    fail(where, f.path_of("drift_mm_s"), "must be at most " + num(kMaxAmplitudeMm) + " mm/s in magnitude");
  f.finish();
  return b;
}

PulsationMotion read_pulsation(const json& j, std::string_view where) {
  Fields f(j, "pulsation", where);
  PulsationMotion p;
  p.fraction = finite(f, "fraction", 0.0, true);
  if (!(p.fraction >= 0.0 && p.fraction < 1.0))
    fail(where, f.path_of("fraction"), "must be in [0, 1) of the local radius (got " + num(p.fraction) + ")");
  p.period_s = period(f, "period_s");
  p.phase_rad = finite(f, "phase_rad", 0.0, false);
  f.finish();
  return p;
}

GridSequenceMotion read_sequence(const json& j, std::string_view where, const std::filesystem::path& folder,
                                 bool read_grids) {
  Fields f(j, "grid_sequence", where);
  GridSequenceMotion s;
  const std::string repeat = f.text("repeat", "clamp");
  if (repeat != "clamp" && repeat != "periodic")
    fail(where, f.path_of("repeat"), "expected \"clamp\" or \"periodic\" (got \"" + repeat + "\")");
  s.periodic = repeat == "periodic";
  if (s.periodic) s.period_s = period(f, "period_s");
  else if (f.find("period_s")) fail(where, f.path_of("period_s"), "only with \"repeat\": \"periodic\"");
  const json* frames = f.find("frames");
  const std::string fpath = f.path_of("frames");
  if (!frames) fail(where, fpath, "missing");
  if (!frames->is_array() || frames->empty()) fail(where, fpath, "expected a non-empty array");
  if (frames->size() > static_cast<std::size_t>(kMaxMotionFrames))
    fail(where, fpath, "more than " + std::to_string(kMaxMotionFrames) + " frames");
  for (std::size_t i = 0; i < frames->size(); ++i) {
    Fields fr((*frames)[i], fpath + "[" + std::to_string(i) + "]", where);
    const double t = finite(fr, "time_s", 0.0, true);
    if (!s.time_s.empty() && !(t > s.time_s.back()))
      fail(where, fr.path_of("time_s"), "must be later than the frame before (got " + num(t) + ")");
    if (s.periodic && !s.time_s.empty() && !(t < s.time_s.front() + s.period_s))
      fail(where, fr.path_of("time_s"), "must lie within period_s of the first frame's time");
    if (!fr.find("grid")) fail(where, fr.path_of("grid"), "missing (a distance grid file)");
    const std::string g = fr.text("grid", "");
    if (g.empty()) fail(where, fr.path_of("grid"), "must name a distance grid file");
    fr.finish();
    s.time_s.push_back(t);
    s.paths.push_back(folder / g);
    if (read_grids) {
      s.grids.push_back(read_distance_grid(s.paths.back()));
      if (!s.grids.back().geometry.same_grid(s.grids.front().geometry))
        fail(where, fr.path_of("grid"), "is not on the first frame's grid geometry (size, spacing, origin, direction)");
    }
  }
  f.finish();
  return s;
}

}  // namespace

Eigen::Vector3d BreathingMotion::offset_mm(double t) const {
  return axis * (amplitude_mm * std::sin(kTwoPi * t / period_s + phase_rad) + drift_mm_s * t);
}

Eigen::Vector3d BreathingMotion::velocity_mm_s(double t) const {
  return axis * (amplitude_mm * kTwoPi / period_s * std::cos(kTwoPi * t / period_s + phase_rad) + drift_mm_s);
}

double PulsationMotion::scale(double t) const { return fraction * std::sin(kTwoPi * t / period_s + phase_rad); }

double PulsationMotion::scale_rate(double t) const {
  return fraction * kTwoPi / period_s * std::cos(kTwoPi * t / period_s + phase_rad);
}

GridSequenceMotion::Bracket GridSequenceMotion::bracket(double t) const {
  Bracket b;
  const std::size_t n = time_s.size();
  if (n < 2) return b;
  const double t0 = time_s.front();
  if (periodic) {
    t = t0 + std::fmod(t - t0, period_s);
    if (t < t0) t += period_s;
  } else if (t <= t0) {
    return b;
  } else if (t >= time_s.back()) {
    b.i = b.j = n - 1;
    return b;
  }
  // The last frame whose time is at or before t.
  const std::size_t i =
      static_cast<std::size_t>(std::upper_bound(time_s.begin(), time_s.end(), t) - time_s.begin()) - 1;
  b.i = i;
  b.j = i + 1 < n ? i + 1 : 0;
  const double t_next = i + 1 < n ? time_s[i + 1] : t0 + period_s;
  const double span = t_next - time_s[i];
  b.w = t == time_s[i] ? 0.0 : (t - time_s[i]) / span;
  b.w_rate_per_s = 1.0 / span;
  return b;
}

DuctMotion parse_duct_motion(std::string_view text, std::string_view where, const std::filesystem::path& folder,
                             bool read_grids) {
  const json root = json_fields::parse_object(text, where);
  Fields top(root, "", where);
  json_fields::check_format_and_version(top, kFormat, kVersion);
  DuctMotion m;
  m.where = std::string(where);
  if (const json* b = top.object("breathing")) m.breathing = read_breathing(*b, where);
  if (const json* p = top.object("pulsation")) m.pulsation = read_pulsation(*p, where);
  if (const json* s = top.object("grid_sequence")) {
    if (m.pulsation) fail(where, "grid_sequence", "excludes pulsation (a sequence carries its own shapes)");
    m.grid_sequence = read_sequence(*s, where, folder, read_grids);
  }
  top.finish();
  if (!m.breathing && !m.pulsation && !m.grid_sequence)
    fail(where, "breathing", "no motion given (breathing, pulsation or grid_sequence)");
  return m;
}

DuctMotion read_duct_motion(const std::filesystem::path& path) {
  const std::string text = read_file_bytes(path, kMaxFileBytes);
  return parse_duct_motion(text, path.string(), path.parent_path());
}

std::string duct_motion_json_text(const DuctMotion& m) {
  ordered_json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  if (m.breathing) {
    const BreathingMotion& b = *m.breathing;
    j["breathing"] = {{"axis", {b.axis[0], b.axis[1], b.axis[2]}},
                      {"amplitude_mm", b.amplitude_mm},
                      {"period_s", b.period_s},
                      {"phase_rad", b.phase_rad},
                      {"drift_mm_s", b.drift_mm_s}};
  }
  if (m.pulsation)
    j["pulsation"] = {{"fraction", m.pulsation->fraction},
                      {"period_s", m.pulsation->period_s},
                      {"phase_rad", m.pulsation->phase_rad}};
  if (m.grid_sequence) {
    const GridSequenceMotion& s = *m.grid_sequence;
    ordered_json frames = ordered_json::array();
    for (std::size_t i = 0; i < s.time_s.size(); ++i)
      frames.push_back({{"time_s", s.time_s[i]}, {"grid", s.paths[i].string()}});
    ordered_json g;
    g["repeat"] = s.periodic ? "periodic" : "clamp";
    if (s.periodic) g["period_s"] = s.period_s;
    g["frames"] = frames;
    j["grid_sequence"] = g;
  }
  return j.dump(2) + "\n";
}

}  // namespace endoproto
