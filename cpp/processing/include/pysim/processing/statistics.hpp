// Detection statistics and thresholds (paper section 3.1, eq 22).
//
// Per pixel the square-law statistic is W = U^2 + V^2, or the background-robust W = U^2 + V^2 - 2 S
// (section 2.5); a window's detection statistic is Z = sum of W over its pixels. The thresholds are for a
// window of n pixels under a uniform background of mu counts per pixel per frame (mu = lambda_b T_int, as S
// measures it) and no signal, for a design false-alarm probability PFA = P(Z >= gamma):
//
//  * Gaussian (eq 22 as printed, generalised to n pixels): Z ~ Normal(E[Z], Var[Z]) with the Gaussian
//    counters of eqs 20-21, i.e. E[W] = 2 mu (0 for the robust statistic), sd[W] = 2 mu:
//        gamma = 2 n mu - 2 sqrt(n) mu Phi^-1(PFA)          (robust: - 2 sqrt(n) mu Phi^-1(PFA)).
//    For n = 16 and T_int = 4 N T_s (N square-wave periods of 4 slots, the project's reading of the paper's
//    "T_int = N T_s") this is the printed 128 N T_s lambda_b - 32 N T_s lambda_b Phi^-1(PFA).
//  * ChiSquare: what eq 22 approximates. With Gaussian U, V (variance mu each, independent under a uniform
//    background) Z / mu is chi-square with 2n degrees of freedom exactly:
//        gamma = mu F^-1_{chi2(2n)}(1 - PFA)                 (robust: mu (F^-1(1 - PFA) - 2n)).
//  * ExactPoisson: the exact distribution of Z for Poisson counts. Over whole periods each counter class
//    (counters.hpp of the detector) gets mu / 4 background counts, and with n_c the class counts
//        U^2 + V^2 = 2 (n0 - n3)^2 + 2 (n1 - n2)^2,   U^2 + V^2 - 2S = 2 [(n0 - n3)^2 - (n0 + n3)] + 2 [...],
//    so Z / 2 is a sum of 2n independent copies of X = (a - b)^2 (robust: (a - b)^2 - (a + b)) with a, b
//    independent Poisson(mu / 4). Its mass function is the 2n-fold convolution of X's, computed by FFT.
//    gamma is the smallest attainable value with P(Z >= gamma) <= PFA.
// These are configuration-time functions: they allocate and may throw std::invalid_argument.
#pragma once

#include <vector>

namespace pysim::processing {

enum class Statistic : int {
  SquareLaw = 0,         //!< W = U^2 + V^2
  BackgroundRobust = 1,  //!< W = U^2 + V^2 - 2 S
};

enum class ThresholdMethod : int {
  Gaussian = 0,      //!< eq 22 as printed (Gaussian approximation of Z)
  ChiSquare = 1,     //!< the chi-square distribution eq 22 approximates
  ExactPoisson = 2,  //!< the exact distribution of Z for Poisson photon counts
};

//! Per-pixel statistic W (section 2.5).
inline double pixel_statistic(double U, double V, double S, Statistic s) {
  const double w = U * U + V * V;
  return s == Statistic::BackgroundRobust ? w - 2.0 * S : w;
}

//! Phi^-1(p), the standard normal quantile, 0 < p < 1 (Newton on erfc; relative error ~1e-15).
double normal_quantile(double p);
//! P(chi2_dof > x) for an even number of degrees of freedom (a finite Poisson sum).
double chi_square_sf_even(double x, int dof);
//! x with P(chi2_dof > x) = q, for even dof and 0 < q < 1.
double chi_square_isf_even(double q, int dof);

//! Threshold gamma for a window of `npix` pixels, background `mu` [counts/pixel/frame], design `pfa`.
double threshold_gaussian(double pfa, double mu, int npix, Statistic s);
double threshold_chi_square(double pfa, double mu, int npix, Statistic s);
double threshold_exact(double pfa, double mu, int npix, Statistic s);

//! The exact distribution of Z under a uniform Poisson background (header comment).
class ExactDistribution {
 public:
  ExactDistribution(double mu, int npix, Statistic s);
  //! P(Z >= gamma).
  double sf(double gamma) const;
  //! Smallest attainable gamma with P(Z >= gamma) <= pfa.
  double threshold(double pfa) const;
  double mean() const;      //!< E[Z] from the mass function
  double variance() const;  //!< Var[Z] from the mass function
  //! Attainable values of Z (spaced by 2) and their probabilities, where non-negligible.
  void support(std::vector<double>& z, std::vector<double>& p) const;

 private:
  std::vector<double> pmf_;    // P(Z / 2 = k + lo_) for k = 0 .. size - 1
  std::vector<double> tail_;   // P(Z / 2 >= k + lo_)
  long long lo_ = 0;
};

}  // namespace pysim::processing
