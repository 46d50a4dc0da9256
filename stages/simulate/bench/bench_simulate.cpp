// endoproto-bench-simulate: step rate of our solver for scripts/bench-simulate. A chain design
// pushed passively into a duct at a constant speed (contact against the distance grid), and the
// same chain and push with no duct (free), each timed over the step loop only, the faster of
// `--repeat` runs. Prints one JSON object on stdout; the script formats it beside MuJoCo's.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <nlohmann/json.hpp>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/duct_motion.hpp"
#include "formats/frame.hpp"
#include "stages/simulate/bench/bench_setup.hpp"
#include "stages/simulate/contact.hpp"
#include "stages/simulate/dynamics.hpp"
#include "stages/simulate/moving_wall.hpp"
#include "stages/simulate/simulator.hpp"

using namespace endoproto;
using namespace endoproto::sim;
using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;

// CPU time of this process, s: on a shared machine the wall time also counts the other
// processes' turns on the core, the CPU time only ours.
double cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct RunFigures {
  double wall_s = 1e300;
  double cpu_s = 0.0;
  long steps = 0;
  double simulated_s = 0.0;
  double depth_mm = 0.0;
  double max_penetration_mm = 0.0;
  double mean_active_points = 0.0;
  double mean_grid_samples = 0.0;
  double max_total_force_N = 0.0;
  int links_inside = 0;
  std::string error;
};

RunFigures run_once(const bench::BenchCase& c, const SimulationOptions& so, double duration_s) {
  Simulation sim(c.model, so);
  sim.set_passive();
  const long total = std::lround(duration_s / so.dt_s);
  RunFigures f;
  double active = 0.0, samples = 0.0;
  const auto t0 = Clock::now();
  const double c0 = cpu_s();
  try {
    for (long k = 0; k < total;) {
      k += sim.advance(total - k);
      const ContactSummary& cs = sim.contact();
      active += cs.active_points;
      samples += static_cast<double>(cs.grid_samples);
      f.max_penetration_mm = std::max(f.max_penetration_mm, cs.max_penetration_m * 1e3);
      f.max_total_force_N = std::max(f.max_total_force_N, cs.total_normal_force_N);
    }
  } catch (const SimulationError& e) {
    f.error = e.what();
  }
  f.wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  f.cpu_s = cpu_s() - c0;
  f.steps = sim.steps();
  f.simulated_s = sim.time_s();
  f.depth_mm = sim.q()[0] * 1e3;
  f.mean_active_points = f.steps ? active / static_cast<double>(f.steps) : 0.0;
  f.mean_grid_samples = f.steps ? samples / static_cast<double>(f.steps) : 0.0;
  for (int b = 1; b <= c.model.chain.n_links; ++b)
    if ((sim.data().world_p[b] * 1e3 - c.entry.source_mm).dot(c.entry.tangent) > 0.0) ++f.links_inside;
  return f;
}

json figures_json(const RunFigures& f) {
  json j;
  bench::put_rates(j, f.wall_s, f.cpu_s, f.steps, f.simulated_s, f.depth_mm);
  j["links_inside"] = f.links_inside;
  j["max_penetration_mm"] = f.max_penetration_mm;
  j["max_total_contact_force_N"] = f.max_total_force_N;
  j["mean_active_points"] = f.mean_active_points;
  j["mean_grid_samples_per_step"] = f.mean_grid_samples;
  j["error"] = f.error.empty() ? json(nullptr) : json(f.error);
  return j;
}

