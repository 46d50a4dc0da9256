// ChainTrajectory: the time series a simulation of an articulated endoscope writes (the joint
// angle responses of the paper's Figure 4, the insertion, the contact load on every link).
// (Named ChainTrajectory: Trajectory is the optimiser's centreline path.)
//
// Per sample: time (s), insertion of the base along the duct entry tangent (mm), every joint
// angle (degrees, joint j between link j-1 and link j, j = 1..N) and the total normal contact
// force on every link (N). Frames: joint angles are relative (link-local); no world frame.
#pragma once

#include <string_view>
#include <vector>

namespace endoproto {

struct ChainTrajectory {
  int links = 0;                         // N
  std::vector<double> time_s;            // samples, non-decreasing
  std::vector<double> insertion_mm;      // samples
  std::vector<double> joint_angle_deg;   // samples x N, sample-major
  std::vector<double> contact_force_N;   // samples x N, sample-major, >= 0
  // A moving duct (empty when it stands still): per sample, the duct's rigid displacement from
  // the imaged one (LPS mm, samples x 3) and the scale s of its lumen's radius, R (1 + s), so
  // that a renderer can place the wall as it was.
  std::vector<double> wall_offset_mm;
  std::vector<double> wall_radius_scale;
  bool moving_wall() const { return !wall_offset_mm.empty() || !wall_radius_scale.empty(); }

  std::size_t samples() const { return time_s.size(); }
  double angle_deg(std::size_t sample, int joint) const {  // joint 1..N
    return joint_angle_deg[sample * static_cast<std::size_t>(links) + static_cast<std::size_t>(joint - 1)];
  }
  double force_N(std::size_t sample, int link) const {  // link 1..N
    return contact_force_N[sample * static_cast<std::size_t>(links) + static_cast<std::size_t>(link - 1)];
  }
  // Appends one sample; `angles_deg` and `forces_N` hold N values each.
  void append(double t_s, double insertion, const double* angles_deg, const double* forces_N);
  // The wall of the sample last appended: 3 offsets (mm) and the radius scale.
  void append_wall(const double* offset_mm, double radius_scale);
};

// Throws FormatError(where, field, ...) on N < 1, arrays of the wrong size, non-finite values,
// decreasing times or negative forces; field names the array and sample ("time_s[12]").
void validate_trajectory(const ChainTrajectory& t, std::string_view where);

}  // namespace endoproto
