// Writes modelDescription.xml for FMI 2.0 or 3.0 from the model's one variable table (model_spec()).
// Usage: <model>_mdgen 2|3 <output file>. Value references are value_reference()'s, as in the wrappers.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <set>
#include <sstream>
#include <string>

#include "fmu_model.hpp"

using namespace pysim::fmu;

namespace {

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char ch : s) {
    switch (ch) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += ch;
    }
  }
  return out;
}

std::string number(double v, VarType type) {
  char buf[40];
  if (type == VarType::Integer) {
    std::snprintf(buf, sizeof(buf), "%d", static_cast<int>(v));
  } else if (type == VarType::Boolean) {
    std::snprintf(buf, sizeof(buf), "%s", v != 0.0 ? "true" : "false");
  } else {
    // The shortest of %.15g..%.17g that reads back as the same double.
    for (int digits = 15; digits <= 17; ++digits) {
      std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
      if (std::strtod(buf, nullptr) == v) break;
    }
  }
  return buf;
}

const char* causality(Causality c) {
  switch (c) {
    case Causality::Parameter: return "parameter";
    case Causality::Input: return "input";
    case Causality::Output: return "output";
  }
  return "";
}

const char* variability(const VariableSpec& v) {
  // Integer, Boolean and String variables cannot be continuous.
  if (v.type != VarType::Real && v.variability == Variability::Continuous) return "discrete";
  switch (v.variability) {
    case Variability::Fixed: return "fixed";
    case Variability::Tunable: return "tunable";
    case Variability::Discrete: return "discrete";
    case Variability::Continuous: return "continuous";
  }
  return "";
}

bool has_start(const VariableSpec& v) { return v.causality != Causality::Output; }

double start_of(const VariableSpec& v, int e) {
  if (v.start.empty()) return 0.0;
  return v.start.size() == 1 ? v.start[0] : v.start[static_cast<size_t>(e)];
}

std::string range(const VariableSpec& v) {
  std::string s;
  if (v.type == VarType::Real || v.type == VarType::Integer) {
    if (std::isfinite(v.min)) s += " min=\"" + number(v.min, v.type) + "\"";
    if (std::isfinite(v.max)) s += " max=\"" + number(v.max, v.type) + "\"";
  }
  return s;
}

std::set<std::string> units(const ModelSpec& spec) {
  std::set<std::string> u;
  for (const auto& v : spec.variables)
    if (!v.unit.empty() && v.type == VarType::Real) u.insert(v.unit);
  u.insert("s");
  return u;
}

void header_common(std::ostream& o, const ModelSpec& spec) {
  o << "  <UnitDefinitions>\n";
  for (const auto& u : units(spec)) o << "    <Unit name=\"" << xml_escape(u) << "\"/>\n";
  o << "  </UnitDefinitions>\n";
  o << "  <LogCategories>\n"
       "    <Category name=\"logEvents\" description=\"events and information\"/>\n"
       "    <Category name=\"logStatusWarning\" description=\"warnings\"/>\n"
       "    <Category name=\"logStatusError\" description=\"errors: the reason of every error status\"/>\n"
       "  </LogCategories>\n";
  o << "  <DefaultExperiment startTime=\"0\" stepSize=\"0.001\"/>\n";
}

void fmi2(std::ostream& o, const ModelSpec& spec) {
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<fmiModelDescription fmiVersion=\"2.0\" modelName=\"" << xml_escape(spec.model_name) << "\" guid=\""
    << xml_escape(spec.instantiation_token) << "\" description=\"" << xml_escape(spec.description)
    << "\" generationTool=\"pysim\" variableNamingConvention=\"structured\" numberOfEventIndicators=\"0\">\n";
  o << "  <CoSimulation modelIdentifier=\"" << xml_escape(spec.model_name)
    << "\" canHandleVariableCommunicationStepSize=\"true\" canGetAndSetFMUstate=\"true\""
       " canSerializeFMUstate=\"true\" canNotUseMemoryManagementFunctions=\"true\""
       " canBeInstantiatedOnlyOncePerProcess=\"false\" needsExecutionTool=\"false\"/>\n";
  header_common(o, spec);
  o << "  <ModelVariables>\n";
  o << "    <ScalarVariable name=\"time\" valueReference=\"" << kTimeValueReference
    << "\" causality=\"independent\" variability=\"continuous\""
       " description=\"simulation time\"><Real unit=\"s\"/></ScalarVariable>\n";
  static const char* tags[] = {"Real", "Integer", "Boolean", "String"};
  std::vector<int> outputs;
  int index = 2;  // position in ModelVariables (1-based) for ModelStructure; index 1 is time
  for (size_t k = 0; k < spec.variables.size(); ++k) {
    const auto& v = spec.variables[k];
    for (int e = 0; e < v.size; ++e, ++index) {
      std::string name = v.name;
      if (v.size > 1) name += "[" + std::to_string(e + 1) + "]";
      const uint32_t vr = value_reference(spec, FmiVersion::Fmi2, static_cast<int>(k), e);
      o << "    <ScalarVariable name=\"" << xml_escape(name) << "\" valueReference=\"" << vr << "\" causality=\""
        << causality(v.causality) << "\" variability=\"" << variability(v) << "\"";
      if (v.causality == Causality::Parameter) o << " initial=\"exact\"";
      o << " description=\"" << xml_escape(v.description) << "\">";
      o << "<" << tags[static_cast<int>(v.type)];
      if (v.type == VarType::Real && !v.unit.empty()) o << " unit=\"" << xml_escape(v.unit) << "\"";
      if (has_start(v)) {
        if (v.type == VarType::String)
          o << " start=\"" << xml_escape(v.start_string) << "\"";
        else
          o << " start=\"" << number(start_of(v, e), v.type) << "\"";
      }
      o << range(v) << "/></ScalarVariable>\n";
      if (v.causality == Causality::Output) outputs.push_back(index);
    }
  }
  o << "  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n";
  for (int i : outputs) o << "      <Unknown index=\"" << i << "\"/>\n";
  o << "    </Outputs>\n    <InitialUnknowns>\n";
  for (int i : outputs) o << "      <Unknown index=\"" << i << "\"/>\n";
  o << "    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n";
}

