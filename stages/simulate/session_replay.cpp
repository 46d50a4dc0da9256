#include "stages/simulate/session_replay.hpp"

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/distance_grid_io.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/frame.hpp"
#include "formats/trajectory_io.hpp"
#include "formats/trajectory_vtp.hpp"
#include "stages/simulate/trajectory_geometry.hpp"

namespace endoproto::nav {

void write_session_trajectory(const std::filesystem::path& out, const Session& session) {
  const ChainTrajectory& t = session.trajectory();
  if (file_extension(out) == ".vtp") write_trajectory_vtp(out, t, sim::trajectory_joint_points_mm(session.model(), t));
  else if (file_extension(out) == ".csv") write_trajectory_csv(out, t);
  else fail(out.string(), "--out", "the trajectory is written as .csv or .vtp");
}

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

ReplaySummary replay_log_file(const std::filesystem::path& log_path, const ReplayFiles& files,
                              const std::filesystem::path& out) {
  const std::string ext = file_extension(out);
  if (ext != ".csv" && ext != ".vtp") fail(out.string(), "--out", "the trajectory is written as .csv or .vtp");
  const NavigationLog log = read_navigation_log(log_path);
  const NavigationSettings& s = log.settings;
  const DistanceGrid grid = read_distance_grid(files.grid ? *files.grid : s.grid);
  CentrelineReadOptions co;
  co.file_frame = *parse_frame(files.centreline_frame ? *files.centreline_frame : s.centreline_frame);
  const std::filesystem::path centreline_path = files.centreline ? *files.centreline : s.centreline;
  const Centreline centreline = read_centreline(centreline_path, co);
  std::optional<DuctMotion> motion;
  const std::optional<std::filesystem::path> motion_path = files.duct_motion ? files.duct_motion : s.duct_motion;
  if (motion_path) motion = read_duct_motion(*motion_path);
  SessionInputs in = replay_inputs(log, grid, centreline, motion ? &*motion : nullptr);
  in.where = centreline_path.string();
  Session session(in, s.options);
  replay_commands(session, log, log_path.string());
  write_session_trajectory(out, session);
  return ReplaySummary{session.step(), session.time_s(), log.commands.size(), session.error()};
}

}  // namespace endoproto::nav
