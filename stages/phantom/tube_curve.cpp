#include "stages/phantom/tube_curve.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace endoproto {

CurveFrame piece_frame(const CurvePiece& p, double u) {
  u = std::clamp(u, 0.0, p.length_mm);
  if (p.kind == CurvePiece::Kind::Line) return {p.origin + u * p.e1, p.e1, Eigen::Vector3d::Zero()};
  const double R = p.helix_radius_mm, b = p.rise_mm;
  const double w = 1.0 / std::sqrt(R * R + b * b);
  const double a = p.phase_rad + w * u;
  const double ca = std::cos(a), sa = std::sin(a);
  CurveFrame f;
  f.position_mm = p.origin + R * ca * p.e1 + R * sa * p.e2 + b * w * u * p.e3;
  f.tangent = R * w * (-sa * p.e1 + ca * p.e2) + b * w * p.e3;
  f.curvature = -R * w * w * (ca * p.e1 + sa * p.e2);
  return f;
}

TubeCurve::TubeCurve(const Eigen::Vector3d& start_mm, const Eigen::Vector3d& direction)
    : start_mm_(start_mm), start_direction_(direction.normalized()) {
  if (!start_direction_.allFinite()) throw std::invalid_argument("TubeCurve: direction is zero");
}

TubeCurve::TubeCurve(const CurvePiece& first) {
  const CurveFrame f = piece_frame(first, 0.0);
  start_mm_ = f.position_mm;
  start_direction_ = f.tangent;
  pieces_.push_back(first);
  start_s_.push_back(first.length_mm);
}

void TubeCurve::append_line(double length_mm) {
  if (!(length_mm > 0.0)) throw std::invalid_argument("TubeCurve: line length must be positive");
  CurvePiece p;
  p.kind = CurvePiece::Kind::Line;
  p.origin = pieces_.empty() ? start_mm_ : end_position();
  p.e1 = pieces_.empty() ? start_direction_ : end_tangent();
  p.e1.normalize();
  p.length_mm = length_mm;
  pieces_.push_back(p);
  start_s_.push_back(start_s_.back() + length_mm);
}

void TubeCurve::append_arc(double bend_radius_mm, double angle_rad, const Eigen::Vector3d& bend_towards) {
  if (!(bend_radius_mm > 0.0) || !(angle_rad > 0.0))
    throw std::invalid_argument("TubeCurve: arc radius and angle must be positive");
  const Eigen::Vector3d P = pieces_.empty() ? start_mm_ : end_position();
  const Eigen::Vector3d T = (pieces_.empty() ? start_direction_ : end_tangent()).normalized();
  Eigen::Vector3d N = bend_towards - bend_towards.dot(T) * T;
  if (N.norm() < 1e-9) throw std::invalid_argument("TubeCurve: bend direction is parallel to the tangent");
  N.normalize();
  // A helix with zero rise centred at P + R N, starting at phase 0 on -N with tangent T.
  CurvePiece p;
  p.kind = CurvePiece::Kind::Helix;
  p.origin = P + bend_radius_mm * N;
  p.e1 = -N;
  p.e2 = T;
  p.e3 = p.e1.cross(p.e2);
  p.helix_radius_mm = bend_radius_mm;
  p.rise_mm = 0.0;
  p.phase_rad = 0.0;
  p.length_mm = bend_radius_mm * angle_rad;
  pieces_.push_back(p);
  start_s_.push_back(start_s_.back() + p.length_mm);
}

void TubeCurve::append_piece(const CurvePiece& piece) {
  if (!(piece.length_mm > 0.0)) throw std::invalid_argument("TubeCurve: piece length must be positive");
  const CurveFrame f = piece_frame(piece, 0.0);
  const Eigen::Vector3d P = pieces_.empty() ? start_mm_ : end_position();
  const Eigen::Vector3d T = pieces_.empty() ? start_direction_ : end_tangent();
  if ((f.position_mm - P).norm() > 1e-6 || (f.tangent - T).norm() > 1e-6)
    throw std::invalid_argument("TubeCurve: piece does not continue the curve");
  pieces_.push_back(piece);
  start_s_.push_back(start_s_.back() + piece.length_mm);
}

double TubeCurve::radius_mm(double s) const {
  const double L = length_mm();
  if (L <= 0.0) return radius_start_mm_;
  s = std::clamp(s, 0.0, L);
  return radius_start_mm_ + (radius_end_mm_ - radius_start_mm_) * (s / L);
}

double TubeCurve::radius_slope() const {
  const double L = length_mm();
  return L > 0.0 ? (radius_end_mm_ - radius_start_mm_) / L : 0.0;
}

double TubeCurve::max_radius_mm() const { return std::max(radius_start_mm_, radius_end_mm_); }
double TubeCurve::min_radius_mm() const { return std::min(radius_start_mm_, radius_end_mm_); }

double TubeCurve::min_bend_radius_mm() const {
  double m = std::numeric_limits<double>::infinity();
  for (const CurvePiece& p : pieces_) {
    if (p.kind != CurvePiece::Kind::Helix) continue;
    const double R = p.helix_radius_mm, b = p.rise_mm;
    m = std::min(m, (R * R + b * b) / R);
  }
  return m;
}

CurveFrame TubeCurve::frame(double s) const {
  if (pieces_.empty()) return {start_mm_, start_direction_, Eigen::Vector3d::Zero()};
  s = std::clamp(s, 0.0, length_mm());
  // upper_bound over piece starts: the piece whose [start, end) holds s; the last one holds L.
  auto it = std::upper_bound(start_s_.begin() + 1, start_s_.end() - 1, s);
  const std::size_t p = static_cast<std::size_t>(it - (start_s_.begin() + 1));
  return piece_frame(pieces_[p], s - start_s_[p]);
}

}  // namespace endoproto
