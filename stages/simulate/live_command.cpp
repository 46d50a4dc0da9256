#include "stages/simulate/live_command.hpp"

namespace endoproto::nav {

const char* controller_name(NavController c) { return nav_controller_name(c); }
std::optional<NavController> parse_controller(std::string_view name) { return parse_nav_controller(name); }

}  // namespace endoproto::nav
