// ChainModel: the constant part of an articulated endoscope simulation (MuJoCo's mjModel role).
//
// Bodies: 0 is the insertion carriage, sliding along the base frame's z axis (the duct entry
// tangent) through the prismatic joint 0; bodies 1..N are the links. Link i's frame has its
// origin on joint i (its proximal end) and its z axis along the link, which spans z in [0, L_i].
// Joint i >= 1 is a pin joint at the distal end of body i-1 (z = L_{i-1}; the carriage has
// length 0) rotating about the parent's x or y axis: the paper's 90-degree alternation.
// SI units inside the solver: m, kg, s, N, rad.
#pragma once

#include <vector>

#include "stages/simulate/spatial.hpp"

namespace endoproto::sim {

enum class JointAxis { X, Y };

struct ChainModel {
  int n_links = 0;                    // N; bodies and joints number N + 1
  std::vector<double> length_m;       // N + 1: body lengths (0 for the carriage)
  std::vector<double> mass_kg;        // N + 1
  std::vector<Vec3> com_m;            // N + 1: centre of mass in the body frame
  std::vector<Mat3> inertia_com;      // N + 1: rotational inertia about the COM, body frame (kg m^2)
  std::vector<Mat6> spatial_inertia;  // N + 1: derived from the three above
  std::vector<JointAxis> axis;        // N + 1: axis[0] unused (prismatic along z)
  double link_radius_m = 0.0;         // outer radius of every link
  Mat3 base_rotation = Mat3::Identity();  // world_from_base: base z = entry tangent
  Vec3 base_position_m = Vec3::Zero();    // world position of the base origin
  Vec3 gravity_world = Vec3::Zero();      // m/s^2, world frame

  int dofs() const { return n_links + 1; }
};

// Mass and inertia of a solid (or hollow when inner_radius_m > 0) cylinder of the given length
// along z with its base at z = 0: m = rho pi (r^2 - r_i^2) L, Izz = m (r^2 + r_i^2) / 2,
// Ixx = Iyy = m (3 (r^2 + r_i^2) + L^2) / 12 about the centre.
void cylinder_body(double length_m, double radius_m, double inner_radius_m, double density_kg_m3,
                   double& mass_kg, Vec3& com_m, Mat3& inertia_com);

// A chain of cylinders with alternating axes (joint 1 about x, joint 2 about y, ...), a carriage
// of mass `carriage_mass_kg` (its inertia is irrelevant: it only translates).
ChainModel make_cylinder_chain(const std::vector<double>& lengths_m, double radius_m,
                               double inner_radius_m, double density_kg_m3,
                               double carriage_mass_kg);

// Recomputes spatial_inertia from mass, COM and inertia (after editing those).
void refresh_spatial_inertia(ChainModel& model);

}  // namespace endoproto::sim
