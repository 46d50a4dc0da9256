#include "stages/simulate/self_collision.hpp"

#include <fcl/geometry/shape/capsule.h>
#include <fcl/narrowphase/detail/gjk_solver_libccd.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <cmath>

namespace endoproto::sim {

struct SelfCollision::Impl {
  SelfCollisionParams params;
  double radius = 0.0;
  int n = 0;
  std::vector<double> length;                    // N + 1
  std::vector<std::shared_ptr<fcl::Capsuled>> capsule;  // N + 1, [0] null
  std::vector<std::uint8_t> excluded;            // (N + 1)^2: pairs never checked
  mutable std::vector<Vec3> centre;              // N + 1, world, per call
  // Kept here: fcl::distance without a solver allocates one on every call.
  fcl::detail::GJKSolver_libccd<double> solver;

  fcl::Transform3d transform(const ChainData& data, int b) const {
    fcl::Transform3d tf = fcl::Transform3d::Identity();
    tf.linear() = data.world_R[b];
    tf.translation() = centre[static_cast<size_t>(b)];
    return tf;
  }

  void centres(const ChainData& data) const {
    for (int b = 1; b <= n; ++b)
      centre[static_cast<size_t>(b)] = data.world_p[b] + data.world_R[b].col(2) * (0.5 * length[b]);
  }

  double distance(const ChainData& data, int i, int j, Vec3& pi, Vec3& pj) const {
    fcl::DistanceRequestd request;
    request.enable_nearest_points = true;
    // Unsigned request on purpose: FCL answers capsule pairs from the axis segments' closest
    // points, exact and negative when they overlap; its signed mode goes through EPA instead.
    request.enable_signed_distance = false;
    fcl::DistanceResultd result;
    fcl::distance(capsule[static_cast<size_t>(i)].get(), transform(data, i),
                  capsule[static_cast<size_t>(j)].get(), transform(data, j), &solver, request, result);
    pi = result.nearest_points[0];
    pj = result.nearest_points[1];
    return result.min_distance;
  }
};

SelfCollision::SelfCollision(const ChainModel& model, const SelfCollisionParams& params)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.params = params;
  m.radius = model.link_radius_m;
  m.n = model.n_links;
  m.length = model.length_m;
  m.capsule.resize(static_cast<size_t>(m.n + 1));
  for (int b = 1; b <= m.n; ++b) m.capsule[static_cast<size_t>(b)] = std::make_shared<fcl::Capsuled>(m.radius, m.length[b]);
  m.centre.assign(static_cast<size_t>(m.n + 1), Vec3::Zero());
  const size_t side = static_cast<size_t>(m.n + 1);
  m.excluded.assign(side * side, 1);
  for (int i = 1; i <= m.n; ++i) {
    double gap = 0.0;  // axis distance between link i's distal end and link j's joint, straight
    for (int j = i + 1; j <= m.n; ++j) {
      if (j >= i + 2) gap += m.length[j - 1];
      const bool keep = j >= i + 2 && gap > 2.0 * m.radius;
      m.excluded[static_cast<size_t>(i) * side + static_cast<size_t>(j)] = keep ? 0 : 1;
    }
  }
}

SelfCollision::~SelfCollision() = default;
SelfCollision::SelfCollision(SelfCollision&&) noexcept = default;
SelfCollision& SelfCollision::operator=(SelfCollision&&) noexcept = default;

bool SelfCollision::checks_pair(int i, int j) const {
  if (i > j) std::swap(i, j);
  if (i < 1 || j > impl_->n) return false;
  return !impl_->excluded[static_cast<size_t>(i) * static_cast<size_t>(impl_->n + 1) + static_cast<size_t>(j)];
}

double SelfCollision::distance(const ChainData& data, int i, int j, Vec3* point_i, Vec3* point_j) const {
  impl_->centres(data);
  Vec3 pi, pj;
  const double d = impl_->distance(data, i, j, pi, pj);
  if (point_i) *point_i = pi;
  if (point_j) *point_j = pj;
  return d;
}

