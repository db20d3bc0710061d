// Local sensors and actuator geometry of the isolator (paper sections 2.1.1 and 2.1.2, eqs. 1-5).
#pragma once

#include <Eigen/Core>
#include <array>

#include "pysim/multibody/spatial.hpp"

namespace pysim::transceiver {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

//! Voice-coil and LVDT geometry, outer gimbal axes (OGF), reference configuration.
struct IsolatorGeometry {
  std::array<multibody::Vec3, 6> v_vc_ogcm;  //!< [m] coil locations from the outer gimbal's mass centre
  std::array<multibody::Vec3, 6> u_vc;       //!< [-] unit lines of action (force on the platform is +f u)
  multibody::Vec3 v_inb2joint;               //!< [m] outer gimbal mass centre -> free joint
  multibody::Vec3 v_body2joint;              //!< [m] platform mass centre -> free joint
};

//! eqs. 1-3: displacements [m] sensed along the six lines of action for the free-joint translation r_OGF
//! (of the joint point, OGF axes) and orientation q_OGF2PF (scalar last, passive). Noise-free.
Vec6 lvdt_displacements(const IsolatorGeometry& g, const multibody::Vec3& r_OGF, const multibody::Vec4& q_OGF2PF);

//! The pose u = [dx dy dz dthx dthy dthz] as joint coordinates: translation r = u[0:3] and the platform turned
//! by the rotation vector u[3:6] (OGF axes) relative to the outer gimbal.
multibody::Vec4 pose_quaternion(const Vec6& u);

//! eq. 4: K_pose, the inverse of the sensor Jacobian ds/du at the reference, by central differences with
//! steps `step` (m and rad). Displacement-to-pose map [m or rad per m].
Mat6 k_pose(const IsolatorGeometry& g, double step = 1e-6);

//! eq. 5: K_vcf^-1, the matrix whose column k is [u_k; (v_vc_pcm_k - v_body2joint) x u_k], mapping coil forces
//! to the force and the torque about the free-joint point on the platform (OGF), at the reference.
Mat6 k_vcf_inverse(const IsolatorGeometry& g);

//! eq. 5: K_vcf = (K_vcf^-1)^-1, from [f; tau] (N, N m, OGF) to the six coil forces [N].
Mat6 k_vcf(const IsolatorGeometry& g);

}  // namespace pysim::transceiver
