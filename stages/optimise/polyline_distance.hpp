// Exact Euclidean distance from points to a polyline (LPS, mm), fast enough for the level-1
// objective's millions of queries per run.
//
// Near the polyline (within `band_mm`), a uniform grid of cells of `cell_mm` holds, for each
// cell, the segments that can be nearest to some point of the cell: those whose distance to the
// cell centre c is at most d(c) + cell diagonal, d(c) the polyline's distance at c (a point p of
// the cell is within half a diagonal of c, so its nearest segment is at most d(c) + diagonal
// from c). A query is then a minimum over that short list. Grids of 4 and 16 times the cell
// cover 4 and 16 times the band the same way. Farther points go to a kd-tree (PCL) over points resampled every
// cell_mm along the polyline: with d0 the nearest sample's distance, the nearest segment owns a
// sample within d0 + cell_mm / 2 of the query (any polyline point is within cell_mm / 2 of a
// sample of its own segment), and the segments of the samples in that radius are checked
// exactly. Every path returns the exact distance to within rounding.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

namespace endoproto {

class PolylineDistance {
 public:
  // points: at least 1; coincident consecutive points are allowed. cell_mm > 0, band_mm >= 0.
  // The grid's cell count is capped (the cell grows for very large polylines).
  explicit PolylineDistance(const std::vector<Eigen::Vector3d>& points_mm, double cell_mm = 0.5,
                            double band_mm = 2.0);
  ~PolylineDistance();
  PolylineDistance(PolylineDistance&&) noexcept;
  PolylineDistance& operator=(PolylineDistance&&) noexcept;

  // Distance (mm) from p to the nearest point of the polyline. Thread-safe.
  double distance(const Eigen::Vector3d& p_mm) const;

  // Brute force over every segment: the reference the tests compare with.
  double distance_brute_force(const Eigen::Vector3d& p_mm) const;

  double cell_mm() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace endoproto
