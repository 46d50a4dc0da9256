#include "stages/navigate/messages.hpp"

#include "formats/error.hpp"

namespace endoproto::nav {

ParseResult parse_client_message(std::string_view text, const SessionLimits& limits) {
  ParseResult r;
  if (text.size() > kMaxMessageBytes) {
    r.error = "message: " + std::to_string(text.size()) + " bytes, beyond the limit of " +
              std::to_string(kMaxMessageBytes);
    return r;
  }
  try {
    r.command = parse_nav_command_text(text, "message", limits.max_speed_mm_s);
  } catch (const FormatError& e) {
    r.error = e.what();
  } catch (const std::exception& e) {
    // Anything else the JSON library may raise on hostile text stays one line too.
    r.error = std::string("message: ") + e.what();
  }
  return r;
}

}  // namespace endoproto::nav
