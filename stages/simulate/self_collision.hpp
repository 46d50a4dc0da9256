// Link-versus-link collision: the chain cannot pass through itself.
//
// Each link b is a capsule around its axis segment, from its joint (z = 0) to its distal end
// (z = L_b), of the link radius r: the cylinder of the link with rounded ends. The signed distance
// between two capsules (negative when they overlap) and its witness points come from FCL
// (fcl::distance on fcl::Capsule, which FCL solves exactly from the closest points of the two
// axis segments, so it holds for overlapping capsules too; see DEPENDENCIES.md for why FCL is
// not used against the duct's mesh). Pairs checked: links i < j with j - i >= 2 (neighbours
// share a joint and touch by construction) whose capsules are apart in the straight chain
// (links shorter than their diameter would always touch their second neighbour), and only
// when their bounding spheres (centre at L/2, radius L/2 + r) meet; after a pair (i, j) whose
// spheres are apart by a slack s, the links j + 1, ... that lie within s of link j along the
// chain cannot meet link i's sphere either and are skipped untested.
// An overlap delta = -distance > 0 gives the penalty law of the wall, linear:
//   f = max(0, k delta + c delta_dot),   delta_dot the approach speed along n,
// with n the unit vector from link i's closest axis point to link j's; link j is pushed along
// +n and link i along -n, both at the mid-point of the witness points, so the pair's forces
// carry no net force or moment (momentum is conserved).
#pragma once

#include <limits>
#include <memory>
#include <vector>

#include "stages/simulate/chain_data.hpp"
#include "stages/simulate/model_from_design.hpp"

namespace endoproto::sim {

struct SelfCollisionSummary {
  int active_pairs = 0;
  double total_force_N = 0.0;
  double max_overlap_m = 0.0;  // deepest overlap (0 when none)
  int max_overlap_link_i = -1, max_overlap_link_j = -1;
  long narrow_phase_pairs = 0;  // pairs passed to FCL by the last call
  // A lower bound (m) on the gap between the capsules of any pair checked, from the bounding
  // spheres' slack and the narrow phase's distances (0 when a pair overlaps); infinity without
  // pairs.
  double clearance_m = std::numeric_limits<double>::infinity();
};

class SelfCollision {
 public:
  SelfCollision(const ChainModel& model, const SelfCollisionParams& params);
  ~SelfCollision();
  SelfCollision(SelfCollision&&) noexcept;
  SelfCollision& operator=(SelfCollision&&) noexcept;

  // Adds the pair forces to data.f_ext (body frames) and fills `summary`. Needs
  // forward_kinematics for world poses and body velocities. Allocates nothing.
  void accumulate(const ChainModel& model, ChainData& data, SelfCollisionSummary& summary) const;

  // Signed distance (m) between the capsules of links i and j at the poses in `data`, with the
  // witness points on each capsule's surface (world, m) when the pointers are given.
  double distance(const ChainData& data, int i, int j, Vec3* point_i = nullptr,
                  Vec3* point_j = nullptr) const;

  // Whether the pair (i, j) is checked at all.
  bool checks_pair(int i, int j) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace endoproto::sim
