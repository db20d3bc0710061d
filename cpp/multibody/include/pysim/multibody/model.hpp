// The immutable multibody tree (Pinocchio's Model/Data split: this is the Model; algorithms write Data).
//
// Conventions, as in SD/FAST: every body frame has its origin at the body's mass centre and, in the
// reference configuration (all joint coordinates zero, free-joint quaternions identity), every body frame is
// aligned with the base frame. Vectors of the description (bodytojoint, inbtojoint, pin axes, force-element
// locations and directions) are given in that reference configuration.
//
// Body 0 is the prescribed base: its mass centre is fixed in inertial space and its attitude q_IF2BB, rate
// omega_BB_BB and angular acceleration are inputs. Bodies are stored parents before children.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "pysim/multibody/spatial.hpp"

namespace pysim::multibody {

enum class JointType {
  Prescribed,  //!< the base: 6 DOF, motion given (no coordinates of its own)
  Pin,         //!< 1 DOF rotation about an axis fixed in both bodies
  UJoint,      //!< 2 DOF: pin 1 fixed in the inboard body, pin 2 fixed in the body (rotated by pin 1)
  Free,        //!< 6 DOF: translation of the joint point in the inboard frame, then quaternion q_inb2body
};

const char* joint_type_name(JointType t);

struct Body {
  std::string name;
  int parent = -1;                  //!< index of the inboard body, -1 for the base
  JointType joint = JointType::Pin;
  double mass = 0.0;                //!< [kg]
  Mat3 inertia = Mat3::Zero();      //!< [kg m^2] about the mass centre, body axes
  Vec3 bodytojoint = Vec3::Zero();  //!< [m] from this body's mass centre to the joint, reference configuration
  Vec3 inbtojoint = Vec3::Zero();   //!< [m] from the inboard body's mass centre to the joint
  Vec3 axis[2] = {Vec3::UnitZ(), Vec3::UnitX()};  //!< [-] unit pin axes (pin: axis[0]; u-joint: both)
  double spring[2] = {0.0, 0.0};    //!< [N m/rad] joint springs per pin axis (pin, u-joint)
  double damping[2] = {0.0, 0.0};   //!< [N m s/rad] joint dampers per pin axis
  int q_index = 0;                  //!< first position coordinate in q
  int v_index = 0;                  //!< first velocity coordinate in v
  int nq = 0;                       //!< number of position coordinates (free: 3 + 4 quaternion)
  int nv = 0;                       //!< number of velocity coordinates (free: 3 translation rates + 3 rates)
  Vec3 r_ref = Vec3::Zero();        //!< [m] mass centre in the base frame, reference configuration (derived)
  int line = 0;                     //!< line of the description where the body starts (for messages)
};

//! 6x6 linear spring-damper between two bodies at a point (an umbilical, a flexure).
//! Deflection e = [delta; phi]: delta is the displacement of the point fixed in B from the point fixed in A
//! (coincident in the reference configuration), in A axes; phi = 2 vec(q_A2B) (sign chosen with w >= 0),
//! the rotation vector to second order. Wrench y = K e + D de/dt acts on B (minus) and on A (plus) at the
//! point fixed in B, the rotational part mapped through the quaternion kinematics so that V = e^T K e / 2 is
//! an exact potential (conservative when D = 0).
struct Bushing {
  std::string name;
  int body_a = 0, body_b = 0;
  Vec3 location_a = Vec3::Zero();  //!< [m] the point from A's mass centre, A axes
  Vec3 location_b = Vec3::Zero();  //!< [m] the same point from B's mass centre, B axes (derived)
  Mat6 stiffness = Mat6::Zero();   //!< [N/m, N/rad, N m/m, N m/rad] symmetric, positive semi-definite
  Mat6 damping = Mat6::Zero();     //!< [N s/m, ..., N m s/rad] symmetric, positive semi-definite
  int line = 0;
};

//! A force of given magnitude along a line of action fixed in A (a voice coil): +f u on B at the point fixed
//! in B that coincides with the A point in the reference configuration, -f u on A at the same place.
struct PointForce {
  std::string name;
  int body_a = 0, body_b = 0;
  Vec3 location_a = Vec3::Zero();  //!< [m] from A's mass centre, A axes
  Vec3 location_b = Vec3::Zero();  //!< [m] from B's mass centre, B axes (derived)
  Vec3 direction_a = Vec3::UnitX();  //!< [-] unit line of action, A axes
  int line = 0;
};

//! A block of the description that the multibody loader does not interpret (e.g. `optics`), kept with its
//! line numbers so that the application can check it and name the line in its messages.
struct ExtraBlock {
  struct Entry {
    std::string key;
    std::vector<std::string> values;
    int line = 0;
  };
  std::string type, name;
  int line = 0;
  std::vector<Entry> entries;
  const Entry* find(const std::string& key) const {
    for (const auto& e : entries)
      if (e.key == key) return &e;
    return nullptr;
  }
};

//! Description error: names the file and the line (and the key and value when there is one).
class DescriptionError : public std::runtime_error {
 public:
  DescriptionError(const std::string& file, int line, const std::string& message)
      : std::runtime_error(file + ":" + std::to_string(line) + ": " + message), file_(file), line_(line) {}
  const std::string& file() const { return file_; }
  int line() const { return line_; }

 private:
  std::string file_;
  int line_;
};

class Model {
 public:
  //! Checks the tree and derives indices and reference positions. Throws DescriptionError.
  Model(std::string source, std::vector<Body> bodies, std::vector<Bushing> bushings,
        std::vector<PointForce> point_forces, std::vector<ExtraBlock> extra = {});

  const std::string& source() const { return source_; }  //!< file name or "<built-in ...>"
  int num_bodies() const { return static_cast<int>(bodies_.size()); }
  int nq() const { return nq_; }
  int nv() const { return nv_; }
  const Body& body(int i) const { return bodies_.at(static_cast<size_t>(i)); }
  const std::vector<Body>& bodies() const { return bodies_; }
  const std::vector<Bushing>& bushings() const { return bushings_; }
  const std::vector<PointForce>& point_forces() const { return point_forces_; }
  const std::vector<ExtraBlock>& extra_blocks() const { return extra_; }
  //! Index of a body by name, -1 if none.
  int body_index(const std::string& name) const;

  //! Neutral (reference) configuration: zero angles and translations, identity quaternions.
  Eigen::VectorXd neutral() const;

 private:
  std::string source_;
  std::vector<Body> bodies_;
  std::vector<Bushing> bushings_;
  std::vector<PointForce> point_forces_;
  std::vector<ExtraBlock> extra_;
  int nq_ = 0, nv_ = 0;
};

}  // namespace pysim::multibody
