// Counter timing and the statistics of U, V, S (paper eqs 20-21).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "pysim/detector/array.hpp"
#include "pysim/detector/counters.hpp"

using namespace pysim::detector;

namespace {

// Independent reference: the counter weights and beacon level straight from their definitions, sampled on
// a fine grid of midpoints (slot units).
int weight_u(double s, double E) {
  const double r = std::fmod(s - E + 400.0, 4.0);  // phase of U's own square wave
  return r < 2.0 ? +1 : -1;
}
int weight_v(double s, double E) {
  const double r = std::fmod(s - (E - 1.0) + 400.0, 4.0);  // a quarter period (one slot) earlier
  return r < 2.0 ? +1 : -1;
}
bool beacon_on(double s) { return std::fmod(s, 4.0) < 2.0; }

int class_of(int u, int v) { return u > 0 ? (v > 0 ? 0 : 1) : (v > 0 ? 2 : 3); }

// Fraction of a Gaussian (centre c, width s) on [a, b].
double frac(double a, double b, double c, double s) {
  return 0.5 * (std::erf((b - c) / (std::sqrt(2.0) * s)) - std::erf((a - c) / (std::sqrt(2.0) * s)));
}

}  // namespace

TEST(DetectorCounters, ClassTimesMatchTheWeightDefinitions) {
  const double Ts = 2e-6;
  for (double E : {0.0, 0.25, 0.5, 0.8}) {
    for (auto [a, b] : {std::pair{0.0, 4.0}, {0.3, 3.7}, {1.1, 9.55}, {5.0, 5.25}, {2.5, 102.75}}) {
      const ClassTimes t = class_times(Ts, E, a * Ts, b * Ts);
      double tot[4] = {0, 0, 0, 0}, on[4] = {0, 0, 0, 0};
      const int n = 200000;
      const double ds = (b - a) / n;
      for (int i = 0; i < n; ++i) {
        const double s = a + (i + 0.5) * ds;
        const int c = class_of(weight_u(s, E), weight_v(s, E));
        tot[c] += ds;
        if (beacon_on(s)) on[c] += ds;
      }
      // Midpoint sampling is exact except in the cells holding a breakpoint (at most 8 per period).
      const double tol = (8.0 * std::ceil((b - a) / 4.0 + 1.0)) * ds * Ts;
      for (int c = 0; c < 4; ++c) {
        EXPECT_NEAR(t.total[c], tot[c] * Ts, tol) << "E=" << E << " c=" << c << " [" << a << "," << b << "]";
        EXPECT_NEAR(t.on[c], on[c] * Ts, tol) << "E=" << E << " c=" << c;
      }
    }
  }
}

TEST(DetectorCounters, WholePeriodsAndAdditivity) {
  const double Ts = 1e-6, E = 0.35;
  const ClassTimes t = class_times(Ts, E, 8 * Ts, (8 + 4 * 250) * Ts);  // 250 whole periods
  const double on_pp[4] = {1.0, 1.0 - E, E, 0.0};
  for (int c = 0; c < 4; ++c) {
    EXPECT_NEAR(t.total[c], 250 * Ts, 1e-15);
    EXPECT_NEAR(t.on[c], 250 * on_pp[c] * Ts, 1e-15);
  }
  // [a, c] = [a, b] + [b, c] at arbitrary cut points, and long times keep their precision.
  const double a = 1234.5678, b = 1234.5679123, c = 1234.5681;
  const ClassTimes ab = class_times(Ts, E, a, b), bc = class_times(Ts, E, b, c), ac = class_times(Ts, E, a, c);
  for (int k = 0; k < 4; ++k) {
    EXPECT_NEAR(ab.total[k] + bc.total[k], ac.total[k], 1e-12);
    EXPECT_NEAR(ab.on[k] + bc.on[k], ac.on[k], 1e-12);
  }
  double sum = 0;
  for (int k = 0; k < 4; ++k) sum += ac.total[k];
  EXPECT_NEAR(sum, c - a, 1e-12);
}