void SelfCollision::accumulate(const ChainModel& model, ChainData& data, SelfCollisionSummary& s) const {
  const Impl& m = *impl_;
  s = SelfCollisionSummary{};
  if (!m.params.enabled || m.n < 3) return;
  m.centres(data);
  const size_t side = static_cast<size_t>(m.n + 1);
  const double r = m.radius;
  // Velocity (world) of the material point of body b at world position x.
  auto point_velocity = [&](int b, const Vec3& x) -> Vec3 {
    const Mat3& R = data.world_R[b];
    const Vec6& v = data.v[b];
    const Vec3 local = R.transpose() * (x - data.world_p[b]);
    return R * (v.tail<3>() + v.head<3>().cross(local));
  };
  // Adds the world force F at world point x to body b's external force (body frame, about its origin).
  auto apply = [&](int b, const Vec3& x, const Vec3& F) {
    const Mat3& R = data.world_R[b];
    const Vec3 F_local = R.transpose() * F;
    const Vec3 x_local = R.transpose() * (x - data.world_p[b]);
    data.f_ext[b].head<3>() += x_local.cross(F_local);
    data.f_ext[b].tail<3>() += F_local;
  };
  for (int i = 1; i <= m.n; ++i) {
    const Vec3& ci = m.centre[static_cast<size_t>(i)];
    const double hi = 0.5 * m.length[i] + r;
    for (int j = i + 2; j <= m.n; ++j) {
      if (m.excluded[static_cast<size_t>(i) * side + static_cast<size_t>(j)]) continue;
      const double reach = hi + 0.5 * m.length[j] + r;
      const double gap2 = (m.centre[static_cast<size_t>(j)] - ci).squaredNorm();
      if (gap2 >= reach * reach) {
        // From link j to j + 1 the centre moves by at most (L_j + L_{j+1}) / 2 and the reach
        // grows by (L_{j+1} - L_j) / 2: the spheres' slack falls by at most L_{j+1}. The links
        // it cannot bring into reach are skipped unseen: a few tests per link instead of N.
        double slack = std::sqrt(gap2) - reach;
        while (j < m.n && slack > m.length[j + 1]) slack -= m.length[++j];
        s.clearance_m = std::min(s.clearance_m, slack);
        continue;
      }
      ++s.narrow_phase_pairs;
      Vec3 pi, pj;
      const double d = m.distance(data, i, j, pi, pj);
      s.clearance_m = std::min(s.clearance_m, std::max(0.0, d));
      if (!(d < 0.0)) continue;
      // Witness points: p_i = a_i + r n, p_j = a_j - r n on the axis points a_i, a_j, so
      // p_j - p_i = d n.
      Vec3 n = (pj - pi) / d;
      if (!(std::abs(d) > 1e-12) || !(n.squaredNorm() > 0.5)) {
        n = m.centre[static_cast<size_t>(j)] - ci;
        if (!(n.norm() > 0)) continue;
      }
      n.normalize();
      const double delta = -d;
      const Vec3 x = 0.5 * (pi + pj);
      const double delta_dot = -(point_velocity(j, x) - point_velocity(i, x)).dot(n);
      const double f = m.params.stiffness_N_m * delta + m.params.damping_Ns_m * delta_dot;
      if (delta > s.max_overlap_m) {
        s.max_overlap_m = delta;
        s.max_overlap_link_i = i;
        s.max_overlap_link_j = j;
      }
      if (!(f > 0.0)) continue;
      apply(j, x, f * n);
      apply(i, x, -f * n);
      if (data.linearise_ext) {
        // Each link as if the other stood still (the pair's coupling term is left out).
        for (int b : {i, j}) {
          const Mat3& R = data.world_R[b];
          const Vec3 x_local = R.transpose() * (x - data.world_p[b]);
          const Vec3 n_local = R.transpose() * n;
          data.ext_linearised[b] = 1;
          add_rank_one_point_matrix(data.K_ext[b], x_local, n_local, m.params.stiffness_N_m);
          add_rank_one_point_matrix(data.D_ext[b], x_local, n_local, m.params.damping_Ns_m);
        }
      }
      ++s.active_pairs;
      s.total_force_N += f;
    }
  }
  (void)model;
}

}  // namespace endoproto::sim
