#include "stages/devoxelise/winding_number.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace endoproto {

double triangle_winding(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const double la = a.norm(), lb = b.norm(), lc = c.norm();
  const double det = a.dot(b.cross(c));
  const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
  return std::atan2(det, den) / (2.0 * std::numbers::pi);
}

WindingNumber::WindingNumber(const SurfaceMesh& mesh, double beta) : beta2_(beta * beta) {
  const std::size_t nf = mesh.faces.size();
  if (!mesh.vertices.empty()) {
    Eigen::Vector3d lo = mesh.vertices[0], hi = lo;
    for (const auto& v : mesh.vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    origin_ = 0.5 * (lo + hi);
  }
  a_.resize(nf);
  b_.resize(nf);
  c_.resize(nf);
  std::vector<Eigen::Vector3d> centroid(nf);
  order_.resize(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    a_[f] = mesh.vertices[static_cast<std::size_t>(mesh.faces[f][0])] - origin_;
    b_[f] = mesh.vertices[static_cast<std::size_t>(mesh.faces[f][1])] - origin_;
    c_[f] = mesh.vertices[static_cast<std::size_t>(mesh.faces[f][2])] - origin_;
    centroid[f] = (a_[f] + b_[f] + c_[f]) / 3.0;
    order_[f] = static_cast<std::int32_t>(f);
  }
  nodes_.reserve(2 * nf / 4 + 2);
  if (nf > 0) build(0, static_cast<std::int32_t>(nf), centroid);
}

std::int32_t WindingNumber::build(std::int32_t first, std::int32_t count, std::vector<Eigen::Vector3d>& centroid) {
  const auto id = static_cast<std::int32_t>(nodes_.size());
  nodes_.emplace_back();
  Node n;
  n.first = first;
  n.count = count;
  double area = 0.0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (std::int32_t i = first; i < first + count; ++i) {
    const auto f = static_cast<std::size_t>(order_[static_cast<std::size_t>(i)]);
    const Eigen::Vector3d an = 0.5 * (b_[f] - a_[f]).cross(c_[f] - a_[f]);
    const double s = an.norm();
    n.area_normal += an;
    n.centre += s * centroid[f];
    area += s;
    lo = lo.cwiseMin(centroid[f]);
    hi = hi.cwiseMax(centroid[f]);
  }
  n.centre = area > 0.0 ? Eigen::Vector3d(n.centre / area) : Eigen::Vector3d(0.5 * (lo + hi));
  for (std::int32_t i = first; i < first + count; ++i) {
    const auto f = static_cast<std::size_t>(order_[static_cast<std::size_t>(i)]);
    const Eigen::Vector3d an = 0.5 * (b_[f] - a_[f]).cross(c_[f] - a_[f]);
    n.moment += (centroid[f] - n.centre) * an.transpose();
    n.radius = std::max({n.radius, (a_[f] - n.centre).norm(), (b_[f] - n.centre).norm(), (c_[f] - n.centre).norm()});
  }
  constexpr std::int32_t kLeaf = 8;
  if (count > kLeaf) {
    int axis = 0;
    (hi - lo).maxCoeff(&axis);
    const std::int32_t mid = first + count / 2;
    std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + first + count,
                     [&](std::int32_t x, std::int32_t y) {
                       return centroid[static_cast<std::size_t>(x)][axis] < centroid[static_cast<std::size_t>(y)][axis];
                     });
    n.left = build(first, mid - first, centroid);
    n.right = build(mid, first + count - mid, centroid);
  }
  nodes_[static_cast<std::size_t>(id)] = n;
  return id;
}

double WindingNumber::at(const Eigen::Vector3d& q_world) const {
  if (nodes_.empty()) return 0.0;
  const Eigen::Vector3d q = q_world - origin_;
  double w = 0.0;
  std::int32_t stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& n = nodes_[static_cast<std::size_t>(stack[--top])];
    const Eigen::Vector3d d = n.centre - q;
    const double d2 = d.squaredNorm();
    if (d2 > beta2_ * n.radius * n.radius) {
      // The solid angle of a small patch of area vector N at offset d from q is N.g(d), with
      // g(d) = d / |d|^3; to second order about the node's centre, sum N.g(d) + tr(Dg(d) C)
      // with Dg(d) = I / |d|^3 - 3 d d^T / |d|^5 and C the moment of the area vectors.
      const double inv = 1.0 / std::sqrt(d2), inv3 = inv * inv * inv;
      const double first_order = n.area_normal.dot(d) * inv3;
      const double second_order = n.moment.trace() * inv3 - 3.0 * d.dot(n.moment * d) * inv3 * inv * inv;
      w += (first_order + second_order) / (4.0 * std::numbers::pi);
    } else if (n.left < 0) {
      for (std::int32_t i = n.first; i < n.first + n.count; ++i) {
        const auto f = static_cast<std::size_t>(order_[static_cast<std::size_t>(i)]);
        w += triangle_winding(a_[f] - q, b_[f] - q, c_[f] - q);
      }
    } else {
      stack[top++] = n.left;
      stack[top++] = n.right;
    }
  }
  return w;
}

}  // namespace endoproto
