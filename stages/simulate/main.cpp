// endoproto-simulate: pushes an articulated SMA endoscope design into a duct (distance grid and
// centreline) or runs the paper's Figure 4 step-order experiment; writes the trajectory (CSV or
// .vtp), a JSON report and optional PNG snapshots. Follows stages/common/cli_main.hpp: usage
// errors exit 2, failures one line on stderr and exit 1, with no output file left behind.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "formats/centreline_io/centreline_io.hpp"
#include "formats/chain_design.hpp"
#include "formats/distance_grid_io.hpp"
#include "formats/duct_motion.hpp"
#include "formats/error.hpp"
#include "formats/file_io.hpp"
#include "formats/trajectory_io.hpp"
#include "formats/mesh_io/mesh_io.hpp"
#include "formats/trajectory_vtp.hpp"
#include "stages/common/cli_main.hpp"
#include "stages/common/points_arg.hpp"
#include "stages/common/triple.hpp"
#include "stages/simulate/duct_series.hpp"
#include "stages/simulate/session_replay.hpp"
#include "stages/simulate/duct_run.hpp"
#include "stages/simulate/moving_wall.hpp"
#include "stages/simulate/snapshots.hpp"
#include "stages/simulate/step_response.hpp"
#include "stages/simulate/trajectory_geometry.hpp"

using namespace endoproto;
using namespace endoproto::sim;
using nlohmann::json;

