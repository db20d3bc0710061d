// The plant's step does not allocate (see test_multibody_nomalloc.cpp for the method). Pinocchio proves this with EIGEN_RUNTIME_NO_MALLOC, but that check is
// an eigen_assert, compiled out in the Release builds the library ships in; instead this test counts calls to
// malloc (glibc lets a program replace malloc/calloc/realloc/free; these forward to glibc's allocator), which also
// sees allocations by SUNDIALS and the C++ library, not only Eigen's.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>

#include "pysim/transceiver/plant.hpp"

extern "C" {
void* __libc_malloc(size_t n);
void* __libc_calloc(size_t n, size_t m);
void* __libc_realloc(void* p, size_t n);
void __libc_free(void* p);
}

namespace {
std::atomic<bool> g_counting{false};  // test-only instrumentation, not library state
std::atomic<long> g_allocations{0};
}  // namespace

extern "C" {
void* malloc(size_t n) noexcept {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(size_t n, size_t m) noexcept {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, m);
}
void* realloc(void* p, size_t n) noexcept {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
void free(void* p) noexcept { __libc_free(p); }
}

namespace {
struct Counting {
  Counting() {
    g_allocations = 0;
    g_counting = true;
  }
  ~Counting() { g_counting = false; }
  long count() const { return g_allocations.load(); }
};
}  // namespace

TEST(NoMalloc, PlantStepDoesNotAllocate) {
  using namespace pysim::transceiver;
  std::string err;
  auto plant = Plant::create(PlantParams{}, err);
  ASSERT_TRUE(plant) << err;
  PlantInputs u;
  PlantOutputs y;
  ASSERT_TRUE(plant->initialize(0.0, u, y, err)) << err;
  u.w_BB_BB = Eigen::Vector3d(1e-4, -2e-5, 3e-5);
  u.dw_BB_BB = Eigen::Vector3d(1e-5, 0.0, -1e-5);
  u.voicecoil_f << 1e-4, -1e-4, 2e-4, 0.0, 1e-4, -3e-4;
  u.fsm_tau << 1e-8, -1e-8;
  u.gimbal_tau << 1e-5, 0.0;
  ASSERT_TRUE(plant->step(0.0, 1e-3, u, y, err)) << err;
  bool ok = true;
  {
    Counting c;
    for (int k = 1; k < 100; ++k) ok = ok && plant->step(k * 1e-3, 1e-3, u, y, err);
    EXPECT_EQ(c.count(), 0);
  }
  EXPECT_TRUE(ok) << err;
  {
    std::vector<uint8_t> buf;
    buf.reserve(4096);
    Counting c;
    plant->save_state(buf);
    EXPECT_EQ(c.count(), 0);  // into reserved space: usable from an FMU's getFMUstate without allocating
    ASSERT_TRUE(plant->restore_state(buf.data(), buf.size(), err)) << err;
  }
}
