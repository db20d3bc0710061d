// Time integration of a Model with SUNDIALS CVODE (6.4): one SUNContext per Integrator, never shared, so
// instances may run in parallel threads. The inputs are piecewise constant over a communication step, so the
// integrator is re-initialised (CVodeReInit) at every communication point and quaternions are renormalised
// there. Within a step the base's angular acceleration is held constant and its attitude and rate evolve with
// it: omega(t) = omega(t_k) + domega (t - t_k), q_IF2BB integrated with the other states.
//
// State vector y = [q (nq), v (nv), q_IF2BB (4)].
#pragma once

#include <memory>
#include <string>

#include "pysim/multibody/algorithms.hpp"

namespace pysim::multibody {

enum class Method { Adams, BDF };

struct IntegratorOptions {
  double rtol = 1e-9;       //!< [-] CVODE relative tolerance
  double atol = 1e-12;      //!< [state units] CVODE absolute tolerance, all components
  long max_steps = 20000;   //!< CVODE internal steps allowed per communication step
  Method method = Method::Adams;  //!< Adams-Moulton with fixed-point iteration (non-stiff) or BDF + Newton
};

//! Inputs held constant over one communication step.
struct StepInputs {
  BaseMotion base;              //!< base attitude, rate and acceleration at the start of the step
  Eigen::VectorXd tau;          //!< [N m, N] joint forces (nv)
  Eigen::VectorXd point_force;  //!< [N] point-force magnitudes (Model::point_forces().size())
};

class Integrator {
 public:
  //! nullptr and a message if the options are invalid or SUNDIALS cannot be set up.
  static std::unique_ptr<Integrator> create(const Model& model, const IntegratorOptions& options, std::string& error);
  ~Integrator();
  Integrator(const Integrator&) = delete;
  Integrator& operator=(const Integrator&) = delete;

  //! Set time and state (quaternions are normalised). Base attitude from q_base.
  void set_state(double t, const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Vec4& q_IF2BB);
  //! Advance from t to t + h with inputs u held constant. False with a message on failure (state unchanged
  //! then). The caller checks inputs for finiteness; t must equal time().
  bool advance(double t, double h, const StepInputs& u, std::string& error);

  double time() const { return t_; }
  Eigen::Map<const Eigen::VectorXd> q() const;
  Eigen::Map<const Eigen::VectorXd> v() const;
  Vec4 q_IF2BB() const;
  //! Base rate at time() (omega at the step start plus domega times the step).
  const Vec3& omega_BB_BB() const { return omega_end_; }
  const Model& model() const { return model_; }
  const IntegratorOptions& options() const { return options_; }
  //! The whole state y = [q, v, q_IF2BB], for saving and restoring.
  Eigen::Map<const Eigen::VectorXd> state() const;
  void set_state_vector(double t, const Eigen::VectorXd& y, const Vec3& omega_BB_BB);
  //! Counters of the last advance (CVODE internal steps and right-hand-side evaluations).
  long last_steps() const { return last_steps_; }
  long last_rhs_evaluations() const { return last_rhs_; }

 private:
  Integrator(const Model& model, const IntegratorOptions& options);
  struct Access;  // the CVODE callbacks (defined with the SUNDIALS types in integrator.cpp)
  friend struct Access;
  void normalize_quaternions();

  const Model& model_;
  IntegratorOptions options_;
  Data data_;
  void* ctx_ = nullptr;    // SUNContext
  void* y_ = nullptr;      // N_Vector
  void* mem_ = nullptr;    // CVODE memory
  void* nls_ = nullptr;    // SUNNonlinearSolver (Adams)
  void* A_ = nullptr;      // SUNMatrix (BDF)
  void* ls_ = nullptr;     // SUNLinearSolver (BDF)
  double t_ = 0.0;
  double t_step_ = 0.0;    // start of the current step (base-rate reference)
  const StepInputs* inputs_ = nullptr;  // valid during advance()
  Vec3 omega_end_ = Vec3::Zero();
  std::string cvode_message_;  // last message from CVODE's error handler
  long last_steps_ = 0, last_rhs_ = 0;
  Eigen::VectorXd y_backup_;  // the state at the start of a step, restored if CVODE fails
};

}  // namespace pysim::multibody
