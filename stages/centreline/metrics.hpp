// Comparing a centreline with a reference (both in the same frame; LPS mm in endoproto), with the
// measures of the coronary centreline evaluation framework of Schaap et al. 2009 (Medical Image
// Analysis 13(5):701-714) plus radius, length and topology:
//   - distance from each point of one curve to the other's polyline (exact point-to-segment),
//     mean / max / rms, in both directions;
//   - overlap OV = (TPM + TPR) / (points of ours + points of the reference), where a point is a hit
//     when it lies within the reference's radius (at the nearest reference point) of the other
//     curve;
//   - radius error: |r - r_ref| / r_ref at our points against the nearest reference point;
//   - length error: for every End of the reference, the path length from its source, against
//     that of our nearest End;
//   - branch and bifurcation counts.
// Both curves are resampled at `sample_step_mm` first, so point counts do not depend on how
// densely either file was written.
#pragma once

#include <cstddef>
#include <vector>

#include "formats/centreline.hpp"

namespace endoproto {

struct CentrelineMetricsOptions {
  double sample_step_mm = 0.1;
  // Points within this many radii (the reference's radius at the node) of a reference node
  // (source, bifurcation, end) are left out of the "core" statistics: there the medial axis and
  // a generating curve legitimately differ. 0 keeps every point.
  double node_exclusion_radii = 1.0;
  // Our points whose nearest reference point is a reference Source or End beyond which they lie
  // are left out of every statistic: compares over the reference's extent only (a reference that
  // stops short of the duct's end, as VMTK's does by one radius).
  bool clip_to_reference = false;
};

struct DistanceStats {
  std::size_t count = 0;
  double mean_mm = 0.0, max_mm = 0.0, rms_mm = 0.0;
};

struct EndLength {
  double reference_mm = 0.0;  // path length from the reference's source to this reference End
  double ours_mm = 0.0;       // same for our End nearest to it
  double end_gap_mm = 0.0;    // distance between the two End nodes
};

struct CentrelineMetrics {
  DistanceStats ours_to_reference, reference_to_ours;            // every (kept) point
  DistanceStats ours_to_reference_core, reference_to_ours_core;  // outside the node zones
  std::size_t hits_ours = 0, hits_reference = 0;
  std::size_t points_ours = 0, points_reference = 0;
  double overlap = 0.0;
  std::size_t radius_points = 0;  // core points of ours where the reference radius is > 0
  double radius_error_mean = 0.0, radius_error_max = 0.0;  // relative (0.05 = 5%)
  double radius_bias = 0.0;  // signed mean of (r - r_ref) / r_ref
  double length_ours_mm = 0.0, length_reference_mm = 0.0;  // sums over branches
  std::vector<EndLength> end_lengths;
  double length_error_mean_mm = 0.0, length_error_max_mm = 0.0;  // |ours - reference| over ends
  int branches_ours = 0, branches_reference = 0;
  int bifurcations_ours = 0, bifurcations_reference = 0;
  int ends_ours = 0, ends_reference = 0;
};

CentrelineMetrics compare_centrelines(const Centreline& ours, const Centreline& reference,
                                      const CentrelineMetricsOptions& options = {});

}  // namespace endoproto
