// The generalised winding number of a triangle soup (Jacobson, Kavan and Sorkine-Hornung 2013):
// w(q) = sum over faces of the solid angle they subtend at q, over 4 pi. It is 1 inside and 0
// outside a closed mesh oriented counter-clockwise from outside, and degrades gracefully where
// the mesh has holes, open ends or self-intersections: a point is inside where w > 1/2.
//
// Evaluated hierarchically (Barill, Dickson, Schmidt, Levin and Jacobson 2018): a bounding-volume
// tree over the faces, where a node farther than `beta` times its radius from q contributes its
// far-field expansion (the dipole of its area-weighted normal sum at its area-weighted centroid,
// and the first moment of its area vectors about it; not the second-order terms of the paper),
// and nearer nodes are opened down to exact solid angles (van Oosterom and Strackee 1983). With
// beta = 2 the error measured against the exact sum is at most 0.07 (a sphere of 5120 faces,
// tests), falling as 1 / beta^2: far below the 1/2 that decides a side.
// Positions in LPS mm (any frame works: w is invariant under rigid motion).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "formats/mesh.hpp"

namespace endoproto {

class WindingNumber {
 public:
  explicit WindingNumber(const SurfaceMesh& mesh, double beta = 2.0);

  // w at q; thread-safe. Exact (to rounding) with beta = infinity.
  double at(const Eigen::Vector3d& q) const;

 private:
  struct Node {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // area-weighted centroid of its faces
    Eigen::Vector3d area_normal = Eigen::Vector3d::Zero();  // sum of the faces' area vectors
    Eigen::Matrix3d moment = Eigen::Matrix3d::Zero();       // sum of (centroid - centre) area^T
    double radius = 0.0;                                // centre to its farthest vertex
    std::int32_t first = 0, count = 0;                  // faces order_[first, first + count)
    std::int32_t left = -1, right = -1;                 // children; -1 for a leaf
  };
  std::int32_t build(std::int32_t first, std::int32_t count, std::vector<Eigen::Vector3d>& centroid);

  std::vector<Eigen::Vector3d> a_, b_, c_;  // corners per face, relative to origin_
  std::vector<std::int32_t> order_;
  std::vector<Node> nodes_;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double beta2_ = 4.0;
};

// Exact solid angle over 4 pi of triangle (a, b, c) seen from the origin: positive when the
// origin lies on the side its counter-clockwise normal points away from.
double triangle_winding(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace endoproto
