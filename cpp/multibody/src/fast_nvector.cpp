// Optimised vector operations for the serial N_Vector of CVODE's state.
//
// Why: Debian's libsundials 6.4.1 (static and shared) is compiled without optimisation (every local lives on
// the stack; objdump of VDiff_Serial shows it), so CVODE's vector operations cost ~20 instructions per element
// and dominate the integrator's overhead on this short state. SUNDIALS lets a program supply its own vector
// operations through the N_Vector ops table, which clones inherit; these are the same serial loops compiled
// with the project's optimisation. Per element they perform the serial module's operations in its order, up to
// its special cases (e.g. c (x + y) for a = b in N_VLinearSum, here a x + a y): the same results to rounding.
#include "fast_nvector.hpp"

#include <nvector/nvector_serial.h>

#include <cmath>

namespace pysim::multibody::detail {
namespace {

inline sunindextype len(N_Vector v) { return NV_LENGTH_S(v); }
inline realtype* dat(N_Vector v) { return NV_DATA_S(v); }

void linear_sum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  const sunindextype n = len(x);
  const realtype *xd = dat(x), *yd = dat(y);
  realtype* zd = dat(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
}
void constant(realtype c, N_Vector z) {
  const sunindextype n = len(z);
  realtype* zd = dat(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c;
}
void prod(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = len(x);
  const realtype *xd = dat(x), *yd = dat(y);
  realtype* zd = dat(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] * yd[i];
}
void div(N_Vector x, N_Vector y, N_Vector z) {
  const sunindextype n = len(x);
  const realtype *xd = dat(x), *yd = dat(y);
  realtype* zd = dat(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] / yd[i];
}
void scale(realtype c, N_Vector x, N_Vector z) {
  const sunindextype n = len(x);
  const realtype* xd = dat(x);
  realtype* zd = dat(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
}
void absolute(N_Vector x, N_Vector z) {
  const sunindextype n = len(x);
  const realtype* xd = dat(x);
  realtype* zd = dat(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = std::abs(xd[i]);
}
void inv(N_Vector x, N_Vector z) {
  const sunindextype n = len(x);
  const realtype* xd = dat(x);
  realtype* zd = dat(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = 1.0 / xd[i];
}
void add_const(N_Vector x, realtype b, N_Vector z) {
  const sunindextype n = len(x);
  const realtype* xd = dat(x);
  realtype* zd = dat(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + b;
}
realtype dot(N_Vector x, N_Vector y) {
  const sunindextype n = len(x);
  const realtype *xd = dat(x), *yd = dat(y);
  realtype s = 0.0;
  for (sunindextype i = 0; i < n; ++i) s += xd[i] * yd[i];
  return s;
}
realtype max_norm(N_Vector x) {
  const sunindextype n = len(x);
  const realtype* xd = dat(x);
  realtype m = 0.0;
  for (sunindextype i = 0; i < n; ++i) m = std::abs(xd[i]) > m ? std::abs(xd[i]) : m;
  return m;
}
realtype wsqrsum(N_Vector x, N_Vector w) {
  const sunindextype n = len(x);
  const realtype *xd = dat(x), *wd = dat(w);
  realtype s = 0.0;
  for (sunindextype i = 0; i < n; ++i) {
    const realtype p = xd[i] * wd[i];
    s += p * p;
  }
  return s;
}
realtype wrms_norm(N_Vector x, N_Vector w) { return std::sqrt(wsqrsum(x, w) / static_cast<realtype>(len(x))); }
realtype wrms_norm_mask(N_Vector x, N_Vector w, N_Vector id) {
  const sunindextype n = len(x);
  const realtype *xd = dat(x), *wd = dat(w), *idd = dat(id);
  realtype s = 0.0;
  for (sunindextype i = 0; i < n; ++i)
    if (idd[i] > 0.0) {
      const realtype p = xd[i] * wd[i];
      s += p * p;
    }
  return std::sqrt(s / static_cast<realtype>(n));
}
realtype minimum(N_Vector x) {
  const sunindextype n = len(x);
  const realtype* xd = dat(x);
  realtype m = xd[0];
  for (sunindextype i = 1; i < n; ++i) m = xd[i] < m ? xd[i] : m;
  return m;
}
realtype wl2_norm(N_Vector x, N_Vector w) { return std::sqrt(wsqrsum(x, w)); }
realtype l1_norm(N_Vector x) {
  const sunindextype n = len(x);
  const realtype* xd = dat(x);
  realtype s = 0.0;
  for (sunindextype i = 0; i < n; ++i) s += std::abs(xd[i]);
  return s;
}
void compare(realtype c, N_Vector x, N_Vector z) {
  const sunindextype n = len(x);
  const realtype* xd = dat(x);
  realtype* zd = dat(z);
  for (sunindextype i = 0; i < n; ++i) zd[i] = std::abs(xd[i]) >= c ? 1.0 : 0.0;
}
booleantype inv_test(N_Vector x, N_Vector z) {
  const sunindextype n = len(x);
  const realtype* xd = dat(x);
  realtype* zd = dat(z);
  booleantype ok = SUNTRUE;
  for (sunindextype i = 0; i < n; ++i) {
    if (xd[i] == 0.0) {
      ok = SUNFALSE;
    } else {
      zd[i] = 1.0 / xd[i];
    }
  }
  return ok;
}
realtype min_quotient(N_Vector num, N_Vector denom) {
  const sunindextype n = len(num);
  const realtype *nd = dat(num), *dd = dat(denom);
  booleantype none = SUNTRUE;
  realtype m = BIG_REAL;
  for (sunindextype i = 0; i < n; ++i) {
    if (dd[i] == 0.0) continue;
    const realtype r = nd[i] / dd[i];
    if (none) {
      m = r;
      none = SUNFALSE;
    } else if (r < m) {
      m = r;
    }
  }
  return m;
}
int linear_combination(int nvec, realtype* c, N_Vector* X, N_Vector z) {
  const sunindextype n = len(z);
  realtype* zd = dat(z);
  // z may be X[0]: each element is read before it is written.
  for (sunindextype i = 0; i < n; ++i) {
    realtype s = c[0] * dat(X[0])[i];
    for (int k = 1; k < nvec; ++k) s += c[k] * dat(X[k])[i];
    zd[i] = s;
  }
  return 0;
}
int scale_add_multi(int nvec, realtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  const sunindextype n = len(x);
  const realtype* xd = dat(x);
  for (int k = 0; k < nvec; ++k) {
    const realtype* yd = dat(Y[k]);
    realtype* zd = dat(Z[k]);
    for (sunindextype i = 0; i < n; ++i) zd[i] = a[k] * xd[i] + yd[i];
  }
  return 0;
}
int dot_prod_multi(int nvec, N_Vector x, N_Vector* Y, realtype* d) {
  for (int k = 0; k < nvec; ++k) d[k] = dot(x, Y[k]);
  return 0;
}
int linear_sum_array(int nvec, realtype a, N_Vector* X, realtype b, N_Vector* Y, N_Vector* Z) {
  for (int k = 0; k < nvec; ++k) linear_sum(a, X[k], b, Y[k], Z[k]);
  return 0;
}
int scale_array(int nvec, realtype* c, N_Vector* X, N_Vector* Z) {
  for (int k = 0; k < nvec; ++k) scale(c[k], X[k], Z[k]);
  return 0;
}
int const_array(int nvec, realtype c, N_Vector* Z) {
  for (int k = 0; k < nvec; ++k) constant(c, Z[k]);
  return 0;
}
int wrms_norm_array(int nvec, N_Vector* X, N_Vector* W, realtype* nrm) {
  for (int k = 0; k < nvec; ++k) nrm[k] = wrms_norm(X[k], W[k]);
  return 0;
}
int wrms_norm_mask_array(int nvec, N_Vector* X, N_Vector* W, N_Vector id, realtype* nrm) {
  for (int k = 0; k < nvec; ++k) nrm[k] = wrms_norm_mask(X[k], W[k], id);
  return 0;
}

}  // namespace

void use_fast_serial_ops(N_Vector v) {
  N_Vector_Ops o = v->ops;
  o->nvlinearsum = linear_sum;
  o->nvconst = constant;
  o->nvprod = prod;
  o->nvdiv = div;
  o->nvscale = scale;
  o->nvabs = absolute;
  o->nvinv = inv;
  o->nvaddconst = add_const;
  o->nvdotprod = dot;
  o->nvmaxnorm = max_norm;
  o->nvwrmsnorm = wrms_norm;
  o->nvwrmsnormmask = wrms_norm_mask;
  o->nvmin = minimum;
  o->nvwl2norm = wl2_norm;
  o->nvl1norm = l1_norm;
  o->nvcompare = compare;
  o->nvinvtest = inv_test;
  o->nvminquotient = min_quotient;
  o->nvlinearcombination = linear_combination;
  o->nvscaleaddmulti = scale_add_multi;
  o->nvdotprodmulti = dot_prod_multi;
  o->nvlinearsumvectorarray = linear_sum_array;
  o->nvscalevectorarray = scale_array;
  o->nvconstvectorarray = const_array;
  o->nvwrmsnormvectorarray = wrms_norm_array;
  o->nvwrmsnormmaskvectorarray = wrms_norm_mask_array;
  o->nvdotprodlocal = dot;
  o->nvmaxnormlocal = max_norm;
  o->nvminlocal = minimum;
  o->nvl1normlocal = l1_norm;
  o->nvinvtestlocal = inv_test;
  o->nvminquotientlocal = min_quotient;
  o->nvwsqrsumlocal = wsqrsum;
}

}  // namespace pysim::multibody::detail
