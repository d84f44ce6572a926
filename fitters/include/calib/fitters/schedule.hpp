// Running independent tasks of known expected cost on the current TBB task
// arena, largest first, with failures that do not depend on the thread count.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

namespace calib {

// The order to start tasks of `costs` in: decreasing cost, ties in index
// order (so the order is a function of the costs alone).
std::vector<size_t> LargestFirst(const std::vector<double>& costs);

// Runs run(i) once for every i < costs.size(). Parallel: on the threads of
// the current task arena, each free thread starting the next task of
// LargestFirst (greedy longest-processing-time scheduling); each task runs
// in its own isolated region, so a thread waiting inside a task (a nested
// parallel loop) never picks up another task of this call and keeps no
// thread-local state (NLopt's generator) of one fit across another. Serial:
// in index order, on the calling thread.
// A task that throws stops the start of every task of larger index; the
// others still run, and the exception of the smallest index is rethrown. So
// which error a caller sees depends on the tasks, not on the threads.
void RunLargestFirst(const std::vector<double>& costs, bool parallel,
                     const std::function<void(size_t)>& run);

}  // namespace calib
