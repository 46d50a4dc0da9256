// Replays a recorded log (formats/navigation_log.hpp) on a session built from its settings:
// each command is applied after advancing to its step index, then the session advances to the
// end line's step (without one, to the last command's). The session's trajectory is then the
// recorded last segment's, byte for byte once written (the steps are fixed and deterministic).
#pragma once

#include <memory>

#include "formats/navigation_log.hpp"
#include "stages/navigate/session.hpp"

namespace endoproto::nav {

// Applies log.commands to `session` (new, step 0). FormatError(where, "line K", ...) when a
// command's step lies behind the session's (the log does not belong to these settings).
void replay_commands(Session& session, const NavigationLog& log, std::string_view where);

// SessionInputs from the log's settings (design, target) over the given grid, centreline and
// motion, which must outlive the result.
SessionInputs replay_inputs(const NavigationLog& log, const DistanceGrid& grid, const Centreline& centreline,
                            const DuctMotion* motion);

}  // namespace endoproto::nav
