// The workspace that the algorithms write (Pinocchio's Data). Allocated once from a Model; the algorithms
// themselves do not allocate.
#pragma once

#include <vector>

#include "pysim/multibody/model.hpp"

namespace pysim::multibody {

//! The prescribed motion of the base (body 0): its mass centre is fixed at the inertial origin.
struct BaseMotion {
  Vec4 q_IF2BB{0.0, 0.0, 0.0, 1.0};  //!< [-] attitude, scalar last, passive
  Vec3 omega_BB_BB = Vec3::Zero();     //!< [rad/s] angular velocity of BB relative to IF, in BB
  Vec3 domega_BB_BB = Vec3::Zero();    //!< [rad/s^2] its time derivative, in BB
};

struct Data {
  explicit Data(const Model& model);

  // Per body i (body coordinates have their origin at the mass centre), written by forward_kinematics.
  std::vector<Transform> X_parent;  //!< ^i X_parent(i): parent coordinates -> body coordinates
  std::vector<Mat3> R_IF;           //!< active rotation: columns are body i's axes in IF (= C(q_IF2i)^T)
  std::vector<Vec3> r_IF;           //!< [m] mass centre in IF
  std::vector<Vec6> v;              //!< [rad/s, m/s] spatial velocity in body coordinates
  std::vector<Vec6> a;              //!< [rad/s^2, m/s^2] spatial acceleration (RNEA, ABA)
  std::vector<Vec6> c;              //!< velocity-product acceleration c_J + v x v_J (RBDA Table 5.1)
  std::vector<Mat6> S;              //!< motion subspace, first nv columns used, body coordinates
  std::vector<Mat6> I;              //!< spatial inertia at the mass centre
  std::vector<Vec6> f_ext;          //!< [N m, N] force elements' spatial force on the body (compute_forces)
  std::vector<Vec6> f;              //!< body forces (RNEA)
  std::vector<Mat6> IA, Ic;         //!< articulated (ABA) and composite (CRBA) inertias
  std::vector<Vec6> pA;             //!< articulated bias forces
  std::vector<Mat6> U, Dinv;        //!< ABA: U = IA S (6 x nv), D^-1 (nv x nv)
  std::vector<Vec6> u;              //!< ABA: tau - S^T pA (nv)

  Eigen::VectorXd tau;          //!< [N m, N] joint forces used by the last dynamics call (nv)
  Eigen::VectorXd tau_passive;  //!< [N m, N] joint springs and dampers (nv), from compute_forces
  Eigen::VectorXd ddq;          //!< [rad/s^2, m/s^2] accelerations from aba / forward_dynamics (nv)
  Eigen::VectorXd tau_rnea;     //!< joint forces from rnea (nv)
  Eigen::MatrixXd M;            //!< [kg m^2, ...] joint-space mass matrix from crba (nv x nv)
  double potential_energy = 0.0;  //!< [J] of springs and bushings, from compute_forces
};

}  // namespace pysim::multibody
