#include "pysim/multibody/model.hpp"

namespace pysim::multibody {

const char* joint_type_name(JointType t) {
  switch (t) {
    case JointType::Prescribed: return "prescribed";
    case JointType::Pin: return "pin";
    case JointType::UJoint: return "ujoint";
    case JointType::Free: return "free";
  }
  return "?";
}

Model::Model(std::string source, std::vector<Body> bodies, std::vector<Bushing> bushings,
             std::vector<PointForce> point_forces, std::vector<ExtraBlock> extra)
    : source_(std::move(source)),
      bodies_(std::move(bodies)),
      bushings_(std::move(bushings)),
      point_forces_(std::move(point_forces)),
      extra_(std::move(extra)) {
  if (bodies_.empty()) throw DescriptionError(source_, 0, "no bodies");
  if (bodies_[0].joint != JointType::Prescribed || bodies_[0].parent != -1)
    throw DescriptionError(source_, bodies_[0].line, "body '" + bodies_[0].name + "': the first body must be the prescribed base");
  for (size_t i = 0; i < bodies_.size(); ++i) {
    Body& b = bodies_[i];
    if (i > 0 && (b.joint == JointType::Prescribed || b.parent < 0 || b.parent >= static_cast<int>(i)))
      throw DescriptionError(source_, b.line, "body '" + b.name + "': the inboard body must come before it");
    if (!(b.mass > 0.0)) throw DescriptionError(source_, b.line, "body '" + b.name + "': mass must be positive");
    b.q_index = nq_;
    b.v_index = nv_;
    switch (b.joint) {
      case JointType::Prescribed: b.nq = 0; b.nv = 0; break;
      case JointType::Pin: b.nq = 1; b.nv = 1; break;
      case JointType::UJoint: b.nq = 2; b.nv = 2; break;
      case JointType::Free: b.nq = 7; b.nv = 6; break;
    }
    for (int k = 0; k < 2; ++k) b.axis[k].normalize();
    nq_ += b.nq;
    nv_ += b.nv;
    // Reference configuration: all frames aligned, so positions simply add up.
    b.r_ref = i == 0 ? Vec3::Zero() : Vec3(bodies_[static_cast<size_t>(b.parent)].r_ref + b.inbtojoint - b.bodytojoint);
  }
  auto check_pair = [&](int a, int b, const std::string& name, int line) {
    if (a < 0 || b < 0 || a >= num_bodies() || b >= num_bodies() || a == b)
      throw DescriptionError(source_, line, "'" + name + "': expected two different existing bodies");
  };
  for (auto& e : bushings_) {
    check_pair(e.body_a, e.body_b, e.name, e.line);
    e.location_b = bodies_[static_cast<size_t>(e.body_a)].r_ref + e.location_a - bodies_[static_cast<size_t>(e.body_b)].r_ref;
  }
  for (auto& e : point_forces_) {
    check_pair(e.body_a, e.body_b, e.name, e.line);
    e.direction_a.normalize();
    e.location_b = bodies_[static_cast<size_t>(e.body_a)].r_ref + e.location_a - bodies_[static_cast<size_t>(e.body_b)].r_ref;
  }
}

int Model::body_index(const std::string& name) const {
  for (size_t i = 0; i < bodies_.size(); ++i)
    if (bodies_[i].name == name) return static_cast<int>(i);
  return -1;
}

Eigen::VectorXd Model::neutral() const {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(nq_);
  for (const auto& b : bodies_)
    if (b.joint == JointType::Free) q[b.q_index + 6] = 1.0;  // quaternion [x y z w] after the translation
  return q;
}

}  // namespace pysim::multibody
