// pysim._core.processing: the portable detector processing (thin bindings; the code is cpp/processing).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <memory>
#include <stdexcept>
#include <string>

#include "pysim/processing/processor.hpp"
#include "pysim/processing/statistics.hpp"

namespace py = pybind11;
using namespace pysim::processing;

namespace {

using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Ints = py::array_t<int32_t, py::array::c_style | py::array::forcecast>;

Doubles need(const py::object& o, py::ssize_t n, const char* name) {
  Doubles a = Doubles::ensure(o);
  if (!a || a.size() != n)
    throw std::invalid_argument(std::string(name) + ": expected " + std::to_string(n) + " numbers");
  return a;
}
Ints need_int(const py::object& o, const char* name) {
  Ints a = Ints::ensure(o);
  if (!a || a.size() != kWindows) throw std::invalid_argument(std::string(name) + ": expected 64 integers");
  return a;
}

void raise(Status s, const char* where) {
  if (s != Status::Ok) throw std::invalid_argument(std::string(where) + ": " + status_message(s));
}

py::tuple layout_arrays(const Layout& l) {
  return py::make_tuple(py::array_t<int32_t>(kWindows, l.x0.data()), py::array_t<int32_t>(kWindows, l.y0.data()));
}

// The Python face of FrameResult: numpy arrays of the per-window values.
py::dict result_dict(const FrameResult& r) {
  py::array_t<double> Z(kWindows), gamma(kWindows), cx({kWindows, 2}), sumS(kWindows);
  py::array_t<bool> valid(kWindows);
  py::array_t<int32_t> role(kWindows), npix(kWindows);
  for (int k = 0; k < kWindows; ++k) {
    const WindowResult& w = r.window[k];
    Z.mutable_data()[k] = w.Z;
    gamma.mutable_data()[k] = w.gamma;
    cx.mutable_data()[2 * k] = w.x;
    cx.mutable_data()[2 * k + 1] = w.y;
    sumS.mutable_data()[k] = w.sum_S;
    valid.mutable_data()[k] = w.valid;
    role.mutable_data()[k] = static_cast<int32_t>(w.role);
    npix.mutable_data()[k] = w.npix;
  }
  py::dict d;
  d["mode"] = r.mode;
  d["uplink_valid"] = r.uplink_valid;
  d["uplink_valid_raw"] = r.uplink_valid_raw;
  d["uplink_centroid"] = py::array_t<double>(2, std::array<double, 2>{r.uplink_x, r.uplink_y}.data());
  d["downlink_valid"] = r.downlink_valid;
  d["downlink_centroid"] = py::array_t<double>(2, std::array<double, 2>{r.downlink_x, r.downlink_y}.data());
  d["k_star"] = r.k_star;
  d["background"] = r.background;
  d["threshold"] = r.threshold;
  d["Z"] = Z;
  d["gamma"] = gamma;
  d["window_valid"] = valid;
  d["window_centroid"] = cx;
  d["sum_S"] = sumS;
  d["role"] = role;
  d["npix"] = npix;
  return d;
}

}  // namespace

