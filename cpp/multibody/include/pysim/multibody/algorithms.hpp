// Rigid-body algorithms as free functions over (Model, Data), after Featherstone, "Rigid Body Dynamics
// Algorithms" (RBDA, Springer 2008):
//   forward_kinematics  chapter 4 (joint models, jcalc) and section 5.3 (velocity propagation)
//   rnea                chapter 5, Table 5.1 (recursive Newton-Euler inverse dynamics)
//   crba                chapter 6, section 6.2 (composite-rigid-body mass matrix)
//   aba                 chapter 7, Table 7.1 (articulated-body forward dynamics)
// with the base (body 0) in prescribed motion: its spatial velocity and acceleration enter the recursions as
// known boundary values, as gravity does in RBDA's a_0 = -g trick. There is no gravity (a spacecraft in
// free fall); the base's mass centre is fixed in inertial space.
//
// Joint coordinates q (nq) and rates v (nv), per body in tree order:
//   pin     q = theta, v = dtheta/dt
//   ujoint  q = [theta1, theta2], v = rates (R = exp(u1 theta1) exp(u2 theta2), eqs. 11-13 of the paper)
//   free    q = [p (3), q_inb2body (4, x y z w)], v = [dp/dt in the inboard frame (3), omega of the body
//           relative to the inboard body, in body axes (3)]  (SD/FAST's sixdof: sliders, then a ball)
// The algorithms do not allocate (Data is sized by its constructor); quaternions in q are normalised on use.
// External forces are an argument of the dynamics algorithms, as in Pinocchio's aba(model, data, q, v, tau,
// fext): nothing an earlier call left in Data changes what a later one computes.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "pysim/multibody/data.hpp"

namespace pysim::multibody {

using ConstRef = Eigen::Ref<const Eigen::VectorXd>;

//! [N m, N] one external spatial force [n; f] per body (num_bodies() of them), body coordinates at the mass
//! centre; the base's entry is ignored (its motion is prescribed).
using BodyForces = std::vector<Vec6>;

//! Positions, orientations, motion subspaces, spatial velocities and velocity products of every body.
void forward_kinematics(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v);

//! Force elements at the state left by forward_kinematics: bushings and point forces (magnitudes
//! point_force, one per Model::point_forces()) as body forces into data.f_ext (the result of this call, to
//! pass on to aba or rnea), joint springs and dampers into data.tau_passive, and data.potential_energy.
void compute_forces(const Model& model, Data& data, ConstRef q, ConstRef v, ConstRef point_force);

//! Inverse dynamics (RNEA, RBDA Table 5.1): the joint forces that give accelerations qdd at (q, v) under the
//! base motion, with the external forces fext acting on the bodies. Returns data.tau_rnea.
const Eigen::VectorXd& rnea(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v,
                            ConstRef qdd, const BodyForces& fext);
//! Inverse dynamics without external forces.
const Eigen::VectorXd& rnea(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v,
                            ConstRef qdd);

//! Joint-space mass matrix (CRBA), symmetric, into data.M.
const Eigen::MatrixXd& crba(const Model& model, Data& data, ConstRef q);

//! Forward dynamics (ABA, RBDA Table 7.1) with joint forces tau and the external forces fext acting on the
//! bodies. Returns data.ddq.
const Eigen::VectorXd& aba(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v,
                           ConstRef tau, const BodyForces& fext);
//! Forward dynamics with joint forces tau only (no external forces, no force elements).
const Eigen::VectorXd& aba(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v,
                           ConstRef tau);

//! Forward dynamics with the force elements: joint forces tau plus springs and dampers, bushings, and point
//! forces of magnitudes point_force (compute_forces, then aba with data.f_ext). Returns data.ddq.
const Eigen::VectorXd& forward_dynamics(const Model& model, Data& data, const BaseMotion& base, ConstRef q,
                                        ConstRef v, ConstRef tau, ConstRef point_force);

//! dq/dt from v (free joints: dp/dt = v_lin, quaternion kinematics from omega in body axes).
void configuration_rate(const Model& model, ConstRef q, ConstRef v, Eigen::Ref<Eigen::VectorXd> qdot);

//! Kinetic energy of all bodies, base included, in the inertial frame, at the state of forward_kinematics.
double kinetic_energy(const Model& model, const Data& data);

//! Kinetic energy plus the potential energy of springs and bushings at (q, v).
double mechanical_energy(const Model& model, Data& data, const BaseMotion& base, ConstRef q, ConstRef v);

}  // namespace pysim::multibody
