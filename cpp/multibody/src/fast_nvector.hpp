// Internal: optimised serial N_Vector operations (see fast_nvector.cpp for why).
#pragma once

#include <sundials/sundials_nvector.h>

namespace pysim::multibody::detail {

//! Replace the vector operations of a serial N_Vector by optimised equivalents; clones inherit them.
void use_fast_serial_ops(N_Vector v);

}  // namespace pysim::multibody::detail
