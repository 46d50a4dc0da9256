// What endoproto-navigate's server serves, over a RealtimeSession: every client message through
// nav::parse_client_message (the controller's commands submitted, a watcher's refused, a bad one
// closing its connection), the state and info messages (state_message.hpp) and the wall mesh
// (mesh_message.hpp).
#pragma once

#include <atomic>
#include <string>

#include "stages/navigate/realtime_session.hpp"
#include "stages/navigate/server.hpp"

namespace endoproto::navigate {

class NavigationBackend final : public ServerBackend {
 public:
  NavigationBackend(RealtimeSession& live, const nav::SessionLimits& limits, std::string info_json,
                    std::string mesh_bytes)
      : live_(live), limits_(limits), info_(std::move(info_json)), mesh_(std::move(mesh_bytes)) {}

  Verdict on_message(std::string_view text, bool controls) override;
  std::string state_json(int clients) override;
  std::string info_json() override { return info_; }
  const std::string& mesh_bytes() override { return mesh_; }

  // Frames rendered so far, shown in the state (set by the frame sink).
  void count_frame() { ++frames_; }

 private:
  RealtimeSession& live_;
  nav::SessionLimits limits_;
  std::string info_, mesh_;
  std::atomic<long long> frames_{0};
};

}  // namespace endoproto::navigate
