// The contract of the navigation session's client message parser (stages/navigate/messages.hpp)
// on any input bytes, checked by its libFuzzer harness (fuzz_client_message.cpp) and by
// tests/navigate/test_messages.cpp over the seed corpus:
//   - it returns exactly one of a command and an error, and never throws;
//   - an error is one line starting with "message" (the parser names the message, then the field);
//   - a command keeps the bounds the session relies on: push |speed| <= the limit, bend x and y in
//     [-1, 1], seq < 2^53, every number finite; and its JSON text (nav_command_json_text) parses
//     back to the same command, so that what the server accepts, the log can record.
// Only for inputs within the size bound; longer ones must be refused by size alone.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>
#include <string_view>

#include "stages/navigate/messages.hpp"

namespace endoproto::fuzz {

inline constexpr double kClientMessageMaxSpeed = 20.0;

inline void check_client_message(std::string_view bytes) {
  const nav::SessionLimits limits{kClientMessageMaxSpeed};
  nav::ParseResult r;
  try {
    r = nav::parse_client_message(bytes, limits);
  } catch (const std::exception& e) {
    throw std::logic_error(std::string("parse_client_message threw: ") + e.what());
  }
  if (r.command.has_value() == !r.error.empty())
    throw std::logic_error("parse_client_message set both or neither of command and error");
  if (!r.command) {
    if (r.error.rfind("message", 0) != 0) throw std::logic_error("error does not start with 'message': " + r.error);
    if (r.error.find('\n') != std::string::npos) throw std::logic_error("error is not one line: " + r.error);
    if (bytes.size() > nav::kMaxMessageBytes && r.error.find("bytes") == std::string::npos)
      throw std::logic_error("an oversized message was not refused by its size: " + r.error);
    return;
  }
  if (bytes.size() > nav::kMaxMessageBytes) throw std::logic_error("an oversized message was accepted");
  const nav::Command& c = *r.command;
  if (!(std::abs(c.speed_mm_s) <= kClientMessageMaxSpeed) || !(std::abs(c.bend_x) <= 1.0) ||
      !(std::abs(c.bend_y) <= 1.0) || c.seq > kMaxNavSeq)
    throw std::logic_error("accepted a command out of its bounds: " + nav_command_json_text(c));
  const nav::ParseResult again = nav::parse_client_message(nav_command_json_text(c), limits);
  if (!again.command || !(*again.command == c))
    throw std::logic_error("command does not round-trip through nav_command_json_text: " + nav_command_json_text(c));
}

}  // namespace endoproto::fuzz
