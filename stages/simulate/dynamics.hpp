// Rigid-body dynamics of the chain in reduced coordinates q = (s, theta_1 .. theta_N):
// s the carriage insertion (m), theta_i the pin joint angles (rad).
//
//   forward_kinematics  joint transforms, world poses, body velocities (Featherstone 4.x)
//   aba                 forward dynamics in O(N), articulated-body algorithm (Table 7.1)
//   rnea                inverse dynamics, recursive Newton-Euler (Table 5.1)
//   crba                joint-space mass matrix, composite-rigid-body algorithm (Table 6.2)
//
// All take external forces from data.f_ext (body frames) and gravity from the model, and
// allocate nothing. Checked against each other in tests: aba(q, qd, tau) = M^-1 (tau - c),
// rnea(aba(tau)) = tau.
#pragma once

#include <Eigen/Core>

#include "stages/simulate/chain_data.hpp"

namespace endoproto::sim {

// Fills X_parent, world_R, world_p, v and c from q and qd.
void forward_kinematics(const ChainModel& model, ChainData& data, const Eigen::VectorXd& q,
                        const Eigen::VectorXd& qd);

// Forward dynamics: data.qdd from tau (tau[0] = carriage force, N). With `prescribed_insertion`,
// joint 0's acceleration is `insertion_qdd` instead (kinematically driven insertion) and
// data.tau[0] receives the force the drive must apply. Calls forward_kinematics itself.
// `armature` (N + 1 values, kg m^2 or kg, or null) adds a diagonal term to the joint-space mass
// matrix, solving (M + diag(armature)) qdd = tau - c: with armature = h * damping it gives the
// linearly implicit treatment of joint damping over a step h (Featherstone's ABA with rotor
// inertia: D_i = S_i^T IA_i S_i + armature_i).
void aba(const ChainModel& model, ChainData& data, const Eigen::VectorXd& q,
         const Eigen::VectorXd& qd, const Eigen::VectorXd& tau, bool prescribed_insertion = false,
         double insertion_qdd = 0.0, const double* armature = nullptr);

// Inverse dynamics: data.tau from q, qd, qdd. Calls forward_kinematics itself.
void rnea(const ChainModel& model, ChainData& data, const Eigen::VectorXd& q,
          const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd);

// Mass matrix into data.M (needs X_parent: call forward_kinematics first).
void crba(const ChainModel& model, ChainData& data);

// Kinetic energy 1/2 qd^T M qd computed from body velocities (needs forward_kinematics), and the
// gravitational potential energy of all bodies (J).
double kinetic_energy(const ChainModel& model, const ChainData& data);
double potential_energy(const ChainModel& model, const ChainData& data);

}  // namespace endoproto::sim
