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
        RunFigures f = run_once(c, o, duration);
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
        RunFigures f = run_once(c, o, duration);
        if (f.wall_s < best.wall_s) best = f;
      }
      out["moving"] = figures_json(best);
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
