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

// Solves H x = r for H = sum_b J_b^T B_b J_b + diag(armature), the joint-space matrix of the
// body matrices B_b (symmetric positive definite 6x6, body frame; the spatial inertias give the
// mass matrix) with J_b body b's Jacobian, in O(N) by the articulated-body recursions at zero
// velocity and gravity (Featherstone 7.3 with B in place of the inertia). With
// `prescribed_insertion`, x[0] = x0 is imposed and the return value is the generalised force
// that row 0 then needs, (H x)_0 - r_0; otherwise 0. With `body_force` (N + 1 spatial forces,
// body frame, such as bias_forces' data.f), the right-hand side is r - force_scale * sum_b J_b^T
// f_b: the forces' generalised effect comes out of the same backward pass (no RNEA backward
// pass; `body_force` may be data.f). Needs X_parent (forward_kinematics); uses data.IA, pA, U,
// D, u and a as workspace; writes x (size N + 1). Allocates nothing.
double solve_joint_space(const ChainModel& model, ChainData& data, const std::vector<Mat6>& body_matrix,
                         const double* armature, const Eigen::VectorXd& r, bool prescribed_insertion,
                         double x0, Eigen::VectorXd& x, const std::vector<Vec6>* body_force = nullptr,
                         double force_scale = 1.0);

// RNEA's forward pass at qdd = 0 (needs forward_kinematics): data.f holds the force each body
// needs for its velocity-product and gravity accelerations, net of f_ext; their generalised sum
// is the bias C(q, qd) qd + g(q) - J^T f_ext that rnea(q, qd, 0) returns. Returns the kinetic
// energy (J), from the same products.
double bias_forces(const ChainModel& model, ChainData& data);

// Inverse dynamics: data.tau from q, qd, qdd. Calls forward_kinematics itself unless
// `kinematics_done` says data already holds it for this q and qd.
void rnea(const ChainModel& model, ChainData& data, const Eigen::VectorXd& q,
          const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd, bool kinematics_done = false);

// Mass matrix into data.M (needs X_parent: call forward_kinematics first).
void crba(const ChainModel& model, ChainData& data);
// The same recursion on any body matrices (N + 1, body frame): H = sum_b J_b^T B_b J_b, dense,
// O(N^2); H must have size (N + 1) x (N + 1). Uses data.Ic as workspace.
void joint_space_matrix(const ChainModel& model, ChainData& data, const std::vector<Mat6>& body_matrix,
                        Eigen::MatrixXd& H);

// Kinetic energy 1/2 qd^T M qd computed from body velocities (needs forward_kinematics), and the
// gravitational potential energy of all bodies (J).
double kinetic_energy(const ChainModel& model, const ChainData& data);
double potential_energy(const ChainModel& model, const ChainData& data);

}  // namespace endoproto::sim
