// Optical model of the transceiver (paper section 2.2, eqs. 6-19).
//
// Directions are line-of-sight unit vectors: the uplink direction points from the spacecraft to the uplink
// source, the downlink direction is where the downlink beam is sent. Angles follow eqs. 9-10:
// az = atan2(d_x, d_y), el = atan2(d_z, sqrt(d_x^2 + d_y^2)), zero along the boresight +y.
//
// The reflected frame (eq. 15) is built once from the FSM at zero joint angles. The downlink's sky direction
// in PF has the components of the reflected beam in RF (eq. 19's "RF coaligned with PF", the primary's last
// reflection returning the beam to +y); with this, a downlink sent back along the uplink's line of sight lands
// exactly fold_offset pixels from the uplink spot, which is the fold mirror's stated purpose (eq. 18).
#pragma once

#include <Eigen/Core>
#include <string>

#include "pysim/focal_plane.hpp"
#include "pysim/multibody/spatial.hpp"

namespace pysim::transceiver {

using multibody::Mat3;
using multibody::Vec3;
using multibody::Vec4;

// Defaults are the interface numbers of pysim/focal_plane.hpp; the system description's optics block sets them
// (the built-in transceiver.sys gives the same values, which cpp/tests/test_transceiver_plant.cpp checks).
struct Optics {
  double pixels_per_radian = focal_plane::kPixelsPerRadian;  //!< [px/rad] K_OS = 1/8e-6 (eq. 8)
  Eigen::Vector2d centre{focal_plane::kBoresightX, focal_plane::kBoresightY};         //!< [px] bias of eq. 7
  Eigen::Vector2d fold_offset{focal_plane::kFoldOffsetX, focal_plane::kFoldOffsetY};  //!< [px] extra bias of eq. 18 (fold mirror)
  Vec3 fsm_normal_PF{0.0, 1.0, 0.0};              //!< [-] mirror normal at zero joint angles (n of eq. 11)
  Vec3 downlink_incident_PF{0.0, -1.0, 0.0};      //!< [-] propagation direction of the beam arriving at the FSM
  Vec3 fsm_pin1_PF = Vec3::UnitZ();               //!< [-] u-joint pin 1 (eq. 11)
  Vec3 fsm_pin2_PF = Vec3::UnitX();               //!< [-] u-joint pin 2 at zero angles (eq. 12)
  Mat3 T_PF2RF = Mat3::Identity();                //!< [-] reflected frame of eq. 15 (derived by finalize())

  //! Derives T_PF2RF from the nominal reflection; false (message in error) if the reflected beam is not
  //! perpendicular to PF's z axis (eq. 15 needs it) or the beam does not hit the mirror's front.
  bool finalize(std::string& error);
  //! Incidence angle on the FSM at zero joint angles [rad].
  double incidence_angle() const;
};

//! eqs. 9-10 (and 16-17): azimuth and elevation of a direction [rad].
Eigen::Vector2d az_el(const Vec3& d);

//! eqs. 6-10: uplink (receive beam) focal-plane position [px] (x = column, y = row).
Eigen::Vector2d uplink_position(const Optics& o, const Vec4& q_IF2PF, const Vec3& uplink_direction_IF);

//! eqs. 11-13: FSM normal in PF for the u-joint angles.
Vec3 fsm_normal(const Optics& o, double theta1, double theta2);

struct Downlink {
  Eigen::Vector2d position;  //!< [px] focal-plane position (eq. 18)
  Eigen::Vector2d az_el_RF;  //!< [rad] eqs. 16-17 in the reflected frame
  Vec3 direction_PF;         //!< [-] sky direction of the downlink in PF
  Vec3 direction_IF;         //!< [-] eq. 19
  double az = 0.0, el = 0.0; //!< [rad] inertial azimuth and elevation of direction_IF
};

//! eqs. 11-19: downlink focal-plane position and inertial direction.
Downlink downlink(const Optics& o, double theta1, double theta2, const Vec4& q_IF2PF);

}  // namespace pysim::transceiver
