// The heap policy of the commands that read a large input once and build
// arrays of the same size from it (calib match, calib evaluate): memory they
// free stays in the heap and serves their next arrays, instead of going back
// to the kernel and being faulted in again page by page (about 10 us a 4 KiB
// page on a virtual machine; docs/benchmarks.md, "Matching and detection
// quality"). glibc serves a large allocation with its own mapping, unmapped
// when freed; M_MMAP_MAX 0 makes every allocation come from the heap, and
// M_TRIM_THRESHOLD keeps its freed top.
// The figures are those of the default policy, to the bit; only the page
// faults (and some peak memory) change.
#pragma once

#include <malloc.h>

namespace calib::app {

inline void KeepFreedMemoryForReuse() {
  mallopt(M_MMAP_MAX, 0);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
}

}  // namespace calib::app