TEST(DetectorCounters, MeansFollowEqs20And21) {
  // A spot wholly inside one pixel's neighbourhood, E varied; the window sums of the expected counters
  // must be eq 20-21 exactly: E[U] = 4N(1-E) lambda_s T_s, E[V] = 4N E lambda_s T_s, E[S] = (lambda_s + 16 lambda_b) T_int.
  for (double E : {0.0, 0.2, 0.5, 0.9}) {
    ArrayParams p;
    p.counter_offset = E;
    p.earth_flux = 0.0;
    p.background_flux = 3e4;
    const ArrayModel m(p);
    Integration integ;
    SpotInputs in;
    in.uplink_x = 41.7;  // window x0 = 40: columns 40..43
    in.uplink_y = 22.2;  // window y0 = 20: rows 20..23
    in.uplink_flux = 2e5;
    const double h = 1e-3;
    for (int s = 0; s < 10; ++s) integ.add_step(m, in, s * h, s * h + h);
    const int N = static_cast<int>(std::lround(10 * h / (4 * p.slot_time)));  // periods in T_int
    double su = 0, sv = 0, ss = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        const PixelMeans mu = integ.means(m, (20 + i) * kSide + 40 + j);
        su += mu.U();
        sv += mu.V();
        ss += mu.S();
      }
    // Fraction of the spot inside the window, from erf (independent of the model's code path).
    const double f = frac(40, 44, 41.7, p.uplink_sigma) * frac(20, 24, 22.2, p.uplink_sigma);
    const double lam_s = 2e5 * f;
    EXPECT_NEAR(su, 4.0 * N * (1.0 - E) * lam_s * p.slot_time, 1e-9 * lam_s);
    EXPECT_NEAR(sv, 4.0 * N * E * lam_s * p.slot_time, 1e-9 * lam_s);
    EXPECT_NEAR(ss, (lam_s + 16 * 3e4) * 10 * h, 1e-9 * ss);
  }
}

TEST(DetectorCounters, DrawnCountersHaveTheStatisticsOfEqs20And21) {
  // Monte Carlo over frames: sample means and variances of U, V, S of one pixel within 5 standard errors.
  const int frames = 4000;
  for (double E : {0.0, 0.3, 0.75}) {
    ArrayParams p;
    p.counter_offset = E;
    p.earth_flux = 0.0;
    p.background_flux = 5e3;
    p.uplink_sigma = 0.4;
    p.seed = 11;
    const ArrayModel m(p);
    Integration integ;
    SpotInputs in;
    in.uplink_x = 70.5;
    in.uplink_y = 33.5;
    in.uplink_flux = 4e4;
    const double h = 1e-3;
    for (int s = 0; s < 10; ++s) integ.add_step(m, in, s * h, s * h + h);
    const int pixel = 33 * kSide + 70;
    const PixelMeans mu = integ.means(m, pixel);
    const double T = 10 * h, Ts = p.slot_time, N = T / (4 * Ts);
    const double lam_s = 4e4 * frac(70, 71, 70.5, 0.4) * frac(33, 34, 33.5, 0.4);  // the pixel's share
    const double lam_b = 5e3;
    // eqs 20-21 for this pixel
    const double EU = 4 * N * (1 - E) * lam_s * Ts, EV = 4 * N * E * lam_s * Ts, VarUV = 4 * N * (lam_b + lam_s) * Ts;
    EXPECT_NEAR(mu.U(), EU, 1e-9 * EU);
    EXPECT_NEAR(mu.V(), EV, 1e-9 * EU);
    double s1[3] = {0, 0, 0}, s2[3] = {0, 0, 0};
    for (int f = 0; f < frames; ++f) {
      double x[3];
      integ.draw(m, static_cast<uint64_t>(f), pixel, x[0], x[1], x[2]);
      for (int c = 0; c < 3; ++c) {
        s1[c] += x[c];
        s2[c] += x[c] * x[c];
      }
    }
    const double mean[3] = {EU, EV, VarUV};  // E[S] = Var[S] = total counts = Var[U]
    for (int c = 0; c < 3; ++c) {
      const double m1 = s1[c] / frames, var = s2[c] / frames - m1 * m1;
      const double se_mean = std::sqrt(VarUV / frames);
      // Var of a sample variance: (kappa4 + 2 sigma^4) / n with kappa4 = total mean for these Poisson sums.
      const double se_var = std::sqrt((VarUV + 2 * VarUV * VarUV) / frames);
      EXPECT_NEAR(m1, mean[c], 5 * se_mean) << "E=" << E << " counter " << "UVS"[c];
      EXPECT_NEAR(var, VarUV, 5 * se_var) << "E=" << E << " counter " << "UVS"[c];
    }
  }
}
