#include "stages/simulate/dynamics.hpp"

#include <cmath>

namespace endoproto::sim {

// M -= a u u^T, by columns: Eigen's product expression here went out of line, and in place Ia
// needs no temporary. 3 to 4% of the step's time against the one-line form, measured.
static void subtract_scaled_outer(Mat6& M, const Vec6& u_in, double a) {
  const Vec6 u = u_in;  // a local copy: M cannot alias it
  double* m = M.data();
  for (int j = 0; j < 6; ++j) {
    const double uj = a * u[j];
    for (int i = 0; i < 6; ++i) m[6 * j + i] -= u[i] * uj;
  }
}

static Vec6 unit_axis(int k, double value) {
  Vec6 s = Vec6::Zero();
  s[k] = value;
  return s;
}

void forward_kinematics(const ChainModel& model, ChainData& data, const Eigen::VectorXd& q,
                        const Eigen::VectorXd& qd) {
  const int nb = model.dofs();
  for (int b = 0; b < nb; ++b) {
    Transform& X = data.X_parent[b];
    const Mat3& R_world_parent = b == 0 ? model.base_rotation : data.world_R[b - 1];
    const Vec3& p_world_parent = b == 0 ? model.base_position_m : data.world_p[b - 1];
    Mat3& R = data.world_R[b];
    if (b == 0) {
      X = Transform();
      X.r = Vec3(0, 0, q[0]);
      R = R_world_parent;
      data.world_p[b] = p_world_parent + q[0] * R_world_parent.col(2);
    } else {
      const double cq = std::cos(q[b]), sq = std::sin(q[b]);
      const double L = model.length_m[b - 1];
      const bool about_x = model.axis[b] == JointAxis::X;
      X = Transform::pin(about_x, cq, sq, L);
      // R_world_parent times the pin's rotation: two columns turn, one stays.
      const int turn_a = about_x ? 1 : 2, turn_b = about_x ? 2 : 0, fixed = about_x ? 0 : 1;
      R.col(fixed) = R_world_parent.col(fixed);
      R.col(turn_a) = cq * R_world_parent.col(turn_a) + sq * R_world_parent.col(turn_b);
      R.col(turn_b) = cq * R_world_parent.col(turn_b) - sq * R_world_parent.col(turn_a);
      data.world_p[b] = p_world_parent + L * R_world_parent.col(2);
    }

    const Vec6 vJ = unit_axis(joint_axis_index(model, b), qd[b]);
    if (b == 0) {
      data.v[b] = vJ;  // the base frame is fixed
      data.c[b].setZero();
    } else {
      data.v[b] = X.apply_motion(data.v[b - 1]) + vJ;
      data.c[b] = cross_motion(data.v[b], vJ);
    }
  }
}

// Gravity enters as a fictitious upward acceleration of the fixed base (Featherstone 5.3).
static Vec6 base_acceleration(const ChainModel& model) {
  Vec6 a0 = Vec6::Zero();
  a0.tail<3>() = -(model.base_rotation.transpose() * model.gravity_world);
  return a0;
}

void aba(const ChainModel& model, ChainData& data, const Eigen::VectorXd& q,
         const Eigen::VectorXd& qd, const Eigen::VectorXd& tau, bool prescribed_insertion,
         double insertion_qdd, const double* armature) {
  forward_kinematics(model, data, q, qd);
  const int nb = model.dofs();
  for (int b = 0; b < nb; ++b) {
    data.IA[b] = model.spatial_inertia[b];
    data.pA[b] = cross_force(data.v[b], model.spatial_inertia[b] * data.v[b]) - data.f_ext[b];
  }
  for (int b = nb - 1; b >= 0; --b) {
    const int k = joint_axis_index(model, b);
    data.U[b] = data.IA[b].col(k);
    data.D[b] = data.U[b][k] + (armature ? armature[b] : 0.0);
    data.u[b] = tau[b] - data.pA[b][k];
    if (b > 0) {
      // IA[b] becomes Ia in place: the forward pass reads IA of the carriage only.
      Mat6& Ia = data.IA[b];
      subtract_scaled_outer(Ia, data.U[b], 1.0 / data.D[b]);
      const Vec6 pa = data.pA[b] + Ia * data.c[b] + data.U[b] * (data.u[b] / data.D[b]);
      data.X_parent[b].add_inertia_to_parent(Ia, data.IA[b - 1]);
      data.pA[b - 1] += data.X_parent[b].inverse_force(pa);
    }
  }
  const Vec6 a_base = base_acceleration(model);
  for (int b = 0; b < nb; ++b) {
    const int k = joint_axis_index(model, b);
    const Vec6 a_parent = b == 0 ? a_base : data.a[b - 1];
    const Vec6 a_pre = data.X_parent[b].apply_motion(a_parent) + data.c[b];
    if (b == 0 && prescribed_insertion) {
      data.qdd[0] = insertion_qdd;
      data.a[0] = a_pre + unit_axis(k, insertion_qdd);
      // Force the drive supplies: S^T (IA a + pA) (Featherstone 9.2, hybrid dynamics).
      data.tau[0] = (data.IA[0] * data.a[0] + data.pA[0])[k];
      continue;
    }
    data.qdd[b] = (data.u[b] - data.U[b].dot(a_pre)) / data.D[b];
    data.a[b] = a_pre + unit_axis(k, data.qdd[b]);
  }
}

double solve_joint_space(const ChainModel& model, ChainData& data, const std::vector<Mat6>& B,
                         const double* armature, const Eigen::VectorXd& r, bool prescribed_insertion,
                         double x0, Eigen::VectorXd& x, const std::vector<Vec6>* body_force,
                         double force_scale) {
  const int nb = model.dofs();
  // Body forces enter as the articulated bias forces they are: the backward pass carries them
  // down the chain as RNEA's backward pass would, folded into the same recursion.
  for (int b = 0; b < nb; ++b) {
    data.IA[b] = B[b];
    if (body_force) data.pA[b].noalias() = force_scale * (*body_force)[b];
    else data.pA[b].setZero();
  }
  for (int b = nb - 1; b >= 0; --b) {
    const int k = joint_axis_index(model, b);
    data.U[b] = data.IA[b].col(k);
    data.D[b] = data.U[b][k] + (armature ? armature[b] : 0.0);
    data.u[b] = r[b] - data.pA[b][k];
    if (b > 0) {
      Mat6& Ia = data.IA[b];  // in place, as in aba
      subtract_scaled_outer(Ia, data.U[b], 1.0 / data.D[b]);
      const Vec6 pa = data.pA[b] + data.U[b] * (data.u[b] / data.D[b]);
      data.X_parent[b].add_inertia_to_parent(Ia, data.IA[b - 1]);
      data.pA[b - 1] += data.X_parent[b].inverse_force(pa);
    }
  }
  double reaction = 0.0;
  for (int b = 0; b < nb; ++b) {
    const int k = joint_axis_index(model, b);
    const Vec6 a_pre = b == 0 ? Vec6::Zero() : data.X_parent[b].apply_motion(data.a[b - 1]);
    if (b == 0 && prescribed_insertion) {
      x[0] = x0;
      data.a[0] = a_pre + unit_axis(k, x0);
      reaction = (data.IA[0] * data.a[0] + data.pA[0])[k] + (armature ? armature[0] * x0 : 0.0) - r[0];
      continue;
    }
    x[b] = (data.u[b] - data.U[b].dot(a_pre)) / data.D[b];
    data.a[b] = a_pre + unit_axis(k, x[b]);
  }
  return reaction;
}

// RNEA's forward pass: body accelerations (joint accelerations qdd, none when null) and the
// forces data.f each body needs, net of f_ext. Returns the kinetic energy, from the same I v.
static double body_forces(const ChainModel& model, ChainData& data, const Eigen::VectorXd* qdd) {
  const int nb = model.dofs();
  const Vec6 a_base = base_acceleration(model);
  double energy = 0.0;
  for (int b = 0; b < nb; ++b) {
    const Vec6 a_parent = b == 0 ? a_base : data.a[b - 1];
    data.a[b] = data.X_parent[b].apply_motion(a_parent) + data.c[b];
    if (qdd) data.a[b][joint_axis_index(model, b)] += (*qdd)[b];
    const Mat6& I = model.spatial_inertia[b];
    const Vec6 Iv = I * data.v[b];
    energy += 0.5 * data.v[b].dot(Iv);
    data.f[b] = I * data.a[b] + cross_force(data.v[b], Iv) - data.f_ext[b];
  }
  return energy;
}

double bias_forces(const ChainModel& model, ChainData& data) { return body_forces(model, data, nullptr); }

void rnea(const ChainModel& model, ChainData& data, const Eigen::VectorXd& q,
          const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd, bool kinematics_done) {
  if (!kinematics_done) forward_kinematics(model, data, q, qd);
  const int nb = model.dofs();
  body_forces(model, data, &qdd);
  for (int b = nb - 1; b >= 0; --b) {
    data.tau[b] = data.f[b][joint_axis_index(model, b)];
    if (b > 0) data.f[b - 1] += data.X_parent[b].inverse_force(data.f[b]);
  }
}

void joint_space_matrix(const ChainModel& model, ChainData& data, const std::vector<Mat6>& B,
                        Eigen::MatrixXd& H) {
  const int nb = model.dofs();
  for (int b = 0; b < nb; ++b) data.Ic[b] = B[b];
  for (int b = nb - 1; b > 0; --b) data.X_parent[b].add_inertia_to_parent(data.Ic[b], data.Ic[b - 1]);
  for (int i = 0; i < nb; ++i) {
    // F = Ic_i S_i, carried down the chain to every ancestor j: H(i, j) = S_j^T F.
    Vec6 F = data.Ic[i].col(joint_axis_index(model, i));
    H(i, i) = F[joint_axis_index(model, i)];
    for (int j = i; j > 0; --j) {
      F = data.X_parent[j].inverse_force(F);
      const double hij = F[joint_axis_index(model, j - 1)];
      H(i, j - 1) = hij;
      H(j - 1, i) = hij;
    }
  }
}

void crba(const ChainModel& model, ChainData& data) {
  joint_space_matrix(model, data, model.spatial_inertia, data.M);
}

double kinetic_energy(const ChainModel& model, const ChainData& data) {
  double e = 0.0;
  for (int b = 0; b < model.dofs(); ++b)
    e += 0.5 * data.v[b].dot(model.spatial_inertia[b] * data.v[b]);
  return e;
}

double potential_energy(const ChainModel& model, const ChainData& data) {
  double e = 0.0;
  for (int b = 0; b < model.dofs(); ++b) {
    const Vec3 com_world = data.world_p[b] + data.world_R[b] * model.com_m[b];
    e -= model.mass_kg[b] * model.gravity_world.dot(com_world);
  }
  return e;
}

}  // namespace endoproto::sim
