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

// Orientation in its parent of a body turned by an angle (cosine c, sine s) about the parent's
// x axis (about_x) or y axis: [1 0 0; 0 c -s; 0 s c] or [c 0 s; 0 1 0; -s 0 c].
inline Mat3 pin_rotation(bool about_x, double c, double s) {
  Mat3 R;
  if (about_x) R << 1, 0, 0, 0, c, -s, 0, s, c;
  else R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}

// Plücker transform from frame A to frame B: B's origin sits at `r` (A coordinates) and
// `E` maps A coordinates to B coordinates (E = R^T when R is B's orientation in A).
struct Transform {
  Mat3 E = Mat3::Identity();
  Vec3 r = Vec3::Zero();
  // A pin joint's transform, as pin() makes it: B rotated by an angle (cosine c, sine s) about
  // A's x or y axis, at r = (0, 0, L). inertia_to_parent then works on the two rotated axes and
  // the one offset only; General is any E and r.
  enum class Kind : unsigned char { General, PinX, PinY };
  Kind kind = Kind::General;
  double c = 1.0, s = 0.0, L = 0.0;

  static Transform pin(bool about_x, double c, double s, double L) {
    Transform X;
    X.kind = about_x ? Kind::PinX : Kind::PinY;
    X.c = c;
    X.s = s;
    X.L = L;
    X.E = pin_rotation(about_x, c, s).transpose();
    X.r = Vec3(0, 0, L);
    return X;
  }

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
  // I_A += X^T I_B X (inertia_to_parent below), without the temporary.
  void add_inertia_to_parent(const Mat6& I_B, Mat6& I_A) const {
    if (kind == Kind::PinX) add_pin_inertia<1>(I_B, I_A);
    else if (kind == Kind::PinY) add_pin_inertia<0>(I_B, I_A);
    else I_A += inertia_to_parent(I_B);
  }
  // I_A = X^T I_B X: a spatial inertia (or articulated inertia) expressed in B, moved to A.
  // I_B must be symmetric. By 3x3 blocks, I_B = [P Q; Q^T S] rotated into A's axes
  // (P' = E^T P E, ...) and shifted by r (rx = [r]x):
  //   I_A = [P' - Q' rx + rx Q'^T - rx S' rx,  Q' + rx S';  (Q' + rx S')^T,  S'],
  // a tenth of the flops of the two 6x6 products.
  Mat6 inertia_to_parent(const Mat6& I_B) const {
    if (kind != Kind::General) {
      Mat6 out = Mat6::Zero();
      add_inertia_to_parent(I_B, out);
      return out;
    }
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

 private:
  // The same formula for a pin: M' = R M R^T touches the rows and columns of the two axes the
  // rotation turns (a plane rotation each), and rx = [(0, 0, L)]x has two entries, so the shift
  // terms are a few rows and columns scaled by L. Plain arrays with the axes known at compile
  // time: a fifth of the general form's instructions.
  template <int p>
  void add_pin_inertia(const Mat6& I_B, Mat6& I_A) const {
    // Rotation in the plane of axes (p, 2): row p <- c row p - t row 2, row 2 <- t row p +
    // c row 2, the same on the columns; t = s about x (axes 1, 2), -s about y (axes 0, 2).
    constexpr int q = 2;
    const double t = p == 1 ? s : -s;
    double P[3][3], Q[3][3], S[3][3];
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) {
        P[i][j] = I_B(i, j);
        Q[i][j] = I_B(i, 3 + j);
        S[i][j] = I_B(3 + i, 3 + j);
      }
    auto rotate = [&](double (&M)[3][3]) {
      for (int j = 0; j < 3; ++j) {
        const double a = M[p][j], b = M[q][j];
        M[p][j] = c * a - t * b;
        M[q][j] = t * a + c * b;
      }
      for (int i = 0; i < 3; ++i) {
        const double a = M[i][p], b = M[i][q];
        M[i][p] = c * a - t * b;
        M[i][q] = t * a + c * b;
      }
    };
    rotate(P);
    rotate(Q);
    rotate(S);
    // Q + rx S: rows (Q_0 - L S_1, Q_1 + L S_0, Q_2). Q rx: columns (L Q_1, -L Q_0, 0).
    // rx S rx = L^2 [-S11 S10 0; S01 -S00 0; 0 0 0].
    double QA[3][3], QR[3][3];
    for (int j = 0; j < 3; ++j) {
      QA[0][j] = Q[0][j] - L * S[1][j];
      QA[1][j] = Q[1][j] + L * S[0][j];
      QA[2][j] = Q[2][j];
    }
    for (int i = 0; i < 3; ++i) {
      QR[i][0] = L * Q[i][1];
      QR[i][1] = -L * Q[i][0];
      QR[i][2] = 0.0;
    }
    const double L2 = L * L;
    P[0][0] += L2 * S[1][1];
    P[0][1] -= L2 * S[1][0];
    P[1][0] -= L2 * S[0][1];
    P[1][1] += L2 * S[0][0];
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) {
        I_A(i, j) += P[i][j] - QR[i][j] - QR[j][i];
        I_A(i, 3 + j) += QA[i][j];
        I_A(3 + j, i) += QA[i][j];
        I_A(3 + i, 3 + j) += S[i][j];
      }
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
