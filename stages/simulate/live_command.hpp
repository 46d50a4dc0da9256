// The commands that drive a live navigation session (session.hpp): the user's push and pull,
// pause, resume, reset, controller choice and head bending. Their encoding (the client's JSON
// messages, the recorded log) is formats/navigation_log.hpp's; this header names them for the
// session's side.
#pragma once

#include <optional>
#include <string_view>

#include "formats/navigation_log.hpp"

namespace endoproto::nav {

using endoproto::NavController;
using Command = endoproto::NavCommand;
using LoggedCommand = endoproto::NavLoggedCommand;
// The session's settings: speed bound, warning threshold, sampling, step, control period, ramp
// and bending rate (formats/navigation_log.hpp NavigationOptions).
using SessionOptions = endoproto::NavigationOptions;

const char* controller_name(NavController c);                     // "passive", "follow", ...
std::optional<NavController> parse_controller(std::string_view name);

// What a client message may ask for: the ranges the parser checks (messages.hpp).
struct SessionLimits {
  double max_speed_mm_s = 20.0;  // |push speed| bound
};
inline SessionLimits session_limits(const SessionOptions& o) { return SessionLimits{o.max_speed_mm_s}; }

}  // namespace endoproto::nav
