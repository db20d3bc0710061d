#include "pysim/processing/statistics.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <stdexcept>
#include <string>

namespace pysim::processing {

namespace {

void check_args(const char* what, double pfa, double mu, int npix) {
  if (!(pfa > 0.0 && pfa < 1.0))
    throw std::invalid_argument(std::string(what) + ": pfa = " + std::to_string(pfa) + ", expected 0 < pfa < 1");
  if (!std::isfinite(mu) || mu < 0.0)
    throw std::invalid_argument(std::string(what) + ": background mu = " + std::to_string(mu) +
                                ", expected a finite number >= 0 [counts/pixel/frame]");
  if (npix < 1 || npix > 1024)
    throw std::invalid_argument(std::string(what) + ": npix = " + std::to_string(npix) + ", expected 1..1024");
}

double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

// In-place iterative radix-2 FFT; sign -1 forward, +1 inverse (unscaled). One table of twiddles, each
// evaluated directly by cos/sin (no accumulated recurrence error); blocks are walked contiguously.
void fft(std::vector<std::complex<double>>& a, int sign) {
  const size_t n = a.size();
  for (size_t i = 1, j = 0; i < n; ++i) {
    size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  const double pi = std::acos(-1.0);
  std::vector<std::complex<double>> tw(n / 2);
  for (size_t k = 0; k < n / 2; ++k) {
    const double ang = sign * 2.0 * pi * static_cast<double>(k) / static_cast<double>(n);
    tw[k] = std::complex<double>(std::cos(ang), std::sin(ang));
  }
  for (size_t len = 2; len <= n; len <<= 1) {
    const size_t half = len / 2, step = n / len;
    for (size_t i = 0; i < n; i += len)
      for (size_t k = 0; k < half; ++k) {
        const std::complex<double> u = a[i + k], v = a[i + k + half] * tw[k * step];
        a[i + k] = u + v;
        a[i + k + half] = u - v;
      }
  }
}

}  // namespace

double normal_quantile(double p) {
  if (!(p > 0.0 && p < 1.0)) throw std::invalid_argument("normal_quantile: p = " + std::to_string(p) + ", expected 0 < p < 1");
  // Start from the tail asymptote, then Newton on the tail probability (erfc keeps it accurate far out).
  const bool upper = p > 0.5;
  const double q = upper ? 1.0 - p : p;  // lower-tail probability to match
  const double t = std::sqrt(-2.0 * std::log(q));
  double z = -(t - (2.515517 + 0.802853 * t + 0.010328 * t * t) / (1.0 + 1.432788 * t + 0.189269 * t * t + 0.001308 * t * t * t));
  for (int it = 0; it < 50; ++it) {
    const double f = normal_cdf(z) - q;
    const double d = std::exp(-0.5 * z * z) / std::sqrt(2.0 * std::acos(-1.0));
    const double step = f / d;
    z -= step;
    if (std::fabs(step) <= 1e-15 * std::max(1.0, std::fabs(z))) break;
  }
  return upper ? -z : z;
}

double chi_square_sf_even(double x, int dof) {
  if (dof < 2 || dof % 2 != 0) throw std::invalid_argument("chi_square_sf_even: dof = " + std::to_string(dof) + ", expected an even number >= 2");
  if (!(x > 0.0)) return 1.0;
  // P(chi2_2n > x) = P(Poisson(x / 2) <= n - 1).
  const double h = 0.5 * x;
  const int n = dof / 2;
  double term = std::exp(-h), sum = term;
  if (term == 0.0) {
    // Far tail: sum in logs.
    double lsum = -INFINITY;
    for (int k = 0; k < n; ++k) {
      const double lt = -h + k * std::log(h) - std::lgamma(k + 1.0);
      lsum = std::max(lsum, lt) + std::log1p(std::exp(-std::fabs(lsum - lt)));
    }
    return std::exp(lsum);
  }
  for (int k = 1; k < n; ++k) {
    term *= h / k;
    sum += term;
  }
  return std::min(sum, 1.0);
}

double chi_square_isf_even(double q, int dof) {
  if (!(q > 0.0 && q < 1.0)) throw std::invalid_argument("chi_square_isf_even: q = " + std::to_string(q) + ", expected 0 < q < 1");
  double lo = 0.0, hi = std::max(1.0, static_cast<double>(dof));
  while (chi_square_sf_even(hi, dof) > q) {
    lo = hi;
    hi *= 2.0;
  }
  for (int it = 0; it < 200 && hi - lo > 1e-14 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (chi_square_sf_even(mid, dof) > q ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double threshold_gaussian(double pfa, double mu, int npix, Statistic s) {
  check_args("threshold_gaussian", pfa, mu, npix);
  // eq 22: gamma = E[Z] - sd[Z] Phi^-1(PFA), E[W] = 2 mu, sd[W] = 2 mu per pixel (Gaussian counters).
  const double mean = s == Statistic::SquareLaw ? 2.0 * npix * mu : 0.0;
  return mean - 2.0 * std::sqrt(static_cast<double>(npix)) * mu * normal_quantile(pfa);
}

double threshold_chi_square(double pfa, double mu, int npix, Statistic s) {
  check_args("threshold_chi_square", pfa, mu, npix);
  const double q = chi_square_isf_even(pfa, 2 * npix);
  return s == Statistic::SquareLaw ? mu * q : mu * (q - 2.0 * npix);
}

double threshold_exact(double pfa, double mu, int npix, Statistic s) {
  check_args("threshold_exact", pfa, mu, npix);
  return ExactDistribution(mu, npix, s).threshold(pfa);
}

ExactDistribution::ExactDistribution(double mu, int npix, Statistic s) {
  check_args("ExactDistribution", 0.5, mu, npix);
  const int terms = 2 * npix;  // Z / 2 = sum of 2 n independent copies of X
  const double m = 0.25 * mu;  // background counts per class
  if (!(m > 0.0)) {
    pmf_ = {1.0};  // no photons: Z = 0
    tail_ = {1.0};
    lo_ = 0;
    return;
  }
  // Poisson(m) mass, truncated where the remaining mass is below 1e-30 of the total.
  const int K = static_cast<int>(std::ceil(m + 14.0 * std::sqrt(m) + 25.0));
  std::vector<double> p(static_cast<size_t>(K) + 1);
  for (int a = 0; a <= K; ++a) p[a] = std::exp(-m + a * std::log(m) - std::lgamma(a + 1.0));
  // Mass function of X on integers [xlo, xhi].
  long long xlo = 0, xhi = 0;
  for (int a = 0; a <= K; ++a)
    for (int b = 0; b <= K; ++b) {
      const long long d = a - b;
      const long long x = d * d - (s == Statistic::BackgroundRobust ? a + b : 0);
      if (p[a] * p[b] < 1e-300) continue;
      xlo = std::min(xlo, x);
      xhi = std::max(xhi, x);
    }
  std::vector<double> px(static_cast<size_t>(xhi - xlo + 1), 0.0);
  for (int a = 0; a <= K; ++a)
    for (int b = 0; b <= K; ++b) {
      const long long d = a - b;
      const long long x = d * d - (s == Statistic::BackgroundRobust ? a + b : 0);
      px[static_cast<size_t>(x - xlo)] += p[a] * p[b];
    }
  // Moments of X give the support the sum needs: the sum is nearly chi-square-like, and 20 standard
  // deviations above its mean its mass is below 1e-13 even for 2 x 2 windows (chi-square with 8 degrees
  // of freedom), so the array can end there. The little mass beyond wraps to the lowest values of Z, far
  // from any threshold.
  double ex = 0.0, ex2 = 0.0;
  for (size_t i = 0; i < px.size(); ++i) {
    const double x = static_cast<double>(static_cast<long long>(i) + xlo);
    ex += x * px[i];
    ex2 += x * x * px[i];
  }
  const double sd = std::sqrt(std::max(ex2 - ex * ex, 0.0) * terms);
  // A few terms at a low background have a heavier tail than that: one large X. Cover the largest X of
  // non-negligible mass (> 1e-25) on top of the other terms' bulk too.
  long long xbig = xlo;
  for (size_t i = 0; i < px.size(); ++i)
    if (px[i] > 1e-25) xbig = static_cast<long long>(i) + xlo;
  const double span_needed = std::max(terms * (ex - static_cast<double>(xlo)) + 20.0 * sd,
                                      static_cast<double>(xbig - xlo) + (terms - 1) * (ex - xlo) + 20.0 * sd) + 64.0;
  const auto span = static_cast<size_t>(std::ceil(span_needed));
  size_t n = 64;
  while (n < span) n <<= 1;
  std::vector<std::complex<double>> f(n, 0.0);
  for (size_t i = 0; i < px.size() && i < span; ++i) f[i] = px[i];
  fft(f, -1);
  for (auto& c : f) c = std::pow(c, terms);
  fft(f, +1);
  // Keep the span; round-off (~1e-17 per value) can make the empty far tail slightly negative: clip it.
  pmf_.resize(span);
  for (size_t i = 0; i < span; ++i) pmf_[i] = std::max(0.0, f[i].real() / static_cast<double>(n));
  lo_ = terms * xlo;
  tail_.assign(pmf_.size(), 0.0);
  double acc = 0.0;
  for (size_t i = pmf_.size(); i-- > 0;) {  // sum from the far tail up: small terms first
    acc += pmf_[i];
    tail_[i] = acc;
  }
}

double ExactDistribution::sf(double gamma) const {
  // P(Z >= gamma) = P(Z / 2 >= ceil(gamma / 2)) since Z is even.
  const double k = std::ceil(0.5 * gamma) - static_cast<double>(lo_);
  if (k <= 0.0) return 1.0;
  if (k >= static_cast<double>(tail_.size())) return 0.0;
  return tail_[static_cast<size_t>(k)];
}

double ExactDistribution::threshold(double pfa) const {
  // tail_ decreases with k: the first index whose tail is <= pfa.
  size_t lo = 0, hi = tail_.size();
  while (lo < hi) {
    const size_t mid = (lo + hi) / 2;
    if (tail_[mid] <= pfa) hi = mid; else lo = mid + 1;
  }
  return 2.0 * (static_cast<double>(lo) + static_cast<double>(lo_));
}

double ExactDistribution::mean() const {
  double s = 0.0;
  for (size_t i = 0; i < pmf_.size(); ++i) s += pmf_[i] * 2.0 * (static_cast<double>(i) + lo_);
  return s;
}

double ExactDistribution::variance() const {
  const double m = mean();
  double s = 0.0;
  for (size_t i = 0; i < pmf_.size(); ++i) {
    const double d = 2.0 * (static_cast<double>(i) + lo_) - m;
    s += pmf_[i] * d * d;
  }
  return s;
}

void ExactDistribution::support(std::vector<double>& z, std::vector<double>& p) const {
  z.clear();
  p.clear();
  for (size_t i = 0; i < pmf_.size(); ++i) {
    if (pmf_[i] <= 0.0) continue;
    z.push_back(2.0 * (static_cast<double>(i) + lo_));
    p.push_back(pmf_[i]);
  }
}

}  // namespace pysim::processing
