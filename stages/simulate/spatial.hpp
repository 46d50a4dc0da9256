// Spatial (6D) vector algebra for rigid-body dynamics, after Featherstone, "Rigid Body Dynamics
// Algorithms" (2008), chapter 2. Motion vectors are [angular; linear], force vectors
// [moment; force], both expressed in a body's frame at that frame's origin. Units: m, kg, s, N.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace endoproto::sim {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

inline Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Plücker transform from frame A to frame B: B's origin sits at `r` (A coordinates) and
// `E` maps A coordinates to B coordinates (E = R^T when R is B's orientation in A).
struct Transform {
  Mat3 E = Mat3::Identity();
  Vec3 r = Vec3::Zero();

  Vec6 apply_motion(const Vec6& m) const {  // A -> B
    Vec6 out;
    const Vec3 w = m.head<3>();
    out.head<3>() = E * w;
    out.tail<3>() = E * (m.tail<3>() - r.cross(w));
    return out;
  }
  Vec6 apply_force(const Vec6& f) const {  // A -> B
    Vec6 out;
    const Vec3 lin = f.tail<3>();
    out.tail<3>() = E * lin;
    out.head<3>() = E * (f.head<3>() - r.cross(lin));
    return out;
  }
  Vec6 inverse_motion(const Vec6& m) const {  // B -> A
    Vec6 out;
    const Vec3 w = E.transpose() * m.head<3>();
    out.head<3>() = w;
    out.tail<3>() = E.transpose() * m.tail<3>() + r.cross(w);
    return out;
  }
  Vec6 inverse_force(const Vec6& f) const {  // B -> A
    Vec6 out;
    const Vec3 lin = E.transpose() * f.tail<3>();
    out.tail<3>() = lin;
    out.head<3>() = E.transpose() * f.head<3>() + r.cross(lin);
    return out;
  }
  // 6x6 motion-transform matrix [E 0; -E [r]x E].
  Mat6 motion_matrix() const {
    Mat6 X = Mat6::Zero();
    X.topLeftCorner<3, 3>() = E;
    X.bottomRightCorner<3, 3>() = E;
    X.bottomLeftCorner<3, 3>() = -E * skew(r);
    return X;
  }
  // I_A = X^T I_B X: a spatial inertia (or articulated inertia) expressed in B, moved to A.
  // I_B must be symmetric. By 3x3 blocks, I_B = [P Q; Q^T S] rotated into A's axes
  // (P' = E^T P E, ...) and shifted by r (rx = [r]x):
  //   I_A = [P' - Q' rx + rx Q'^T - rx S' rx,  Q' + rx S';  (Q' + rx S')^T,  S'],
  // a tenth of the flops of the two 6x6 products.
  Mat6 inertia_to_parent(const Mat6& I_B) const {
    const Mat3 Et = E.transpose();
    const Mat3 P = Et * I_B.topLeftCorner<3, 3>() * E;
    const Mat3 Q = Et * I_B.topRightCorner<3, 3>() * E;
    const Mat3 S = Et * I_B.bottomRightCorner<3, 3>() * E;
    const Mat3 rx = skew(r);
    const Mat3 Q_A = Q + rx * S;
    const Mat3 QR = Q * rx;
    Mat6 out;
    out.topLeftCorner<3, 3>() = P - QR - QR.transpose() - rx * S * rx;
    out.topRightCorner<3, 3>() = Q_A;
    out.bottomLeftCorner<3, 3>() = Q_A.transpose();
    out.bottomRightCorner<3, 3>() = S;
    return out;
  }
};

// v x m (motion cross motion).
inline Vec6 cross_motion(const Vec6& v, const Vec6& m) {
  Vec6 out;
  const Vec3 w = v.head<3>(), u = v.tail<3>();
  out.head<3>() = w.cross(m.head<3>());
  out.tail<3>() = w.cross(m.tail<3>()) + u.cross(m.head<3>());
  return out;
}

// v x* f (motion cross force).
inline Vec6 cross_force(const Vec6& v, const Vec6& f) {
  Vec6 out;
  const Vec3 w = v.head<3>(), u = v.tail<3>();
  out.head<3>() = w.cross(f.head<3>()) + u.cross(f.tail<3>());
  out.tail<3>() = w.cross(f.tail<3>());
  return out;
}

// The 6x6 matrix Phi^T A Phi that a 3x3 point matrix A (force per displacement or per velocity
// of a point at r, body frame) gives on the body's spatial motion, Phi = [-[r]x 1] mapping a
// spatial motion vector to the point's linear motion (Phi^T maps the point force to the body's
// spatial force). Symmetric when A is.
inline Mat6 point_matrix_to_body(const Vec3& r, const Mat3& A) {
  Eigen::Matrix<double, 3, 6> Phi;
  Phi.leftCols<3>() = -skew(r);
  Phi.rightCols<3>().setIdentity();
  return Phi.transpose() * A * Phi;
}

// The same for A = a n n^T (one direction n): a w w^T with w = Phi^T n = [r x n; n].
inline void add_rank_one_point_matrix(Mat6& out, const Vec3& r, const Vec3& n, double a) {
  Vec6 w;
  w.head<3>() = r.cross(n);
  w.tail<3>() = n;
  out.noalias() += a * w * w.transpose();
}

// Spatial inertia of a body of mass m with centre of mass c and rotational inertia Ic about c,
// all in the body frame: [Ic + m [c]x [c]x^T, m [c]x; m [c]x^T, m 1].
inline Mat6 spatial_inertia(double m, const Vec3& c, const Mat3& Ic) {
  Mat6 I;
  const Mat3 C = skew(c);
  I.topLeftCorner<3, 3>() = Ic + m * C * C.transpose();
  I.topRightCorner<3, 3>() = m * C;
  I.bottomLeftCorner<3, 3>() = m * C.transpose();
  I.bottomRightCorner<3, 3>() = m * Mat3::Identity();
  return I;
}

}  // namespace endoproto::sim