// CPU cost of the parts of one derivative evaluation at the final state of a run, warm: forward
// kinematics, the contact forces (broad and narrow phase), the articulated-body algorithm.
json kernel_profile(const bench::BenchCase& c, const SimulationOptions& so, double duration_s) {
  Simulation sim(c.model, so);
  sim.set_passive();
  const long total = std::lround(duration_s / so.dt_s);
  try {
    for (long k = 0; k < total;) k += sim.advance(total - k);
  } catch (const SimulationError&) {
  }
  const ChainModel& m = sim.model().chain;
  ChainData d(m);
  const Eigen::VectorXd q = sim.q(), qd = sim.qd();
  Eigen::VectorXd tau = Eigen::VectorXd::Zero(m.dofs());
  std::vector<InteractionPoint> pts = make_interaction_points(m, c.model.rings_per_link, c.model.points_per_ring);
  ContactSummary cs;
  cs.body_normal_force_N.assign(static_cast<size_t>(m.dofs()), 0.0);
  cs.body_normal_force_local_N.assign(static_cast<size_t>(m.dofs()), Vec3::Zero());
  const int reps = 20000;
  auto time_it = [&](auto&& fn) {  // CPU microseconds per call
    const double c0 = cpu_s();
    for (int i = 0; i < reps; ++i) fn();
    return 1e6 * (cpu_s() - c0) / reps;
  };
  json j;
  j["forward_kinematics_us"] = time_it([&] { forward_kinematics(m, d, q, qd); });
  j["contact_us"] = time_it([&] {
    for (auto& f : d.f_ext) f.setZero();
    accumulate_contact_forces(m, d, c.grid, pts, c.model.contact, cs);
  });
  j["aba_us"] = time_it([&] { aba(m, d, q, qd, tau, true, 0.0); });
  j["interaction_points"] = pts.size();
  j["grid_samples_per_contact_call"] = cs.grid_samples;
  j["active_points"] = cs.active_points;
  return j;
}

}  // namespace

// Named, neither inlined nor folded into one another, so that callgrind can count each one's instructions alone
// (--toggle-collect='endoproto::sim::bench::*_duct_run*' and '*contact_against_*').
namespace endoproto::sim::bench {

[[gnu::noipa]] RunFigures still_duct_run(const BenchCase& c, const SimulationOptions& so, double duration_s) {
  return run_once(c, so, duration_s);
}
[[gnu::noipa]] RunFigures moving_duct_run(const BenchCase& c, const SimulationOptions& so, double duration_s) {
  return run_once(c, so, duration_s);
}

// The chain's states along a run, every `every` steps (fixed steps): kinematics done, ready for
// the contact's evaluation.
struct ChainStates {
  std::vector<ChainData> data;
  std::vector<double> time_s;
};
ChainStates run_states(const BenchCase& c, const SimulationOptions& so, double duration_s, long every) {
  SimulationOptions o = so;
  o.quiet_step_s = 0.0;
  Simulation sim(c.model, o);
  sim.set_passive();
  const long total = std::lround(duration_s / o.dt_s);
  ChainStates st;
  try {
    for (long k = 0; k < total;) {
      const long next = std::min(total, k + every);
      while (k < next) k += sim.advance(next - k);
      ChainData d(c.model.chain);
      forward_kinematics(c.model.chain, d, sim.q(), sim.qd());
      d.linearise_ext = true;  // as the implicit step evaluates the contact
      st.data.push_back(std::move(d));
      st.time_s.push_back(sim.time_s());
    }
  } catch (const SimulationError&) {
  }
  return st;
}

struct ContactWork {
  long long active_points = 0, grid_samples = 0;
};

// The contact at every state, `reps` times over, by `evaluate(state index, points, summary)`.
template <class Evaluate>
ContactWork contact_at_states(const BenchCase& c, ChainStates& st, int reps, Evaluate&& evaluate) {
  const std::vector<InteractionPoint> pts =
      make_interaction_points(c.model.chain, c.model.rings_per_link, c.model.points_per_ring);
  ContactSummary cs;
  ContactWork w;
  for (int r = 0; r < reps; ++r)
    for (std::size_t i = 0; i < st.data.size(); ++i) {
      for (auto& f : st.data[i].f_ext) f.setZero();
      evaluate(i, pts, cs);
      w.active_points += cs.active_points;
      w.grid_samples += cs.grid_samples;
    }
  return w;
}

// Against the moving wall at the state's time, or against the still grid `still` with its origin
// at origin_at[i] (standing where the moving wall's field stands then, up to the motion's own
// terms).
[[gnu::noipa]] ContactWork contact_against_moving(const BenchCase& c, ChainStates& st, const MovingWall& wall,
                                                  int reps) {
  return contact_at_states(c, st, reps, [&](std::size_t i, const auto& pts, ContactSummary& cs) {
    const WallAtTime at{&wall, wall.at(st.time_s[i])};
    accumulate_contact_forces(c.model.chain, st.data[i], c.grid, pts, c.model.contact, cs, nullptr, &at);
  });
}
[[gnu::noipa]] ContactWork contact_against_still(const BenchCase& c, ChainStates& st, DistanceGrid& still,
                                                 const std::vector<Eigen::Vector3d>& origin_at, int reps) {
  return contact_at_states(c, st, reps, [&](std::size_t i, const auto& pts, ContactSummary& cs) {
    still.geometry.origin_mm = origin_at[i];
    accumulate_contact_forces(c.model.chain, st.data[i], still, pts, c.model.contact, cs, nullptr, nullptr);
  });
}

}  // namespace endoproto::sim::bench

