// Spatial vector algebra after Featherstone, "Rigid Body Dynamics Algorithms" (RBDA, 2008), chapter 2,
// and the project's quaternion convention (docs/multibody.md, Conventions): q = [x, y, z, w], scalar last, passive
// (q_A2B maps vectors in A into B: v_B = C(q_A2B) v_A).
//
// Spatial motion and force vectors are stacked [angular; linear] as in RBDA. A body's coordinate frame has
// its origin at the body's mass centre (SD/FAST's convention), so a spatial inertia is block diagonal there.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

namespace pysim::multibody {

using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;

//! Skew-symmetric cross-product matrix: skew(a) b = a x b.
inline Mat3 skew(const Vec3& a) {
  Mat3 s;
  s << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return s;
}

//! Rotation matrix of an active rotation by angle about the unit axis u (Rodrigues): exp(skew(u) angle).
inline Mat3 axis_angle(const Vec3& u, double angle) {
  // R = c 1 + s skew(u) + (1 - c) u u^T, written out (the hot path calls this for every pin axis).
  const double s = std::sin(angle), c = std::cos(angle), t = 1.0 - c;
  const double x = u.x(), y = u.y(), z = u.z();
  Mat3 R;
  R << c + t * x * x, t * x * y - s * z, t * x * z + s * y,  //
      t * x * y + s * z, c + t * y * y, t * y * z - s * x,   //
      t * x * z - s * y, t * y * z + s * x, c + t * z * z;
  return R;
}

// ---- Quaternions [x, y, z, w], scalar last, passive (docs/multibody.md) ----

//! Direction cosine matrix C(q) of a passive quaternion: v_B = C(q_A2B) v_A (paper eq. 6).
//! C(q) = (w^2 - e.e) I + 2 e e^T - 2 w skew(e). Equals the transpose of the active rotation R_AB that turns
//! A's axes into B's axes, so for q = [u sin(a/2), cos(a/2)] frame B is frame A turned by +a about u.
inline Mat3 dcm(const Vec4& q) {
  const Vec3 e = q.head<3>();
  const double w = q[3];
  return (w * w - e.squaredNorm()) * Mat3::Identity() + 2.0 * e * e.transpose() - 2.0 * w * skew(e);
}

//! The active rotation R_AB = C(q_A2B)^T: columns are B's axes in A.
inline Mat3 rotation_of(const Vec4& q) { return dcm(q).transpose(); }

//! Composition: C(q_A2C) = C(q_B2C) C(q_A2B), returns q_A2C.
//! With scalar-last passive quaternions this is the Hamilton product q_A2B (x) q_B2C of the same four
//! numbers read as active rotations (the order reverses with the passive reading).
inline Vec4 compose(const Vec4& q_A2B, const Vec4& q_B2C) {
  const Vec3 a = q_A2B.head<3>(), b = q_B2C.head<3>();
  const double aw = q_A2B[3], bw = q_B2C[3];
  Vec4 r;
  r.head<3>() = aw * b + bw * a + a.cross(b);
  r[3] = aw * bw - a.dot(b);
  return r;
}

//! Conjugate (inverse for a unit quaternion): q_B2A from q_A2B.
inline Vec4 conjugate(const Vec4& q) { return Vec4(-q[0], -q[1], -q[2], q[3]); }

//! Time derivative of q_A2B given omega_BA_B, the angular velocity of B relative to A expressed in B:
//! d/dt e = (w omega + e x omega) / 2, d/dt w = -e.omega / 2.
inline Vec4 quaternion_rate(const Vec4& q, const Vec3& omega_B) {
  const Vec3 e = q.head<3>();
  Vec4 d;
  d.head<3>() = 0.5 * (q[3] * omega_B + e.cross(omega_B));
  d[3] = -0.5 * e.dot(omega_B);
  return d;
}

//! Passive quaternion q_A2B of the frame B obtained by turning A by the rotation vector phi (in A).
inline Vec4 quaternion_from_rotation_vector(const Vec3& phi) {
  const double a = phi.norm();
  Vec4 q;
  if (a < 1e-8) {
    q.head<3>() = 0.5 * phi;  // sin(a/2)/a -> 1/2 to O(a^2), below rounding here
    q[3] = 1.0 - a * a / 8.0;
  } else {
    q.head<3>() = std::sin(0.5 * a) / a * phi;
    q[3] = std::cos(0.5 * a);
  }
  return q;
}

//! Passive quaternion from a rotation matrix R_AB (active, columns are B's axes in A), i.e. C = R^T.
inline Vec4 quaternion_from_rotation(const Mat3& R_AB) {
  // Eigen's Quaternion is scalar-first in its constructor and active in toRotationMatrix(); the four
  // numbers of the active quaternion of R_AB equal those of our passive q_A2B, stored as x, y, z, w.
  const Eigen::Quaterniond qe(R_AB);
  Vec4 q(qe.x(), qe.y(), qe.z(), qe.w());
  if (q[3] < 0.0) q = -q;
  return q;
}

// ---- Plucker transforms (RBDA section 2.8) ----

//! ^B X_A for motion vectors: E rotates A coordinates into B coordinates, r is B's origin relative to A's
//! origin in A coordinates. Force vectors transform with ^B X_A^* = ^B X_A^{-T}.
struct Transform {
  Mat3 E = Mat3::Identity();
  Vec3 r = Vec3::Zero();

