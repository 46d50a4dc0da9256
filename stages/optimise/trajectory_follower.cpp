#include "stages/optimise/trajectory_follower.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace endoproto {

struct TrajectoryFollower::Place {
  int k = 0;       // segment of x_, from x_[k] to x_[k+1]
  double t = 0.0;  // in [0, 1]
};

namespace {

// First segment direction of nonzero length, scanning from `first` by `step`.
Eigen::Vector3d segment_direction(const std::vector<Eigen::Vector3d>& p, bool from_end) {
  const int n = static_cast<int>(p.size());
  for (int s = 0; s + 1 < n; ++s) {
    const int i = from_end ? n - 2 - s : s;
    const Eigen::Vector3d d = p[static_cast<std::size_t>(i) + 1] - p[static_cast<std::size_t>(i)];
    if (d.norm() > 0.0) return d.normalized();
  }
  throw std::invalid_argument("trajectory: all points coincide");
}

void check_lengths(std::span<const double> lengths, double max_length) {
  if (lengths.empty()) throw std::invalid_argument("lengths_mm: no link");
  double sum = 0.0;
  for (double l : lengths) {
    if (!(std::isfinite(l) && l > 0.0)) throw std::invalid_argument("lengths_mm: every length must be finite and > 0");
    sum += l;
  }
  if (sum > max_length * (1.0 + 1e-12))
    throw std::invalid_argument("lengths_mm: chain of " + std::to_string(sum) + " mm exceeds the follower's " +
                                std::to_string(max_length) + " mm");
}

void check_settings(const FollowSettings& s) {
  if (s.progression_steps < 1) throw std::invalid_argument("progression_steps: must be at least 1");
  if (s.samples_per_step < 1) throw std::invalid_argument("samples_per_step: must be at least 1");
  if (!(s.joint_limit_deg > 0.0 && s.joint_limit_deg <= 180.0))
    throw std::invalid_argument("joint_limit_deg: must lie in (0, 180]");
}

// Rotates link frame R about its joint axis (x for odd joints, y for even ones, 1-based) by the
// angle that best points its z at w, within +-limit (cos_limit, sin_limit its cosine and sine).
// The angle's cosine and sine come from the projection of w itself, so no trigonometric call is
// needed unless the caller wants the angle.
inline void turn_towards(Eigen::Matrix3d& R, int joint, const Eigen::Vector3d& w, double cos_limit, double sin_limit,
                         double* angle) {
  const bool about_x = joint % 2 == 1;
  const Eigen::Vector3d x = R.col(0), y = R.col(1), z = R.col(2);
  const double along = w.dot(z), across = about_x ? -w.dot(y) : w.dot(x);
  const double h = std::sqrt(along * along + across * across);
  double c = 1.0, s = 0.0;
  if (h > 0.0) {
    c = along / h;
    s = across / h;
    if (c < cos_limit) {
      c = cos_limit;
      s = std::copysign(sin_limit, across);
    }
  }
  if (angle) *angle = std::atan2(s, c);
  if (about_x) {
    R.col(1) = c * y + s * z;
    R.col(2) = -s * y + c * z;
  } else {
    R.col(0) = c * x - s * z;
    R.col(2) = s * x + c * z;
  }
}

}  // namespace