namespace {

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json vector_or_null(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(number_or_null(x));
  return a;
}

const char* controller_name(ControllerType t) {
  switch (t) {
    case ControllerType::Passive: return "passive";
    case ControllerType::Follow: return "follow";
    case ControllerType::Agents: return "agents";
  }
  return "passive";
}

// Writes the trajectory (.csv, or the .vtp time series with the links' world geometry), the
// report, then the snapshots (when asked); a failure removes what was written before it.
// The ParaView series of a moving duct (--duct-mesh): the imaged wall mesh and the motion.
struct SeriesInputs {
  const SurfaceMesh* mesh = nullptr;
  const DuctMotion* motion = nullptr;
};

void write_outputs(const std::filesystem::path& out, const std::optional<std::filesystem::path>& report,
                   const ChainTrajectory& t, const json& j, const SimulationModel& model,
                   const Centreline* duct, const std::string& frames, const SeriesInputs& series = {}) {
  std::vector<Eigen::Vector3d> points;
  if (!frames.empty() || file_extension(out) == ".vtp") points = trajectory_joint_points_mm(model, t);
  if (file_extension(out) == ".vtp") write_trajectory_vtp(out, t, points);
  else write_trajectory_csv(out, t);
  try {
    if (series.mesh) write_duct_series(out, t, points, *series.mesh, *duct, *series.motion);
    if (report) write_file_atomic(*report, j.dump(2) + "\n");
    if (!frames.empty()) {
      SnapshotOptions so;
      so.link_radius_mm = model.chain.link_radius_m * 1e3;
      write_snapshots(frames, t, points, duct, so);
    }
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(out, ec);
    if (series.mesh) {
      std::filesystem::remove(duct_series_path(out), ec);
      std::filesystem::remove_all(out.parent_path() / (out.stem().string() + "-series"), ec);
    }
    if (report) std::filesystem::remove(*report, ec);
    throw;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Simulate an articulated SMA endoscope (ChainDesign JSON) pushed into a duct (signed "
      "distance grid, LPS mm, and its centreline), or the paper's Figure 4 step-order experiment "
      "(--step-order: base held, no duct, no gravity). Writes the trajectory (CSV or VTK .vtp), a JSON "
      "report and, with --frames, PNG snapshots.",
      "endoproto-simulate"};
  std::string grid_path, centreline_path, design_path, controller = "passive", out_path, report_path;
  std::string integrator, centreline_frame = "lps", target, frames;
  double duration = 0.0, dt = 0.0, sample_period = 0.0;
  std::optional<double> quiet_step;
  std::optional<double> insertion_speed, depth, step_order;
  int seed = 0;
  app.add_option("--grid", grid_path, "Signed distance grid (.mha .mhd .nrrd .nhdr), mm, negative in the lumen");
  app.add_option("--centreline", centreline_path, "Centreline of the duct (.vtp .csv .json .mrk.json)");
  app.add_option("--centreline-frame", centreline_frame,
                 "Frame of a centreline file that records none (VMTK writes RAS)")
      ->check(CLI::IsMember({"lps", "ras"}, CLI::ignore_case))->capture_default_str();
  [[maybe_unused]] auto* design_opt = app.add_option("--design", design_path,
                                    "Chain design (endoproto-chain-design JSON); required unless --replay");
  app.add_option("--controller", controller, "passive | follow | agents")
      ->check(CLI::IsMember({"passive", "follow", "agents"}))->capture_default_str();
  app.add_option("--duration", duration, "Simulated time, s (default: 10, or 3 with --step-order)");
  auto* speed_opt = app.add_option("--insertion-speed", insertion_speed, "Insertion speed, mm/s (default: the design's)");
  std::optional<double> insertion_force;
  app.add_option("--insertion-force", insertion_force,
                 "Push the carriage with this constant force, N, instead of at a speed (the chain goes as far as it "
                 "is pushed; the design's max_insertion_force_N does not apply)")
      ->excludes(speed_opt);
  std::string gravity;
  app.add_option("--gravity", gravity,
                 "Gravity X,Y,Z, m/s^2, in the grid's frame (LPS: a patient supine on the table has it along +Y, "
                 "posterior: 0,9.81,0); default none");
  auto* depth_opt = app.add_option("--depth", depth, "Stop when the insertion reaches this depth, mm");
  auto* target_opt = app.add_option("--target", target,
                                    std::string("Target point in the lumen, ") + endoproto::cli::kPointForms +
                                        ": the run stops when the head's tip comes "
                                    "within --target-radius of it, and follow plans along the centreline to it");
  std::optional<double> target_radius;
  app.add_option("--target-radius", target_radius,
                 "With --target, mm (default: the duct's radius at the centreline's point nearest the target)")
      ->needs(target_opt);
  depth_opt->excludes(target_opt);
  app.add_option("--dt", dt, "Time step, s (default: 5e-4 for implicit, the stable step of the model for the others)");
  app.add_option("--integrator", integrator,
                 "implicit (the default in a duct: linearly implicit Euler on every spring and damper, "
                 "contact included, at 5e-4 s) | rk4 (the default with --step-order: fourth order, "
                 "stable on undamped modes, keeps the lightly damped oscillations of Figure 4) | rk2 | "
                 "semi-implicit (first order, implicit joint damping only)")
      ->check(CLI::IsMember({"rk2", "rk4", "semi-implicit", "implicit"}));
  app.add_option("--quiet-step", quiet_step,
                 "Implicit in a duct: the longest step, s, while no joint is driven, no point or link "
                 "pair is in contact or near it and the motion is smooth (a whole number of --dt; "
                 "default 5e-3, the controllers' period; 0: every step is --dt)");
  app.add_option("--seed", seed, "Random seed (the simulation is deterministic; kept for scripts)");
  app.add_option("--sample-period", sample_period, "Trajectory sampling period, s (default 0.01, 0.001 with --step-order)");
  app.add_option("--out", out_path, "Trajectory output: .csv, or .vtp (every sample in one polydata, with the links' geometry)")->required();
  app.add_option("--report", report_path, "Report output (.json)");
  app.add_option("--frames", frames, "Folder for PNG snapshots (at most 100, evenly over the run)");
  std::string duct_motion_path;
  auto* motion_opt = app.add_option(
      "--duct-motion", duct_motion_path,
      "Duct motion (endoproto-duct-motion JSON): breathing (a rigid displacement along an LPS axis, amplitude mm, "
      "period s, phase rad, drift mm/s), pulsation (the lumen's radius changing by a fraction, period s) or a "
      "sequence of distance grids at given times (s); the contact uses the wall's position and velocity at "
      "each step's time; default: the duct stands still");
  std::string duct_mesh_path;
  auto* duct_mesh_opt = app.add_option(
      "--duct-mesh", duct_mesh_path,
      "With --duct-motion and a .vtp --out: the duct's wall mesh as imaged (.vtp .stl .ply .obj, LPS mm), written "
      "where it stood beside the chain at up to 100 samples as a ParaView time series OUT.pvd (folder OUT-series/)");
  duct_mesh_opt->needs(motion_opt);
  auto* step_opt = app.add_option("--step-order", step_order, "Figure 4 experiment: order every joint DEG at t = 0");
  step_opt->excludes("--grid")->excludes("--centreline")->excludes("--gravity")->excludes("--insertion-force")
      ->excludes(target_opt)->excludes(motion_opt);
  std::string replay_path;
  auto* replay_opt = app.add_option(
      "--replay", replay_path,
      "Replay a recorded navigation session (its commands.jsonl, endoproto-navigate --record): runs the logged "
      "commands at their steps and writes the trajectory of its last segment (since its last reset) to --out, "
      "byte for byte the recorded trajectory.csv or .vtp. The grid, centreline (and its frame), duct motion, "
      "design, target and session options come from the log's first line; --grid, --centreline, "
      "--centreline-frame and --duct-motion replace the log's paths (a moved case folder)");
  replay_opt->excludes(design_opt)->excludes(step_opt)->excludes("--controller")->excludes("--duration")
      ->excludes(speed_opt)->excludes("--insertion-force")->excludes("--gravity")->excludes(depth_opt)
      ->excludes(target_opt)->excludes("--dt")->excludes("--integrator")->excludes("--quiet-step")
      ->excludes("--sample-period")->excludes("--report")->excludes("--frames");
  endoproto::cli::CommonFlags common;
  endoproto::cli::add_common_flags(app, common);

  return endoproto::cli::run(app, argc, argv, [&]() -> int {
    if (file_extension(out_path) != ".csv" && file_extension(out_path) != ".vtp")
      fail(out_path, "--out", "the trajectory is written as .csv or .vtp");
    if (!duct_mesh_path.empty() && file_extension(out_path) != ".vtp")
      throw endoproto::cli::UsageError("--duct-mesh: the ParaView series goes beside a .vtp --out (got " + out_path + ")");
    std::optional<Eigen::Vector3d> target_mm;
    if (!target.empty()) {
      target_mm = endoproto::cli::parse_point("--target", target);
    }
    Eigen::Vector3d gravity_m_s2 = Eigen::Vector3d::Zero();
    if (!gravity.empty()) {
      const auto g = endoproto::cli::parse_triple<double>("--gravity", gravity, endoproto::cli::expected_triple("X,Y,Z in m/s^2"));
      gravity_m_s2 = Eigen::Vector3d(g[0], g[1], g[2]);
      if (gravity_m_s2.norm() > 1000.0) throw endoproto::cli::UsageError("--gravity: must be at most 1000 m/s^2");
    }
    if (insertion_force && (!std::isfinite(*insertion_force) || std::abs(*insertion_force) > 1000.0))
      throw endoproto::cli::UsageError("--insertion-force: must be a finite force of at most 1000 N");
    if (target_radius && (!std::isfinite(*target_radius) || !(*target_radius > 0.0)))
      throw endoproto::cli::UsageError("--target-radius: must be a finite positive distance in mm");
    if (!(dt >= 0.0) || !std::isfinite(dt)) throw endoproto::cli::UsageError("--dt: must be a finite positive step");
    if (quiet_step && (!(*quiet_step >= 0.0) || !std::isfinite(*quiet_step) || *quiet_step > 1.0))
      throw endoproto::cli::UsageError("--quiet-step: must be a finite step between 0 and 1 s");
    if (replay_opt->count()) {
      nav::ReplayFiles files;
      if (!grid_path.empty()) files.grid = grid_path;
      if (!centreline_path.empty()) files.centreline = centreline_path;
      if (!duct_motion_path.empty()) files.duct_motion = duct_motion_path;
      if (app.get_option("--centreline-frame")->count()) files.centreline_frame = centreline_frame;
      nav::replay_log_file(replay_path, files, out_path);
      return 0;
    }
    if (design_path.empty()) throw endoproto::cli::UsageError("--design: required unless --replay is given");
    const std::optional<std::filesystem::path> report =
        report_path.empty() ? std::nullopt : std::optional<std::filesystem::path>(report_path);
    const ChainDesign design = read_chain_design(design_path);
    SimulationModel model = model_from_design(design, design_path);
    if (integrator.empty()) integrator = step_opt->count() ? "rk4" : "implicit";
    const Integrator integ = *parse_integrator(integrator);
    const auto wall0 = std::chrono::steady_clock::now();
    auto wall_s = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(); };

    json j;
    j["links"] = model.chain.n_links;
    if (step_order) {
      if (!std::isfinite(*step_order) || std::abs(*step_order) > 180.0)
        throw endoproto::cli::UsageError("--step-order: must be a finite angle within 180 degrees");
      StepOrderOptions so;
      so.order_deg = *step_order;
      so.duration_s = duration > 0 ? duration : 3.0;
      so.dt_s = dt > 0 ? dt : stable_time_step(model, false, integ);
      so.integrator = integ;
      if (sample_period > 0) so.sample_period_s = sample_period;
      const StepOrderResult r = run_step_order(model, so);
      const double wall = wall_s();
      j["controller"] = "step_order";
      j["order_deg"] = so.order_deg;
      j["dt_s"] = so.dt_s;
      j["integrator"] = integrator;
      j["simulated_time_s"] = r.simulated_time_s;
      j["wall_time_s"] = wall;
      j["real_time_factor"] = r.simulated_time_s / wall;
      j["steps"] = r.steps;
      j["reached_depth_mm"] = 0.0;
      j["reached_target"] = nullptr;
      j["max_contact_force_N"] = 0.0;
      j["mean_contact_force_N"] = 0.0;
      j["contact_impulse_Ns"] = 0.0;
      j["max_penetration_mm"] = 0.0;
      j["max_centreline_deviation_mm"] = nullptr;
      j["sma_energy_J"] = r.sma_energy_J;
      j["response_band"] = so.band;
      j["response_time_s"] = vector_or_null(r.response_time_s);
      j["steady_error_deg"] = vector_or_null(r.steady_error_deg);
      j["overshoot_deg"] = vector_or_null(r.overshoot_deg);
      j["rms_deviation_deg"] = vector_or_null(r.rms_deviation_deg);
      write_outputs(out_path, report, r.trajectory, j, model, nullptr, frames);
      return 0;
    }

    if (grid_path.empty() || centreline_path.empty())
      throw endoproto::cli::UsageError("--grid, --centreline: both are required unless --step-order is given");
    const DistanceGrid grid = read_distance_grid(grid_path);
    CentrelineReadOptions co;
    co.file_frame = *parse_frame(centreline_frame);
    const Centreline cl = read_centreline(centreline_path, co);
    std::optional<DuctMotion> motion;
    std::optional<MovingWall> moving_wall;
    if (!duct_motion_path.empty()) {
      motion = read_duct_motion(duct_motion_path);
      moving_wall.emplace(*motion, grid, cl);
    }
    const double speed_mm_s = insertion_speed ? *insertion_speed : design.base.insertion_speed_mm_per_s;
    if (!std::isfinite(speed_mm_s)) fail("--insertion-speed", "value", "must be finite");
    const double duration_s = duration > 0 ? duration : 10.0;
    // The chain starts in the introducer, head at the entry: only the part pushed past the
    // entry during the run must fit the duct.
    // Pushed by a force, the chain may go in whole.
    double pushed_mm = insertion_force ? chain_length_mm(design)
                                       : std::min(chain_length_mm(design), std::abs(speed_mm_s) * duration_s);
    if (depth) pushed_mm = std::min(pushed_mm, std::max(0.0, *depth));
    double target_arc_mm = 0.0, radius_mm = 0.0;
    if (target_mm) {
      // The target must be reachable inside the duct, along a path leaving the entry.
      const double phi = grid.distance(*target_mm);
      if (!(phi < 0.0))
        fail(target, "--target", "lies outside the grid's lumen (signed distance " + std::to_string(phi) + " mm)");
      const std::optional<CentrelineEntry> ce = centreline_entry(cl);
      if (!ce) fail(centreline_path, "branches", "no branch leaves the source with a defined tangent");
      const DuctPath to = path_to_point(cl, *target_mm, &ce->axis);
      target_arc_mm = to.arc_mm.back();
      radius_mm = target_radius ? *target_radius : std::max(-grid.distance(to.points_mm.back()), 0.0);
      if (!(radius_mm > 0.0))
        fail(centreline_path, "branches", "the centreline's point nearest the target lies on the duct's wall");
      pushed_mm = std::min(pushed_mm, target_arc_mm + radius_mm);
    }
    const DuctEntry entry = duct_entry(cl, grid, pushed_mm, 0.5 * design.links.diameter_mm, centreline_path);
    place_at_entry(model, entry);
    if (moving_wall) {
      const Eigen::Vector3d entry_mm = model.contact.entry_point_m * 1e3;
      moving_wall->set_entry(entry_mm, entry.tangent);
      check_entry_stays_in_lumen(*moving_wall, entry_mm, duration_s);
    }

    DuctRunOptions o;
    o.sim.grid = &grid;
    if (moving_wall) o.sim.wall = &*moving_wall;
    o.sim.integrator = integ;
    o.sim.dt_s = dt > 0 ? dt : stable_time_step(model, true, integ);
    o.sim.quiet_step_s = quiet_step                      ? *quiet_step
                         : integ == Integrator::Implicit ? quiet_time_step(model)
                                                         : 0.0;
    o.sim.base = insertion_force ? BaseDrive::Force : BaseDrive::Speed;
    if (insertion_force) o.sim.insertion_force_N = *insertion_force;
    o.sim.gravity_world = gravity_m_s2;
    o.controller = controller == "follow"   ? ControllerType::Follow
                   : controller == "agents" ? ControllerType::Agents
                                            : ControllerType::Passive;
    o.sim.insertion_speed_m_s = speed_mm_s * 1e-3;
    o.sim.max_insertion_force_N = design.base.max_insertion_force_N;
    o.duration_s = duration_s;
    o.depth_mm = depth;
    o.target_mm = target_mm;
    o.target_radius_mm = radius_mm;
    if (sample_period > 0) o.sample_period_s = sample_period;
    const DuctRunResult r = run_in_duct(model, cl, entry, o);
    const double wall = wall_s();
    j["controller"] = controller_name(o.controller);
    j["dt_s"] = o.sim.dt_s;
    j["integrator"] = integrator;
    j["quiet_step_s"] = o.sim.quiet_step_s;
    if (insertion_force) j["insertion_force_N"] = *insertion_force;
    else j["insertion_speed_mm_s"] = speed_mm_s;
    j["gravity_m_s2"] = {gravity_m_s2[0], gravity_m_s2[1], gravity_m_s2[2]};
    j["simulated_time_s"] = r.simulated_time_s;
    j["wall_time_s"] = wall;
    j["real_time_factor"] = r.simulated_time_s / wall;
    j["steps"] = r.steps;
    j["reached_depth_mm"] = r.reached_depth_mm;
    j["reached_target"] = r.reached_target;
    j["time_to_target_s"] = r.time_to_target_s ? json(*r.time_to_target_s) : json(nullptr);
    if (target_mm) {
      j["target_mm"] = {(*target_mm)[0], (*target_mm)[1], (*target_mm)[2]};
      j["target_radius_mm"] = radius_mm;
      j["target_path_arc_mm"] = target_arc_mm;
      j["closest_approach_mm"] = r.closest_approach_mm;
    }
    j["stalled"] = r.stalled;
    j["stall_time_s"] = r.stalled ? json(r.stall_time_s) : json(nullptr);
    j["max_contact_force_N"] = r.max_contact_force_N;
    j["mean_contact_force_N"] = r.mean_contact_force_N;
    j["contact_impulse_Ns"] = r.contact_impulse_Ns;
    j["max_penetration_mm"] = r.max_penetration_mm;
    j["max_centreline_deviation_mm"] = r.max_centreline_deviation_mm;
    j["sma_energy_J"] = r.sma_energy_J;
    if (motion) {
      j["duct_motion"] = json::parse(duct_motion_json_text(*motion));
      j["max_wall_displacement_mm"] = r.max_wall_displacement_mm;
      j["max_wall_speed_mm_s"] = r.max_wall_speed_mm_s;
    }
    std::optional<SurfaceMesh> duct_mesh;
    if (!duct_mesh_path.empty()) duct_mesh = read_mesh(duct_mesh_path);
    write_outputs(out_path, report, r.trajectory, j, model, &cl, frames,
                  {duct_mesh ? &*duct_mesh : nullptr, motion ? &*motion : nullptr});
    return 0;
  });
}
