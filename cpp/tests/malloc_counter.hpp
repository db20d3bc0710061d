// Test-only allocation counter for the "hot path does not allocate" tests (one per test executable).
// Pinocchio proves this with EIGEN_RUNTIME_NO_MALLOC, but that check is an eigen_assert, compiled out in the
// Release builds the library ships in; instead the tests count calls to malloc (glibc lets a program replace
// malloc/calloc/realloc/free; these forward to glibc's allocator), which also sees allocations by SUNDIALS
// and the C++ library, not only Eigen's. Include it in exactly one translation unit of a test executable.
#pragma once

#include <atomic>
#include <cstdlib>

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

//! Counts allocations while alive.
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
