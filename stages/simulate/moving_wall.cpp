#include "stages/simulate/moving_wall.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "formats/error.hpp"

namespace endoproto::sim {

namespace {

// Within this band (mm) of the wall, beyond the pulsation's own reach, a voxel gets its local
// radius: the contact's narrow phase samples only there (its broad phase proves the rest clear),
// and a trilinear sample reads voxels up to a cell's diagonal away.
constexpr double kRadiusBandMm = 2.0;
// A sequence frame's wall: its voxels within this distance (mm) of it.
constexpr double kFrameWallMm = 1.0;

struct RadiusPoint {
  Eigen::Vector3d p;
  double r;
};

// R on the grid's voxels whose distance exceeds -band (the rest, deep in the lumen, get R_max):
// the radius of the nearest centreline point.
DistanceGrid local_radius_grid(const DistanceGrid& grid, const Centreline& c, double band_mm, double r_max) {
  std::vector<RadiusPoint> pts;
  for (const CentrelineBranch& b : c.branches)
    for (const CentrelinePoint& p : b.points) pts.push_back({p.position_mm, p.radius_mm});
  DistanceGrid r;
  r.geometry = grid.geometry;
  r.distance_mm.assign(grid.distance_mm.size(), static_cast<float>(r_max));
  const auto& g = grid.geometry;
  for (std::int64_t k = 0; k < g.size[2]; ++k)
    for (std::int64_t j = 0; j < g.size[1]; ++j)
      for (std::int64_t i = 0; i < g.size[0]; ++i) {
        const auto idx = static_cast<std::size_t>(g.linear_index(i, j, k));
        if (!(grid.distance_mm[idx] > -band_mm)) continue;
        const Eigen::Vector3d x = g.world_from_index(Eigen::Vector3d(double(i), double(j), double(k)));
        double best = std::numeric_limits<double>::infinity(), radius = r_max;
        for (const RadiusPoint& p : pts) {
          const double d2 = (p.p - x).squaredNorm();
          if (d2 < best) {
            best = d2;
            radius = p.r;
          }
        }
        r.distance_mm[idx] = static_cast<float>(radius);
      }
  return r;
}

}  // namespace

MovingWall::MovingWall(const DuctMotion& motion, const DistanceGrid& imaged, const Centreline& centreline)
    : motion_(motion), imaged_(imaged), broad_(&imaged) {
  if (motion.breathing) {
    const BreathingMotion& b = *motion.breathing;
    max_speed_mm_s_ += b.amplitude_mm * 2.0 * std::numbers::pi / b.period_s + std::abs(b.drift_mm_s);
  }
  if (motion.pulsation) {
    const PulsationMotion& p = *motion.pulsation;
    for (const CentrelineBranch& b : centreline.branches)
      for (const CentrelinePoint& q : b.points) radius_max_mm_ = std::max(radius_max_mm_, q.radius_mm);
    max_speed_mm_s_ += p.fraction * 2.0 * std::numbers::pi / p.period_s * radius_max_mm_;
    const double h = imaged.geometry.spacing_mm.maxCoeff();
    radius_ = local_radius_grid(imaged, centreline, p.fraction * radius_max_mm_ + kRadiusBandMm + 2.0 * h,
                                radius_max_mm_);
    // The broad phase's bound, voxelwise phi_0 + fraction R (rounded up to single precision): its
    // trilinear interpolant is trilinear(phi_0) + fraction trilinear(R), at or above the field at
    // any |s| <= fraction, and tighter than phi_0 + fraction R_max where the duct is narrower than
    // its widest part.
    envelope_ = imaged;
    for (std::size_t v = 0; v < envelope_.distance_mm.size(); ++v) {
      const double bound = double(imaged.distance_mm[v]) + p.fraction * double(radius_.distance_mm[v]);
      float f = static_cast<float>(bound);
      if (double(f) < bound) f = std::nextafter(f, std::numeric_limits<float>::infinity());
      envelope_.distance_mm[v] = f;
    }
    broad_ = &envelope_;
  }
  if (motion.grid_sequence) {
    const GridSequenceMotion& s = *motion.grid_sequence;
    envelope_ = s.grids.front();
    for (const DistanceGrid& g : s.grids)
      for (std::size_t v = 0; v < g.distance_mm.size(); ++v)
        envelope_.distance_mm[v] = std::max(envelope_.distance_mm[v], g.distance_mm[v]);
    broad_ = &envelope_;
    const std::size_t n = s.grids.size();
    const auto& geo = envelope_.geometry;
    frame_displacement_mm_.assign(n, 0.0);
    frame_speed_mm_s_.assign(n, 0.0);
    double fastest = 0.0;
    for (std::size_t f = 0; f < n; ++f) {
      const DistanceGrid& a = s.grids[f];
      const std::size_t next = f + 1 < n ? f + 1 : (s.periodic ? 0 : f);
      const DistanceGrid& b = s.grids[next];
      const double span = f + 1 < n ? s.time_s[f + 1] - s.time_s[f] : s.periodic ? s.time_s[0] + s.period_s - s.time_s[f] : 1.0;
      double change = 0.0, change_near = 0.0;
      for (std::int64_t k = 0; k < geo.size[2]; ++k)
        for (std::int64_t j = 0; j < geo.size[1]; ++j)
          for (std::int64_t i = 0; i < geo.size[0]; ++i) {
            const auto v = static_cast<std::size_t>(geo.linear_index(i, j, k));
            const double dv = std::abs(double(b.distance_mm[v]) - double(a.distance_mm[v]));
            change = std::max(change, dv);
            if (std::abs(a.distance_mm[v]) > kFrameWallMm) continue;
            change_near = std::max(change_near, dv);
            const Eigen::Vector3d x = geo.world_from_index(Eigen::Vector3d(double(i), double(j), double(k)));
            frame_displacement_mm_[f] = std::max(frame_displacement_mm_[f], std::abs(imaged.distance(x)));
          }
      frame_speed_mm_s_[f] = change_near / span;
      fastest = std::max(fastest, change / span);
    }
    max_speed_mm_s_ += fastest;
  }
}

void MovingWall::set_entry(const Eigen::Vector3d& entry_point_mm, const Eigen::Vector3d& tangent) {
  has_entry_ = true;
  entry_point_mm_ = entry_point_mm;
  entry_tangent_ = tangent.normalized();
}

MovingWall::State MovingWall::at(double t) const {
  State s;
  s.time_s = t;
  if (motion_.breathing) {
    s.offset_mm = motion_.breathing->offset_mm(t);
    s.velocity_mm_s = motion_.breathing->velocity_mm_s(t);
  }
  if (motion_.pulsation) {
    s.scale = motion_.pulsation->scale(t);
    s.scale_rate_per_s = motion_.pulsation->scale_rate(t);
  }
  if (motion_.grid_sequence) s.bracket = motion_.grid_sequence->bracket(t);
  return s;
}

MovingWall::Sample MovingWall::field_sample(const State& s, const Eigen::Vector3d& q, GridInterpolation interp) const {
  Sample out{0.0, Eigen::Vector3d::Zero(), s.velocity_mm_s};
  if (motion_.grid_sequence) {
    const GridSequenceMotion& seq = *motion_.grid_sequence;
    const GridSequenceMotion::Bracket& b = s.bracket;
    const DistanceSample a = seq.grids[b.i].sample(q, interp);
    if (b.w == 0.0 && b.w_rate_per_s == 0.0) {
      out.distance_mm = a.distance_mm;
      out.gradient = a.gradient;
      return out;
    }
    const DistanceSample c = seq.grids[b.j].sample(q, interp);
    out.distance_mm = (1.0 - b.w) * a.distance_mm + b.w * c.distance_mm;
    out.gradient = (1.0 - b.w) * a.gradient + b.w * c.gradient;
    // The wall's normal speed: the field's rate at a fixed point over its slope, against it.
    const double rate = b.w_rate_per_s * (c.distance_mm - a.distance_mm);
    const double g2 = out.gradient.squaredNorm();
    if (g2 > 1e-24) out.wall_velocity_mm_s -= rate / g2 * out.gradient;
    return out;
  }
  const DistanceSample d = imaged_.sample(q, interp);
  out.distance_mm = d.distance_mm;
  out.gradient = d.gradient;
  if (motion_.pulsation) {
    const double r = radius_.distance(q, GridInterpolation::Trilinear);
    out.distance_mm -= s.scale * r;
    const double g = d.gradient.norm();
    if (g > 1e-12) out.wall_velocity_mm_s += (s.scale_rate_per_s * r / g) * d.gradient;
  }
  return out;
}

double MovingWall::displacement_mm(const State& s) const {
  double d = s.offset_mm.norm() + std::abs(s.scale) * radius_max_mm_;
  if (motion_.grid_sequence) {
    const auto& b = s.bracket;
    d += (1.0 - b.w) * frame_displacement_mm_[b.i] + b.w * frame_displacement_mm_[b.j];
  }
  return d;
}

double MovingWall::speed_mm_s(const State& s) const {
  double v = s.velocity_mm_s.norm() + std::abs(s.scale_rate_per_s) * radius_max_mm_;
  if (motion_.grid_sequence && s.bracket.w_rate_per_s > 0.0) v += frame_speed_mm_s_[s.bracket.i];
  return v;
}

void check_entry_stays_in_lumen(const MovingWall& wall, const Eigen::Vector3d& entry_mm, double duration_s) {
  const DuctMotion& m = wall.motion();
  double shortest = std::numeric_limits<double>::infinity();
  std::string fields;
  auto add = [&](const char* f) {
    if (!fields.empty()) fields += ", ";
    fields += f;
  };
  if (m.breathing) {
    shortest = std::min(shortest, m.breathing->period_s);
    add("breathing.amplitude_mm");
  }
  if (m.pulsation) {
    shortest = std::min(shortest, m.pulsation->period_s);
    add("pulsation.fraction");
  }
  std::vector<double> times;
  if (m.grid_sequence) {
    add("grid_sequence.frames");
    const auto& t = m.grid_sequence->time_s;
    for (std::size_t i = 0; i + 1 < t.size(); ++i) shortest = std::min(shortest, t[i + 1] - t[i]);
    times = t;
  }
  const double dt = std::isfinite(shortest) ? shortest / 64.0 : duration_s;
  const long n = std::min(1000000L, static_cast<long>(std::ceil(duration_s / dt)));
  for (long k = 0; k <= n; ++k) times.push_back(std::min(duration_s, static_cast<double>(k) * dt));
  for (double t : times) {
    if (t < 0.0 || t > duration_s) continue;
    const double d = wall.sample(wall.at(t), entry_mm, GridInterpolation::Trilinear).distance_mm;
    if (!(d < 0.0))
      fail(m.where, fields,
           "moves the duct's entry (where the introducer ends) out of the lumen at t = " + std::to_string(t) +
               " s (signed distance " + std::to_string(d) + " mm)");
  }
}

}  // namespace endoproto::sim
