// Spatial algebra and the quaternion convention (docs/multibody.md: [x y z w], scalar last, passive).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "pysim/multibody/spatial.hpp"

using namespace pysim::multibody;

namespace {
constexpr double kPi = 3.14159265358979323846;
}

TEST(Quaternion, PassiveConventionMapsVectorsIntoTheTurnedFrame) {
  // Frame B is A turned by +90 deg about z: A's x axis is -y in B, A's y axis is +x in B.
  const Vec4 q(0, 0, std::sin(kPi / 4), std::cos(kPi / 4));
  const Mat3 C = dcm(q);
  EXPECT_NEAR((C * Vec3::UnitX() - Vec3(0, -1, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((C * Vec3::UnitY() - Vec3(1, 0, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR((rotation_of(q) - axis_angle(Vec3::UnitZ(), kPi / 2)).norm(), 0.0, 1e-15);
}

TEST(Quaternion, CompositionMatchesDcmProducts) {
  const Vec4 a = Vec4(0.1, -0.4, 0.3, 0.8).normalized();
  const Vec4 b = Vec4(-0.5, 0.2, 0.1, 0.6).normalized();
  // C(q_A2C) = C(q_B2C) C(q_A2B)
  EXPECT_NEAR((dcm(compose(a, b)) - dcm(b) * dcm(a)).norm(), 0.0, 1e-14);
  EXPECT_NEAR((dcm(conjugate(a)) - dcm(a).transpose()).norm(), 0.0, 1e-15);
}

TEST(Quaternion, RoundTripsThroughRotationsAndRotationVectors) {
  const Vec3 phi(0.3, -0.2, 0.7);
  const Vec4 q = quaternion_from_rotation_vector(phi);
  EXPECT_NEAR((rotation_of(q) - axis_angle(phi.normalized(), phi.norm())).norm(), 0.0, 1e-15);
  EXPECT_NEAR((quaternion_from_rotation(rotation_of(q)) - q).norm(), 0.0, 1e-15);
  // small angles take the series branch and stay consistent with the exact one
  const Vec3 tiny(1e-9, -2e-9, 3e-9);
  EXPECT_NEAR((rotation_of(quaternion_from_rotation_vector(tiny)) - (Mat3::Identity() + skew(tiny))).norm(), 0.0,
              1e-17);
}

TEST(Quaternion, RateIsTheDerivativeOfTheComposition) {
  const Vec4 q = Vec4(0.2, 0.1, -0.3, 0.9).normalized();
  const Vec3 w(0.4, -0.7, 0.2);
  const double dt = 1e-6;
  const Vec4 qp = compose(q, quaternion_from_rotation_vector(w * dt));
  const Vec4 qm = compose(q, quaternion_from_rotation_vector(-w * dt));
  EXPECT_NEAR(((qp - qm) / (2 * dt) - quaternion_rate(q, w)).norm(), 0.0, 1e-9);
}

TEST(Plucker, ForceAndMotionTransformsAreDual) {
  Transform X;
  X.E = axis_angle(Vec3(1, 2, 3).normalized(), 0.7).transpose();
  X.r = Vec3(0.3, -0.1, 0.5);
  Vec6 m, f;
  m << 0.1, -0.2, 0.3, 1.0, 2.0, -1.0;
  f << -0.5, 0.4, 0.2, 3.0, -1.0, 0.5;
  // power is frame independent: (X m) . (X* f) = m . f
  EXPECT_NEAR(X.apply_motion(m).dot(X.apply_force(f)), m.dot(f), 1e-14);
  // round trips and the 6x6 matrix agree to rounding: a few ulps of entries of size ~3
  const double tol = 16 * 3.0 * std::numeric_limits<double>::epsilon();
  EXPECT_NEAR((X.inverse_apply_motion(X.apply_motion(m)) - m).norm(), 0.0, tol);
  EXPECT_NEAR((X.transpose_apply_force(X.apply_force(f)) - f).norm(), 0.0, tol);
  EXPECT_NEAR((X.matrix() * m - X.apply_motion(m)).norm(), 0.0, tol);
  EXPECT_NEAR((X.matrix().transpose() * f - X.transpose_apply_force(f)).norm(), 0.0, tol);
  // translation only: a pure rotation about the old origin gains linear velocity -r x omega at the new one
  Transform T;
  T.r = Vec3(1, 0, 0);
  Vec6 spin;
  spin << 0, 0, 1, 0, 0, 0;
  EXPECT_NEAR((T.apply_motion(spin).tail<3>() - Vec3(0, 1, 0)).norm(), 0.0, 1e-15);
}

TEST(Plucker, CrossProductsAreDual) {
  Vec6 v, m, f;
  v << 0.3, -0.2, 0.1, 0.5, 0.7, -0.4;
  m << 0.1, -0.2, 0.3, 1.0, 2.0, -1.0;
  f << -0.5, 0.4, 0.2, 3.0, -1.0, 0.5;
  // (v x m) . f = -m . (v x* f)  (RBDA eq. 2.33)
  EXPECT_NEAR(cross_motion(v, m).dot(f), -m.dot(cross_force(v, f)), 1e-14);
}