void fmi3(std::ostream& o, const ModelSpec& spec) {
  o << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
    << "<fmiModelDescription fmiVersion=\"3.0\" modelName=\"" << xml_escape(spec.model_name)
    << "\" instantiationToken=\"" << xml_escape(spec.instantiation_token) << "\" description=\""
    << xml_escape(spec.description) << "\" generationTool=\"pysim\" variableNamingConvention=\"structured\">\n";
  o << "  <CoSimulation modelIdentifier=\"" << xml_escape(spec.model_name)
    << "\" canHandleVariableCommunicationStepSize=\"true\" canGetAndSetFMUState=\"true\""
       " canSerializeFMUState=\"true\" canBeInstantiatedOnlyOncePerProcess=\"false\""
       " needsExecutionTool=\"false\" hasEventMode=\"false\" providesIntermediateUpdate=\"false\"/>\n";
  header_common(o, spec);
  o << "  <ModelVariables>\n";
  o << "    <Float64 name=\"time\" valueReference=\"" << kTimeValueReference
    << "\" causality=\"independent\" variability=\"continuous\""
       " unit=\"s\" description=\"simulation time\"/>\n";
  static const char* tags[] = {"Float64", "Int32", "Boolean", "String"};
  std::vector<uint32_t> outputs;
  for (size_t k = 0; k < spec.variables.size(); ++k) {
    const auto& v = spec.variables[k];
    const uint32_t vr = value_reference(spec, FmiVersion::Fmi3, static_cast<int>(k));
    const char* tag = tags[static_cast<int>(v.type)];
    o << "    <" << tag << " name=\"" << xml_escape(v.name) << "\" valueReference=\"" << vr << "\" causality=\""
      << causality(v.causality) << "\" variability=\"" << variability(v) << "\"";
    if (v.causality == Causality::Parameter) o << " initial=\"exact\"";
    if (v.type == VarType::Real && !v.unit.empty()) o << " unit=\"" << xml_escape(v.unit) << "\"";
    o << " description=\"" << xml_escape(v.description) << "\"" << range(v);
    if (has_start(v) && v.type != VarType::String) {
      o << " start=\"";
      for (int e = 0; e < v.size; ++e) o << (e ? " " : "") << number(start_of(v, e), v.type);
      o << "\"";
    }
    if (v.size > 1 || (has_start(v) && v.type == VarType::String)) {
      o << ">";
      if (v.size > 1) o << "<Dimension start=\"" << v.size << "\"/>";
      if (has_start(v) && v.type == VarType::String) o << "<Start value=\"" << xml_escape(v.start_string) << "\"/>";
      o << "</" << tag << ">\n";
    } else {
      o << "/>\n";
    }
    if (v.causality == Causality::Output) outputs.push_back(vr);
  }
  o << "  </ModelVariables>\n  <ModelStructure>\n";
  for (uint32_t r : outputs) o << "    <Output valueReference=\"" << r << "\"/>\n";
  for (uint32_t r : outputs) o << "    <InitialUnknown valueReference=\"" << r << "\"/>\n";
  o << "  </ModelStructure>\n</fmiModelDescription>\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3 || (std::string(argv[1]) != "2" && std::string(argv[1]) != "3")) {
    std::cerr << "usage: " << argv[0] << " 2|3 <modelDescription.xml>\n";
    return 2;
  }
  std::ostringstream text;
  if (std::string(argv[1]) == "2")
    fmi2(text, model_spec());
  else
    fmi3(text, model_spec());
  std::ofstream out(argv[2]);
  out << text.str();
  if (!out) {
    std::cerr << argv[0] << ": cannot write " << argv[2] << "\n";
    return 1;
  }
  return 0;
}
