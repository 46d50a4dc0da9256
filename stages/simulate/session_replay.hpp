// Replays a recorded log (formats/navigation_log.hpp) on a session built from its settings:
// each command is applied after advancing to its step index, then the session advances to the
// end line's step (without one, to the last command's). The session's trajectory is then the
// recorded last segment's, byte for byte once written (the steps are fixed and deterministic).
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "formats/navigation_log.hpp"
#include "stages/simulate/live_session.hpp"

namespace endoproto::nav {

// Applies log.commands to `session` (new, step 0). FormatError(where, "line K", ...) when a
// command's step lies behind the session's (the log does not belong to these settings).
void replay_commands(Session& session, const NavigationLog& log, std::string_view where);

// SessionInputs from the log's settings (design, target) over the given grid, centreline and
// motion, which must outlive the result.
SessionInputs replay_inputs(const NavigationLog& log, const DistanceGrid& grid, const Centreline& centreline,
                            const DuctMotion* motion);

// The trajectory of the session's current segment as out's extension asks (.csv or .vtp, the
// .vtp with the links' geometry from the session's placed model), atomically.
void write_session_trajectory(const std::filesystem::path& out, const Session& session);

// endoproto-simulate --replay: the inputs named by the log's settings line unless given here.
struct ReplayFiles {
  std::optional<std::filesystem::path> grid, centreline, duct_motion;
  std::optional<std::string> centreline_frame;  // "lps" or "ras"
};
struct ReplaySummary {
  long steps = 0;        // of the last segment
  double time_s = 0.0;   // its simulated time
  std::size_t commands = 0;
  std::string error;     // the session's divergence, if it diverged as recorded
};
// Reads the log and the inputs, replays, and writes the last segment's trajectory to `out`
// (.csv or .vtp) as the recorder writes it. FormatError naming the file at fault.
ReplaySummary replay_log_file(const std::filesystem::path& log_path, const ReplayFiles& files,
                              const std::filesystem::path& out);

}  // namespace endoproto::nav
