// The log of an interactive navigation session (endoproto-navigate --record DIR, read back by
// endoproto-simulate --replay): DIR/commands.jsonl, one JSON object per line.
//   line 1   the settings: {"format": "endoproto-navigation-log", "version": 1,
//            "grid": PATH, "centreline": PATH, "centreline_frame": "lps" | "ras",
//            "duct_motion": PATH | null, "design_path": PATH, "design": {ChainDesign object},
//            "target_mm": [x, y, z] | null (LPS), "target_radius_mm": R,
//            "options": {"max_speed_mm_s", "warn_force_N", "sample_period_s", "dt_s",
//                        "control_period_s", "insertion_ramp_s", "bend_rate_per_s"}}
//   then     one line per command, in the order applied:
//            {"step": K, "time_s": T, "command": {"type": "push", "speed_mm_s": 5, "seq": 12}}
//            (the command object as the client sends it, see parse_nav_command), K the number of
//            steps the session had taken since its last reset when the command was applied
//   last     {"end_step": K, "time_s": T} when the session was closed (absent after a crash:
//            a replay then ends at the last command's step)
// Paths are written absolute. Numbers are written with 17 significant digits (exact round trip).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "formats/chain_design.hpp"
#include "formats/limits.hpp"

namespace endoproto {

// Who drives the joints: no power, follow the centreline, the contact agents, or the user's
// head bending with follow-the-leader behind it.
enum class NavController { Passive, Follow, Agents, Manual };
const char* nav_controller_name(NavController c);  // "passive", "follow", "agents", "manual"
std::optional<NavController> parse_nav_controller(std::string_view name);

struct NavCommand {
  enum class Kind { Push, Pause, Resume, Reset, Controller, Bend };
  Kind kind = Kind::Push;
  double speed_mm_s = 0.0;  // Push: insertion speed, negative pulls; |v| <= max_speed_mm_s
  NavController controller = NavController::Passive;  // Controller
  double bend_x = 0.0, bend_y = 0.0;  // Bend: head bending command in [-1, 1] about its x and y axes
  std::uint64_t seq = 0;  // the client's sequence number (< 2^53), echoed in the state
  bool operator==(const NavCommand&) const = default;
};
const char* nav_command_type(NavCommand::Kind kind);  // "push", "pause", ...

inline constexpr std::uint64_t kMaxNavSeq = (std::uint64_t{1} << 53) - 1;

// The settings of a session that a replay needs (see the top of this file). dt_s 0: the implicit
// integrator's step (sim::implicit_time_step).
struct NavigationOptions {
  double max_speed_mm_s = 20.0;   // bound of |Push.speed_mm_s|, > 0
  double warn_force_N = 0.05;     // the contact warning's threshold on one link's force
  double sample_period_s = 0.01;  // trajectory samples
  double dt_s = 0.0;              // the fixed step; 0: implicit_time_step
  double control_period_s = 0.005;  // follow, agents and manual orders refreshed
  double insertion_ramp_s = 0.05;   // half-cosine ramp of the insertion speed
  double bend_rate_per_s = 1.0;     // Manual: head orders move by at most this many joint limits per s
  bool operator==(const NavigationOptions&) const = default;
};

struct NavigationSettings {
  std::filesystem::path grid, centreline, design_path;
  std::string centreline_frame = "lps";
  std::optional<std::filesystem::path> duct_motion;
  ChainDesign design;
  std::optional<Eigen::Vector3d> target_mm;
  double target_radius_mm = 2.0;
  NavigationOptions options;
};

struct NavLoggedCommand {
  long step = 0;      // steps since the last reset when applied
  double time_s = 0;  // the session's time then
  NavCommand command;
  bool operator==(const NavLoggedCommand&) const = default;
};

struct NavigationLog {
  NavigationSettings settings;
  std::vector<NavLoggedCommand> commands;
  std::optional<long> end_step;  // the closing line's, when present
};

// Validates NavigationOptions (finite, positive where a period or bound, dt <= 0.01 s,
// sample and control periods <= 10 s); FormatError(where, "options.<field>", ...).
void validate_navigation_options(const NavigationOptions& o, std::string_view where);

// One command object (the client's message shape): "type" first, known keys only per type,
// finite numbers in range (push |speed_mm_s| <= max_speed_mm_s, bend x and y in [-1, 1]),
// "seq" an integer in [0, 2^53).
// The text is one JSON object, parsed through json_fields (duplicated keys refused, nesting
// bounded); FormatError(where, field, ...), field "json" for a syntax error.
NavCommand parse_nav_command_text(std::string_view json_text, std::string_view where, double max_speed_mm_s);
// The command as one line of compact JSON, only the fields of its type ("seq" when non-zero).
std::string nav_command_json_text(const NavCommand& c);

// The lines, each without its newline.
std::string navigation_settings_line(const NavigationSettings& s);
std::string navigation_command_line(const NavLoggedCommand& c);
std::string navigation_end_line(long end_step, double time_s);

// Writes a log as its session runs: the file is created anew (one that exists is refused) with
// the settings line, and every later line is written and flushed at once, so that what was
// applied is in the file when the process dies. FormatError naming the file on any failure.
class NavigationLogWriter {
 public:
  NavigationLogWriter(const std::filesystem::path& path, const NavigationSettings& settings);
  ~NavigationLogWriter();
  NavigationLogWriter(const NavigationLogWriter&) = delete;
  NavigationLogWriter& operator=(const NavigationLogWriter&) = delete;

  void command(const NavLoggedCommand& c);
  void end(long end_step, double time_s);  // the end line; the file is then closed
  const std::filesystem::path& path() const { return path_; }

 private:
  void line(const std::string& text);
  std::filesystem::path path_;
  std::FILE* file_ = nullptr;
};

// Parses a whole log; errors name `where`, the line ("line 12") and the field. Commands must
// not go back in step except after a reset (a step below the previous one needs a reset before
// it); nothing may follow the end line.
NavigationLog parse_navigation_log(std::string_view text, std::string_view where);
NavigationLog read_navigation_log(const std::filesystem::path& path, const ReadLimits& limits = default_limits());

}  // namespace endoproto
