// A navigation Session (session.hpp) kept on the wall clock by a thread of its own: the
// simulated time follows the time spent running (pauses excluded; a reset starts it again at 0),
// advanced in slices of about a millisecond, the commands applied between slices in the order
// submitted. After every slice the state is published (latest(), under a mutex), so that readers
// (the renderer, the server) never wait on a step. An exception out of the session (its recorder
// failing to write, say) stops the thread: failure() then holds its message and on_failure runs.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <string>
#include <memory>
#include <mutex>
#include <thread>

#include "stages/simulate/live_session.hpp"

namespace endoproto::navigate {

struct PublishedState {
  nav::Snapshot snapshot;
  long long version = 0;  // one more at every publication
  // How far the simulation lags behind the clock when the state is published, s (>= 0 up to the
  // step's own rounding: advance_to stops at the first step at or past the clock).
  double lag_s = 0.0;
  double max_lag_s = 0.0;  // the largest lag since the start, resets excluded
  double run_time_s = 0.0; // wall-clock time spent running since the last reset, s
};

class RealtimeSession {
 public:
  // `session` must outlive this object; its thread starts at once. `on_failure` runs on that
  // thread after a failure (see above).
  explicit RealtimeSession(nav::Session& session, std::function<void()> on_failure = {});
  ~RealtimeSession();  // stop()
  RealtimeSession(const RealtimeSession&) = delete;
  RealtimeSession& operator=(const RealtimeSession&) = delete;

  // Queues a command for the simulation thread (applied before the next slice). Thread-safe.
  void submit(const nav::Command& command);
  // The latest published state. Thread-safe.
  std::shared_ptr<const PublishedState> latest() const;
  // Blocks until a state newer than `version` is published or `timeout_s` passes.
  std::shared_ptr<const PublishedState> wait_newer(long long version, double timeout_s) const;
  // Stops and joins the thread (idempotent); the session then belongs to the caller again.
  void stop();
  // Empty unless the thread stopped on an exception: its message. Thread-safe.
  std::string failure() const;

 private:
  void run();
  void run_clock();
  void publish(double lag_s, double run_time_s);

  nav::Session& session_;
  std::function<void()> on_failure_;
  std::string failure_;
  mutable std::mutex mutex_;
  mutable std::condition_variable published_;
  std::deque<nav::Command> pending_;
  std::shared_ptr<const PublishedState> latest_;
  double max_lag_s_ = 0.0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace endoproto::navigate
