// The client's text messages to a live session: one JSON object each, at most kMaxMessageBytes.
//   {"type": "push", "speed_mm_s": 5, "seq": 12}   insertion speed, mm/s, |v| <= max_speed_mm_s
//   {"type": "pause"}  {"type": "resume"}  {"type": "reset"}
//   {"type": "controller", "name": "passive" | "follow" | "agents" | "manual"}
//   {"type": "bend", "x": 0.5, "y": -1}             head bending command, each in [-1, 1]
// "seq" is optional in every message: an integer in [0, 2^53) echoed in the state. Strict, in
// this order: the size bound, valid JSON (nesting bounded, no duplicated key), an object, a
// known "type", known keys only, the right types, finite numbers in range.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "stages/simulate/live_command.hpp"

namespace endoproto::nav {

inline constexpr std::size_t kMaxMessageBytes = 1024;

// Exactly one of the two is set: the command, or a one-line error naming the field
// ("message: speed_mm_s: 25 is beyond the session's limit of 20 mm/s").
struct ParseResult {
  std::optional<Command> command;
  std::string error;
};

// Never throws (bar std::bad_alloc).
ParseResult parse_client_message(std::string_view text, const SessionLimits& limits);

}  // namespace endoproto::nav