TrajectoryFollower::TrajectoryFollower(Trajectory trajectory, double max_chain_length_mm, double cell_mm,
                                       double band_mm)
    : trajectory_(std::move(trajectory)),
      max_length_(max_chain_length_mm),
      distance_(trajectory_.points_mm, cell_mm, band_mm) {
  if (!(std::isfinite(max_length_) && max_length_ > 0.0))
    throw std::invalid_argument("max_chain_length_mm: must be finite and > 0");
  const auto& p = trajectory_.points_mm;
  // The duct's axis when the centreline gives it, as the simulator's entry takes it: a hooked
  // start's first segment may point across the duct.
  t0_ = trajectory_.entry_axis.norm() > 0.5 ? Eigen::Vector3d(trajectory_.entry_axis.normalized())
                                            : segment_direction(p, false);
  const Eigen::Vector3d t_end = segment_direction(p, true);
  // The extensions are longer than any chain, so that every placement finds its sphere exit.
  const double extension = max_length_ + 1.0;
  x_.reserve(p.size() + 2);
  u_.reserve(p.size() + 2);
  x_.push_back(p.front() - extension * t0_);
  u_.push_back(-extension);
  for (std::size_t i = 0; i < p.size(); ++i) {
    x_.push_back(p[i]);
    u_.push_back(trajectory_.arc_mm[i]);
  }
  x_.push_back(p.back() + extension * t_end);
  u_.push_back(trajectory_.arc_mm.back() + extension);

  int least = 0;
  for (int a = 1; a < 3; ++a)
    if (std::abs(t0_[a]) < std::abs(t0_[least])) least = a;
  const Eigen::Vector3d e = Eigen::Vector3d::Unit(least);
  const Eigen::Vector3d x0 = (e - e.dot(t0_) * t0_).normalized();
  base_.col(0) = x0;
  base_.col(1) = t0_.cross(x0);
  base_.col(2) = t0_;
}

Eigen::Vector3d TrajectoryFollower::point(const Place& at) const {
  const std::size_t k = static_cast<std::size_t>(at.k);
  return x_[k] + at.t * (x_[k + 1] - x_[k]);
}

double TrajectoryFollower::arc(const Place& at) const {
  const std::size_t k = static_cast<std::size_t>(at.k);
  return u_[k] + at.t * (u_[k + 1] - u_[k]);
}

TrajectoryFollower::Place TrajectoryFollower::at_arc(double u, int hint_segment) const {
  const int last = static_cast<int>(x_.size()) - 2;
  int k;
  if (hint_segment >= 0 && hint_segment <= last && u_[static_cast<std::size_t>(hint_segment)] <= u &&
      u < u_[static_cast<std::size_t>(hint_segment) + 1]) {
    k = hint_segment;
  } else {
    k = static_cast<int>(std::upper_bound(u_.begin(), u_.end(), u) - u_.begin()) - 1;
  }
  if (k < 0) return {0, 0.0};
  if (k > last) return {last, 1.0};
  const double span = u_[static_cast<std::size_t>(k) + 1] - u_[static_cast<std::size_t>(k)];
  return {k, span > 0.0 ? std::clamp((u - u_[static_cast<std::size_t>(k)]) / span, 0.0, 1.0) : 0.0};
}

TrajectoryFollower::Place TrajectoryFollower::exit_sphere(const Eigen::Vector3d& p, double length, Place from) const {
  const double L2 = length * length;
  Eigen::Vector3d a = point(from);
  const double ra2 = (a - p).squaredNorm();
  if (ra2 >= L2) return at_arc(arc(from) + length, from.k);
  // The arc between two points is at least their distance, so every trajectory point less than
  // L - |a - p| of arc past `from` is still inside the sphere: skip them.
  const double skip = (length - std::sqrt(ra2)) * (1.0 - 1e-9);
  const Place ahead = at_arc(arc(from) + skip, from.k);
  if (ahead.k > from.k || (ahead.k == from.k && ahead.t > from.t)) {
    const Eigen::Vector3d b = point(ahead);
    if ((b - p).squaredNorm() < L2) {
      from = ahead;
      a = b;
    }
  }
  const int last = static_cast<int>(x_.size()) - 2;
  double ta = from.t;
  for (int k = from.k; k <= last; ++k, ta = 0.0) {
    const Eigen::Vector3d& b = x_[static_cast<std::size_t>(k) + 1];
    if ((b - p).squaredNorm() < L2) continue;
    a = x_[static_cast<std::size_t>(k)] + ta * (b - x_[static_cast<std::size_t>(k)]);
    // |a + s (b - a) - p|^2 = L^2 with a inside and b outside: one root in (0, 1].
    const Eigen::Vector3d ab = b - a, pa = a - p;
    const double A = ab.squaredNorm(), B = pa.dot(ab), C = pa.squaredNorm() - L2;
    if (A <= 0.0) return {k, 1.0};
    const double q = std::sqrt(std::max(0.0, B * B - A * C));
    const double s = B <= 0.0 ? (q - B) / A : -C / (B + q);
    return {k, ta + std::clamp(s, 0.0, 1.0) * (1.0 - ta)};
  }
  return {last, 1.0};
}

