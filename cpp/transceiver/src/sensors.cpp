#include "pysim/transceiver/sensors.hpp"

#include <Eigen/LU>

namespace pysim::transceiver {

using multibody::Vec3;
using multibody::Vec4;

Vec6 lvdt_displacements(const IsolatorGeometry& g, const Vec3& r_OGF, const Vec4& q_OGF2PF) {
  const multibody::Mat3 C_PF2OGF = multibody::dcm(q_OGF2PF).transpose();  // C(q*) of eq. 2
  Vec6 s;
  for (size_t k = 0; k < 6; ++k) {
    const Vec3 v_pcm = g.v_vc_ogcm[k] - (g.v_inb2joint - g.v_body2joint);                  // eq. 1
    const Vec3 moved = g.v_inb2joint + r_OGF + C_PF2OGF * (v_pcm - g.v_body2joint);        // eq. 2
    s[static_cast<Eigen::Index>(k)] = (moved - g.v_vc_ogcm[k]).dot(g.u_vc[k]);            // eq. 3
  }
  return s;
}

Vec4 pose_quaternion(const Vec6& u) { return multibody::quaternion_from_rotation_vector(u.tail<3>()); }

Mat6 k_pose(const IsolatorGeometry& g, double step) {
  // eq. 4: ds/du by central differences about the reference pose u = 0, then its inverse.
  Mat6 J;
  for (int j = 0; j < 6; ++j) {
    Vec6 up = Vec6::Zero(), um = Vec6::Zero();
    up[j] = step;
    um[j] = -step;
    const Vec6 sp = lvdt_displacements(g, up.head<3>(), pose_quaternion(up));
    const Vec6 sm = lvdt_displacements(g, um.head<3>(), pose_quaternion(um));
    J.col(j) = (sp - sm) / (2.0 * step);
  }
  return J.inverse();
}

Mat6 k_vcf_inverse(const IsolatorGeometry& g) {
  Mat6 A;
  for (size_t k = 0; k < 6; ++k) {
    const Vec3 v_pcm = g.v_vc_ogcm[k] - (g.v_inb2joint - g.v_body2joint);  // eq. 1
    const Vec3 lever = v_pcm - g.v_body2joint;  // coil location from the free-joint point
    const auto c = static_cast<Eigen::Index>(k);
    A.block<3, 1>(0, c) = g.u_vc[k];
    A.block<3, 1>(3, c) = lever.cross(g.u_vc[k]);
  }
  return A;
}

Mat6 k_vcf(const IsolatorGeometry& g) { return k_vcf_inverse(g).inverse(); }

}  // namespace pysim::transceiver
