#include "pysim/detector/random.hpp"

#include <cmath>

namespace pysim::detector {

double log_factorial(uint64_t k) {
  if (k < 10) {
    // k! <= 362880 is exact in a double.
    double f = 1.0;
    for (uint64_t i = 2; i <= k; ++i) f *= static_cast<double>(i);
    return std::log(f);
  }
  // Stirling series of lgamma(n), n = k + 1 >= 11; the first omitted term, 1/(1188 n^9), is below 4e-13.
  const double n = static_cast<double>(k) + 1.0;
  const double r = 1.0 / n, r2 = r * r;
  constexpr double kHalfLog2Pi = 0.91893853320467274178;
  return (n - 0.5) * std::log(n) - n + kHalfLog2Pi +
         r * (1.0 / 12.0 - r2 * (1.0 / 360.0 - r2 * (1.0 / 1260.0 - r2 * (1.0 / 1680.0))));
}

uint64_t poisson(Stream& g, double mean) {
  if (!(mean > 0.0)) return 0;
  if (mean < 10.0) {
    // Inversion: the smallest k with F(k) > u. At most a few dozen terms for mean < 10; the loop also ends
    // if the terms underflow before the rounded CDF passes u (u within 1e-16 of 1).
    const double u = g.uniform();
    double p = std::exp(-mean);
    double F = p;
    uint64_t k = 0;
    while (u >= F && p > 0.0) {
      ++k;
      p *= mean / static_cast<double>(k);
      F += p;
    }
    return k;
  }
  // PTRS (Hoermann 1993): a transformed-rejection envelope around the Poisson mass function with a squeeze
  // that accepts most candidates without evaluating the mass function.
  const double slam = std::sqrt(mean);
  const double loglam = std::log(mean);
  const double b = 0.931 + 2.53 * slam;
  const double a = -0.059 + 0.02483 * b;
  const double log_inv_alpha = std::log(1.1239 + 1.1328 / (b - 3.4));
  const double vr = 0.9277 - 3.6224 / (b - 2.0);
  for (;;) {
    const double u = g.uniform() - 0.5;
    const double v = g.uniform();
    const double us = 0.5 - std::fabs(u);
    const double kf = std::floor((2.0 * a / us + b) * u + mean + 0.43);
    if (us >= 0.07 && v <= vr) return static_cast<uint64_t>(kf);
    if (kf < 0.0 || (us < 0.013 && v > us)) continue;
    const auto k = static_cast<uint64_t>(kf);
    if (std::log(v) + log_inv_alpha - std::log(a / (us * us) + b) <= -mean + kf * loglam - log_factorial(k))
      return k;
  }
}

}  // namespace pysim::detector
