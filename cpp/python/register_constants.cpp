// pysim._core.constants: the focal-plane numbers of cpp/common/include/pysim/focal_plane.hpp, so that Python
// (pysim/constants.py) uses the values the C++ core was compiled with instead of a copy of them.
#include <pybind11/pybind11.h>

#include "pysim/focal_plane.hpp"

namespace py = pybind11;
namespace fp = pysim::focal_plane;

void register_constants(py::module_& m) {
  auto sub = m.def_submodule("constants", "Focal-plane interface numbers shared by the C++ core (focal_plane.hpp)");
  sub.attr("ARRAY_PX") = fp::kSide;
  sub.attr("WINDOW_PX") = fp::kWindowSide;
  sub.attr("N_WINDOWS") = fp::kWindows;
  sub.attr("READ_PIXELS") = fp::kReadPixels;
  sub.attr("K_OS") = fp::kPixelsPerRadian;
  sub.attr("BORESIGHT_PX") = py::make_tuple(fp::kBoresightX, fp::kBoresightY);
  sub.attr("FOLD_OFFSET_PX") = py::make_tuple(fp::kFoldOffsetX, fp::kFoldOffsetY);
}
