// TransceiverPlant FMU: the adapter between the FMI glue and pysim::transceiver::Plant (the multibody
// isolator, local sensors and optics of the paper's sections 2.1-2.2). Variable names are ICD.md's.
#include <Eigen/Core>

#include "fmu_model.hpp"
#include "pysim/transceiver/plant.hpp"

namespace pysim::fmu {

namespace {

// Positions in the variable table below; keep both in the same order.
enum Var {
  kBaseQ, kBaseW, kBaseDw, kGimbalTau, kVoicecoilF, kFsmTau,                      // inputs
  kGimbalAngle, kGimbalRate, kPlatformR, kPlatformV, kPlatformQ, kPlatformW,    // outputs
  kPlatformQIF2PF, kFsmAngle, kFsmRate, kLvdtS, kUplinkX, kUplinkY, kDownlinkX,
  kDownlinkY, kDownlinkAz, kDownlinkEl,
  kSeed, kNoiseDensity, kUplinkDirection, kDescriptionFile, kRtol, kAtol, kAtolV, kMaxSteps,  // parameters
};

using transceiver::Plant;
using transceiver::PlantInputs;
using transceiver::PlantOutputs;
using transceiver::PlantParams;

template <class Vec>
void read(const Values& v, int var, Vec& out) {
  for (int i = 0; i < out.size(); ++i) out[i] = v.real(var)[i];
}
template <class Vec>
void write(Values& v, int var, const Vec& in) {
  for (int i = 0; i < in.size(); ++i) v.real(var)[i] = in[i];
}

class TransceiverModel final : public Model {
 public:
  explicit TransceiverModel(const Context& ctx) : ctx_(ctx) {}

  Status initialize(Values& v, double t0) override {
    PlantParams p;
    p.description_file = v.string(kDescriptionFile);
    if (!p.description_file.empty() && p.description_file[0] != '/' && !ctx_.resource_dir().empty())
      p.description_file = ctx_.resource_dir() + "/" + p.description_file;  // relative to resources/
    p.lvdt_noise_density = v.real(kNoiseDensity)[0];
    p.seed = static_cast<uint64_t>(static_cast<uint32_t>(v.integer(kSeed)[0]));
    read(v, kUplinkDirection, p.uplink_direction_IF);
    p.rtol = v.real(kRtol)[0];
    p.atol = v.real(kAtol)[0];
    p.atol_v = v.real(kAtolV)[0];
    p.max_steps = v.integer(kMaxSteps)[0];
    std::string error;
    plant_ = Plant::create(p, error);
    if (!plant_) {
      ctx_.log(Status::Error, "parameters: %s", error.c_str());
      return Status::Error;
    }
    read_inputs(v);
    if (!plant_->initialize(t0, u_, y_, error)) {
      ctx_.log(Status::Error, "initialization: %s", error.c_str());
      return Status::Error;
    }
    write_outputs(v);
    return Status::OK;
  }

  Status step(Values& v, double t, double h) override {
    read_inputs(v);
    std::string error;
    if (!plant_->step(t, h, u_, y_, error)) {
      ctx_.log(Status::Error, "step [%.9g, %.9g] s: %s", t, t + h, error.c_str());
      return Status::Error;
    }
    write_outputs(v);
    return Status::OK;
  }

  void save_state(std::vector<uint8_t>& out) const override {
    if (plant_) plant_->save_state(out);
  }

  bool restore_state(const uint8_t* data, size_t size) override {
    std::string error;
    if (!plant_ || !plant_->restore_state(data, size, error)) {
      ctx_.log(Status::Error, "restoring the plant state: %s", plant_ ? error.c_str() : "not initialized");
      return false;
    }
    return true;
  }

 private:
  void read_inputs(const Values& v) {
    read(v, kBaseQ, u_.q_IF2BB);
    read(v, kBaseW, u_.w_BB_BB);
    read(v, kBaseDw, u_.dw_BB_BB);
    read(v, kGimbalTau, u_.gimbal_tau);
    read(v, kVoicecoilF, u_.voicecoil_f);
    read(v, kFsmTau, u_.fsm_tau);
  }
  void write_outputs(Values& v) const {
    write(v, kGimbalAngle, y_.gimbal_angle);
    write(v, kGimbalRate, y_.gimbal_rate);
    write(v, kPlatformR, y_.platform_r);
    write(v, kPlatformV, y_.platform_v);
    write(v, kPlatformQ, y_.platform_q);
    write(v, kPlatformW, y_.platform_w);
    write(v, kPlatformQIF2PF, y_.q_IF2PF);
    write(v, kFsmAngle, y_.fsm_angle);
    write(v, kFsmRate, y_.fsm_rate);
    write(v, kLvdtS, y_.lvdt_s);
    v.real(kUplinkX)[0] = y_.uplink_x;
    v.real(kUplinkY)[0] = y_.uplink_y;
    v.real(kDownlinkX)[0] = y_.downlink_x;
    v.real(kDownlinkY)[0] = y_.downlink_y;
    v.real(kDownlinkAz)[0] = y_.downlink_az;
    v.real(kDownlinkEl)[0] = y_.downlink_el;
  }

