// A parallel loop whose threads are all joined before it returns.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace calib::io::detail {

// Runs fn(i) for every i in [0, n) on up to hardware_concurrency threads,
// this one included, and joins them before it returns. Unlike a TBB pool,
// no thread of it outlives the call: the guarded reads fork right after
// reading, and a thread still running at a fork (a pool's worker finishing
// its bookkeeping) can hold an allocator lock the child then waits on for
// ever. It did, under AddressSanitizer, whose allocator has no fork handler.
// The first exception thrown (by any i) is rethrown after the join.
template <typename F>
void JoinedParallelFor(std::size_t n, const F& fn) {
  if (n == 0) return;
  const std::size_t wanted =
      std::min<std::size_t>(n, std::max(1u, std::thread::hardware_concurrency()));
  std::atomic<std::size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  const auto work = [&] {
    while (true) {
      const std::size_t i = next.fetch_add(1);
      if (i >= n) return;
      try {
        fn(i);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        next = n;  // the rest is not needed
      }
    }
  };
  std::vector<std::thread> threads;
  for (std::size_t t = 1; t < wanted; ++t) {
    try {
      threads.emplace_back(work);
    } catch (const std::system_error&) {
      break;  // fewer threads; this one does the rest
    }
  }
  work();
  for (std::thread& t : threads) t.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace calib::io::detail
