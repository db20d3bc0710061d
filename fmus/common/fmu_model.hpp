// The internal model API of pysim's FMUs: model code implements this and knows no FMI version.
// One FMI 2.0 and one FMI 3.0 co-simulation wrapper (fmi2_wrapper.cpp, fmi3_wrapper.cpp) sit on top of it,
// check every argument and the call sequence, own the variable values and log through Context.
// modelDescription.xml for both versions is generated from the same ModelSpec (md_generator.cpp).
//
// Lifecycle (one per instance, libcosim-style): instantiate -> parameters and initial inputs are set ->
// Model::initialize(values, t0) -> Model::step(values, t, h) per communication step -> destruction.
// fmi2Reset / fmi3Reset destroy the model object and create a fresh one from the factory.
#pragma once

#include <cstdarg>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace pysim::fmu {

enum class Status { OK, Warning, Error };

enum class VarType { Real, Integer, Boolean, String };  // FMI 3: Float64, Int32, Boolean, String
enum class Causality { Parameter, Input, Output };
enum class Variability { Fixed, Tunable, Discrete, Continuous };

//! One row of a model's variable table. Arrays (size > 1) become name[1]..name[size] scalars in FMI 2 and
//! one array variable with a Dimension in FMI 3.
struct VariableSpec {
  std::string name;             //!< ICD base name, e.g. "basebody.q"
  VarType type = VarType::Real;
  Causality causality = Causality::Input;
  Variability variability = Variability::Continuous;
  int size = 1;                 //!< number of elements
  std::vector<double> start;    //!< inputs and parameters: one value (all elements) or size values
  std::string start_string;     //!< String parameters
  std::string unit;             //!< SI unit symbol, "" for none
  std::string description;
  double min = -std::numeric_limits<double>::infinity();  //!< checked by the wrappers on every set
  double max = std::numeric_limits<double>::infinity();
};

struct ModelSpec {
  std::string model_name;        //!< also the model identifier (binary name)
  std::string instantiation_token;  //!< GUID in FMI 2
  std::string description;
  std::vector<VariableSpec> variables;
};

//! Flat storage of every variable's value, owned by the wrapper. Indices are positions in ModelSpec::variables.
class Values {
 public:
  explicit Values(const ModelSpec& spec);
  double* real(int var) { return reals_.data() + offset_[var]; }
  const double* real(int var) const { return reals_.data() + offset_[var]; }
  int32_t* integer(int var) { return ints_.data() + offset_[var]; }
  const int32_t* integer(int var) const { return ints_.data() + offset_[var]; }
  bool* boolean(int var) { return reinterpret_cast<bool*>(bools_.data() + offset_[var]); }
  const bool* boolean(int var) const { return reinterpret_cast<const bool*>(bools_.data() + offset_[var]); }
  std::string& string(int var) { return strings_[offset_[var]]; }
  const std::string& string(int var) const { return strings_[offset_[var]]; }

  // Used by the wrappers for state snapshots.
  void save(std::vector<uint8_t>& out) const;
  bool restore(const uint8_t*& p, const uint8_t* end);

 private:
  std::vector<size_t> offset_;     // per variable, into the storage of its type
  std::vector<double> reals_;
  std::vector<int32_t> ints_;
  std::vector<uint8_t> bools_;
  std::vector<std::string> strings_;
};

//! What a model may use of its environment: a logger and the FMU's resources folder.
class Context {
 public:
  virtual ~Context() = default;
  //! printf-style message to the importer's logger (category "logStatusError" etc. chosen from status).
  virtual void log(Status status, const char* fmt, ...) const __attribute__((format(printf, 3, 4))) = 0;
  virtual const std::string& resource_dir() const = 0;  //!< absolute path, no trailing slash, "" if unknown
  virtual const std::string& instance_name() const = 0;
};

//! A model instance. No global or static mutable state anywhere: instances run in parallel threads.
//! Methods never throw; they log the reason through the Context and return Status::Error.
class Model {
 public:
  virtual ~Model() = default;
  //! Leaving initialization mode: read parameters and inputs from v, build, write outputs at t0.
  virtual Status initialize(Values& v, double t0) = 0;
  //! One communication step [t, t + h] with the inputs in v held constant; write outputs at t + h into v.
  virtual Status step(Values& v, double t, double h) = 0;
  //! The model's internal state beyond the variable values (integrator state, random generator, ...).
  virtual void save_state(std::vector<uint8_t>& out) const = 0;
  //! Restore what save_state wrote; false (after logging) if the bytes do not fit.
  virtual bool restore_state(const uint8_t* data, size_t size) = 0;
};

// Each FMU's model library defines these two (in namespace pysim::fmu).
const ModelSpec& model_spec();
std::unique_ptr<Model> create_model(const Context& ctx);

// Helpers for save_state/restore_state of plain values.
template <class T>
inline void put(std::vector<uint8_t>& out, const T& x) {
  const auto* b = reinterpret_cast<const uint8_t*>(&x);
  out.insert(out.end(), b, b + sizeof(T));
}
template <class T>
inline bool get(const uint8_t*& p, const uint8_t* end, T& x) {
  if (static_cast<size_t>(end - p) < sizeof(T)) return false;
  std::memcpy(&x, p, sizeof(T));
  p += sizeof(T);
  return true;
}

}  // namespace pysim::fmu
