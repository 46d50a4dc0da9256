// Small operations on open polylines of points (LPS, mm) used while building a centreline.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace endoproto {

using Polyline = std::vector<Eigen::Vector3d>;

double polyline_length(const Polyline& p);

// Cumulative arc length at each vertex (0 at the first).
std::vector<double> polyline_arcs(const Polyline& p);

// Point at arc length s (clamped to [0, length]), linear between vertices.
Eigen::Vector3d point_at_arc(const Polyline& p, const std::vector<double>& arcs, double s);

// Resamples at uniform spacing length / n with n = max(1, round(length / step_mm)), so both ends
// are kept and no segment is longer than 1.5 steps. A polyline of zero length comes back as its
// first point repeated twice.
Polyline resample_uniform(const Polyline& p, double step_mm);

// Moving average over +-half_window vertices, the window shrunk symmetrically near the ends so
// the end points stay fixed and the smoothing pulls no point along the polyline.
Polyline smooth_moving_average(const Polyline& p, int half_window);

// Unit tangents by central differences over +-baseline vertices (one-sided at the ends);
// a zero-length neighbourhood gives the previous tangent (or +x when there is none).
std::vector<Eigen::Vector3d> polyline_tangents(const Polyline& p, int baseline = 1);

// Closest point of the polyline to q: returns the segment index (vertex a = index, b = index + 1)
// and the parameter t in [0, 1] along it. A one-point polyline gives index 0, t 0.
struct PolylineProjection {
  int segment = 0;
  double t = 0.0;
  double distance_mm = 0.0;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
};
PolylineProjection project_on_polyline(const Polyline& p, const Eigen::Vector3d& q);

// Cubic Hermite curve from a (unit tangent ta) to b (tb), a excluded, b included, appended to
// `out` at about `step` spacing; tangents scaled by the chord, so a straight configuration gives
// a straight line.
void append_hermite(Polyline& out, const Eigen::Vector3d& a, const Eigen::Vector3d& ta, const Eigen::Vector3d& b,
                    const Eigen::Vector3d& tb, double step);

// Unit direction of a polyline at vertex i looking towards increasing (dir > 0) or decreasing
// index, over up to `span` vertices; zero when those vertices coincide.
Eigen::Vector3d direction_at(const Polyline& l, int i, int dir, int span);

// Unit vector perpendicular to t (t need not be unit).
Eigen::Vector3d any_perpendicular(const Eigen::Vector3d& t);

}  // namespace endoproto
