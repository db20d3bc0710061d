// The per-frame path does not allocate: the global allocation functions are replaced in this test binary
// (legal C++: [replacement.functions]) and count the calls made while processing frames.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "pysim/processing/processor.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using namespace pysim::processing;

TEST(ProcessingNoAlloc, ProcessAndLayoutDoNotAllocate) {
  for (ThresholdMethod t : {ThresholdMethod::Gaussian, ThresholdMethod::ChiSquare, ThresholdMethod::ExactPoisson}) {
    Config c;
    c.threshold = t;
    c.schmitt = true;
    c.track_window = 2;
    c.mode3_background_windows = 10;
    // Section 5's tracker and phase-locked centroid, which lock within these frames (settle: 40 frames).
    c.centroid_statistic = CentroidStatistic::PhaseLocked;
    c.phase_loop_bandwidth = 5.0;
    Processor p(c);
    std::vector<double> U(kReadPixels, 3.0), V(kReadPixels, -2.0), S(kReadPixels, 90.0);
    U[100] = 700.0;
    U[5] = 700.0;  // a beacon in the mode 3 uplink window
    Layout l;
    FrameResult r;
    const long before = g_allocations.load();
    for (int n = 0; n < 150; ++n) {
      const int mode = n < 100 ? 3 : 1 + n % 3;
      p.layout(mode, 40.0 + n, 50.0, 90.0, 90.0, l);
      p.process(l, U.data(), V.data(), S.data(), r);
    }
    EXPECT_EQ(g_allocations.load() - before, 0) << "threshold method " << static_cast<int>(t);
    EXPECT_TRUE(r.phase_locked);
  }
}
