// The text messages the server sends the page (JSON):
//   state, about 30 a second:
//     {"type": "state", "time_s", "step", "insertion_mm", "speed_mm_s", "controller", "paused",
//      "links": [[px, py, pz, dx, dy, dz, force_N], ...] (base first; proximal joint and distal
//      face centre, LPS mm, as the duct was imaged: minus the moving duct's offset),
//      "head": [x, y, z], "total_force_N", "max_link_force_N", "sma_energy_J",
//      "target_distance_mm" (null without a target), "target_reached", "warning", "last_seq",
//      "error" (empty unless the simulation diverged), "lag_ms", "max_lag_ms", "run_time_s",
//      "frames" (rendered so far), "clients", "wall_offset_mm": [x, y, z]}
//   info, at GET /info.json, once per page:
//     {"links", "link_diameter_mm", "max_speed_mm_s", "warn_force_N", "target_mm" | null,
//      "target_radius_mm", "frame_size": [w, h], "max_insertion_mm", "controllers"}
#pragma once

#include <string>

#include "stages/navigate/realtime_session.hpp"

namespace endoproto::navigate {

struct StateExtras {
  long long frames = 0;
  int clients = 0;
};

std::string state_message(const PublishedState& state, const StateExtras& extras);

std::string info_message(const nav::Session& session, int frame_width, int frame_height);

}  // namespace endoproto::navigate
