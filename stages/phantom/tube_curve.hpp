// TubeCurve: an analytic duct axis c(s) with a radius r(s), both functions of arc length s (mm).
// Positions are LPS, mm. The curve is a chain of pieces, each parametrised by arc length so that
// |c'(s)| = 1 exactly: straight lines, circular arcs and circular helices (an arc is a helix
// with zero rise). Consecutive pieces meet with a common point and tangent (C1; the curvature
// jumps where a line meets an arc). The radius varies linearly in s from radius_start_mm at s = 0
// to radius_end_mm at s = length (equal values give a constant-radius tube).
//
// The tube is the union of the balls B(c(s), r(s)) for s in [0, length]: a constant-radius tube is
// a canal surface, a linear radius on a straight axis gives a cone, and a free end is closed by a
// spherical cap.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace endoproto {

struct CurvePiece {
  enum class Kind { Line, Helix };
  Kind kind = Kind::Line;
  // Line:  c(u) = origin + u * e1.
  // Helix: c(u) = origin + R cos(phase + w u) e1 + R sin(phase + w u) e2 + b w u e3, with
  //        w = 1 / sqrt(R^2 + b^2); origin lies on the axis e3, b = pitch / (2 pi).
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX();
  Eigen::Vector3d e2 = Eigen::Vector3d::UnitY();
  Eigen::Vector3d e3 = Eigen::Vector3d::UnitZ();
  double helix_radius_mm = 0.0;  // R
  double rise_mm = 0.0;          // b (mm per radian of turn)
  double phase_rad = 0.0;
  double length_mm = 0.0;        // u runs over [0, length_mm]
};

// Position, unit tangent and second derivative c''(s) (curvature vector, 1/mm) at one s.
struct CurveFrame {
  Eigen::Vector3d position_mm;
  Eigen::Vector3d tangent;
  Eigen::Vector3d curvature;
};

class TubeCurve {
 public:
  // Starts a curve at `start_mm` heading along `direction` (normalised here).
  TubeCurve(const Eigen::Vector3d& start_mm, const Eigen::Vector3d& direction);
  // Starts a curve with a given first piece (e.g. a helix placed explicitly).
  explicit TubeCurve(const CurvePiece& first);

  // Appends pieces that continue from the current end with the current tangent.
  void append_line(double length_mm);
  // Circular arc of curvature radius `bend_radius_mm` turning by `angle_rad` towards
  // `bend_towards` (any vector not parallel to the current tangent; its normal part is used).
  void append_arc(double bend_radius_mm, double angle_rad, const Eigen::Vector3d& bend_towards);
  // Appends an explicitly placed piece; its start must continue the curve (point and tangent
  // within 1e-6), else std::invalid_argument.
  void append_piece(const CurvePiece& piece);

  void set_radius(double start_mm, double end_mm) { radius_start_mm_ = start_mm; radius_end_mm_ = end_mm; }

  double length_mm() const { return start_s_.back(); }
  double radius_mm(double s) const;
  double radius_slope() const;  // dr/ds, dimensionless
  double max_radius_mm() const;
  double min_radius_mm() const;
  // Smallest curvature radius over all pieces (infinity for a straight curve).
  double min_bend_radius_mm() const;

  // s is clamped to [0, length].
  CurveFrame frame(double s) const;
  Eigen::Vector3d position(double s) const { return frame(s).position_mm; }
  Eigen::Vector3d tangent(double s) const { return frame(s).tangent; }
  Eigen::Vector3d end_position() const { return position(length_mm()); }
  Eigen::Vector3d end_tangent() const { return tangent(length_mm()); }

  const std::vector<CurvePiece>& pieces() const { return pieces_; }
  // Arc length at which piece p starts; piece_start_mm(pieces().size()) == length_mm().
  double piece_start_mm(std::size_t p) const { return start_s_[p]; }

 private:
  std::vector<CurvePiece> pieces_;
  std::vector<double> start_s_{0.0};
  Eigen::Vector3d start_mm_;
  Eigen::Vector3d start_direction_;
  double radius_start_mm_ = 1.0;
  double radius_end_mm_ = 1.0;
};

// Frame of one piece at local arc length u in [0, length_mm].
CurveFrame piece_frame(const CurvePiece& piece, double u);

}  // namespace endoproto
