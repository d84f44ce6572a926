// Runs work that may crash or hang inside a library calib cannot fix (libhdf5
// 1.10 trusts every byte of a file) in a forked child first, so that a
// corrupt file costs the child, never the calib process.
#pragma once

#include <functional>
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace calib::io::detail {

// Called by the work whenever it has made progress (read a chunk, an
// attribute); the stall clock restarts at each call.
using Heartbeat = std::function<void()>;

struct GuardedChildOptions {
  // The child is killed when it reports no progress for this long. Reading
  // one chunk of 65,536 rows takes milliseconds; 20 s leaves room for a slow
  // network file system.
  double stall_seconds = 20;
  // What the child does to the file, for the messages: "reading".
  std::string activity = "reading";
  // Work for the parent while the child runs (hashing the file the child
  // reads), or empty. It runs in a thread started after the fork, so no
  // thread of it exists at the fork (a thread running then can hold a lock
  // the child waits on forever), and is joined before RunInGuardedChild
  // returns or throws. The child's failure is reported first; then an
  // exception of this work is rethrown.
  std::function<void()> beside_child;
  // The heap faulted in at the child's start for libhdf5's chunk buffers
  // (ChildMain); 0 for a child that reads no dataset (attributes only),
  // where populating it would be most of the child's time.
  size_t heap_bytes = size_t{16} << 20;
};

// The memory file (memfd) the child's work wrote its result to; closed with
// this object. The reader may free its pages as it goes.
class ChildResult {
 public:
  explicit ChildResult(int fd) : fd_(fd) {}
  ChildResult(ChildResult&& other) noexcept;
  ChildResult(const ChildResult&) = delete;
  ChildResult& operator=(const ChildResult&) = delete;
  ChildResult& operator=(ChildResult&&) = delete;
  ~ChildResult();
  int fd() const { return fd_; }

 private:
  int fd_;
};

// A memory file for RunInGuardedChild's work to write to, or for the same
// work run without a child. Throws Error(kOther) naming `name` on failure.
ChildResult MakeResultFile(const std::string& name);

// Runs `work` in a forked child and waits for it. Returns the memory file
// `work` wrote to there (`result_fd`) when the child finished without an
// exception. A calib::Error the child threw is thrown
// again here with the same code and message; a child that dies by a signal,
// exits without reporting (a sanitizer report) or stalls while using the CPU
// gives an Error with ErrorCode::kInvalidData "<name>: libhdf5 crashed/hung
// while ...; the file is corrupt". A child that stalls without using the CPU
// (under a quarter of the stall time) was waiting, which says nothing about
// the file: ErrorCode::kOther, "... was waiting, not computing ...". Failures
// of fork or pipe give ErrorCode::kOther.
using GuardedWork = std::function<void(const Heartbeat&, int result_fd)>;
ChildResult RunInGuardedChild(const std::string& name, const GuardedChildOptions& options,
                              const GuardedWork& work);

// The same for several works at once, each in a child of its own (forked
// one after the other, all before the parent's thread beside them starts),
// each with its own memory file and stall clock. The verdict is that of the
// first work, in their order, that failed or stalled: when a work fails,
// the works after it are stopped (an earlier failure is what a sequential
// read would have reported), and a stall stops them all.
std::vector<ChildResult> RunInGuardedChildren(const std::string& name,
                                              const GuardedChildOptions& options,
                                              const std::vector<GuardedWork>& works);

}  // namespace calib::io::detail
