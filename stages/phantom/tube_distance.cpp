#include "stages/phantom/tube_distance.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

namespace endoproto {

struct TubeDistanceField::Candidates {
  std::array<double, kMaxTubes> value;
  std::array<double, kMaxTubes> s;
  Candidates() {
    value.fill(std::numeric_limits<double>::infinity());
    s.fill(0.0);
  }
};

TubeDistanceField::TubeDistanceField(std::vector<TubeCurve> tubes, const Eigen::Vector3d& box_lo_mm,
                                     const Eigen::Vector3d& box_hi_mm, double band_mm,
                                     double polyline_step_mm)
    : tubes_(std::move(tubes)), band_mm_(band_mm), step_mm_(polyline_step_mm) {
  if (tubes_.empty() || tubes_.size() > static_cast<std::size_t>(kMaxTubes))
    throw std::invalid_argument("TubeDistanceField: 1 to " + std::to_string(kMaxTubes) + " tubes expected");
  if (!(band_mm >= 0.0) || !(polyline_step_mm > 0.0))
    throw std::invalid_argument("TubeDistanceField: band must be >= 0 and polyline step > 0");
  if (!((box_hi_mm - box_lo_mm).array() >= 0.0).all())
    throw std::invalid_argument("TubeDistanceField: empty query box");

  double max_reach = 0.0;  // largest radius + band + chord deviation: how far a segment can matter
  for (const TubeCurve& t : tubes_) {
    const double L = t.length_mm();
    if (!(L > 0.0)) throw std::invalid_argument("TubeDistanceField: tube of zero length");
    const double k = t.radius_slope();
    if (!(std::abs(k) < 0.9))
      throw std::invalid_argument("TubeDistanceField: radius changes faster than 0.9 mm per mm");
    if (t.min_radius_mm() <= 0.0) throw std::invalid_argument("TubeDistanceField: radius must be positive");
    Polyline pl;
    // Very long tubes get a coarser polyline so memory stays bounded; the refinement on the
    // analytic curve keeps the distance exact either way.
    const auto n = static_cast<std::int64_t>(std::ceil(L / std::max(step_mm_, L / 200000.0)));
    pl.s.resize(static_cast<std::size_t>(n + 1));
    pl.p.resize(static_cast<std::size_t>(n + 1));
    for (std::int64_t i = 0; i <= n; ++i) {
      pl.s[static_cast<std::size_t>(i)] = L * double(i) / double(n);
      pl.p[static_cast<std::size_t>(i)] = t.position(pl.s[static_cast<std::size_t>(i)]);
    }
    // Where the radius varies, the minimiser of |x - c(s)| - r(s) lies ahead of the foot point
    // on the axis by k rho / sqrt(1 - k^2); the bracket must reach it.
    const double shift = std::abs(k) * (t.max_radius_mm() + band_mm_) / std::sqrt(1.0 - k * k);
    bracket_mm_.push_back(2.0 * L / double(n) + 1.5 * shift);
    polylines_.push_back(std::move(pl));
    max_reach = std::max(max_reach, t.max_radius_mm() + band_mm_ + L / double(n));
  }

  // Cells of about one reach keep the per-query scan short; at most ~64 per axis bounds memory.
  lo_ = box_lo_mm;
  const Eigen::Vector3d extent = box_hi_mm - box_lo_mm;
  cell_mm_ = std::max({max_reach, extent.maxCoeff() / 64.0, 1e-3});
  for (int a = 0; a < 3; ++a) dims_[a] = std::max<std::int64_t>(1, std::int64_t(std::floor(extent[a] / cell_mm_)) + 1);
  const std::int64_t ncell = dims_[0] * dims_[1] * dims_[2];
  std::vector<std::vector<Run>> cells(static_cast<std::size_t>(ncell));

  for (int ti = 0; ti < int(tubes_.size()); ++ti) {
    const Polyline& pl = polylines_[std::size_t(ti)];
    const TubeCurve& t = tubes_[std::size_t(ti)];
    for (std::size_t seg = 0; seg + 1 < pl.p.size(); ++seg) {
      const double grow = std::max(t.radius_mm(pl.s[seg]), t.radius_mm(pl.s[seg + 1])) + band_mm_ +
                          (pl.s[seg + 1] - pl.s[seg]);
      const Eigen::Vector3d a = pl.p[seg].cwiseMin(pl.p[seg + 1]).array() - grow;
      const Eigen::Vector3d b = pl.p[seg].cwiseMax(pl.p[seg + 1]).array() + grow;
      std::int64_t c0[3], c1[3];
      bool outside = false;
      for (int ax = 0; ax < 3; ++ax) {
        const double fa = std::floor((a[ax] - lo_[ax]) / cell_mm_);
        const double fb = std::floor((b[ax] - lo_[ax]) / cell_mm_);
        if (fb < 0.0 || fa > double(dims_[ax] - 1)) { outside = true; break; }
        c0[ax] = std::max<std::int64_t>(0, std::int64_t(fa));
        c1[ax] = std::min<std::int64_t>(dims_[ax] - 1, std::int64_t(fb));
      }
      if (outside) continue;
      for (std::int64_t k = c0[2]; k <= c1[2]; ++k)
        for (std::int64_t j = c0[1]; j <= c1[1]; ++j)
          for (std::int64_t i = c0[0]; i <= c1[0]; ++i) {
            auto& runs = cells[std::size_t(i + dims_[0] * (j + dims_[1] * k))];
            const auto s32 = std::int32_t(seg);
            if (!runs.empty() && runs.back().tube == ti && runs.back().last + 1 == s32)
              runs.back().last = s32;
            else
              runs.push_back({ti, s32, s32});
          }
    }
  }
  cell_begin_.resize(std::size_t(ncell + 1));
  cell_begin_[0] = 0;
  for (std::int64_t c = 0; c < ncell; ++c)
    cell_begin_[std::size_t(c + 1)] = cell_begin_[std::size_t(c)] + std::int64_t(cells[std::size_t(c)].size());
  runs_.reserve(std::size_t(cell_begin_.back()));
  for (auto& runs : cells) runs_.insert(runs_.end(), runs.begin(), runs.end());
}

std::int64_t TubeDistanceField::cell_of(const Eigen::Vector3d& x) const {
  std::int64_t c[3];
  for (int a = 0; a < 3; ++a) {
    const double f = std::floor((x[a] - lo_[a]) / cell_mm_);
    if (!(f > 0.0)) c[a] = 0;  // also NaN
    else if (f >= double(dims_[a] - 1)) c[a] = dims_[a] - 1;
    else c[a] = std::int64_t(f);
  }
  return c[0] + dims_[0] * (c[1] + dims_[1] * c[2]);
}

bool TubeDistanceField::surely_far(const Eigen::Vector3d& x) const {
  const std::int64_t c = cell_of(x);
  return cell_begin_[std::size_t(c)] == cell_begin_[std::size_t(c + 1)];
}

void TubeDistanceField::consider_segment(int tube, int seg, const Eigen::Vector3d& x, Candidates& c) const {
  const Polyline& pl = polylines_[std::size_t(tube)];
  const Eigen::Vector3d& p0 = pl.p[std::size_t(seg)];
  const Eigen::Vector3d d = pl.p[std::size_t(seg) + 1] - p0;
  const double dd = d.squaredNorm();
  const double u = dd > 0.0 ? std::clamp((x - p0).dot(d) / dd, 0.0, 1.0) : 0.0;
  const double s = pl.s[std::size_t(seg)] + u * (pl.s[std::size_t(seg) + 1] - pl.s[std::size_t(seg)]);
  const double v = (x - (p0 + u * d)).norm() - tubes_[std::size_t(tube)].radius_mm(s);
  if (v < c.value[std::size_t(tube)]) {
    c.value[std::size_t(tube)] = v;
    c.s[std::size_t(tube)] = s;
  }
}

// Minimises f(s) = |x - c(s)| - r(s) on [s0 - W, s0 + W] by Newton steps on f'(s) = 0, kept
// inside a shrinking bracket (bisection whenever a step would leave it).
double TubeDistanceField::minimise_on_tube(int tube, const Eigen::Vector3d& x, double s0, double& s_out) const {
  const TubeCurve& t = tubes_[std::size_t(tube)];
  const double k = t.radius_slope();
  const double W = bracket_mm_[std::size_t(tube)];
  double a = std::max(0.0, s0 - W), b = std::min(t.length_mm(), s0 + W);

  // f'(s) = -(x - c).c' / |x - c| - k;  f''(s) = (1 - (x - c).c'') / rho - ((x - c).c')^2 / rho^3.
  auto derivatives = [&](double s, double& g, double& h) {
    const CurveFrame f = t.frame(s);
    const Eigen::Vector3d d = x - f.position_mm;
    const double rho = d.norm();
    if (rho < 1e-12) { g = -k; h = 1.0; return; }
    const double dt = d.dot(f.tangent);
    g = -dt / rho - k;
    h = (1.0 - d.dot(f.curvature)) / rho - dt * dt / (rho * rho * rho);
  };
  double g, h;
  derivatives(a, g, h);
  double s;
  if (g >= 0.0) {
    s = a;
  } else {
    derivatives(b, g, h);
    if (g <= 0.0) {
      s = b;
    } else {
      s = std::clamp(s0, a, b);
      for (int it = 0; it < 60; ++it) {
        derivatives(s, g, h);
        if (g < 0.0) a = s; else b = s;
        double next = (h > 0.0) ? s - g / h : 0.5 * (a + b);
        if (!(next > a && next < b)) next = 0.5 * (a + b);
        const bool done = std::abs(next - s) < 1e-11 || (b - a) < 1e-11;
        s = next;
        if (done) break;
      }
    }
  }
  s_out = s;
  return (x - t.position(s)).norm() - t.radius_mm(s);
}

TubeNearest TubeDistanceField::refine(const Eigen::Vector3d& x, const Candidates& c) const {
  TubeNearest best;
  // A polyline value exceeds the curve's by at most the chord deviation: keep a margin of a step.
  for (int ti = 0; ti < int(tubes_.size()); ++ti) {
    const auto& s_samples = polylines_[std::size_t(ti)].s;
    const double keep = band_mm_ + (s_samples[1] - s_samples[0]);
    if (!(c.value[std::size_t(ti)] <= keep)) continue;
    double s = 0.0;
    const double v = minimise_on_tube(ti, x, c.s[std::size_t(ti)], s);
    if (v < best.distance_mm) best = {v, ti, s};
  }
  if (!(best.distance_mm <= band_mm_)) return TubeNearest{};
  return best;
}

TubeNearest TubeDistanceField::nearest(const Eigen::Vector3d& x) const {
  const std::int64_t cell = cell_of(x);
  const std::int64_t r0 = cell_begin_[std::size_t(cell)], r1 = cell_begin_[std::size_t(cell + 1)];
  if (r0 == r1) return TubeNearest{};
  Candidates c;
  for (std::int64_t r = r0; r < r1; ++r) {
    const Run& run = runs_[std::size_t(r)];
    for (std::int32_t seg = run.first; seg <= run.last; ++seg) consider_segment(run.tube, seg, x, c);
  }
  return refine(x, c);
}

TubeNearest TubeDistanceField::nearest_brute_force(const Eigen::Vector3d& x) const {
  Candidates c;
  for (int ti = 0; ti < int(tubes_.size()); ++ti)
    for (std::size_t seg = 0; seg + 1 < polylines_[std::size_t(ti)].p.size(); ++seg)
      consider_segment(ti, int(seg), x, c);
  return refine(x, c);
}

}  // namespace endoproto
