#include "calib/fitters/schedule.hpp"

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <limits>
#include <mutex>
#include <numeric>

namespace calib {

std::vector<size_t> LargestFirst(const std::vector<double>& costs) {
  std::vector<size_t> order(costs.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return costs[a] > costs[b]; });
  return order;
}

void RunLargestFirst(const std::vector<double>& costs, bool parallel,
                     const std::function<void(size_t)>& run) {
  const size_t n = costs.size();
  constexpr size_t kNone = std::numeric_limits<size_t>::max();
  std::atomic<size_t> first_failure{kNone};
  std::exception_ptr failure;
  std::mutex mutex;
  auto attempt = [&](size_t i) {
    if (i > first_failure.load()) return;
    try {
      run(i);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex);
      if (i < first_failure.load()) {
        first_failure = i;
        failure = std::current_exception();
      }
    }
  };
  if (!parallel || n < 2) {
    for (size_t i = 0; i < n; ++i) attempt(i);
  } else {
    const std::vector<size_t> order = LargestFirst(costs);
    std::atomic<size_t> next{0};
    // One worker loop per thread of the arena: each takes the next task of
    // the order when it is free. A loop no thread reaches before the others
    // have emptied the order finds nothing to do.
    const auto slots = static_cast<size_t>(std::max(1, tbb::this_task_arena::max_concurrency()));
    tbb::parallel_for(
        size_t{0}, std::min(slots, n),
        [&](size_t) {
          for (size_t k = next++; k < n; k = next++)
            tbb::this_task_arena::isolate([&] { attempt(order[k]); });
        },
        tbb::simple_partitioner());
  }
  if (failure) std::rethrow_exception(failure);
}

}  // namespace calib
