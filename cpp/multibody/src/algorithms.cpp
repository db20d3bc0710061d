#include "pysim/multibody/algorithms.hpp"

#include <cassert>
#include <type_traits>

#include <Eigen/Cholesky>

namespace pysim::multibody {

Data::Data(const Model& model) {
  const auto n = static_cast<size_t>(model.num_bodies());
  X_parent.resize(n);
  R_IF.assign(n, Mat3::Identity());
  r_IF.assign(n, Vec3::Zero());
  v.assign(n, Vec6::Zero());
  a.assign(n, Vec6::Zero());
  c.assign(n, Vec6::Zero());
  S.assign(n, Mat6::Zero());
  I.resize(n);
  for (size_t i = 0; i < n; ++i) I[i] = spatial_inertia(model.bodies()[i].mass, model.bodies()[i].inertia);
  f_ext.assign(n, Vec6::Zero());
  f.assign(n, Vec6::Zero());
  IA.assign(n, Mat6::Zero());
  Ic.assign(n, Mat6::Zero());
  pA.assign(n, Vec6::Zero());
  U.assign(n, Mat6::Zero());
  Dinv.assign(n, Mat6::Zero());
  u.assign(n, Vec6::Zero());
  tau = Eigen::VectorXd::Zero(model.nv());
  tau_passive = Eigen::VectorXd::Zero(model.nv());
  ddq = Eigen::VectorXd::Zero(model.nv());
  tau_rnea = Eigen::VectorXd::Zero(model.nv());
  M = Eigen::MatrixXd::Zero(model.nv(), model.nv());
}

namespace {

// Calls f with the joint's velocity count as a compile-time constant, so per-joint blocks are fixed-size.
template <class F>
void with_nv(int nv, F&& f) {
  switch (nv) {
    case 1: f(std::integral_constant<int, 1>{}); break;
    case 2: f(std::integral_constant<int, 2>{}); break;
    case 6: f(std::integral_constant<int, 6>{}); break;
    default: break;  // the prescribed base has no coordinates
  }
}

// As with_nv for the 1- and 2-DOF joints only (pin, u-joint).
template <class F>
void with_nv_small(int nv, F&& f) {
  if (nv == 1) f(std::integral_constant<int, 1>{});
  if (nv == 2) f(std::integral_constant<int, 2>{});
}

Vec4 unit_quaternion(const Eigen::Ref<const Eigen::VectorXd>& q, int index) {
  Vec4 x = q.segment<4>(index);
  return x / x.norm();
}

// jcalc (RBDA section 4.4, Table 4.1 generalised to the body frame at the mass centre): the body's rotation
// R_pc relative to the parent (v_parent = R_pc v_body), its mass-centre position r_pc in parent axes, the
// motion subspace S and the joint velocity product c_J = (dS/dt) dq/dt, all in body coordinates.
void jcalc(const Body& b, const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& v,
           Mat3& R_pc, Vec3& r_pc, Mat6& S, Vec6& vJ, Vec6& cJ, bool with_velocity) {
  const Vec3& bj = b.bodytojoint;  // joint point from the body's mass centre, body axes
  S.setZero();
  vJ.setZero();
  cJ.setZero();
  switch (b.joint) {
    case JointType::Prescribed:
      R_pc.setIdentity();
      r_pc.setZero();
      return;
    case JointType::Pin: {
      const Vec3& u = b.axis[0];
      R_pc = axis_angle(u, q[b.q_index]);
      r_pc = b.inbtojoint - R_pc * bj;
      // A body point at the mass centre moves with omega x (-bodytojoint) = bodytojoint x omega.
      S.block<3, 1>(0, 0) = u;
      S.block<3, 1>(3, 0) = bj.cross(u);
      if (with_velocity) vJ = S.col(0) * v[b.v_index];
      return;
    }
    case JointType::UJoint: {
      const Vec3 &u1 = b.axis[0], &u2 = b.axis[1];
      const Mat3 R1 = axis_angle(u1, q[b.q_index]);
      const Mat3 R2 = axis_angle(u2, q[b.q_index + 1]);
      R_pc = R1 * R2;
      r_pc = b.inbtojoint - R_pc * bj;
      // omega (body axes) = R2^T u1 dtheta1 + u2 dtheta2, since pin 2 is fixed in the body.
      const Vec3 s1 = R2.transpose() * u1;
      S.block<3, 1>(0, 0) = s1;
      S.block<3, 1>(0, 1) = u2;
      S.block<3, 1>(3, 0) = bj.cross(s1);
      S.block<3, 1>(3, 1) = bj.cross(u2);
      if (with_velocity) {
        const double w1 = v[b.v_index], w2 = v[b.v_index + 1];
        vJ = S.col(0) * w1 + S.col(1) * w2;
        // d/dt (R2^T u1) = -(u2 dtheta2) x (R2^T u1); the second column is constant.
        const Vec3 ds1 = -w2 * u2.cross(s1);
        cJ.head<3>() = ds1 * w1;
        cJ.tail<3>() = bj.cross(ds1) * w1;
      }
      return;
    }
    case JointType::Free: {
      const Vec3 p = q.segment<3>(b.q_index);
      R_pc = rotation_of(unit_quaternion(q, b.q_index + 3));  // q_inb2body passive -> R = C^T
      r_pc = b.inbtojoint + p - R_pc * bj;
      // v = [dp/dt (inboard axes), omega (body axes)]: spatial velocity [omega; R^T dp/dt + bj x omega].
      S.block<3, 3>(0, 3).setIdentity();
      S.block<3, 3>(3, 0) = R_pc.transpose();
      S.block<3, 3>(3, 3) = skew(bj);
      if (with_velocity) {
        const Vec3 pd = v.segment<3>(b.v_index);
        const Vec3 w = v.segment<3>(b.v_index + 3);
        vJ = S * v.segment<6>(b.v_index);
        // d/dt R^T = -skew(omega) R^T in body axes.
        cJ.tail<3>() = -w.cross(R_pc.transpose() * pd);
      }
      return;
    }
  }
}

void kinematics_pass(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v,
                     bool with_velocity) {
  const int n = model.num_bodies();
  data.R_IF[0] = rotation_of(base.q_IF2BB / base.q_IF2BB.norm());
  data.r_IF[0].setZero();
  data.v[0] << base.omega_BB_BB, Vec3::Zero();  // the base's mass centre is fixed
  data.c[0].setZero();
  for (int i = 1; i < n; ++i) {
    const Body& b = model.body(i);
    const auto si = static_cast<size_t>(i), sp = static_cast<size_t>(b.parent);
    Mat3 R_pc = Mat3::Identity();
    Vec3 r_pc = Vec3::Zero();
    Vec6 vJ = Vec6::Zero(), cJ = Vec6::Zero();
    jcalc(b, q, v, R_pc, r_pc, data.S[si], vJ, cJ, with_velocity);
    data.X_parent[si].E = R_pc.transpose();
    data.X_parent[si].r = r_pc;
    data.R_IF[si] = data.R_IF[sp] * R_pc;
    data.r_IF[si] = data.r_IF[sp] + data.R_IF[sp] * r_pc;
    if (with_velocity) {
      data.v[si] = data.X_parent[si].apply_motion(data.v[sp]) + vJ;
      data.c[si] = cJ + cross_motion(data.v[si], vJ);
    }
  }
}

// X^T I X for a spatial inertia I (6x6, symmetric) and X = ^i X_p given by (E, r): the inertia expressed in the
// parent's coordinates (RBDA eq. 2.66 generalised to articulated inertias), by 3x3 blocks instead of two 6x6
// products. With I = [A B; B^T C] and A' = E^T A E etc.: X^T I X = [A' - B' rx + rx (B'^T - C' rx), B' + rx C';
// B'^T - C' rx, C'], rx = skew(r).
void add_transformed_inertia(const Transform& X, const Mat6& I, Mat6& out) {
  const Mat3 Et = X.E.transpose();
  const Mat3 A = Et * I.topLeftCorner<3, 3>() * X.E;
  const Mat3 B = Et * I.topRightCorner<3, 3>() * X.E;
  const Mat3 C = Et * I.bottomRightCorner<3, 3>() * X.E;
  const Mat3 rx = skew(X.r);
  const Mat3 Bt_minus_Crx = B.transpose() - C * rx;
  const Mat3 top_left = A - B * rx + rx * Bt_minus_Crx;
  const Mat3 top_right = B + rx * C;
  out.topLeftCorner<3, 3>() += 0.5 * (top_left + top_left.transpose());  // symmetric by construction
  out.topRightCorner<3, 3>() += top_right;
  out.bottomLeftCorner<3, 3>() += top_right.transpose();
  out.bottomRightCorner<3, 3>() += C;
}

// Free joint (6 DOF, S square and invertible; jcalc's S = [0 1; R^T skew(b)] for v = [dp/dt, omega]):
// S^{-1} m = [R (m_lin - b x m_ang); m_ang] and S^{-T} f = [f_ang + b x (R^T f_lin'), ...] (see below).
Vec6 free_S_inverse(const Mat6& S, const Vec3& b, const Vec6& m) {
  const Mat3 Rt = S.block<3, 3>(3, 0);  // R^T
  Vec6 out;
  out.head<3>() = Rt.transpose() * (m.tail<3>() - b.cross(m.head<3>()));
  out.tail<3>() = m.head<3>();
  return out;
}
// Solves S^T x = tau for the spatial force x: S^T x = [R x_lin; x_ang - b x x_lin].
Vec6 free_S_inverse_transpose(const Mat6& S, const Vec3& b, const Vec6& tau) {
  const Mat3 Rt = S.block<3, 3>(3, 0);
  Vec6 x;
  x.tail<3>() = Rt * tau.head<3>();
  x.head<3>() = tau.tail<3>() + b.cross(x.tail<3>());
  return x;
}

// ABA passes 2 and 3 (RBDA Table 7.1) on the kinematics in data, joint forces data.tau and the external
// forces fext (nullptr: none). A free joint passes no inertia to its parent (its I^a = IA - U D^-1 U^T vanishes for a square S) and the bias
// force p^a = S^-T tau; its acceleration follows from a_i = IA^-1 (S^-T tau - p^A) (RBDA section 7.3, a 6-DOF
// joint as a floating base), which avoids the 6x6 D^-1.
void aba_passes(const Model& model, Data& data, const BaseMotion& base, const BodyForces* fext) {
  const int n = model.num_bodies();
  for (int i = 0; i < n; ++i) {
    const auto si = static_cast<size_t>(i);
    const Body& b = model.body(i);
    data.IA[si] = data.I[si];
    data.pA[si] = cross_force(data.v[si], inertia_times(b.mass, b.inertia, data.v[si]));
    if (fext) data.pA[si] -= (*fext)[si];
  }
  for (int i = n - 1; i >= 1; --i) {
    const Body& b = model.body(i);
    const auto si = static_cast<size_t>(i);
    const auto sp = static_cast<size_t>(b.parent);
    if (b.joint == JointType::Free) {
      if (b.parent > 0) {
        const Vec6 pa = free_S_inverse_transpose(data.S[si], b.bodytojoint, data.tau.segment<6>(b.v_index));
        data.pA[sp] += data.X_parent[si].transpose_apply_force(pa);
      }
      continue;
    }
    with_nv_small(b.nv, [&](auto N_) {
      constexpr int N = decltype(N_)::value;
      const Eigen::Matrix<double, 6, N> S = data.S[si].leftCols<N>();
      const Eigen::Matrix<double, 6, N> U = data.IA[si].lazyProduct(S);
      const Eigen::Matrix<double, N, N> D = S.transpose().lazyProduct(U);
      Eigen::Matrix<double, N, N> Dinv;
      if constexpr (N == 1) {
        Dinv(0, 0) = 1.0 / D(0, 0);
      } else {
        static_assert(N == 2, "pin and u-joint only; free joints are handled above");
        const double det = D(0, 0) * D(1, 1) - D(0, 1) * D(1, 0);
        Dinv << D(1, 1) / det, -D(0, 1) / det, -D(1, 0) / det, D(0, 0) / det;
      }
      const Eigen::Matrix<double, N, 1> u = data.tau.segment<N>(b.v_index) - S.transpose() * data.pA[si];
      data.U[si].leftCols<N>() = U;
      data.Dinv[si].topLeftCorner<N, N>() = Dinv;
      data.u[si].head<N>() = u;
      if (b.parent > 0) {  // the base's motion is prescribed: nothing to accumulate into it
        const Mat6 Ia = data.IA[si] - U.lazyProduct(Dinv.lazyProduct(U.transpose()));
        const Vec6 pa = data.pA[si] + Ia * data.c[si] + U * (Dinv * u);
        add_transformed_inertia(data.X_parent[si], Ia, data.IA[sp]);
        data.pA[sp] += data.X_parent[si].transpose_apply_force(pa);
      }
    });
  }
  data.a[0] << base.domega_BB_BB, Vec3::Zero();
  for (int i = 1; i < n; ++i) {
    const Body& b = model.body(i);
    const auto si = static_cast<size_t>(i), sp = static_cast<size_t>(b.parent);
    const Vec6 ap = data.X_parent[si].apply_motion(data.a[sp]) + data.c[si];
    if (b.joint == JointType::Free) {
      const Vec6 z = free_S_inverse_transpose(data.S[si], b.bodytojoint, data.tau.segment<6>(b.v_index)) - data.pA[si];
      const Vec6 a = data.IA[si].llt().solve(z);
      data.a[si] = a;
      data.ddq.segment<6>(b.v_index) = free_S_inverse(data.S[si], b.bodytojoint, a - ap);
      continue;
    }
    with_nv_small(b.nv, [&](auto N_) {
      constexpr int N = decltype(N_)::value;
      const Eigen::Matrix<double, N, 1> qdd =
          data.Dinv[si].topLeftCorner<N, N>() *
          (data.u[si].head<N>() - data.U[si].leftCols<N>().transpose() * ap);
      data.ddq.segment<N>(b.v_index) = qdd;
      data.a[si] = ap + data.S[si].leftCols<N>() * qdd;
    });
  }
}

}  // namespace

void forward_kinematics(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v) {
  kinematics_pass(model, data, base, q, v, true);
}

void compute_forces(const Model& model, Data& data, ConstRef q, ConstRef v, ConstRef point_force) {
  for (auto& f : data.f_ext) f.setZero();
  data.potential_energy = 0.0;
  data.tau_passive.setZero();

  for (const Bushing& e : model.bushings()) {
    const auto A = static_cast<size_t>(e.body_a), B = static_cast<size_t>(e.body_b);
    const Mat3 R_AB = data.R_IF[A].transpose() * data.R_IF[B];
    const Vec3 x_PA = data.r_IF[A] + data.R_IF[A] * e.location_a;
    const Vec3 x_PB = data.r_IF[B] + data.R_IF[B] * e.location_b;
    const Vec3 delta = data.R_IF[A].transpose() * (x_PB - x_PA);
    const Vec3 w_A = data.v[A].head<3>(), w_B = data.v[B].head<3>();
    const Vec3 vP_A = data.v[A].tail<3>() + w_A.cross(e.location_a);
    const Vec3 vP_B = data.v[B].tail<3>() + w_B.cross(e.location_b);
    // d(delta)/dt in A axes: relative velocity minus the turning of A's axes.
    const Vec3 ddelta = R_AB * vP_B - vP_A - w_A.cross(delta);
    // Relative attitude as a quaternion with w >= 0: for a free joint between A and B it is the joint's own
    // coordinate (cheaper and exact); otherwise from the rotation matrix.
    const Body& bb = model.body(e.body_b);
    Vec4 qr;
    if (bb.parent == e.body_a && bb.joint == JointType::Free) {
      qr = q.segment<4>(bb.q_index + 3);
      qr /= qr.norm();
      if (qr[3] < 0.0) qr = -qr;
    } else {
      qr = quaternion_from_rotation(R_AB);
    }
    const Vec3 eps = qr.head<3>();
    const Mat3 G = qr[3] * Mat3::Identity() + skew(eps);  // d(2 eps)/dt = G omega_rel (body B axes)
    const Vec3 phi = 2.0 * eps;
    const Vec3 w_rel_B = w_B - R_AB.transpose() * w_A;
    Vec6 e6, de6;
    e6 << delta, phi;
    de6 << ddelta, G * w_rel_B;
    const Vec6 Ke = e.stiffness * e6;
    const Vec6 y = Ke + e.damping * de6;
    data.potential_energy += 0.5 * e6.dot(Ke);
    const Vec3 F = y.head<3>(), Mphi = y.tail<3>();
    // On B: -F at the point (B axes) and the torque conjugate to omega_rel; on A the reactions, applied at
    // the same place (the point fixed in B), so that the pair does no work except through e.
    const Vec3 fB = -R_AB.transpose() * F;
    const Vec3 tB = -G.transpose() * Mphi;
    data.f_ext[B].head<3>() += e.location_b.cross(fB) + tB;
    data.f_ext[B].tail<3>() += fB;
    const Vec3 lA = e.location_a + delta;
    data.f_ext[A].head<3>() += lA.cross(F) - R_AB * tB;
    data.f_ext[A].tail<3>() += F;
  }

  // Point forces, accumulated per pair of bodies in A's axes about A's mass centre (n, f on B), then applied
  // once: on B as (R_AB^T (n - p x f), R_AB^T f) about its mass centre (p: B's mass centre in A), on A as -(n, f).
  const auto& pfs = model.point_forces();
  size_t k = 0;
  while (k < pfs.size()) {
    const int a = pfs[k].body_a, b = pfs[k].body_b;
    const auto A = static_cast<size_t>(a), B = static_cast<size_t>(b);
    const Mat3 R_AB = data.R_IF[A].transpose() * data.R_IF[B];
    const Vec3 p = data.R_IF[A].transpose() * (data.r_IF[B] - data.r_IF[A]);
    Vec3 n = Vec3::Zero(), f = Vec3::Zero();
    for (; k < pfs.size() && pfs[k].body_a == a && pfs[k].body_b == b; ++k) {
      const Vec3 F = pfs[k].direction_a * point_force[static_cast<Eigen::Index>(k)];
      const Vec3 lA = p + R_AB * pfs[k].location_b;  // the point fixed in B, in A
      n += lA.cross(F);
      f += F;
    }
    const Vec3 fB = R_AB.transpose() * f;
    data.f_ext[B].head<3>() += R_AB.transpose() * (n - p.cross(f));
    data.f_ext[B].tail<3>() += fB;
    data.f_ext[A].head<3>() -= n;
    data.f_ext[A].tail<3>() -= f;
  }

  for (const Body& b : model.bodies()) {
    const int np = b.joint == JointType::Pin ? 1 : b.joint == JointType::UJoint ? 2 : 0;
    for (int k = 0; k < np; ++k) {
      const double th = q[b.q_index + k], w = v[b.v_index + k];
      data.tau_passive[b.v_index + k] = -b.spring[k] * th - b.damping[k] * w;
      data.potential_energy += 0.5 * b.spring[k] * th * th;
    }
  }
}

namespace {

// RNEA (RBDA Table 5.1) with the external forces fext (nullptr: none).
const Eigen::VectorXd& rnea_impl(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v,
                                 ConstRef qdd, const BodyForces* fext) {
  kinematics_pass(model, data, base, q, v, true);
  const int n = model.num_bodies();
  data.a[0] << base.domega_BB_BB, Vec3::Zero();
  for (int i = 1; i < n; ++i) {
    const Body& b = model.body(i);
    const auto si = static_cast<size_t>(i), sp = static_cast<size_t>(b.parent);
    Vec6 a = data.X_parent[si].apply_motion(data.a[sp]) + data.c[si];
    with_nv(b.nv, [&](auto N_) {
      constexpr int N = decltype(N_)::value;
      a += data.S[si].leftCols<N>() * qdd.segment<N>(b.v_index);
    });
    data.a[si] = a;
    data.f[si] = inertia_times(b.mass, b.inertia, a) +
                 cross_force(data.v[si], inertia_times(b.mass, b.inertia, data.v[si]));
    if (fext) data.f[si] -= (*fext)[si];
  }
  for (int i = n - 1; i >= 1; --i) {
    const Body& b = model.body(i);
    const auto si = static_cast<size_t>(i);
    with_nv(b.nv, [&](auto N_) {
      constexpr int N = decltype(N_)::value;
      data.tau_rnea.segment<N>(b.v_index) = data.S[si].leftCols<N>().transpose() * data.f[si];
    });
    if (b.parent > 0)
      data.f[static_cast<size_t>(b.parent)] += data.X_parent[si].transpose_apply_force(data.f[si]);
  }
  return data.tau_rnea;
}

}  // namespace

const Eigen::VectorXd& rnea(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v,
                            ConstRef qdd, const BodyForces& fext) {
  assert(fext.size() == static_cast<size_t>(model.num_bodies()));
  return rnea_impl(model, data, base, q, v, qdd, &fext);
}

const Eigen::VectorXd& rnea(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v,
                            ConstRef qdd) {
  return rnea_impl(model, data, base, q, v, qdd, nullptr);
}

const Eigen::MatrixXd& crba(const Model& model, Data& data, ConstRef q) {
  kinematics_pass(model, data, BaseMotion{}, q, q.head(0), false);
  const int n = model.num_bodies();
  for (int i = 0; i < n; ++i) data.Ic[static_cast<size_t>(i)] = data.I[static_cast<size_t>(i)];
  for (int i = n - 1; i >= 1; --i) {
    const Body& b = model.body(i);
    if (b.parent > 0) {
      const Mat6 X = data.X_parent[static_cast<size_t>(i)].matrix();
      data.Ic[static_cast<size_t>(b.parent)].noalias() += X.transpose() * data.Ic[static_cast<size_t>(i)] * X;
    }
  }
  data.M.setZero();
  for (int i = 1; i < n; ++i) {
    const Body& bi = model.body(i);
    const auto si = static_cast<size_t>(i);
    with_nv(bi.nv, [&](auto N_) {
      constexpr int N = decltype(N_)::value;
      Eigen::Matrix<double, 6, N> F = data.Ic[si] * data.S[si].leftCols<N>();
      data.M.block<N, N>(bi.v_index, bi.v_index) = data.S[si].leftCols<N>().transpose() * F;
      int j = i;
      while (model.body(j).parent > 0) {
        for (int k = 0; k < N; ++k) F.col(k) = data.X_parent[static_cast<size_t>(j)].transpose_apply_force(F.col(k));
        j = model.body(j).parent;
        const Body& bj = model.body(j);
        with_nv(bj.nv, [&](auto M_) {
          constexpr int NJ = decltype(M_)::value;
          const Eigen::Matrix<double, NJ, N> Mji = data.S[static_cast<size_t>(j)].leftCols<NJ>().transpose() * F;
          data.M.block<NJ, N>(bj.v_index, bi.v_index) = Mji;
          data.M.block<N, NJ>(bi.v_index, bj.v_index) = Mji.transpose();
        });
      }
    });
  }
  return data.M;
}

const Eigen::VectorXd& aba(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v,
                           ConstRef tau, const BodyForces& fext) {
  assert(fext.size() == static_cast<size_t>(model.num_bodies()));
  kinematics_pass(model, data, base, q, v, true);
  data.tau = tau;
  aba_passes(model, data, base, &fext);
  return data.ddq;
}

const Eigen::VectorXd& aba(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v,
                           ConstRef tau) {
  kinematics_pass(model, data, base, q, v, true);
  data.tau = tau;
  aba_passes(model, data, base, nullptr);
  return data.ddq;
}

const Eigen::VectorXd& forward_dynamics(const Model& model, Data& data, const BaseMotion& base, ConstRef q,
                                        ConstRef v, ConstRef tau, ConstRef point_force) {
  kinematics_pass(model, data, base, q, v, true);
  compute_forces(model, data, q, v, point_force);
  data.tau = tau + data.tau_passive;
  aba_passes(model, data, base, &data.f_ext);
  return data.ddq;
}

void configuration_rate(const Model& model, ConstRef q, ConstRef v, Eigen::Ref<Eigen::VectorXd> qdot) {
  for (const Body& b : model.bodies()) {
    switch (b.joint) {
      case JointType::Prescribed: break;
      case JointType::Pin: qdot[b.q_index] = v[b.v_index]; break;
      case JointType::UJoint: qdot.segment<2>(b.q_index) = v.segment<2>(b.v_index); break;
      case JointType::Free:
        qdot.segment<3>(b.q_index) = v.segment<3>(b.v_index);
        qdot.segment<4>(b.q_index + 3) = quaternion_rate(q.segment<4>(b.q_index + 3), v.segment<3>(b.v_index + 3));
        break;
    }
  }
}

double kinetic_energy(const Model& model, const Data& data) {
  double T = 0.0;
  for (int i = 0; i < model.num_bodies(); ++i) {
    const auto si = static_cast<size_t>(i);
    T += 0.5 * data.v[si].dot(data.I[si] * data.v[si]);
  }
  return T;
}

double mechanical_energy(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v) {
  kinematics_pass(model, data, base, q, v, true);
  const Eigen::VectorXd::Index np = static_cast<Eigen::VectorXd::Index>(model.point_forces().size());
  // Energy of the conservative elements: point forces play no part (not a hot path, may allocate).
  compute_forces(model, data, q, v, Eigen::VectorXd::Zero(np));
  return kinetic_energy(model, data) + data.potential_energy;
}

}  // namespace pysim::multibody