  //! ^B X_A m (RBDA eq. 2.25 in E, r form)
  Vec6 apply_motion(const Vec6& m) const {
    Vec6 out;
    out.head<3>() = E * m.head<3>();
    out.tail<3>() = E * (m.tail<3>() - r.cross(m.head<3>()));
    return out;
  }
  //! ^B X_A^* f
  Vec6 apply_force(const Vec6& f) const {
    Vec6 out;
    out.head<3>() = E * (f.head<3>() - r.cross(f.tail<3>()));
    out.tail<3>() = E * f.tail<3>();
    return out;
  }
  //! (^B X_A)^T f: a force in B coordinates expressed in A coordinates (= ^A X_B^* f).
  Vec6 transpose_apply_force(const Vec6& f) const {
    Vec6 out;
    const Vec3 n = E.transpose() * f.head<3>();
    const Vec3 g = E.transpose() * f.tail<3>();
    out.head<3>() = n + r.cross(g);
    out.tail<3>() = g;
    return out;
  }
  //! ^A X_B m: a motion in B coordinates expressed in A coordinates.
  Vec6 inverse_apply_motion(const Vec6& m) const {
    Vec6 out;
    const Vec3 w = E.transpose() * m.head<3>();
    out.head<3>() = w;
    out.tail<3>() = E.transpose() * m.tail<3>() + r.cross(w);
    return out;
  }
  //! The 6x6 matrix of ^B X_A.
  Mat6 matrix() const {
    Mat6 X;
    X.topLeftCorner<3, 3>() = E;
    X.topRightCorner<3, 3>().setZero();
    X.bottomLeftCorner<3, 3>() = -E * skew(r);
    X.bottomRightCorner<3, 3>() = E;
    return X;
  }
};

//! Spatial cross product for motions, v x m (RBDA eq. 2.31).
inline Vec6 cross_motion(const Vec6& v, const Vec6& m) {
  Vec6 out;
  out.head<3>() = v.head<3>().cross(m.head<3>());
  out.tail<3>() = v.head<3>().cross(m.tail<3>()) + v.tail<3>().cross(m.head<3>());
  return out;
}

//! Spatial cross product for forces, v x* f (RBDA eq. 2.32).
inline Vec6 cross_force(const Vec6& v, const Vec6& f) {
  Vec6 out;
  out.head<3>() = v.head<3>().cross(f.head<3>()) + v.tail<3>().cross(f.tail<3>());
  out.tail<3>() = v.head<3>().cross(f.tail<3>());
  return out;
}

//! I v for the spatial inertia at the mass centre diag(I_c, m 1): [I_c omega; m v].
inline Vec6 inertia_times(double mass, const Mat3& inertia_c, const Vec6& v) {
  Vec6 out;
  out.head<3>() = inertia_c * v.head<3>();
  out.tail<3>() = mass * v.tail<3>();
  return out;
}

//! Spatial inertia at the mass centre, in body coordinates: diag(I_c, m 1) (RBDA eq. 2.62 with c = 0).
inline Mat6 spatial_inertia(double mass, const Mat3& inertia_c) {
  Mat6 I = Mat6::Zero();
  I.topLeftCorner<3, 3>() = inertia_c;
  I.bottomRightCorner<3, 3>() = mass * Mat3::Identity();
  return I;
}

}  // namespace pysim::multibody
