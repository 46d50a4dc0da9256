#include "stages/navigate/realtime_session.hpp"

#include <algorithm>
#include <chrono>

namespace endoproto::navigate {
namespace {

using Clock = std::chrono::steady_clock;
constexpr auto kSlice = std::chrono::microseconds(1000);

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

}  // namespace

RealtimeSession::RealtimeSession(nav::Session& session, std::function<void()> on_failure)
    : session_(session), on_failure_(std::move(on_failure)) {
  publish(0.0, 0.0);
  thread_ = std::thread([this] { run(); });
}

RealtimeSession::~RealtimeSession() { stop(); }

void RealtimeSession::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void RealtimeSession::submit(const nav::Command& command) {
  std::lock_guard lock(mutex_);
  pending_.push_back(command);
}

std::shared_ptr<const PublishedState> RealtimeSession::latest() const {
  std::lock_guard lock(mutex_);
  return latest_;
}

std::shared_ptr<const PublishedState> RealtimeSession::wait_newer(long long version, double timeout_s) const {
  std::unique_lock lock(mutex_);
  published_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                      [&] { return latest_->version > version || stop_; });
  return latest_;
}

void RealtimeSession::publish(double lag_s, double run_time_s) {
  auto s = std::make_shared<PublishedState>();
  s->snapshot = session_.snapshot();
  s->lag_s = lag_s;
  s->run_time_s = run_time_s;
  {
    std::lock_guard lock(mutex_);
    max_lag_s_ = std::max(max_lag_s_, lag_s);
    s->max_lag_s = max_lag_s_;
    s->version = latest_ ? latest_->version + 1 : 0;
    latest_ = std::move(s);
  }
  published_.notify_all();
}

void RealtimeSession::run() {
  try {
    run_clock();
  } catch (const std::exception& e) {
    {
      std::lock_guard lock(mutex_);
      failure_ = e.what();
    }
    published_.notify_all();
    if (on_failure_) on_failure_();
  }
}

std::string RealtimeSession::failure() const {
  std::lock_guard lock(mutex_);
  return failure_;
}

// The clock: `run_time` grows by the wall time of each slice while the session runs (not paused,
// not diverged) and restarts at 0 with a reset, as the session's time does.
void RealtimeSession::run_clock() {
  Clock::duration run_time{};
  Clock::time_point last = Clock::now();
  while (!stop_) {
    std::deque<nav::Command> commands;
    {
      std::lock_guard lock(mutex_);
      commands.swap(pending_);
    }
    for (const nav::Command& c : commands) {
      session_.apply(c);
      if (c.kind == nav::Command::Kind::Reset) run_time = {};
    }
    const Clock::time_point now = Clock::now();
    const bool running = !session_.paused() && session_.error().empty();
    if (running) run_time += now - last;
    last = now;
    if (running) session_.advance_to(seconds(run_time));
    // The lag as a reader sees it: the clock now (the advance took time too) against the state.
    const double clock_s = running ? seconds(run_time + (Clock::now() - now)) : session_.time_s();
    publish(std::max(0.0, clock_s - session_.time_s()), seconds(run_time));
    std::this_thread::sleep_until(now + kSlice);
  }
}

}  // namespace endoproto::navigate
