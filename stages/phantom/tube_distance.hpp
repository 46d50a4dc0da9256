// TubeDistanceField: signed distance (mm, LPS) to the wall of a union of tubes, negative inside.
//
//   d(x) = min over tubes of  min over s in [0, L] of ( |x - c(s)| - r(s) )
//
// i.e. the distance to the union of the balls B(c(s), r(s)) (see tube_curve.hpp). Outside the
// union this is the exact Euclidean distance to its surface, for any radius profile: for a cone
// (linear radius on a line) it is (rho cos(beta) - r(z)), not the naive (rho - r(z)). Inside a
// single tube whose bend radius exceeds its radius it is exactly minus the depth; inside the
// overlap of two tubes (a bifurcation) it is minus the larger of the two depths, which is never
// deeper than the true depth of the union. The zero level set is the union's wall everywhere.
//
// Method: each curve is cut into a polyline of `polyline_step_mm`; the segments are registered,
// grown by their radius plus `band_mm`, in a uniform bucket grid over the query box. A query
// scans its bucket's segments for the best candidate per tube, then minimises |x - c(s)| - r(s)
// on the analytic curve by safeguarded Newton iteration around that candidate. Points farther
// than band_mm from every wall are reported as +infinity without further work.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <vector>

#include "stages/phantom/tube_curve.hpp"

namespace endoproto {

struct TubeNearest {
  double distance_mm = std::numeric_limits<double>::infinity();  // signed, negative inside
  int tube = -1;                                                  // index of the nearest tube
  double s_mm = 0.0;                                              // minimiser on that tube
};

class TubeDistanceField {
 public:
  static constexpr int kMaxTubes = 16;

  // `box_lo_mm`/`box_hi_mm`: LPS bounds of the region that will be queried (queries outside it
  // are answered too, by the same bucket clamped to the box, but may miss far tubes).
  // `band_mm` >= 0: the distance beyond which the exact value is not needed.
  TubeDistanceField(std::vector<TubeCurve> tubes, const Eigen::Vector3d& box_lo_mm,
                    const Eigen::Vector3d& box_hi_mm, double band_mm, double polyline_step_mm = 0.1);

  // Exact signed distance when it is <= band_mm; +infinity otherwise.
  double signed_distance(const Eigen::Vector3d& x_mm) const { return nearest(x_mm).distance_mm; }
  TubeNearest nearest(const Eigen::Vector3d& x_mm) const;

  // True when no wall can be within band_mm of x: the cheap test done before any distance work.
  bool surely_far(const Eigen::Vector3d& x_mm) const;

  // The same minimisation on one tube without the bucket grid: a scan of every polyline segment
  // (slow; the reference for tests and for queries far outside the box).
  TubeNearest nearest_brute_force(const Eigen::Vector3d& x_mm) const;

  const std::vector<TubeCurve>& tubes() const { return tubes_; }
  double band_mm() const { return band_mm_; }

 private:
  struct Run { std::int32_t tube, first, last; };  // segments [first, last] of one tube
  struct Polyline { std::vector<double> s; std::vector<Eigen::Vector3d> p; };

  struct Candidates;  // best polyline value and its s, per tube

  std::int64_t cell_of(const Eigen::Vector3d& x) const;
  void consider_segment(int tube, int seg, const Eigen::Vector3d& x, Candidates& c) const;
  TubeNearest refine(const Eigen::Vector3d& x, const Candidates& c) const;
  double minimise_on_tube(int tube, const Eigen::Vector3d& x, double s0, double& s_out) const;

  std::vector<TubeCurve> tubes_;
  std::vector<Polyline> polylines_;
  std::vector<double> bracket_mm_;  // per tube: half-width of the Newton bracket around s0
  double band_mm_;
  double step_mm_;
  Eigen::Vector3d lo_;
  double cell_mm_;
  std::int64_t dims_[3];
  std::vector<std::int64_t> cell_begin_;  // CSR offsets into runs_
  std::vector<Run> runs_;
};

}  // namespace endoproto