void register_processing(py::module_& m) {
  auto p = m.def_submodule("processing", "Portable detector processing (paper sections 3.1, 3.2, 3.4)");
  p.attr("WINDOWS") = kWindows;
  p.attr("READ_PIXELS") = kReadPixels;

  py::enum_<Statistic>(p, "Statistic")
      .value("SquareLaw", Statistic::SquareLaw, "W = U^2 + V^2")
      .value("BackgroundRobust", Statistic::BackgroundRobust, "W = U^2 + V^2 - 2 S");
  py::enum_<ThresholdMethod>(p, "ThresholdMethod")
      .value("Gaussian", ThresholdMethod::Gaussian, "eq 22 as printed")
      .value("ChiSquare", ThresholdMethod::ChiSquare, "the chi-square distribution eq 22 approximates")
      .value("ExactPoisson", ThresholdMethod::ExactPoisson, "the exact distribution for Poisson counts");
  py::enum_<BackgroundMode>(p, "BackgroundMode")
      .value("Global", BackgroundMode::Global)
      .value("Local", BackgroundMode::Local);
  py::enum_<Mode2Weighting>(p, "Mode2Weighting").value("Z", Mode2Weighting::Z).value("Equal", Mode2Weighting::Equal);
  py::enum_<WindowRole>(p, "WindowRole")
      .value("Off", WindowRole::Off)
      .value("Uplink", WindowRole::Uplink)
      .value("Downlink", WindowRole::Downlink)
      .value("Background", WindowRole::Background);

  py::class_<Config>(p, "Config", "Processing configuration (fields and units: docs/processing.md)")
      .def(py::init<>())
      .def_readwrite("statistic", &Config::statistic)
      .def_readwrite("threshold", &Config::threshold)
      .def_readwrite("pfa", &Config::pfa)
      .def_readwrite("min_threshold", &Config::min_threshold)
      .def_readwrite("and_samples", &Config::and_samples)
      .def_readwrite("schmitt", &Config::schmitt)
      .def_readwrite("schmitt_release_pfa", &Config::schmitt_release_pfa)
      .def_readwrite("mode2_size", &Config::mode2_size)
      .def_readwrite("mode2_weighting", &Config::mode2_weighting)
      .def_readwrite("track_window", &Config::track_window)
      .def_readwrite("mode3_background_windows", &Config::mode3_background_windows)
      .def_readwrite("background_mode", &Config::background_mode)
      .def_readwrite("background_init", &Config::background_init)
      .def_readwrite("background_gain", &Config::background_gain)
      .def_readwrite("downlink_subtract_background", &Config::downlink_subtract_background)
      .def_readwrite("downlink_detect_sigma", &Config::downlink_detect_sigma)
      .def("check", [](const Config& c) { return check(c); }, "'' if valid, else the reason");

  py::class_<Processor>(p, "Processor", "Per-frame processing with its state (background, AND, Schmitt)")
      .def(py::init<const Config&>(), py::arg("config"))
      .def_property_readonly("config", &Processor::config)
      .def("reset", &Processor::reset)
      .def_property_readonly("background_estimate", &Processor::background_estimate)
      .def("threshold", &Processor::threshold, py::arg("mu"), py::arg("npix") = 16)
      .def("release_threshold", &Processor::release_threshold, py::arg("mu"), py::arg("npix") = 16)
      .def("layout",
           [](const Processor& pr, int mode, std::array<double, 2> up, std::array<double, 2> down) {
             Layout l;
             raise(pr.layout(mode, up[0], up[1], down[0], down[1], l), "layout");
             return layout_arrays(l);
           },
           py::arg("mode"), py::arg("uplink_ref") = std::array<double, 2>{64.0, 64.0},
           py::arg("downlink_ref") = std::array<double, 2>{90.0, 90.0},
           "(x0, y0): int32 arrays of the 64 windows' top-left pixels for a mode (x0 < 0: off).")
      .def("process",
           [](Processor& pr, py::object U, py::object V, py::object S, py::object x0, py::object y0, int mode) {
             const Doubles u = need(U, kReadPixels, "U"), v = need(V, kReadPixels, "V"), s = need(S, kReadPixels, "S");
             const Ints a = need_int(x0, "x0"), b = need_int(y0, "y0");
             FrameResult r;
             raise(pr.process(mode, a.data(), b.data(), u.data(), v.data(), s.data(), r), "process");
             return result_dict(r);
           },
           py::arg("U"), py::arg("V"), py::arg("S"), py::arg("x0"), py::arg("y0"), py::arg("mode"),
           "Processes one frame (1024 counters each in ICD order); returns a dict of the results.");

  p.def("make_layout",
        [](const Config& c, int mode, std::array<double, 2> up, std::array<double, 2> down) {
          Layout l;
          raise(make_layout(c, mode, up[0], up[1], down[0], down[1], l), "make_layout");
          return layout_arrays(l);
        },
        py::arg("config"), py::arg("mode"), py::arg("uplink_ref") = std::array<double, 2>{64.0, 64.0},
        py::arg("downlink_ref") = std::array<double, 2>{90.0, 90.0});
  p.def("window_role", [](int mode, int k, int32_t x0) { return window_role(mode, k, x0); });

  p.def("statistic",
        [](Doubles U, Doubles V, Doubles S, Statistic s) {
          if (U.size() != V.size() || U.size() != S.size()) throw std::invalid_argument("U, V, S: expected equal sizes");
          Doubles W(U.request().shape);
          for (py::ssize_t i = 0; i < U.size(); ++i) W.mutable_data()[i] = pixel_statistic(U.data()[i], V.data()[i], S.data()[i], s);
          return W;
        },
        py::arg("U"), py::arg("V"), py::arg("S"), py::arg("statistic") = Statistic::SquareLaw,
        "Per-pixel W (section 2.5), elementwise.");
  p.def("normal_quantile", &normal_quantile, py::arg("p"));
  p.def("chi_square_sf_even", &chi_square_sf_even, py::arg("x"), py::arg("dof"));
  p.def("chi_square_isf_even", &chi_square_isf_even, py::arg("q"), py::arg("dof"));
  p.def("threshold_gaussian", &threshold_gaussian, py::arg("pfa"), py::arg("mu"), py::arg("npix") = 16,
        py::arg("statistic") = Statistic::SquareLaw);
  p.def("threshold_chi_square", &threshold_chi_square, py::arg("pfa"), py::arg("mu"), py::arg("npix") = 16,
        py::arg("statistic") = Statistic::SquareLaw);
  p.def("threshold_exact", &threshold_exact, py::arg("pfa"), py::arg("mu"), py::arg("npix") = 16,
        py::arg("statistic") = Statistic::SquareLaw);

  py::class_<ExactDistribution>(p, "ExactDistribution",
                                "Exact distribution of a window's Z under a uniform Poisson background")
      .def(py::init<double, int, Statistic>(), py::arg("mu"), py::arg("npix") = 16,
           py::arg("statistic") = Statistic::SquareLaw)
      .def("sf", &ExactDistribution::sf, py::arg("gamma"), "P(Z >= gamma)")
      .def("threshold", &ExactDistribution::threshold, py::arg("pfa"))
      .def("mean", &ExactDistribution::mean)
      .def("variance", &ExactDistribution::variance)
      .def("support", [](const ExactDistribution& e) {
        std::vector<double> z, pr;
        e.support(z, pr);
        return py::make_tuple(py::array_t<double>(static_cast<py::ssize_t>(z.size()), z.data()),
                              py::array_t<double>(static_cast<py::ssize_t>(pr.size()), pr.data()));
      });
}
