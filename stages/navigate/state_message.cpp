#include "stages/navigate/state_message.hpp"

#include <cmath>
#include <nlohmann/json.hpp>

namespace endoproto::navigate {
namespace {

using nlohmann::json;

json point(const Eigen::Vector3d& p) { return json::array({p.x(), p.y(), p.z()}); }
json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

}  // namespace

std::string state_message(const PublishedState& state, const StateExtras& extras) {
  const nav::Snapshot& s = state.snapshot;
  json links = json::array();
  for (const nav::LinkState& l : s.links) {
    const Eigen::Vector3d p = l.proximal_mm - s.wall_offset_mm, d = l.distal_mm - s.wall_offset_mm;
    links.push_back(json::array({p.x(), p.y(), p.z(), d.x(), d.y(), d.z(), finite_or_null(l.force_N)}));
  }
  json j = {{"type", "state"},
            {"time_s", s.time_s},
            {"step", s.step},
            {"insertion_mm", s.insertion_mm},
            {"speed_mm_s", s.speed_mm_s},
            {"controller", nav::controller_name(s.controller)},
            {"paused", s.paused},
            {"links", std::move(links)},
            {"head", point(s.head_tip_mm - s.wall_offset_mm)},
            {"total_force_N", finite_or_null(s.total_force_N)},
            {"max_link_force_N", finite_or_null(s.max_link_force_N)},
            {"sma_energy_J", finite_or_null(s.sma_energy_J)},
            {"target_distance_mm", s.target_distance_mm ? finite_or_null(*s.target_distance_mm) : json(nullptr)},
            {"target_reached", s.target_reached},
            {"warning", s.warning},
            {"last_seq", s.last_seq},
            {"error", s.error},
            {"lag_ms", state.lag_s * 1e3},
            {"max_lag_ms", state.max_lag_s * 1e3},
            {"run_time_s", state.run_time_s},
            {"frames", extras.frames},
            {"clients", extras.clients},
            {"wall_offset_mm", point(s.wall_offset_mm)}};
  return j.dump();
}

std::string info_message(const nav::Session& session, int frame_width, int frame_height) {
  const nav::SessionInputs& in = session.inputs();
  const nav::SessionOptions& o = session.options();
  json j = {{"links", session.design().link_count()},
            {"link_diameter_mm", session.design().links.diameter_mm},
            {"max_speed_mm_s", o.max_speed_mm_s},
            {"warn_force_N", o.warn_force_N},
            {"target_mm", in.target_mm ? point(*in.target_mm) : json(nullptr)},
            {"target_radius_mm", in.target_radius_mm},
            {"frame_size", json::array({frame_width, frame_height})},
            {"max_insertion_mm", session.max_insertion_mm()},
            {"controllers", json::array({"passive", "follow", "agents", "manual"})}};
  return j.dump();
}

}  // namespace endoproto::navigate
