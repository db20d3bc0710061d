#include "pysim/transceiver/optics.hpp"

#include <cmath>
#include <string>

namespace pysim::transceiver {

using multibody::axis_angle;
using multibody::dcm;

namespace {
Vec3 reflect(const Vec3& n, const Vec3& d) { return d - 2.0 * n.dot(d) * n; }  // eq. 14: (I - 2 n n^T) d
}  // namespace

bool Optics::finalize(std::string& error) {
  fsm_normal_PF.normalize();
  downlink_incident_PF.normalize();
  fsm_pin1_PF.normalize();
  fsm_pin2_PF.normalize();
  if (!(fsm_normal_PF.dot(downlink_incident_PF) < 0.0)) {
    error = "optics: the downlink beam (downlink_incident) must travel against the FSM normal (fsm_normal) to "
            "hit the mirror's front, but their dot product is " + std::to_string(fsm_normal_PF.dot(downlink_incident_PF));
    return false;
  }
  // eq. 15: y = the reflected beam at zero FSM angles, z = PF's z axis, x = y x z.
  const Vec3 y = reflect(fsm_normal_PF, downlink_incident_PF);
  const Vec3 z = Vec3::UnitZ();
  if (std::abs(y.dot(z)) > 1e-9) {
    error = "optics: the nominal reflected downlink beam has z component " + std::to_string(y.z()) +
            " in PF; eq. 15 builds the reflected frame with z = [0 0 1] and needs it perpendicular";
    return false;
  }
  const Vec3 yy = (y - y.dot(z) * z).normalized();
  const Vec3 x = yy.cross(z);
  T_PF2RF.row(0) = x.transpose();
  T_PF2RF.row(1) = yy.transpose();
  T_PF2RF.row(2) = z.transpose();
  return true;
}

double Optics::incidence_angle() const { return std::acos(-fsm_normal_PF.dot(downlink_incident_PF)); }

Eigen::Vector2d az_el(const Vec3& d) {
  return {std::atan2(d.x(), d.y()), std::atan2(d.z(), std::hypot(d.x(), d.y()))};  // eqs. 9-10
}

Eigen::Vector2d uplink_position(const Optics& o, const Vec4& q_IF2PF, const Vec3& uplink_direction_IF) {
  const Vec3 i_PF = dcm(q_IF2PF) * uplink_direction_IF;  // eq. 6
  const Eigen::Vector2d ae = az_el(i_PF);
  return -o.pixels_per_radian * ae + o.centre;  // eq. 7 with K_OS of eq. 8
}

Vec3 fsm_normal(const Optics& o, double theta1, double theta2) {
  const Mat3 R1 = axis_angle(o.fsm_pin1_PF, theta1);
  const Vec3 n1 = R1 * o.fsm_normal_PF;                 // eq. 11
  const Vec3 pin2 = R1 * o.fsm_pin2_PF;                 // eq. 12
  return axis_angle(pin2, theta2) * n1;                 // eq. 13
}

Downlink downlink(const Optics& o, double theta1, double theta2, const Vec4& q_IF2PF) {
  Downlink d;
  const Vec3 n = fsm_normal(o, theta1, theta2);
  const Vec3 r_PF = reflect(n, o.downlink_incident_PF);  // eq. 14
  const Vec3 r_RF = o.T_PF2RF * r_PF;                    // eq. 15
  d.az_el_RF = az_el(r_RF);                              // eqs. 16-17
  d.position = -o.pixels_per_radian * d.az_el_RF + o.centre + o.fold_offset;  // eq. 18
  d.direction_PF = r_RF;  // RF's components are the sky direction in PF (see the header)
  d.direction_IF = dcm(q_IF2PF).transpose() * d.direction_PF;  // eq. 19: C(q_IF2PF)^* maps PF into IF
  const Eigen::Vector2d ae = az_el(d.direction_IF);
  d.az = ae[0];
  d.el = ae[1];
  return d;
}

}  // namespace pysim::transceiver
