// Analytic trajectories (LPS, mm) for tests and benchmarks: curves with known geometry, each
// with a straight lead from the source so that the chain enters along the source tangent, as a
// catheter does. Points about every 0.5 mm; the target is the last point.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "stages/optimise/trajectory.hpp"

namespace endoproto {

// Points every ~step mm from a to b, both included.
std::vector<Eigen::Vector3d> straight_points(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double step = 0.5);

// A straight line of the given length from (10, -20, 30) along (0.6, 0, 0.8).
Trajectory straight_trajectory(double length_mm, double step_mm = 0.5);

// Helix of radius R about z with pitch P (mm per turn), `turns` turns, after a straight lead of
// `lead` mm along its starting tangent. Curvature radius (R^2 + (P / 2 pi)^2) / R.
Trajectory helix_trajectory(double R_mm, double pitch_mm, double turns, double lead_mm);

// A 3D S-curve: a lead along +z, a quarter circle of radius R turning towards +x (x-z plane),
// a quarter circle of radius R turning towards +y (x-y plane), a lead along +y.
Trajectory s_curve_trajectory(double R_mm, double lead_mm);

}  // namespace endoproto
