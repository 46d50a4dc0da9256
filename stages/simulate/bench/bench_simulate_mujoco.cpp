// endoproto-bench-simulate-mujoco: the MuJoCo peer of endoproto-bench-simulate, for
// scripts/bench-simulate. The same chain, placement, step, integrator and push in MuJoCo:
//
//   chain    a carriage on a slider along the entry tangent, then one body per link with a hinge
//            at its proximal end about the parent's x or y axis (the design's alternation), a
//            capsule of the link's radius from z = 0 to z = L, and our cylinder's mass, centre
//            of mass and inertia (<inertial>, so the inertia is the same as ours, not the
//            capsule's). Joint stiffness = sheath + the antagonistic SMA pair's stiffness when
//            both springs are martensitic and unpowered (2 a^2 k(xi = 1): a passive chain), the
//            sheath damping, and the stop as MuJoCo's joint range.
//   drive    a velocity actuator on the slider (kv such that the carriage follows the commanded
//            speed within a millisecond), the command ramped like ours (half cosine over 50 ms).
//   wall     a tube of boxes along the centreline's farthest path from the entry: a ring every
//            `--ring-spacing` mm with `--boxes-per-ring` boxes whose inner faces lie at the
//            grid's inscribed distance -phi at the ring centre. MuJoCo has no signed distance
//            field geom in this version and collides meshes by their convex hulls, so a
//            non-convex duct must be built of convex pieces; a tube of that inscribed radius
//            holds the same lumen as the grid wherever the duct is locally round.
//   contact  links against the wall only (contype/conaffinity), as our grid contact does;
//            solref (time constant 2 ms, critical damping), friction 0.1 like the design.
//   options  the same timestep; RK4 (beside our RK4) or implicit (beside our implicit step:
//            MuJoCo's implicit-in-velocity scheme, its damping and actuator terms implicit, its
//            constraint-based contact stable at large steps); no gravity.
// Prints one JSON object on stdout.
#include <mujoco/mujoco.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "formats/frame.hpp"
#include "stages/simulate/bench/bench_setup.hpp"
#include "stages/simulate/simulator.hpp"

using namespace endoproto;
using namespace endoproto::sim;
using nlohmann::json;

