// Loading and checking the transceiver description: the five bodies of Figure 1, the umbilical, six voice
// coils between the outer gimbal and the platform, and the optics block.
#include <cmath>
#include <string>

#include "pysim/multibody/description.hpp"
#include "pysim/transceiver/plant.hpp"

namespace pysim::transceiver {

using multibody::Body;
using multibody::DescriptionError;
using multibody::JointType;

namespace {

void expect_body(const multibody::Model& m, const std::string& name, const std::string& parent, JointType joint,
                 int& index) {
  index = m.body_index(name);
  if (index < 0)
    throw DescriptionError(m.source(), 0, "the transceiver needs a body named '" + name + "'");
  const Body& b = m.body(index);
  if (b.joint != joint)
    throw DescriptionError(m.source(), b.line, "body '" + name + "' joint '" + multibody::joint_type_name(b.joint) +
                                                   "': the transceiver needs joint '" +
                                                   multibody::joint_type_name(joint) + "'");
  if (!parent.empty() && (b.parent < 0 || m.body(b.parent).name != parent))
    throw DescriptionError(m.source(), b.line, "body '" + name + "': the transceiver needs inb = " + parent);
}

void read_optics(const multibody::Model& m, Optics& o) {
  const multibody::ExtraBlock* blk = nullptr;
  for (const auto& x : m.extra_blocks()) {
    if (x.type != "optics") continue;
    if (blk) throw DescriptionError(m.source(), x.line, "a second 'optics' block");
    blk = &x;
  }
  if (!blk) throw DescriptionError(m.source(), 0, "the transceiver needs an 'optics' block");
  auto need = [&](const char* key) -> const multibody::ExtraBlock::Entry& {
    const auto* e = blk->find(key);
    if (!e) throw DescriptionError(m.source(), blk->line, std::string("optics: missing key '") + key + "'");
    return *e;
  };
  for (const auto& e : blk->entries) {
    const std::string& k = e.key;
    if (k != "pixels_per_radian" && k != "focal_plane_centre" && k != "fold_offset" && k != "fsm_normal" &&
        k != "downlink_incident")
      throw DescriptionError(m.source(), e.line, "optics: unknown key '" + k + "'");
    int count = 0;
    for (const auto& f : blk->entries) count += f.key == k;
    if (count > 1) throw DescriptionError(m.source(), e.line, "optics: key '" + k + "' given twice");
  }
  const auto& kos = need("pixels_per_radian");
  o.pixels_per_radian = multibody::parse_numbers(kos, m.source(), 1)[0];
  if (!(o.pixels_per_radian > 0.0))
    throw DescriptionError(m.source(), kos.line, "optics key 'pixels_per_radian' value '" + kos.values[0] +
                                                     "': expected a positive number");
  auto v2 = [&](const char* key) {
    const auto v = multibody::parse_numbers(need(key), m.source(), 2);
    return Eigen::Vector2d(v[0], v[1]);
  };
  auto v3 = [&](const char* key) {
    const auto& e = need(key);
    const auto v = multibody::parse_numbers(e, m.source(), 3);
    const Vec3 x(v[0], v[1], v[2]);
    if (!(x.norm() > 1e-12))
      throw DescriptionError(m.source(), e.line, std::string("optics key '") + key + "': expected a non-zero vector");
    return x.normalized();
  };
  o.centre = v2("focal_plane_centre");
  o.fold_offset = v2("fold_offset");
  o.fsm_normal_PF = v3("fsm_normal");
  o.downlink_incident_PF = v3("downlink_incident");
  std::string err;
  if (!o.finalize(err)) throw DescriptionError(m.source(), blk->line, err);
}

}  // namespace

std::unique_ptr<TransceiverModel> load_transceiver(const std::string& description_file, std::string& error) {
  try {
    auto tm = std::make_unique<TransceiverModel>();
    const std::vector<std::string> extra{"optics"};
    tm->model = std::make_unique<multibody::Model>(
        description_file.empty()
            ? multibody::parse_description(builtin_description(), builtin_description_name(), extra)
            : multibody::load_description(description_file, extra));
    const multibody::Model& m = *tm->model;
    if (m.num_bodies() != 5)
      throw DescriptionError(m.source(), 0, "the transceiver has five bodies (Figure 1) but the description has " +
                                                std::to_string(m.num_bodies()));
    expect_body(m, "basebody", "", JointType::Prescribed, tm->basebody);
    expect_body(m, "inner_gimbal", "basebody", JointType::Pin, tm->inner_gimbal);
    expect_body(m, "outer_gimbal", "inner_gimbal", JointType::Pin, tm->outer_gimbal);
    expect_body(m, "platform", "outer_gimbal", JointType::Free, tm->platform);
    expect_body(m, "fsm", "platform", JointType::UJoint, tm->fsm);
    const auto& pfs = m.point_forces();
    for (size_t k = 0; k < pfs.size(); ++k) {
      if (pfs[k].body_a != tm->outer_gimbal || pfs[k].body_b != tm->platform)
        throw DescriptionError(m.source(), pfs[k].line,
                               "pointforce '" + pfs[k].name + "': voice coils act between outer_gimbal and platform "
                                                              "(bodies = outer_gimbal platform)");
      tm->voicecoils.push_back(static_cast<int>(k));
    }
    if (tm->voicecoils.size() != 6)
      throw DescriptionError(m.source(), 0, "the transceiver has six voice coils but the description has " +
                                                std::to_string(tm->voicecoils.size()) + " point forces");
    const Body& pf = m.body(tm->platform);
    tm->geometry.v_inb2joint = pf.inbtojoint;
    tm->geometry.v_body2joint = pf.bodytojoint;
    for (size_t k = 0; k < 6; ++k) {
      tm->geometry.v_vc_ogcm[k] = pfs[static_cast<size_t>(tm->voicecoils[k])].location_a;
      tm->geometry.u_vc[k] = pfs[static_cast<size_t>(tm->voicecoils[k])].direction_a;
    }
    read_optics(m, tm->optics);
    const Body& fsm = m.body(tm->fsm);
    tm->optics.fsm_pin1_PF = fsm.axis[0];
    tm->optics.fsm_pin2_PF = fsm.axis[1];
    return tm;
  } catch (const DescriptionError& e) {
    error = e.what();
    return nullptr;
  } catch (const std::exception& e) {
    error = std::string(description_file.empty() ? builtin_description_name() : description_file) + ": " + e.what();
    return nullptr;
  }
}

}  // namespace pysim::transceiver
