// The beacon-phase tracker and the phase-locked centroid (paper section 5; phase.hpp): the phase model against
// the detector's counter weights, the phase detector, the loop's noise bandwidth against its impulse response,
// convergence and steady-state variance on synthetic window sums (independent replicas), rate tracking, the
// lock indicator, and the processor's use of it on constructed frames.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "pysim/detector/counters.hpp"
#include "pysim/processing/phase.hpp"
#include "pysim/processing/processor.hpp"

using namespace pysim::processing;
namespace det = pysim::detector;

namespace {

constexpr double kSlot = 1e-6;  // [s] T_s
constexpr int kPeriods = 2500;  // a 10 ms frame

// E[U], E[V] per signal count from the detector's own class model: the beacon is 2 lambda on its on-slots, so
// a pixel with s = lambda T signal counts gets 2 s on_c / T in class c (counters.hpp).
PhaseDirection detector_direction(double E) {
  const double T = 4.0 * kSlot * kPeriods;
  const det::ClassTimes ct = det::class_times(kSlot, E, 0.0, T);
  PhaseDirection d;
  for (int c = 0; c < det::kClasses; ++c) {
    d.u += det::kWeightU[c] * 2.0 * ct.on[c] / T;
    d.v += det::kWeightV[c] * 2.0 * ct.on[c] / T;
  }
  return d;
}

PhaseLoopParams loop(int order, double bandwidth) {
  PhaseLoopParams p;
  p.order = order;
  p.bandwidth = bandwidth;
  return p;
}

// Window sums of a frame: amplitude A at phase phi plus isotropic Gaussian noise of variance var (sum S = var).
struct Synthetic {
  std::mt19937_64 rng;
  std::normal_distribution<double> n{0.0, 1.0};
  explicit Synthetic(uint64_t seed) : rng(seed) {}
  double feed(PhaseTracker& t, double A, double phi, double var) {
    const PhaseDirection d = phase_direction(phi);
    const double s = std::sqrt(var);
    return t.update(A * d.u + s * n(rng), A * d.v + s * n(rng), var);
  }
};

}  // namespace

TEST(ProcessingPhase, DirectionIsTheDetectorsCounterExpectation) {
  // eqs 20-21 through the detector's class times: E[U] = s (1 - E), E[V] = s E for 0 <= E < 1.
  for (double E : {0.0, 0.1, 0.37, 0.5, 0.75, 0.999}) {
    const PhaseDirection m = detector_direction(E), d = phase_direction(E);
    EXPECT_NEAR(d.u, m.u, 1e-12) << E;
    EXPECT_NEAR(d.v, m.v, 1e-12) << E;
    EXPECT_NEAR(d.u, 1.0 - E, 1e-15);
    EXPECT_NEAR(d.v, E, 1e-15);
  }
  // A counter delay of one more slot turns (U, V) by a quarter turn, (u, v) -> (-v, u) (the square waves are
  // a half period apart after two slots): this carries the detector's quadrant to the whole diamond.
  for (int i = 0; i < 400; ++i) {
    const double phi = 0.01 * i;
    const PhaseDirection a = phase_direction(phi), b = phase_direction(phi + 1.0);
    EXPECT_NEAR(b.u, -a.v, 1e-12) << phi;
    EXPECT_NEAR(b.v, a.u, 1e-12) << phi;
    EXPECT_NEAR(std::fabs(a.u) + std::fabs(a.v), 1.0, 1e-12) << phi;  // the diamond
  }
}