  const Context& ctx_;
  std::unique_ptr<Plant> plant_;
  PlantInputs u_;
  PlantOutputs y_;
};

}  // namespace

const ModelSpec& model_spec() {
  static const ModelSpec spec = [] {
    using C = Causality;
    using V = Variability;
    const auto R = VarType::Real;
    ModelSpec s;
    s.model_name = "TransceiverPlant";
    s.instantiation_token = "{8c4e2f9a-3b71-4d0e-a5c6-1f2e7d9b0a31}";
    s.description =
        "Optical transceiver plant: prescribed basebody, two gimbals, isolated platform on voice coils and an "
        "umbilical, FSM; LVDT local sensors and focal-plane optics (pysim)";
    s.variables = {
        {"basebody.q", R, C::Input, V::Continuous, 4, {0, 0, 0, 1}, "", "", "attitude q_IF2BB [x y z w], prescribed", -1.5, 1.5},
        {"basebody.w", R, C::Input, V::Continuous, 3, {0}, "", "rad/s", "angular velocity of BB relative to IF, in BB"},
        {"basebody.dw", R, C::Input, V::Continuous, 3, {0}, "", "rad/s2", "angular acceleration of BB, in BB"},
        {"gimbal.tau", R, C::Input, V::Continuous, 2, {0}, "", "N.m", "inner and outer gimbal joint torques"},
        {"voicecoil.f", R, C::Input, V::Continuous, 6, {0}, "", "N", "voice coil forces along their lines of action"},
        {"fsm.tau", R, C::Input, V::Continuous, 2, {0}, "", "N.m", "FSM u-joint torques"},
        {"gimbal.angle", R, C::Output, V::Continuous, 2, {}, "", "rad", "inner and outer gimbal angles"},
        {"gimbal.rate", R, C::Output, V::Continuous, 2, {}, "", "rad/s", "inner and outer gimbal rates"},
        {"platform.r", R, C::Output, V::Continuous, 3, {}, "", "m", "free-joint translation of PF relative to OGF, in OGF"},
        {"platform.v", R, C::Output, V::Continuous, 3, {}, "", "m/s", "rate of platform.r, in OGF"},
        {"platform.q", R, C::Output, V::Continuous, 4, {}, "", "", "orientation q_OGF2PF [x y z w]"},
        {"platform.w", R, C::Output, V::Continuous, 3, {}, "", "rad/s", "angular velocity of PF relative to OGF, in PF"},
        {"platform.q_IF2PF", R, C::Output, V::Continuous, 4, {}, "", "", "inertial platform attitude q_IF2PF [x y z w]"},
        {"fsm.angle", R, C::Output, V::Continuous, 2, {}, "", "rad", "FSM u-joint angles"},
        {"fsm.rate", R, C::Output, V::Continuous, 2, {}, "", "rad/s", "FSM u-joint rates"},
        {"lvdt.s", R, C::Output, V::Continuous, 6, {}, "", "m", "local sensor displacements (eqs 1-3), noise included"},
        {"uplink.x", R, C::Output, V::Continuous, 1, {}, "", "px", "uplink (receive) beam focal-plane column (eq 7)"},
        {"uplink.y", R, C::Output, V::Continuous, 1, {}, "", "px", "uplink (receive) beam focal-plane row (eq 7)"},
        {"downlink.x", R, C::Output, V::Continuous, 1, {}, "", "px", "downlink (transmit) beam focal-plane column (eq 18)"},
        {"downlink.y", R, C::Output, V::Continuous, 1, {}, "", "px", "downlink (transmit) beam focal-plane row (eq 18)"},
        {"downlink.az", R, C::Output, V::Continuous, 1, {}, "", "rad", "inertial azimuth of the downlink beam (eq 19)"},
        {"downlink.el", R, C::Output, V::Continuous, 1, {}, "", "rad", "inertial elevation of the downlink beam (eq 19)"},
        {"seed", VarType::Integer, C::Parameter, V::Fixed, 1, {0}, "", "", "seed of the local-sensor noise", 0, 2147483647},
        {"lvdt.noise_density", R, C::Parameter, V::Fixed, 1, {1e-9}, "", "m/sqrt(Hz)", "LVDT white noise density (one-sided)", 0, 1e-3},
        {"uplink.direction", R, C::Parameter, V::Fixed, 3, {0, 1, 0}, "", "", "inertial unit vector of the uplink beam", -1, 1},
        {"description.file", VarType::String, C::Parameter, V::Fixed, 1, {}, "", "", "system description file replacing the built-in one (absolute, or relative to resources/); empty for the built-in"},
        {"cvode.rtol", R, C::Parameter, V::Fixed, 1, {transceiver::PlantParams{}.rtol}, "", "", "CVODE relative tolerance", 1e-14, 1e-2},
        {"cvode.atol", R, C::Parameter, V::Fixed, 1, {transceiver::PlantParams{}.atol}, "", "", "CVODE absolute tolerance of positions and angles [m, rad]", 1e-18, 1e-2},
        {"cvode.atol_v", R, C::Parameter, V::Fixed, 1, {transceiver::PlantParams{}.atol_v}, "", "", "CVODE absolute tolerance of rates [m/s, rad/s]; 0: cvode.atol", 0, 1e-2},
        {"cvode.max_steps", VarType::Integer, C::Parameter, V::Fixed, 1,
         {static_cast<double>(transceiver::PlantParams{}.max_steps)}, "", "",
         "CVODE internal steps allowed per communication step (more: the step fails with CVODE's message)", 1,
         1e9},
    };
    return s;
  }();
  return spec;
}

std::unique_ptr<Model> create_model(const Context& ctx) { return std::make_unique<TransceiverModel>(ctx); }

}  // namespace pysim::fmu
