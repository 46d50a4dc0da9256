// Shared set-up of the simulate benchmark (scripts/bench-simulate): our solver and the MuJoCo
// peer run the same chain from the same placement in the same duct.
//
// The duct entry is the first point of the centreline's farthest path whose inscribed distance
// (-phi of the grid) clears the link radius by 0.5 mm, with the path's tangent there: the source
// of a centreline extracted to a flat end lies on the wall itself, where no chain can start.
// The chain is placed with its head at that point (place_at_entry) and pushed in at a constant
// speed; the links behind the entry are in the introducer and feel no contact, so a chain
// longer than the duct is fine for a benchmark that stops at a depth the duct holds.
#pragma once

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "formats/centreline.hpp"
#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid.hpp"
#include "formats/distance_grid_io.hpp"
#include "stages/simulate/duct_run.hpp"
#include "stages/simulate/follow.hpp"
#include "stages/simulate/model_from_design.hpp"

namespace endoproto::sim::bench {

struct BenchCase {
  ChainDesign design;
  SimulationModel model;  // placed at the entry
  DistanceGrid grid;
  DuctPath path;          // farthest path, LPS mm
  double entry_arc_mm = 0.0;
  DuctEntry entry;
};

// The rate figures both benchmarks print for a run: wall-clock and CPU real-time factor,
// microseconds per step and steps per second, and the depth reached.
inline void put_rates(nlohmann::json& j, double wall_s, double cpu_s, long steps, double simulated_s,
                      double depth_mm) {
  const double n = static_cast<double>(std::max(1L, steps));
  j["wall_time_s"] = wall_s;
  j["steps"] = steps;
  j["simulated_time_s"] = simulated_s;
  j["real_time_factor"] = simulated_s / wall_s;
  j["us_per_step"] = 1e6 * wall_s / n;
  j["steps_per_s"] = static_cast<double>(steps) / wall_s;
  j["cpu_time_s"] = cpu_s;
  j["cpu_real_time_factor"] = simulated_s / cpu_s;
  j["cpu_us_per_step"] = 1e6 * cpu_s / n;
  j["cpu_steps_per_s"] = static_cast<double>(steps) / cpu_s;
  j["reached_depth_mm"] = depth_mm;
}

inline BenchCase load_case(const std::string& design_path, const std::string& grid_path,
                           const std::string& centreline_path, Frame centreline_frame) {
  BenchCase c;
  c.design = read_chain_design(design_path);
  c.model = model_from_design(c.design, design_path);
  c.grid = read_distance_grid(grid_path);
  CentrelineReadOptions co;
  co.file_frame = centreline_frame;
  const Centreline cl = read_centreline(centreline_path, co);
  c.path = farthest_path(cl);
  const double clear_mm = c.model.chain.link_radius_m * 1e3 + 0.5;
  const std::size_t n = c.path.points_mm.size();
  for (std::size_t i = 0; i + 1 < n; ++i) {
    if (c.grid.distance(c.path.points_mm[i]) < -clear_mm) {
      c.entry_arc_mm = c.path.arc_mm[i];
      c.entry.source_mm = c.path.points_mm[i];
      const std::size_t j = std::min(n - 1, i + 4);  // tangent over about 2 mm of the path
      c.entry.tangent = (c.path.points_mm[j] - c.path.points_mm[i]).normalized();
      c.entry.longest_path_mm = c.path.arc_mm.back() - c.entry_arc_mm;
      place_at_entry(c.model, c.entry);
      return c;
    }
  }
  throw std::runtime_error(centreline_path + ": no point of the farthest path clears the link radius");
}

}  // namespace endoproto::sim::bench