double TrajectoryFollower::project_head(const Eigen::Vector3d& head, const Place& near, double reach) const {
  const double u0 = arc(near);
  const int last = static_cast<int>(x_.size()) - 2;
  int k0 = near.k, k1 = near.k;
  while (k0 > 0 && u_[static_cast<std::size_t>(k0)] > u0 - reach) --k0;
  while (k1 < last && u_[static_cast<std::size_t>(k1) + 1] < u0 + reach) ++k1;
  double best = INFINITY, best_u = u0;
  for (int k = k0; k <= k1; ++k) {
    const Eigen::Vector3d& a = x_[static_cast<std::size_t>(k)];
    const Eigen::Vector3d d = x_[static_cast<std::size_t>(k) + 1] - a;
    const double l2 = d.squaredNorm();
    const double t = l2 > 0.0 ? std::clamp((head - a).dot(d) / l2, 0.0, 1.0) : 0.0;
    const double e = (a + t * d - head).squaredNorm();
    if (e < best) {
      best = e;
      best_u = u_[static_cast<std::size_t>(k)] + t * (u_[static_cast<std::size_t>(k) + 1] - u_[static_cast<std::size_t>(k)]);
    }
  }
  return best_u;
}

int TrajectoryFollower::index_at_arc(double u) const {
  const auto& arcs = trajectory_.arc_mm;
  const int i = static_cast<int>(std::upper_bound(arcs.begin(), arcs.end(), u + 1e-9) - arcs.begin()) - 1;
  return std::max(0, i);
}

// Places the links whose distal end is past the source, base to head, calling
// visit(j, proximal, distal, aim, u_proximal, u_distal, theta, frame) for each (aim: the
// trajectory point the link pointed at); returns the head's
// projected arc. Links before them lie straight on the entry line.
template <class Visit>
double TrajectoryFollower::place_chain(std::span<const double> lengths, double base_u, double limit_rad,
                                       bool want_angles, Visit&& visit) const {
  const double cos_limit = std::cos(limit_rad), sin_limit = std::sin(limit_rad);
  const int n = static_cast<int>(lengths.size());
  double u_prox = base_u;
  int j = 0;
  while (j < n && u_prox + lengths[static_cast<std::size_t>(j)] <= 0.0) u_prox += lengths[static_cast<std::size_t>(j++)];
  if (j == n) return u_prox;  // the head is still on the entry line
  Eigen::Matrix3d R = base_;
  Eigen::Vector3d p = x_[1] + u_prox * t0_;
  Place hint = at_arc(u_prox, 0);
  Eigen::Vector3d aim = p;
  for (; j < n; ++j) {
    const double L = lengths[static_cast<std::size_t>(j)];
    const Place q = exit_sphere(p, L, hint);
    aim = point(q);
    double theta = 0.0;
    turn_towards(R, j + 1, (aim - p) / L, cos_limit, sin_limit, want_angles ? &theta : nullptr);
    const Eigen::Vector3d next = p + L * R.col(2);
    const double u_q = arc(q);
    visit(j, p, next, aim, u_prox, u_q, theta, R);
    p = next;
    u_prox = u_q;
    hint = q;
  }
  // Any trajectory point within |head - aim| of the head is within twice that of arc from the
  // aim (an arc is at least its chord): that window holds the head's local projection.
  return project_head(p, hint, 2.0 * (p - aim).norm() + 1e-6);
}