namespace {

std::string vec(const Vec3& v) {
  std::ostringstream s;
  s.precision(17);
  s << v.x() << ' ' << v.y() << ' ' << v.z();
  return s.str();
}

// Columns x and y of a rotation, MuJoCo's xyaxes.
std::string xyaxes(const Mat3& R) { return vec(R.col(0)) + ' ' + vec(R.col(1)); }

std::string build_mjcf(const bench::BenchCase& c, double dt, const std::string& integrator, bool with_wall, double ring_mm,
                       int boxes_per_ring, int* boxes) {
  const ChainModel& m = c.model.chain;
  std::ostringstream x;
  x.precision(17);
  x << "<mujoco model=\"endoproto-chain\">\n"
    << "<compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n"
    << "<option timestep=\"" << dt << "\" integrator=\"" << integrator << "\" gravity=\"0 0 0\"/>\n"
    << "<size njmax=\"4000\" nconmax=\"2000\"/>\n"
    << "<default><geom contype=\"0\" conaffinity=\"0\" solref=\"0.002 1\" friction=\""
    << c.design.contact.friction_coefficient << " 0.005 0.0001\"/></default>\n"
    << "<worldbody>\n";
  *boxes = 0;
  if (with_wall) {
    const double start = c.entry_arc_mm, end = c.path.arc_mm.back();
    const double pi = std::numbers::pi;
    for (double a = start; a <= end; a += ring_mm) {
      const Vec3 p = c.path.point(a);
      Vec3 t = (c.path.point(a + 0.5) - c.path.point(a - 0.5)).normalized();
      if (a - 0.5 < start) t = (c.path.point(a + 1.0) - p).normalized();
      const double R = std::max(0.5, -c.grid.distance(p));
      Vec3 u = std::abs(t.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
      u = (u - u.dot(t) * t).normalized();
      const Vec3 w = t.cross(u);
      const double half_thick = 0.5, half_len = 0.55 * ring_mm;
      const double half_width = 1.1 * R * std::tan(pi / boxes_per_ring) + 0.1;
      for (int k = 0; k < boxes_per_ring; ++k) {
        const double ang = 2.0 * pi * k / boxes_per_ring;
        const Vec3 radial = std::cos(ang) * u + std::sin(ang) * w;
        const Vec3 centre = (p + (R + half_thick) * radial) * 1e-3;
        Mat3 Rb;
        Rb.col(0) = t;
        Rb.col(1) = radial;
        Rb.col(2) = t.cross(radial);
        x << "<geom type=\"box\" contype=\"0\" conaffinity=\"1\" pos=\"" << vec(centre) << "\" xyaxes=\""
          << xyaxes(Rb) << "\" size=\"" << half_len * 1e-3 << ' ' << half_thick * 1e-3 << ' '
          << half_width * 1e-3 << "\"/>\n";
        ++*boxes;
      }
    }
  }
  x << "<body name=\"carriage\" pos=\"" << vec(m.base_position_m) << "\" xyaxes=\"" << xyaxes(m.base_rotation)
    << "\">\n<joint name=\"insertion\" type=\"slide\" axis=\"0 0 1\"/>\n"
    << "<inertial pos=\"0 0 0\" mass=\"" << m.mass_kg[0] << "\" diaginertia=\"1e-9 1e-9 1e-9\"/>\n";
  for (int b = 1; b <= m.n_links; ++b) {
    const JointParams& jp = c.model.joints[b];
    const SmaJointParams& sp = c.model.sma[b];
    const double k = jp.stiffness_Nm_rad + 2.0 * sp.lever_arm_m * sp.lever_arm_m * sp.spring.stiffness_N_m(1.0);
    const Mat3& I = m.inertia_com[b];
    x << "<body name=\"link" << b << "\" pos=\"0 0 " << m.length_m[b - 1] << "\">\n"
      << "<joint type=\"hinge\" axis=\"" << (m.axis[b] == sim::JointAxis::X ? "1 0 0" : "0 1 0")
      << "\" stiffness=\"" << k << "\" damping=\"" << jp.damping_Nms_rad << "\" limited=\"true\" range=\""
      << -jp.limit_rad << ' ' << jp.limit_rad << "\"/>\n"
      << "<inertial pos=\"" << vec(m.com_m[b]) << "\" mass=\"" << m.mass_kg[b] << "\" diaginertia=\""
      << I(0, 0) << ' ' << I(1, 1) << ' ' << I(2, 2) << "\"/>\n"
      << "<geom type=\"capsule\" contype=\"1\" conaffinity=\"0\" fromto=\"0 0 0 0 0 " << m.length_m[b]
      << "\" size=\"" << m.link_radius_m << "\"/>\n";
  }
  for (int b = 1; b <= m.n_links; ++b) x << "</body>\n";
  double total_mass = 0.0;
  for (double mk : m.mass_kg) total_mass += mk;
  x << "</body>\n</worldbody>\n<actuator><velocity joint=\"insertion\" kv=\"" << total_mass / 1e-3
    << "\" ctrllimited=\"false\"/></actuator>\n</mujoco>\n";
  return x.str();
}

// CPU time of this process, s (see bench_simulate.cpp).
double cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct MjFigures {
  double wall_s = 1e300, cpu_s = 0.0;
  long steps = 0;
  double simulated_s = 0.0, depth_mm = 0.0, mean_contacts = 0.0;
  int max_contacts = 0;
};

MjFigures run_mujoco(const std::string& xml, double dt, double duration_s, double speed_m_s, long max_steps) {
  char err[1000] = {0};
  // The model text goes through MuJoCo's virtual file system (2 MB: on the heap).
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  if (mj_makeEmptyFileVFS(vfs.get(), "chain.xml", static_cast<int>(xml.size())) != 0)
    throw std::runtime_error("MuJoCo VFS");
  const int f = mj_findFileVFS(vfs.get(), "chain.xml");
  std::memcpy(vfs->filedata[f], xml.data(), xml.size());
  mjModel* model = mj_loadXML("chain.xml", vfs.get(), err, sizeof err);
  mj_deleteVFS(vfs.get());
  if (!model) throw std::runtime_error(std::string("MuJoCo: ") + err);
  mjData* d = mj_makeData(model);
  const long total = std::min(max_steps, std::lround(duration_s / dt));
  const double ramp = 0.05, pi = std::numbers::pi;
  MjFigures fig;
  double contacts = 0.0;
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = cpu_s();
  for (long k = 0; k < total; ++k) {
    const double t = d->time;
    d->ctrl[0] = t < ramp ? speed_m_s * 0.5 * (1.0 - std::cos(pi * t / ramp)) : speed_m_s;
    mj_step(model, d);
    contacts += d->ncon;
    fig.max_contacts = std::max(fig.max_contacts, d->ncon);
  }
  fig.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  fig.cpu_s = cpu_s() - c0;
  fig.steps = total;
  fig.simulated_s = d->time;
  fig.depth_mm = d->qpos[0] * 1e3;
  fig.mean_contacts = total ? contacts / static_cast<double>(total) : 0.0;
  mj_deleteData(d);
  mj_deleteModel(model);
  return fig;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"MuJoCo peer of endoproto-bench-simulate: the same chain in a tube of boxes", "endoproto-bench-simulate-mujoco"};
  std::string design, grid, centreline, frame = "lps", xml_out, integrator = "RK4";
  double duration = 2.0, speed_mm_s = 30.0, dt = 0.0, ring_mm = 3.0;
  int boxes_per_ring = 12, repeat = 1;
  long max_steps = 200000;
  app.add_option("--design", design, "Chain design JSON")->required();
  app.add_option("--grid", grid, "Signed distance grid of the duct")->required();
  app.add_option("--centreline", centreline, "Centreline of the duct")->required();
  app.add_option("--centreline-frame", frame, "lps | ras")->capture_default_str();
  app.add_option("--duration", duration, "Simulated time per run, s")->capture_default_str();
  app.add_option("--insertion-speed", speed_mm_s, "Push speed, mm/s")->capture_default_str();
  app.add_option("--dt", dt, "Step, s (default: our stable_time_step with contact, RK4)");
  app.add_option("--integrator", integrator, "RK4 | implicit")
      ->check(CLI::IsMember({"RK4", "implicit"}))->capture_default_str();
  app.add_option("--ring-spacing", ring_mm, "Wall: spacing of the rings of boxes, mm")->capture_default_str();
  app.add_option("--boxes-per-ring", boxes_per_ring, "Wall: boxes per ring")->capture_default_str();
  app.add_option("--max-steps", max_steps, "Stop a run after this many steps (its rate is still exact)")->capture_default_str();
  app.add_option("--repeat", repeat, "Runs per case; the fastest counts")->capture_default_str();
  app.add_option("--write-xml", xml_out, "Also write the MJCF model with the wall here");
  CLI11_PARSE(app, argc, argv);
  try {
    const auto fr = parse_frame(frame);
    if (!fr) throw std::runtime_error("--centreline-frame: lps or ras");
    const bench::BenchCase c = bench::load_case(design, grid, centreline, *fr);
    if (!(dt > 0)) dt = stable_time_step(c.model, true, Integrator::RK4);
    json out;
    out["mujoco_version"] = mj_version();
    out["dt_s"] = dt;
    out["integrator"] = integrator;
    for (const bool wall : {true, false}) {
      int boxes = 0;
      const std::string xml = build_mjcf(c, dt, integrator, wall, ring_mm, boxes_per_ring, &boxes);
      if (wall && !xml_out.empty()) {
        FILE* f = std::fopen(xml_out.c_str(), "w");
        if (f) { std::fputs(xml.c_str(), f); std::fclose(f); }
      }
      MjFigures best;
      for (int r = 0; r < std::max(1, repeat); ++r) {
        MjFigures fgs = run_mujoco(xml, dt, duration, speed_mm_s * 1e-3, max_steps);
        if (fgs.wall_s < best.wall_s) best = fgs;
      }
      json j;
      j["wall_boxes"] = boxes;
      bench::put_rates(j, best.wall_s, best.cpu_s, best.steps, best.simulated_s, best.depth_mm);
      j["mean_contacts"] = best.mean_contacts;
      j["max_contacts"] = best.max_contacts;
      out[wall ? "contact" : "free"] = j;
    }
    std::printf("%s\n", out.dump(2).c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "endoproto-bench-simulate-mujoco: %s\n", e.what());
    return 1;
  }
  return 0;
}
