// Thresholds of eq 22: the Gaussian approximation, chi-square, and the exact distribution for Poisson counts.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <vector>

#include "pysim/processing/statistics.hpp"

using namespace pysim::processing;

TEST(ProcessingStatistics, NormalQuantileKnownValues) {
  // Published values of the standard normal quantile.
  EXPECT_NEAR(normal_quantile(0.975), 1.959963984540054, 1e-13);
  EXPECT_NEAR(normal_quantile(0.999), 3.090232306167813, 1e-13);
  EXPECT_NEAR(normal_quantile(1e-6), -4.753424308822899, 1e-12);
  EXPECT_NEAR(normal_quantile(0.5), 0.0, 1e-15);
  EXPECT_THROW(normal_quantile(0.0), std::invalid_argument);
}

TEST(ProcessingStatistics, ChiSquareClosedForms) {
  for (double x : {0.1, 1.0, 7.5, 40.0}) {
    EXPECT_NEAR(chi_square_sf_even(x, 2), std::exp(-x / 2), 1e-15);
    EXPECT_NEAR(chi_square_sf_even(x, 4), std::exp(-x / 2) * (1 + x / 2), 1e-15);
  }
  for (double q : {0.5, 1e-3, 1e-8})
    for (int dof : {8, 32}) EXPECT_NEAR(chi_square_sf_even(chi_square_isf_even(q, dof), dof), q, 1e-10 * q);
  // Far tail without underflow of the first term.
  EXPECT_GT(chi_square_sf_even(1600.0, 32), 0.0);
}

TEST(ProcessingStatistics, GaussianThresholdIsEq22AsPrinted) {
  // eq 22: gamma = 128 N T_s lambda_b - 32 N T_s lambda_b Phi^-1(PFA) with T_int = 4 N T_s, mu = lambda_b T_int.
  const double Ts = 1e-6, lambda_b = 1e4, N = 2500;  // 10 ms of 4-slot periods
  const double mu = lambda_b * 4 * N * Ts;
  for (double pfa : {1e-2, 1e-4, 1e-7}) {
    const double printed = 128 * N * Ts * lambda_b - 32 * N * Ts * lambda_b * normal_quantile(pfa);
    EXPECT_NEAR(threshold_gaussian(pfa, mu, 16, Statistic::SquareLaw), printed, 1e-12 * printed);
    EXPECT_NEAR(threshold_gaussian(pfa, mu, 16, Statistic::BackgroundRobust), printed - 32 * mu, 1e-12 * printed);
  }
}

TEST(ProcessingStatistics, ExactMomentsMatchTheCountingModel) {
  // For Poisson counts (independent of the FFT): per pixel E[U^2 + V^2] = 2 mu, Var = 4 mu^2 + 4 mu;
  // for U^2 + V^2 - 2 S: mean 0, Var = 4 mu^2 (docs/processing.md derives both).
  for (double mu : {0.3, 7.0, 100.0, 900.0})
    for (int npix : {16, 4}) {
      const ExactDistribution sq(mu, npix, Statistic::SquareLaw), rb(mu, npix, Statistic::BackgroundRobust);
      EXPECT_NEAR(sq.mean(), 2 * npix * mu, 1e-9 * npix * mu);
      // FFT round-off (~1e-17 per value) weighted by (Z - E[Z])^2 over the far tail: 1e-6 relative.
      EXPECT_NEAR(sq.variance(), 4 * npix * (mu * mu + mu), 1e-6 * npix * (mu * mu + mu));
      EXPECT_NEAR(rb.mean(), 0.0, 1e-9 * npix * mu);
      EXPECT_NEAR(rb.variance(), 4 * npix * mu * mu, 1e-6 * npix * mu * mu);
    }
}

TEST(ProcessingStatistics, ExactDistributionMatchesEnumerationOfClassCounts) {
  // One pixel, small background: enumerate the four class counts n_c ~ Poisson(mu / 4) directly and form
  // U, V, S from their definitions; the mass function of W must agree.
  const double mu = 2.4, m = mu / 4;
  const int K = 22;
  std::vector<double> p(K + 1);
  for (int a = 0; a <= K; ++a) p[a] = std::exp(-m + a * std::log(m) - std::lgamma(a + 1.0));
  for (Statistic st : {Statistic::SquareLaw, Statistic::BackgroundRobust}) {
    std::map<long, double> pmf;
    for (int a = 0; a <= K; ++a)
      for (int b = 0; b <= K; ++b)
        for (int c = 0; c <= K; ++c)
          for (int d = 0; d <= K; ++d) {
            const long U = a + b - c - d, V = a - b + c - d, S = a + b + c + d;
            pmf[U * U + V * V - (st == Statistic::BackgroundRobust ? 2 * S : 0)] += p[a] * p[b] * p[c] * p[d];
          }
    const ExactDistribution e(mu, 1, st);
    std::vector<double> z, pr;
    e.support(z, pr);
    std::map<long, double> got;
    for (size_t i = 0; i < z.size(); ++i) got[std::lround(z[i])] = pr[i];
    for (const auto& [w, prob] : pmf)
      if (prob > 1e-14) {
        EXPECT_NEAR(got[w], prob, 1e-12 + 1e-9 * prob) << "W = " << w;
      }
    // sf at every attainable value
    double tail = 0;
    for (auto it = pmf.rbegin(); it != pmf.rend(); ++it) {
      tail += it->second;
      if (tail > 1e-12) {
        EXPECT_NEAR(e.sf(static_cast<double>(it->first)), tail, 1e-11) << it->first;
      }
    }
  }
}

TEST(ProcessingStatistics, ExactThresholdIsTheSmallestValueMeetingThePfa) {
  for (double mu : {0.5, 25.0, 100.0})
    for (double pfa : {1e-2, 1e-4, 1e-6}) {
      const ExactDistribution e(mu, 16, Statistic::SquareLaw);
      const double g = e.threshold(pfa);
      EXPECT_LE(e.sf(g), pfa);
      EXPECT_GT(e.sf(g - 2.0), pfa);  // Z takes even values
      EXPECT_DOUBLE_EQ(threshold_exact(pfa, mu, 16, Statistic::SquareLaw), g);
    }
}

TEST(ProcessingStatistics, ExactApproachesChiSquareAndDepartsFromGaussian) {
  // Large background: Poisson counters become Gaussian, so the exact threshold tends to chi-square's; the
  // Gaussian approximation of eq 22 stays low because chi-square's tail is heavier than the normal's.
  for (Statistic st : {Statistic::SquareLaw, Statistic::BackgroundRobust}) {
    const double mu = 1000.0, pfa = 1e-4;
    const double ex = threshold_exact(pfa, mu, 16, st), chi = threshold_chi_square(pfa, mu, 16, st);
    const double ga = threshold_gaussian(pfa, mu, 16, st);
    EXPECT_NEAR(ex / chi, 1.0, 0.01);
    const ExactDistribution e(mu, 16, st);
    EXPECT_GT(e.sf(ga), 5 * pfa);  // the printed threshold false-alarms several times more often
  }
}