namespace {

// The contact's cost at equal contact work: the moving run's chain states (every 25 steps)
// evaluated against the moving wall, and against the still grid displaced by the breathing's
// offset at the state's time (the same field but for the motion's own terms: a breathing duct's
// contact finds the same points at the same depths, so the ratio is the motion's own cost; a
// pulsation's or a sequence's wall also changes shape, and their counts of active points tell how
// far the work differs). CPU time, the faster of 3 passes of `reps` evaluations each.
json equal_state_costs(const bench::BenchCase& c, const SimulationOptions& so, const MovingWall& wall,
                       double duration_s) {
  bench::ChainStates st = bench::run_states(c, so, duration_s, 25);
  DistanceGrid still = c.grid;
  std::vector<Eigen::Vector3d> origin_at;
  for (double t : st.time_s) origin_at.push_back(c.grid.geometry.origin_mm + wall.at(t).offset_mm);
  const int reps = 20;
  double moving_s = 1e300, still_s = 1e300;
  bench::ContactWork mw, sw;
  for (int pass = 0; pass < 3; ++pass) {
    double c0 = cpu_s();
    mw = bench::contact_against_moving(c, st, wall, reps);
    moving_s = std::min(moving_s, cpu_s() - c0);
    c0 = cpu_s();
    sw = bench::contact_against_still(c, st, still, origin_at, reps);
    still_s = std::min(still_s, cpu_s() - c0);
  }
  const double calls = static_cast<double>(reps) * static_cast<double>(st.data.size());
  json j;
  j["states"] = st.data.size();
  j["moving_us_per_call"] = 1e6 * moving_s / calls;
  j["still_us_per_call"] = 1e6 * still_s / calls;
  j["moving_active_points_per_call"] = static_cast<double>(mw.active_points) / calls;
  j["still_active_points_per_call"] = static_cast<double>(sw.active_points) / calls;
  j["moving_grid_samples_per_call"] = static_cast<double>(mw.grid_samples) / calls;
  j["still_grid_samples_per_call"] = static_cast<double>(sw.grid_samples) / calls;
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Step rate of endoproto's chain dynamics, with contact in a duct and free", "endoproto-bench-simulate"};
  std::string design, grid, centreline, frame = "lps", integrator = "rk4";
  double duration = 2.0, speed_mm_s = 30.0, dt = 0.0;
  int repeat = 2;
  app.add_option("--design", design, "Chain design JSON")->required();
  app.add_option("--grid", grid, "Signed distance grid of the duct")->required();
  app.add_option("--centreline", centreline, "Centreline of the duct")->required();
  app.add_option("--centreline-frame", frame, "lps | ras")->capture_default_str();
  app.add_option("--duration", duration, "Simulated time per run, s")->capture_default_str();
  app.add_option("--insertion-speed", speed_mm_s, "Push speed, mm/s")->capture_default_str();
  app.add_option("--dt", dt, "Step, s (default: stable_time_step of the model with contact)");
  app.add_option("--integrator", integrator, "rk4 | rk2 | semi-implicit | implicit")->capture_default_str();
  app.add_option("--repeat", repeat, "Runs per case; the fastest counts")->capture_default_str();
  double quiet_step = 0.0;
  app.add_option("--quiet-step", quiet_step, "Implicit: the longest step while the chain is quiet, s (0: every step --dt)")
      ->capture_default_str();
  std::string duct_motion;
  app.add_option("--duct-motion", duct_motion,
                 "Also time the push into the duct moving by this endoproto-duct-motion JSON (\"moving\")");
  CLI11_PARSE(app, argc, argv);
  try {
    const auto fr = parse_frame(frame);
    if (!fr) throw std::runtime_error("--centreline-frame: lps or ras");
    const bench::BenchCase c = bench::load_case(design, grid, centreline, *fr);
    SimulationOptions so;
    const std::optional<Integrator> integ = parse_integrator(integrator);
    if (!integ) throw std::runtime_error("--integrator: rk4, rk2, semi-implicit or implicit");
    so.integrator = *integ;
    so.dt_s = dt > 0 ? dt : stable_time_step(c.model, true, so.integrator);
    so.quiet_step_s = quiet_step;
    so.base = BaseDrive::Speed;
    so.insertion_speed_m_s = speed_mm_s * 1e-3;
    so.max_insertion_force_N = c.model.max_insertion_force_N;
    json out;
    out["links"] = c.model.chain.n_links;
    out["dt_s"] = so.dt_s;
    out["integrator"] = integrator;
    out["quiet_step_s"] = quiet_step;
    out["insertion_speed_mm_s"] = speed_mm_s;
    out["duration_s"] = duration;
    out["entry_mm"] = {c.entry.source_mm.x(), c.entry.source_mm.y(), c.entry.source_mm.z()};
    out["path_length_from_entry_mm"] = c.entry.longest_path_mm;
    out["interaction_points_per_link"] = c.model.rings_per_link * c.model.points_per_ring;
    for (const bool contact : {true, false}) {
      SimulationOptions o = so;
      o.grid = contact ? &c.grid : nullptr;
      RunFigures best;
      for (int r = 0; r < std::max(1, repeat); ++r) {
        RunFigures f = contact ? bench::still_duct_run(c, o, duration) : run_once(c, o, duration);
        if (f.wall_s < best.wall_s) best = f;
      }
      out[contact ? "contact" : "free"] = figures_json(best);
    }
    if (!duct_motion.empty()) {
      CentrelineReadOptions co;
      co.file_frame = *fr;
      const Centreline cl = read_centreline(centreline, co);
      const DuctMotion motion = read_duct_motion(duct_motion);
      MovingWall wall(motion, c.grid, cl);
      wall.set_entry(c.model.contact.entry_point_m * 1e3, c.entry.tangent);
      SimulationOptions o = so;
      o.grid = &c.grid;
      o.wall = &wall;
      RunFigures best;
      for (int r = 0; r < std::max(1, repeat); ++r) {
        RunFigures f = bench::moving_duct_run(c, o, duration);
        if (f.wall_s < best.wall_s) best = f;
      }
      out["moving"] = figures_json(best);
      out["equal_states"] = equal_state_costs(c, o, wall, duration);
      out["duct_motion"] = json::parse(duct_motion_json_text(motion));
    }
    SimulationOptions o = so;
    o.grid = &c.grid;
    out["contact_kernels"] = kernel_profile(c, o, duration);
    std::printf("%s\n", out.dump(2).c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "endoproto-bench-simulate: %s\n", e.what());
    return 1;
  }
  return 0;
}
