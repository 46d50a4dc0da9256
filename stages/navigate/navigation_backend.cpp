#include "stages/navigate/navigation_backend.hpp"

#include "stages/navigate/messages.hpp"
#include "stages/navigate/state_message.hpp"

namespace endoproto::navigate {

ServerBackend::Verdict NavigationBackend::on_message(std::string_view text, bool controls) {
  nav::ParseResult r = nav::parse_client_message(text, limits_);
  if (!r.command) return {r.error.empty() ? std::string("message: not a command") : r.error, false};
  if (!controls) return {"", true};
  live_.submit(*r.command);
  return {};
}

std::string NavigationBackend::state_json(int clients) {
  return state_message(*live_.latest(), StateExtras{frames_, clients});
}

}  // namespace endoproto::navigate
