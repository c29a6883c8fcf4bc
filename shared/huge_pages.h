#pragma once
// Large buffers backed by transparent huge pages. On these VMs a 4 KiB page fault costs
// about 10 us, which caps the first touch of fresh memory near 400 MB/s; 2 MiB pages lift
// that several-fold. The kernel here grants them only where asked (THP "madvise" mode).
#include <sys/mman.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace poce {

// Marks the 2 MiB-aligned interior of [data, data + bytes) for huge pages; call it before
// the memory is first written. Small buffers are left alone.
inline void advise_huge_pages(void* data, size_t bytes) {
  constexpr uintptr_t kHuge = uintptr_t{2} << 20;
  const uintptr_t begin = (reinterpret_cast<uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t end = (reinterpret_cast<uintptr_t>(data) + bytes) & ~(kHuge - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);  // advice only: failure is harmless
}

template <typename T>
void reserve_huge(std::vector<T>& v, size_t n) {
  v.reserve(n);
  advise_huge_pages(v.data(), v.capacity() * sizeof(T));
}

// A zero-filled vector of n elements whose pages are huge where possible.
template <typename T>
std::vector<T> huge_vector(size_t n) {
  std::vector<T> v;
  reserve_huge(v, n);
  v.resize(n);
  return v;
}

}  // namespace poce
