#include "stages/navigate/recorder.hpp"

#include <system_error>

#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/trajectory_io.hpp"
#include "formats/trajectory_vtp.hpp"
#include "stages/simulate/trajectory_geometry.hpp"

namespace endoproto::nav {

namespace fs = std::filesystem;

static fs::path absolute_path(const fs::path& p) {
  if (p.empty()) return p;
  std::error_code ec;
  const fs::path a = fs::absolute(p, ec);
  return ec ? p : a.lexically_normal();
}

Recorder::Recorder(const fs::path& dir, const NavigationSettings& settings, Session& session, double rewrite_period_s)
    : dir_(dir), session_(&session), rewrite_period_s_(rewrite_period_s) {
  std::error_code ec;
  fs::create_directory(dir_, ec);
  if (ec || !fs::is_directory(dir_)) fail(dir_.string(), "--record", "cannot create the folder: " + ec.message());
  NavigationSettings s = settings;
  s.grid = absolute_path(s.grid);
  s.centreline = absolute_path(s.centreline);
  s.design_path = absolute_path(s.design_path);
  if (s.duct_motion) s.duct_motion = absolute_path(*s.duct_motion);
  s.design = session.design();
  s.options = session.options();
  s.target_mm = session.inputs().target_mm;
  s.target_radius_mm = session.inputs().target_radius_mm;
  log_.emplace(dir_ / "commands.jsonl", s);  // first: refuses a folder that holds a record
  write_file_atomic(dir_ / "design.json", to_json_text(s.design));
  last_write_ = std::chrono::steady_clock::now();
  session.set_observer(this);
}

Recorder::~Recorder() {
  try {
    finish();
  } catch (...) {
    // A destructor must not throw; finish() reports its errors to the callers that call it.
  }
  if (session_) session_->set_observer(nullptr);
}

void Recorder::on_command(const Session& session, const LoggedCommand& command) {
  if (finished_) return;
  log_->command(command);
  if (command.command.kind == Command::Kind::Reset) {
    // The session still holds the segment the reset ends.
    ++segments_;
    const std::string stem = "trajectory-" + std::to_string(segments_);
    write_session_trajectory(dir_ / (stem + ".csv"), session);
    write_session_trajectory(dir_ / (stem + ".vtp"), session);
  }
}

void Recorder::on_advanced(const Session& /*session*/) {
  if (finished_) return;
  const auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_write_).count() >= rewrite_period_s_) write_trajectory();
}

void Recorder::write_trajectory() {
  write_session_trajectory(dir_ / "trajectory.csv", *session_);
  write_session_trajectory(dir_ / "trajectory.vtp", *session_);
  last_write_ = std::chrono::steady_clock::now();
}

void Recorder::finish() {
  if (finished_) return;
  finished_ = true;
  log_->end(session_->step(), session_->time_s());
  write_trajectory();
}

}  // namespace endoproto::nav
