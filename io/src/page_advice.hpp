// Advice to the kernel for arrays about to be written once (the readers'
// destination arrays), shared by the detections wire and the raw readers'
// bundles.
#pragma once

#include <sys/mman.h>

#include <cstdint>

namespace calib::io::detail {

inline constexpr std::uint64_t kAdvicePage = 4096;

// A new array is prepared for being written once: transparent huge pages
// over its 2 MiB-aligned interior (advised for the whole array before any
// block is touched), and each block's pages faulted in by one call
// (MADV_POPULATE_WRITE). Touching fresh pages one by one costs a fault each
// (about 10 us on a virtual machine), which was most of the time of a read.
// Advice only: where the kernel declines (older than Linux 5.14), the first
// writes fault the pages in as before.
inline void AdviseHugePages(void* data, std::uint64_t bytes) {
  constexpr std::uint64_t kHuge = 2 << 20;
  const auto begin = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t from = (begin + kHuge - 1) / kHuge * kHuge;
  const std::uintptr_t to = (begin + bytes) / kHuge * kHuge;
  if (to > from) madvise(reinterpret_cast<void*>(from), to - from, MADV_HUGEPAGE);
}

inline void Populate(void* data, std::uint64_t bytes) {
#ifdef MADV_POPULATE_WRITE
  const auto begin = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t first = (begin + kAdvicePage - 1) / kAdvicePage * kAdvicePage;
  const std::uintptr_t last = (begin + bytes) / kAdvicePage * kAdvicePage;
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_POPULATE_WRITE);
#else
  (void)data;
  (void)bytes;
#endif
}

}  // namespace calib::io::detail