FollowResult TrajectoryFollower::follow(std::span<const double> lengths, const FollowSettings& settings,
                                        bool mean_gap) const {
  check_lengths(lengths, max_length_);
  check_settings(settings);
  const double limit = settings.joint_limit_deg * std::numbers::pi / 180.0;
  double total = 0.0;
  for (double l : lengths) total += l;
  const int target = trajectory_.target_index;

  FollowResult r;
  const double progression_step_mm = trajectory_.target_arc_mm() / settings.progression_steps;
  const double step_mm = progression_step_mm / settings.samples_per_step;
  r.sample_step_mm = step_mm;
  double gap_total = 0.0;
  long gap_count = 0;
  double previous = 0.0;
  // Distal joints whose distance is only needed if it could raise the placement's max: a joint
  // is at most |joint - aim| from the trajectory (its aim point lies on it).
  std::vector<std::pair<Eigen::Vector3d, double>> deferred;
  const double end_arc = trajectory_.arc_mm.back();
  deferred.reserve(lengths.size());
  for (long step = 1;; ++step) {
    const double depth = std::min(double(step) * step_mm, total);
    double gap_sum = 0.0, gap_max = 0.0;
    int count = 0;
    deferred.clear();
    const auto add = [&](double g) {
      gap_sum += g;
      gap_max = std::max(gap_max, g);
      ++count;
    };
    const double head_arc = place_chain(
        lengths, depth - total, limit, false,
        [&](int, const Eigen::Vector3d& p, const Eigen::Vector3d& next, const Eigen::Vector3d& aim, double u_prox,
            double u_dist, double, const Eigen::Matrix3d&) {
          if (u_dist > 0.0) {
            // The bound holds only for an aim on the trajectory itself, not on its extension.
            if (mean_gap || u_dist > end_arc)
              add(distance_.distance(next));
            else
              deferred.emplace_back(next, (next - aim).norm());
          }
          if (0.5 * (u_prox + u_dist) > 0.0) add(distance_.distance(0.5 * (p + next)));
        });
    for (const auto& [point, bound] : deferred)
      if (bound > gap_max) gap_max = std::max(gap_max, distance_.distance(point));
    r.max_gap_mm = std::max(r.max_gap_mm, gap_max);
    r.reached_index = std::max(r.reached_index, std::min(index_at_arc(head_arc), target));
    r.dist += gap_max * ((depth - previous) / progression_step_mm);
    gap_total += gap_sum;
    gap_count += count;
    ++r.steps;
    r.insertion_mm = depth;
    if (r.reached_index >= target || depth >= total) break;
    previous = depth;
  }
  r.reached_target = r.reached_index >= target;
  if (mean_gap)
    r.mean_gap_mm = gap_count > 0 ? gap_total / double(gap_count) : 0.0;
  else
    r.mean_gap_mm = std::numeric_limits<double>::quiet_NaN();
  return r;
}

ChainPose TrajectoryFollower::pose(std::span<const double> lengths, double insertion_mm,
                                   const FollowSettings& settings) const {
  check_lengths(lengths, max_length_);
  check_settings(settings);
  double total = 0.0;
  for (double l : lengths) total += l;
  if (!(insertion_mm >= 0.0 && insertion_mm <= total))
    throw std::invalid_argument("insertion_mm: must lie in [0, chain length]");
  const std::size_t n = lengths.size();
  ChainPose pose;
  pose.joints_mm.resize(n + 1);
  pose.angles_rad.assign(n, 0.0);
  pose.frames.assign(n, base_);
  const double base_u = insertion_mm - total;
  double u = base_u;
  for (std::size_t j = 0; j <= n; ++j) {
    pose.joints_mm[j] = x_[1] + u * t0_;
    if (j < n) u += lengths[j];
  }
  pose.head_arc_mm = place_chain(lengths, base_u, settings.joint_limit_deg * std::numbers::pi / 180.0, true,
                                 [&](int j, const Eigen::Vector3d& p, const Eigen::Vector3d& next,
                                     const Eigen::Vector3d&, double, double, double theta, const Eigen::Matrix3d& R) {
                                   const std::size_t i = static_cast<std::size_t>(j);
                                   pose.joints_mm[i] = p;
                                   pose.joints_mm[i + 1] = next;
                                   pose.angles_rad[i] = theta;
                                   pose.frames[i] = R;
                                 });
  pose.head_index = index_at_arc(pose.head_arc_mm);
  return pose;
}

}  // namespace endoproto
