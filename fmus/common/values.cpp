#include "fmu_model.hpp"

namespace pysim::fmu {

uint32_t value_reference(const ModelSpec& spec, FmiVersion version, int var, int elem) {
  if (version == FmiVersion::Fmi3) return static_cast<uint32_t>(var) + 1;
  uint32_t vr = 1;  // after time
  for (int k = 0; k < var; ++k) vr += static_cast<uint32_t>(spec.variables[static_cast<size_t>(k)].size);
  return vr + static_cast<uint32_t>(elem);
}

ValueReferenceMap::ValueReferenceMap(const ModelSpec& spec, FmiVersion version) {
  entries_.emplace_back(-1, 0);  // kTimeValueReference
  for (size_t k = 0; k < spec.variables.size(); ++k) {
    const int var = static_cast<int>(k);
    const int n = version == FmiVersion::Fmi2 ? spec.variables[k].size : 1;
    for (int e = 0; e < n; ++e) {
      const uint32_t vr = value_reference(spec, version, var, e);
      if (vr >= entries_.size()) entries_.resize(vr + 1, {kUnused, 0});
      entries_[vr] = {var, e};
    }
  }
}

Values::Values(const ModelSpec& spec) {
  size_t nr = 0, ni = 0, nb = 0, ns = 0;
  offset_.reserve(spec.variables.size());
  for (const auto& var : spec.variables) {
    const auto n = static_cast<size_t>(var.size);
    switch (var.type) {
      case VarType::Real: offset_.push_back(nr); nr += n; break;
      case VarType::Integer: offset_.push_back(ni); ni += n; break;
      case VarType::Boolean: offset_.push_back(nb); nb += n; break;
      case VarType::String: offset_.push_back(ns); ns += n; break;
    }
  }
  reals_.assign(nr, 0.0);
  ints_.assign(ni, 0);
  bools_.assign(nb, 0);
  strings_.assign(ns, std::string());
  // Start values of inputs and parameters (one value broadcast, or one per element).
  for (size_t k = 0; k < spec.variables.size(); ++k) {
    const auto& var = spec.variables[k];
    const int vi = static_cast<int>(k);
    for (int e = 0; e < var.size; ++e) {
      double s = 0.0;
      if (!var.start.empty()) s = var.start.size() == 1 ? var.start[0] : var.start[static_cast<size_t>(e)];
      switch (var.type) {
        case VarType::Real: real(vi)[e] = s; break;
        case VarType::Integer: integer(vi)[e] = static_cast<int32_t>(s); break;
        case VarType::Boolean: boolean(vi)[e] = s != 0.0; break;
        case VarType::String: string(vi) = var.start_string; break;
      }
    }
  }
}

void Values::save(std::vector<uint8_t>& out) const {
  const auto* r = reinterpret_cast<const uint8_t*>(reals_.data());
  out.insert(out.end(), r, r + reals_.size() * sizeof(double));
  const auto* i = reinterpret_cast<const uint8_t*>(ints_.data());
  out.insert(out.end(), i, i + ints_.size() * sizeof(int32_t));
  out.insert(out.end(), bools_.begin(), bools_.end());
  for (const auto& s : strings_) {
    put<uint64_t>(out, s.size());
    out.insert(out.end(), s.begin(), s.end());
  }
}

bool Values::restore(const uint8_t*& p, const uint8_t* end) {
  const size_t nr = reals_.size() * sizeof(double), ni = ints_.size() * sizeof(int32_t), nb = bools_.size();
  if (static_cast<size_t>(end - p) < nr + ni + nb) return false;
  std::memcpy(reals_.data(), p, nr);
  p += nr;
  std::memcpy(ints_.data(), p, ni);
  p += ni;
  std::memcpy(bools_.data(), p, nb);
  p += nb;
  for (auto& s : strings_) {
    uint64_t n = 0;
    if (!get(p, end, n) || static_cast<uint64_t>(end - p) < n) return false;
    s.assign(reinterpret_cast<const char*>(p), n);
    p += n;
  }
  return true;
}

}  // namespace pysim::fmu