TEST(ProcessingPhase, DiamondPhaseInvertsTheDirection) {
  for (int i = 0; i < 4000; ++i) {
    const double phi = 0.001 * i;
    for (double A : {1e-3, 1.0, 7.5e5}) {
      const PhaseDirection d = phase_direction(phi);
      EXPECT_NEAR(wrap_phase_error(diamond_phase(A * d.u, A * d.v) - phi), 0.0, 1e-12) << phi << " " << A;
    }
  }
  // Quadrant corners and the four cases.
  EXPECT_DOUBLE_EQ(diamond_phase(2.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(diamond_phase(0.0, 2.0), 1.0);
  EXPECT_DOUBLE_EQ(diamond_phase(-2.0, 0.0), 2.0);
  EXPECT_DOUBLE_EQ(diamond_phase(0.0, -2.0), 3.0);
  EXPECT_LT(diamond_phase(1.0, -1e-300), 4.0);
  EXPECT_TRUE(std::isnan(diamond_phase(0.0, 0.0)));
  EXPECT_TRUE(std::isnan(diamond_phase(NAN, 1.0)));
  EXPECT_TRUE(std::isnan(diamond_phase(1.0, INFINITY)));
  EXPECT_DOUBLE_EQ(wrap_phase(-0.5), 3.5);
  EXPECT_DOUBLE_EQ(wrap_phase(9.25), 1.25);
  EXPECT_DOUBLE_EQ(wrap_phase_error(3.5), -0.5);
  EXPECT_DOUBLE_EQ(wrap_phase_error(-2.0), -2.0);
  EXPECT_DOUBLE_EQ(wrap_phase_error(2.0), -2.0);
}

TEST(ProcessingPhase, LinearStatisticIsUnbiasedAndRejectsUnmodulatedLight) {
  // L = a U + b V with (a, b) = d / |d|^2: per class c the weight a wU_c + b wV_c. From the detector's class
  // means, for a pixel of s signal and m unmodulated counts: E[L] = s, Var L = (a^2 + b^2) E[S].
  const double T = 4.0 * kSlot * kPeriods, s = 250.0, m = 900.0;
  for (double E : {0.0, 0.2, 0.5, 0.83}) {
    const det::ClassTimes ct = det::class_times(kSlot, E, 0.0, T);
    const LinearWeights w = linear_weights(E);
    double mean = 0.0, var = 0.0, mean_S = 0.0, mean_const = 0.0;
    for (int c = 0; c < det::kClasses; ++c) {
      const double wc = w.a * det::kWeightU[c] + w.b * det::kWeightV[c];
      const double mu = s * 2.0 * ct.on[c] / T + m * ct.total[c] / T;  // Poisson mean of class c
      mean += wc * mu;
      var += wc * wc * mu;
      mean_S += mu;
      mean_const += wc * m * ct.total[c] / T;
    }
    EXPECT_NEAR(mean, s, 1e-9) << E;
    EXPECT_NEAR(mean_const, 0.0, 1e-9) << E;  // background, Earth, downlink: no mean in L
    EXPECT_NEAR(var, (w.a * w.a + w.b * w.b) * mean_S, 1e-9) << E;
  }
}

TEST(ProcessingPhase, GainsRealiseTheNoiseBandwidthOfTheImpulseResponse) {
  for (int order : {1, 2})
    for (double bt : {1e-4, 1e-3, 0.01, 0.05}) {
      const PhaseLoopParams p = loop(order, bt / 0.01);
      const PhaseLoopGains g = phase_loop_gains(p);
      EXPECT_NEAR(g.variance_gain, 2.0 * bt, 1e-9 * bt) << order << " " << bt;
      EXPECT_EQ(g.settle_frames, static_cast<int>(std::ceil(2.0 / bt)));
      if (order == 1) {
        EXPECT_EQ(g.k2, 0.0);
      } else {
        EXPECT_GT(g.k2, 0.0);
      }
      // The tracker itself: an impulse in the phase measurement and the sum of the squared response of phi_hat,
      // the noise gain sum h_k^2 = 2 B_L T. The loop is exactly linear while the phase stays on one side of the
      // diamond (here 1.3 .. 1.4, where diamond_phase is 1 - u / n), so the impulse need not be small; a large
      // one keeps the rounding of phi_hat (increments below an ulp are lost) out of the sum.
      PhaseTracker t(p);
      const double phi0 = 1.3, A = 1e6, delta = 0.1;
      auto feed = [&](double phi) {
        const PhaseDirection d = phase_direction(phi);
        t.update(A * d.u, A * d.v, 1.0);
      };
      feed(phi0);
      feed(phi0 + delta);
      double sum = 0.0;
      for (int k = 0; k < 40 * g.settle_frames; ++k) {
        const double h = wrap_phase_error(t.phase() - phi0) / delta;
        sum += h * h;
        feed(phi0);
      }
      EXPECT_NEAR(sum, g.variance_gain, 1e-9 * g.variance_gain) << order << " " << bt;
    }
}

TEST(ProcessingPhase, ConvergesAndItsSteadyStateErrorVarianceMatchesThePrediction) {
  // Independent replicas (one sample each, so the chi-square bound applies): A / sigma = 40, where the
  // linearised phase detector variance sigma^2 |d|^2 / A^2 holds to O((sigma / A)^2). The phase detector, a
  // ratio, has a second-order bias: on a side of the diamond (local phase f = phi - floor(phi), f = V / (U + V) on
  // the first side) E[f] = f + (sigma / A)^2 (2 f - 1) (the curvature of V / (U + V) times the variance); zero
  // at mid-side, and zero by symmetry at a corner (f = 0), where the curvature changes sign. The loop has unit
  // DC gain, so phi_hat's mean carries the same bias.
  const int replicas = 2000;
  const double A = 1600.0, var = 1600.0;
  for (int order : {1, 2})
    for (double phi : {0.0, 0.3, 0.5, 1.5, 2.7, 3.9}) {
      const PhaseLoopParams p = loop(order, 1.0);
      PhaseTracker t(p);
      Synthetic syn(1000 * order + static_cast<uint64_t>(100 * phi));
      const int frames = 3 * t.gains().settle_frames;
      double s1 = 0.0, s2 = 0.0;
      int locked = 0;
      for (int r = 0; r < replicas; ++r) {
        t.reset();
        for (int k = 0; k < frames; ++k) syn.feed(t, A, phi, var);
        const double e = wrap_phase_error(t.phase() - phi);
        s1 += e;
        s2 += e * e;
        locked += t.locked();
      }
      const PhaseDirection d = phase_direction(phi);
      const double predicted = t.gains().variance_gain * var * (d.u * d.u + d.v * d.v) / (A * A);
      const double mean = s1 / replicas, sample_var = s2 / replicas - mean * mean;
      const double f = phi - std::floor(phi);
      const double bias = f == 0.0 ? 0.0 : var / (A * A) * (2.0 * f - 1.0);
      EXPECT_LT(std::fabs(mean - bias), 5.0 * std::sqrt(predicted / replicas))
          << order << " " << phi << ": mean " << mean << ", bias " << bias;
      EXPECT_LT(std::fabs(sample_var / predicted - 1.0), 5.0 * std::sqrt(2.0 / replicas))
          << "order " << order << " phi " << phi << ": " << sample_var << " vs " << predicted;
      EXPECT_EQ(locked, replicas);
      // The tracker's own prediction of its error, from its smoothed amplitude and counts.
      EXPECT_NEAR(t.error_std() / std::sqrt(predicted), 1.0, 0.05) << order << " " << phi;
    }
}

TEST(ProcessingPhase, SecondOrderLoopFollowsAPhaseRateFirstOrderLagsIt) {
  const double nu = 1e-3, A = 1e5;  // [slots/frame]: a clock-rate offset of 1e-3 slot per frame
  for (int order : {1, 2}) {
    PhaseTracker t(loop(order, 1.0));
    double phi = 0.7;
    for (int k = 0; k < 20000; ++k) {
      const PhaseDirection d = phase_direction(phi);
      t.update(A * d.u, A * d.v, 1.0);
      phi = wrap_phase(phi + nu);
    }
    const double e = wrap_phase_error(phi - t.phase());  // the next frame's phase minus its prediction
    if (order == 1) {
      EXPECT_NEAR(e, nu / t.gains().k1, 1e-9);  // e = nu + (1 - K1) e in steady state
    } else {
      EXPECT_NEAR(e, 0.0, 1e-9);
      EXPECT_NEAR(t.rate(), nu, 1e-12);
    }
  }
}

TEST(ProcessingPhase, LockIndicatorSettlesHoldsAndRejectsNoise) {
  const PhaseLoopParams p = loop(2, 1.0);
  PhaseTracker t(p);
  Synthetic syn(7);
  EXPECT_FALSE(t.initialised());
  EXPECT_TRUE(std::isnan(t.phase()));
  EXPECT_TRUE(std::isinf(t.error_std()));
  for (int k = 0; k < t.gains().settle_frames - 1; ++k) {
    syn.feed(t, 400.0, 0.6, 1600.0);
    EXPECT_FALSE(t.locked()) << k;  // not before settle_frames updates
  }
  syn.feed(t, 400.0, 0.6, 1600.0);
  EXPECT_TRUE(t.locked());
  // Frames without a measurement: the lock holds hold_frames, then the tracker restarts.
  for (int k = 0; k < p.hold_frames; ++k) t.coast();
  EXPECT_TRUE(t.locked());
  EXPECT_EQ(t.frames_since_update(), p.hold_frames);
  t.coast();
  EXPECT_FALSE(t.initialised());
  EXPECT_FALSE(t.locked());
  // A zero measurement is a coasted frame.
  EXPECT_TRUE(std::isnan(t.update(0.0, 0.0, 100.0)));
  EXPECT_FALSE(t.initialised());

  // Noise only (no beacon, as when the Earth alone raises the flag): the in-phase amplitude has zero mean,
  // so the indicator stays off (its false-lock rate per frame is below 1e-6; 200 x 2000 frames here).
  int false_locks = 0;
  for (int r = 0; r < 200; ++r) {
    t.reset();
    for (int k = 0; k < 2000; ++k) {
      syn.feed(t, 0.0, 0.0, 1600.0);
      false_locks += t.locked();
    }
  }
  EXPECT_EQ(false_locks, 0);

  // The beacon fades out after lock: the indicator drops within a few smoothing time constants 1 / ka.
  t.reset();
  for (int k = 0; k < 400; ++k) syn.feed(t, 400.0, 2.2, 1600.0);
  ASSERT_TRUE(t.locked());
  int k_lost = -1;
  for (int k = 0; k < 2000 && k_lost < 0; ++k) {
    syn.feed(t, 0.0, 2.2, 1600.0);
    if (!t.locked()) k_lost = k;
  }
  EXPECT_GE(k_lost, 0);
  EXPECT_LT(k_lost, 5.0 / t.gains().ka);
}

TEST(ProcessingPhase, BadParametersNameTheField) {
  PhaseLoopParams p;
  p.order = 3;
  EXPECT_NE(check(p).find("phase_loop_order = 3"), std::string::npos) << check(p);
  EXPECT_THROW(PhaseTracker{p}, std::invalid_argument);
  p = PhaseLoopParams{};
  p.bandwidth = 6.0;  // B T = 0.06 > 0.05
  EXPECT_NE(check(p).find("phase_loop_bandwidth = 6"), std::string::npos) << check(p);
  p = PhaseLoopParams{};
  p.frame_time = 0.0;
  EXPECT_NE(check(p).find("frame_time = 0"), std::string::npos) << check(p);
  p = PhaseLoopParams{};
  p.lock_max_error = 0.0;
  EXPECT_NE(check(p).find("phase_lock_max_error"), std::string::npos);
  p = PhaseLoopParams{};
  p.hold_frames = -1;
  EXPECT_NE(check(p).find("phase_hold_frames = -1"), std::string::npos);
  Config c;
  c.centroid_statistic = static_cast<CentroidStatistic>(5);
  EXPECT_NE(check(c).find("centroid_statistic = 5"), std::string::npos) << check(c);
  c = Config{};
  c.phase_min_snr = -1.0;
  EXPECT_NE(check(c).find("phase_min_snr"), std::string::npos);
  c = Config{};
  c.phase_loop_bandwidth = 0.0;
  EXPECT_NE(check(c).find("phase_loop_bandwidth = 0"), std::string::npos);
  EXPECT_THROW(Processor{c}, std::invalid_argument);
}

namespace {

// A constructed mode 3 frame: background S = b everywhere, U = V = 0 (their mean for unmodulated light), an
// "Earth" adding S only, and beacon pixels of s counts at phase E: U += s (1 - E), V += s E, S += s.
struct Frame {
  std::vector<double> U, V, S;
  Frame() : U(kReadPixels, 0.0), V(kReadPixels, 0.0), S(kReadPixels, 100.0) {}
  void beacon(int k, int i, int j, double s, double E) {
    const int o = 16 * k + 4 * i + j;
    U[o] += s * (1.0 - E);
    V[o] += s * E;
    S[o] += s;
  }
  void earth(int k, int i, int j, double m) { S[16 * k + 4 * i + j] += m; }
};

Config phase_locked(int track) {
  Config c;
  c.and_samples = 1;
  c.background_init = 100.0;
  c.track_window = track;
  c.centroid_statistic = CentroidStatistic::PhaseLocked;
  c.phase_loop_bandwidth = 5.0;  // settles in 40 frames
  return c;
}

}  // namespace

TEST(ProcessingPhase, ProcessorUsesTheLinearCentroidOnceLocked) {
  const double E = 0.3;
  for (int track : {4, 2}) {
    Processor p(phase_locked(track));
    Layout l;
    ASSERT_EQ(p.layout(3, 30.0, 30.0, 90.0, 90.0, l), Status::Ok);
    Frame f;
    f.beacon(0, 1, 2, 400.0, E);
    f.beacon(0, 2, 1, 100.0, E);
    f.beacon(0, 2, 2, 100.0, E);
    f.earth(0, 2, 2, 3000.0);  // unmodulated light: in S, not in E[U] or E[V]
    f.earth(0, 3, 3, 3000.0);
    // eq 23 with the beacon's counts per pixel: the linear statistic's expectation.
    const double sum = 600.0;
    const double x_lin = l.x0[0] + (2.5 * 400 + 1.5 * 100 + 2.5 * 100) / sum;
    const double y_lin = l.y0[0] + (1.5 * 400 + 2.5 * 100 + 2.5 * 100) / sum;
    FrameResult r;
    const int settle = p.phase_tracker().gains().settle_frames;
    for (int n = 0; n < settle + 5; ++n) {
      ASSERT_EQ(p.process(l, f.U.data(), f.V.data(), f.S.data(), r), Status::Ok);
      EXPECT_TRUE(r.uplink_valid_raw);
      EXPECT_DOUBLE_EQ(r.phase_measured, E);  // the window's (sum U, sum V) has phase E exactly
      if (n < settle) {
        EXPECT_FALSE(r.phase_locked) << n;
        EXPECT_FALSE(r.uplink_phase_locked);
        EXPECT_DOUBLE_EQ(r.uplink_x, r.window[0].x);  // W before lock
      }
    }
    EXPECT_TRUE(r.phase_locked);
    EXPECT_TRUE(r.uplink_phase_locked);
    EXPECT_NEAR(r.phase, E, 1e-12);
    EXPECT_NEAR(r.uplink_signal, sum, 1e-9);
    EXPECT_NEAR(r.uplink_x, x_lin, 1e-12) << track;
    EXPECT_NEAR(r.uplink_y, y_lin, 1e-12) << track;
    // W's centroid is still reported per window (the constructed U, V carry no noise, so W weights the beacon
    // pixels by their squared counts and differs from the linear centroid).
    const double w1 = 400.0 * 400.0 * ((1 - E) * (1 - E) + E * E), w2 = w1 / 16.0;
    EXPECT_NEAR(r.window[0].x, l.x0[0] + (2.5 * w1 + 1.5 * w2 + 2.5 * w2) / (w1 + 2 * w2), 1e-9);
    EXPECT_TRUE(r.window[0].valid);

    // A frame whose beacon is too weak for a reliable ratio keeps W's centroid for that frame.
    Frame weak;
    weak.beacon(0, 1, 2, 5.0, E);
    ASSERT_EQ(p.process(l, weak.U.data(), weak.V.data(), weak.S.data(), r), Status::Ok);
    EXPECT_TRUE(r.phase_locked);
    EXPECT_FALSE(r.uplink_phase_locked);
    EXPECT_DOUBLE_EQ(r.uplink_x, r.window[0].x);

    // reset() forgets the tracker.
    p.reset();
    ASSERT_EQ(p.process(l, f.U.data(), f.V.data(), f.S.data(), r), Status::Ok);
    EXPECT_TRUE(std::isnan(r.phase));
    EXPECT_FALSE(r.phase_locked);
  }
}

TEST(ProcessingPhase, DefaultsKeepWAndDetectionIsUnchanged) {
  Config a = phase_locked(2);
  Config b = a;
  b.centroid_statistic = CentroidStatistic::Detection;
  Processor pa(a), pb(b);
  Layout l;
  pa.layout(3, 50.0, 60.0, 90.0, 90.0, l);
  Frame f;
  f.beacon(0, 1, 1, 300.0, 0.8);
  f.beacon(0, 2, 2, 200.0, 0.8);
  f.earth(0, 1, 2, 800.0);
  FrameResult ra, rb;
  for (int n = 0; n < 60; ++n) {
    pa.process(l, f.U.data(), f.V.data(), f.S.data(), ra);
    pb.process(l, f.U.data(), f.V.data(), f.S.data(), rb);
    // The tracker runs in both (it is reported), detection and W are the same, only the centroid differs.
    EXPECT_TRUE(ra.phase == rb.phase || (std::isnan(ra.phase) && std::isnan(rb.phase))) << n;
    EXPECT_EQ(ra.phase_locked, rb.phase_locked);
    EXPECT_EQ(ra.window[0].Z, rb.window[0].Z);
    EXPECT_EQ(ra.window[0].valid, rb.window[0].valid);
    EXPECT_EQ(ra.window[0].x, rb.window[0].x);
    EXPECT_EQ(rb.uplink_x, rb.window[0].x);
    EXPECT_FALSE(rb.uplink_phase_locked);
    EXPECT_EQ(ra.uplink_valid, rb.uplink_valid);
    EXPECT_EQ(ra.downlink_x, rb.downlink_x);
  }
  EXPECT_TRUE(ra.uplink_phase_locked);
  EXPECT_NE(ra.uplink_x, rb.uplink_x);
  // The default Config does not use the tracker for any centroid.
  EXPECT_EQ(Config{}.centroid_statistic, CentroidStatistic::Detection);
}

TEST(ProcessingPhase, AcquisitionModesFeedTheTrackerButKeepW) {
  Processor p(phase_locked(4));
  Layout l1, l2;
  p.layout(1, 0, 0, 0, 0, l1);
  p.layout(2, 50.0, 50.0, 0, 0, l2);
  FrameResult r;
  // Mode 1: window k* (19) holds the beacon at phase 2.5 (counters delayed by two and a half slots).
  Frame f1;
  const PhaseDirection d = phase_direction(2.5);
  const int o = 16 * 19 + 4 * 1 + 2;
  f1.U[o] = 800.0 * d.u;
  f1.V[o] = 800.0 * d.v;
  f1.S[o] += 800.0;
  for (int n = 0; n < 30; ++n) {
    ASSERT_EQ(p.process(l1, f1.U.data(), f1.V.data(), f1.S.data(), r), Status::Ok);
    EXPECT_EQ(r.k_star, 19);
    EXPECT_DOUBLE_EQ(r.phase_measured, 2.5);
  }
  // Mode 2: a spot on the border of two windows; the tracker is fed their pooled sums.
  Frame f2;
  for (int k : {4, 5}) {
    const int q = 16 * k + 4 * 2 + (k == 4 ? 3 : 0);
    f2.U[q] = 500.0 * d.u;
    f2.V[q] = 500.0 * d.v;
    f2.S[q] += 500.0;
  }
  for (int n = 0; n < 30; ++n) {
    ASSERT_EQ(p.process(l2, f2.U.data(), f2.V.data(), f2.S.data(), r), Status::Ok);
    EXPECT_TRUE(r.window[4].valid && r.window[5].valid);
    EXPECT_DOUBLE_EQ(r.phase_measured, 2.5);
  }
  EXPECT_TRUE(r.phase_locked);
  EXPECT_FALSE(r.uplink_phase_locked);  // modes 1 and 2 keep W's centroids
  EXPECT_NEAR(r.phase, 2.5, 1e-12);
  // A frame without a flag coasts the tracker.
  Frame empty;
  ASSERT_EQ(p.process(l2, empty.U.data(), empty.V.data(), empty.S.data(), r), Status::Ok);
  EXPECT_FALSE(r.uplink_valid_raw);
  EXPECT_TRUE(std::isnan(r.phase_measured));
  EXPECT_EQ(p.phase_tracker().frames_since_update(), 1);
}

TEST(ProcessingPhase, PhaseLockedProcessingIsBitForBitRepeatable) {
  Processor a(phase_locked(2)), b(phase_locked(2));
  Layout l;
  a.layout(3, 70.0, 20.0, 90.0, 90.0, l);
  Synthetic syn(99);
  FrameResult ra, rb;
  for (int n = 0; n < 80; ++n) {
    Frame f;
    for (int i = 1; i < 3; ++i)
      for (int j = 1; j < 3; ++j) {
        // noisy beacon pixels at phase 3.4 (a different side of the diamond)
        const PhaseDirection d = phase_direction(3.4);
        const int o = 4 * i + j;
        f.U[o] = 150.0 * d.u + 12.0 * syn.n(syn.rng);
        f.V[o] = 150.0 * d.v + 12.0 * syn.n(syn.rng);
        f.S[o] += 150.0;
      }
    a.process(l, f.U.data(), f.V.data(), f.S.data(), ra);
    b.process(l, f.U.data(), f.V.data(), f.S.data(), rb);
    EXPECT_EQ(std::memcmp(&ra, &rb, sizeof(FrameResult)), 0) << n;
  }
  EXPECT_TRUE(ra.uplink_phase_locked);
  EXPECT_NEAR(ra.phase, 3.4, 0.05);
}
