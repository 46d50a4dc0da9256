// Records a live session into a folder as it runs:
//   DIR/commands.jsonl   the log (formats/navigation_log.hpp): the settings line at the start,
//                        then each command appended and flushed as it is applied, and the end
//                        line at finish(): a client or a server that vanishes loses no command
//   DIR/design.json      the design (to_json_text)
//   DIR/trajectory.csv   the current segment's trajectory (since the last Reset), written as
//   DIR/trajectory.vtp   endoproto-simulate writes them (write_trajectory_csv / _vtp), rewritten
//                        atomically every rewrite_period_s of wall-clock time and at finish()
//   DIR/trajectory-K.csv, .vtp  segment K (1, 2, ...) ended by the K-th Reset, written then
// A replay of commands.jsonl (stages/simulate/session_replay.hpp) gives the last segment's trajectory byte for byte.
// The recorder writes from the session's thread, as an observer: a write that fails throws
// FormatError out of Session::apply or advance_*. A rewrite blocks that thread for two atomic
// writes (each fsync'ed) of the whole segment (tests/navigate/test_replay.cpp prints its
// cost); a caller holding real time may space the rewrites out (rewrite_period_s).
#pragma once

#include <chrono>
#include <filesystem>
#include <optional>

#include "formats/navigation_log.hpp"
#include "stages/simulate/live_session.hpp"
#include "stages/simulate/session_replay.hpp"

namespace endoproto::nav {

class Recorder final : public SessionObserver {
 public:
  // `settings` gives the input paths (made absolute) and the centreline's frame; the design,
  // options and target are taken from the session. Creates DIR (its parents must exist) and
  // refuses one that already holds a commands.jsonl; writes design.json and the settings line,
  // then observes the session (which must outlive the recorder). FormatError naming the file.
  Recorder(const std::filesystem::path& dir, const NavigationSettings& settings, Session& session,
           double rewrite_period_s = 5.0);
  ~Recorder() override;  // finish(), errors swallowed; detaches from the session
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  void on_command(const Session& session, const LoggedCommand& command) override;
  void on_advanced(const Session& session) override;

  void write_trajectory();  // DIR/trajectory.csv and .vtp now
  void finish();            // the end line and the trajectory; the recorder then stops recording
  const std::filesystem::path& dir() const { return dir_; }
  int segments_ended() const { return segments_; }

 private:
  std::filesystem::path dir_;
  Session* session_;
  std::optional<NavigationLogWriter> log_;
  double rewrite_period_s_;
  std::chrono::steady_clock::time_point last_write_;
  int segments_ = 0;
  bool finished_ = false;
};

}  // namespace endoproto::nav
