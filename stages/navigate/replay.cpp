#include "stages/navigate/replay.hpp"

#include "formats/error.hpp"

namespace endoproto::nav {

void replay_commands(Session& session, const NavigationLog& log, std::string_view where) {
  for (std::size_t i = 0; i < log.commands.size(); ++i) {
    const LoggedCommand& c = log.commands[i];
    // Line numbers: the settings line is line 1.
    const std::string line = "line " + std::to_string(i + 2);
    // A paused or diverged session stands still, as it did when recorded.
    if (!session.paused() && session.error().empty()) session.advance_steps(c.step - session.step());
    if (session.step() != c.step)
      fail(where, line,
           "step " + std::to_string(c.step) + " is not where the replayed session is (step " +
               std::to_string(session.step()) + "): the log does not belong to these inputs");
    session.apply(c.command);
  }
  if (!log.end_step) return;
  if (session.error().empty() && !session.paused()) session.advance_steps(*log.end_step - session.step());
  if (session.step() != *log.end_step)
    fail(where, "end_step",
         std::to_string(*log.end_step) + " is not where the replayed session ended (step " +
             std::to_string(session.step()) + "): the log does not belong to these inputs");
}

SessionInputs replay_inputs(const NavigationLog& log, const DistanceGrid& grid, const Centreline& centreline,
                            const DuctMotion* motion) {
  SessionInputs in;
  in.grid = &grid;
  in.centreline = &centreline;
  in.design = log.settings.design;
  in.motion = motion;
  in.target_mm = log.settings.target_mm;
  in.target_radius_mm = log.settings.target_radius_mm;
  in.where = log.settings.centreline.string();
  return in;
}

}  // namespace endoproto::nav
