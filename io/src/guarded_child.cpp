#include "guarded_child.hpp"

#include "background_hashes.hpp"

#include <fcntl.h>
#include <malloc.h>
#include <poll.h>
#include <signal.h>
#include <sys/mman.h>  // memfd_create
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <optional>
#include <new>
#include <sstream>
#include <string>
#include <system_error>
#include <thread>
#include <utility>
#include <vector>

#include "calib/error.hpp"

namespace calib::io::detail {
namespace {

// The child's report on the pipe: any number of kProgress bytes, then one
// kDone byte, or one kFailed byte followed by the ErrorCode byte and the
// message. Anything else (nothing, a truncated report) means the child died.
// The result itself goes to a memory file (memfd) rather than the pipe: a
// pipe moves 64 KiB per context switch, which on a busy machine made 24 MB
// take seconds.
constexpr char kProgress = 'p';
constexpr char kDone = 'o';
constexpr char kFailed = 'x';

void WriteAll(int fd, const char* data, size_t size) {
  while (size > 0) {
    const ssize_t n = write(fd, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // the parent is gone; nobody to tell
    data += n;
    size -= static_cast<size_t>(n);
  }
}

void ReportFailure(int fd, ErrorCode code, const std::string& message) {
  std::string report;
  report += kFailed;
  report += static_cast<char>(static_cast<int>(code));
  report += message;
  WriteAll(fd, report.data(), report.size());
}

// The child's whole life. Never returns: _exit skips atexit handlers and
// the destructors of the parent's objects, and flushes none of its buffers.
[[noreturn]] void ChildMain(int fd, int result_fd, size_t heap_bytes, const GuardedWork& work) {
  signal(SIGPIPE, SIG_IGN);
  // libhdf5 allocates and frees a buffer of about a chunk per chunk read;
  // glibc would map each afresh and hand it back, and every first touch of a
  // page is a fault (about 10 us on a virtual machine, the fixed cost of a
  // read). Keeping freed memory in the heap lets the next chunk reuse it.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // The heap a read of 65,536-row chunks needs (the compressed chunk, the
  // inflated one, the conversion buffer), faulted in by one call rather than
  // page by page, and kept: freed, it stays in the heap for libhdf5. Its
  // 2 MiB-aligned interior is advised for transparent huge pages first: on
  // the development VM populating a 4 KiB page costs about 5.6 us and a
  // 2 MiB page about 1.7 us a 4 KiB page's worth, and this populate was on
  // the critical path of every read (docs/choices.md, "Fixed cost of a
  // process"). Advice only: where the kernel has no huge page to give, it
  // populates small pages as before.
  if (void* heap = heap_bytes > 0 ? malloc(heap_bytes) : nullptr) {
#ifdef MADV_POPULATE_WRITE
    constexpr std::uintptr_t kPage = 4096, kHuge = 2 << 20;
    const auto at = reinterpret_cast<std::uintptr_t>(heap);
    const std::uintptr_t huge_begin = (at + kHuge - 1) / kHuge * kHuge;
    const std::uintptr_t huge_end = (at + heap_bytes) / kHuge * kHuge;
    if (huge_end > huge_begin)
      madvise(reinterpret_cast<void*>(huge_begin), huge_end - huge_begin, MADV_HUGEPAGE);
    const auto begin = (at + kPage - 1) / kPage * kPage;
    const auto end = (at + heap_bytes) / kPage * kPage;
    madvise(reinterpret_cast<void*>(begin), end - begin, MADV_POPULATE_WRITE);
#endif
    free(heap);
  }
  // The default action for faults: a host program's handler (a test
  // framework's, a crash reporter's) must not run, print or flush in here.
  for (int sig : {SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT, SIGTRAP, SIGSYS}) signal(sig, SIG_DFL);
  try {
    work([fd] { WriteAll(fd, &kProgress, 1); }, result_fd);
    WriteAll(fd, &kDone, 1);
  } catch (const Error& e) {
    ReportFailure(fd, e.code(), e.what());
  } catch (const std::bad_alloc&) {
    ReportFailure(fd, ErrorCode::kOther, "not enough memory to read the file");
  } catch (const std::exception& e) {
    ReportFailure(fd, ErrorCode::kOther, e.what());
  } catch (...) {
    ReportFailure(fd, ErrorCode::kOther, "unknown failure while reading");
  }
  close(fd);
  close(result_fd);
  _exit(0);
}

std::string Describe(int status) {
  std::ostringstream out;
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* name = sigabbrev_np(sig);
    out << "crashed (signal " << sig;
    if (name) out << ", SIG" << name;
    out << ")";
  } else if (WIFEXITED(status)) {
    out << "failed (the reading process ended with status " << WEXITSTATUS(status)
        << " and no report; a sanitizer report above says where)";
  } else {
    out << "failed (the reading process ended abnormally)";
  }
  return out.str();
}

int WaitFor(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return 0;
  }
  return status;
}

}  // namespace

ChildResult::ChildResult(ChildResult&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}

ChildResult::~ChildResult() {
  if (fd_ >= 0) close(fd_);
}

ChildResult MakeResultFile(const std::string& name) {
  const int fd = memfd_create("calib-guarded-result", MFD_CLOEXEC);
  if (fd < 0) {
    throw Error(ErrorCode::kOther, name + ": cannot create a memory file for the guarded reader (" +
                                       std::strerror(errno) + ")");
  }
  return ChildResult(fd);
}

// The text of /proc/PID/NAME (its first kilobyte), or empty when /proc cannot
// tell.
std::string ProcText(pid_t pid, const char* name) {
  const std::string path = "/proc/" + std::to_string(pid) + "/" + name;
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return {};
  char text[1024];
  const ssize_t n = read(fd, text, sizeof text - 1);
  close(fd);
  return n > 0 ? std::string(text, static_cast<size_t>(n)) : std::string();
}

// The CPU time (user + system) the process `pid` has used, in seconds, or a
// negative number when /proc cannot tell.
double CpuSecondsOf(pid_t pid) {
  const std::string text = ProcText(pid, "stat");
  // Fields after the command name, which is in parentheses and may hold
  // spaces: state is field 3, utime 14 and stime 15.
  const size_t paren = text.rfind(')');
  if (paren == std::string::npos) return -1.0;
  unsigned long long utime = 0, stime = 0;
  if (std::sscanf(text.c_str() + paren + 1, " %*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %llu %llu",
                  &utime, &stime) != 2)
    return -1.0;
  const long ticks = sysconf(_SC_CLK_TCK);
  return ticks > 0 ? static_cast<double>(utime + stime) / static_cast<double>(ticks) : -1.0;
}

// The time (seconds) the process `pid` has been runnable: on a CPU, or
// waiting in a run queue for one (/proc/PID/schedstat's first two fields),
// or a negative number when the kernel does not keep schedstat. A loop is
// runnable all the time however busy the machine, while a wait (a stalled
// file system, a lock) is not runnable at all; CPU time alone cannot tell a
// starved loop from a wait.
double RunnableSecondsOf(pid_t pid) {
  unsigned long long on_cpu_ns = 0, waiting_ns = 0;
  if (std::sscanf(ProcText(pid, "schedstat").c_str(), "%llu %llu", &on_cpu_ns, &waiting_ns) != 2)
    return -1.0;
  return static_cast<double>(on_cpu_ns + waiting_ns) * 1e-9;
}

namespace {

// What a child did since its last progress: CPU used and time runnable,
// each negative when /proc cannot tell.
struct Activity {
  double cpu = -1.0;
  double runnable = -1.0;

  static Activity Of(pid_t pid) { return {CpuSecondsOf(pid), RunnableSecondsOf(pid)}; }
  Activity Since(const Activity& before) const {
    return {cpu >= 0.0 && before.cpu >= 0.0 ? cpu - before.cpu : -1.0,
            runnable >= 0.0 && before.runnable >= 0.0 ? runnable - before.runnable : -1.0};
  }
};

// One forked child as the parent follows it.
struct Child {
  pid_t pid = -1;
  int pipe = -1;                 // read end of its report pipe; -1 once at its end
  std::chrono::steady_clock::time_point deadline;
  Activity at_progress;  // sampled at (about) its last progress
  std::chrono::steady_clock::time_point sampled;
  // Sampled once half its stall limit has passed without progress, so
  // that the verdict judges the stall's second half: a child queued behind
  // a busy machine's other work right after its fork (or its last
  // progress) is runnable for a while even when it then waits.
  std::optional<Activity> halfway;
  std::chrono::steady_clock::time_point halfway_at;
  std::string report;            // from the first byte that is not kProgress
  bool stalled = false;
  bool stopped = false;          // killed because an earlier child failed
  Activity in_stall;
  double in_stall_seconds = 0;  // the stretch in_stall covers
  int status = 0;

  // What the report and exit status say: done, or a failure.
  bool Done() const {
    return WIFEXITED(status) && WEXITSTATUS(status) == 0 && report.size() == 1 && report[0] == kDone;
  }
  bool Failed() const { return !report.empty() && report[0] != kDone; }
};

std::string Seconds(double s) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(1);
  out << s;
  return out.str();
}

// A stall is a wait when the child was runnable (computing, or queued for a
// CPU) for less than a quarter of the stretch judged (the stall's second
// half); without schedstat, when it used less than a quarter of it in CPU
// time (an idle machine's answer).
[[noreturn]] void ThrowStall(const std::string& name, const GuardedChildOptions& options,
                             const Activity& in_stall, double seconds) {
  const double busy = in_stall.runnable >= 0.0 ? in_stall.runnable : in_stall.cpu;
  std::string used;
  if (in_stall.cpu >= 0.0) used = Seconds(in_stall.cpu) + " s of CPU";
  if (in_stall.runnable >= 0.0)
    used += (used.empty() ? "" : " and ") + std::string("was runnable for ") +
            Seconds(in_stall.runnable) + " s";
  const std::string stretch = "in the last " + Seconds(seconds) + " s of it";
  std::ostringstream msg;
  if (busy >= 0.0 && busy < 0.25 * seconds) {
    // Not evidence against the file: exit 1, not 3.
    msg << name << ": the guarded reader made no progress while " << options.activity
        << " the file for " << options.stall_seconds << " s and " << stretch << " used " << used
        << ": it was waiting, not computing (a stalled file system, or "
           "a lock held when it was forked); the process was stopped. On a slow file system "
           "raise CALIB_HDF5_STALL_SECONDS";
    throw Error(ErrorCode::kOther, msg.str());
  }
  msg << name << ": libhdf5 hung while " << options.activity << " the file (no progress for "
      << options.stall_seconds << " s";
  if (!used.empty()) msg << ", " << stretch << " it used " << used;
  msg << "; the process was stopped); the file is corrupt";
  ThrowInvalidData(msg.str());
}

// The verdict on a child that neither stalled nor was stopped, when it did
// not finish: its own error, or how it died.
[[noreturn]] void ThrowFailure(const std::string& name, const GuardedChildOptions& options,
                               const Child& c) {
  const bool exited_cleanly = WIFEXITED(c.status) && WEXITSTATUS(c.status) == 0;
  if (exited_cleanly && c.report.size() >= 2 && c.report[0] == kFailed) {
    const int code = static_cast<unsigned char>(c.report[1]);
    const bool known = code >= static_cast<int>(ErrorCode::kOther) &&
                       code <= static_cast<int>(ErrorCode::kFitFailed);
    throw Error(known ? static_cast<ErrorCode>(code) : ErrorCode::kOther, c.report.substr(2));
  }
  ThrowInvalidData(name + ": libhdf5 " + Describe(c.status) + " while " + options.activity +
                   " the file; the file is corrupt");
}

}  // namespace

std::vector<ChildResult> RunInGuardedChildren(const std::string& name,
                                              const GuardedChildOptions& options,
                                              const std::vector<GuardedWork>& works) {
  using Clock = std::chrono::steady_clock;
  // Closes the memory files however this function ends, unless returned.
  std::vector<ChildResult> results;
  for (size_t i = 0; i < works.size(); ++i) results.push_back(MakeResultFile(name));
  std::vector<Child> children(works.size());
  // Kills and reaps every child still running however this function ends.
  struct Reaper {
    std::vector<Child>& children;
    ~Reaper() {
      for (Child& c : children) {
        if (c.pipe >= 0) close(c.pipe);
        if (c.pid > 0) {
          kill(c.pid, SIGKILL);
          WaitFor(c.pid);
        }
      }
    }
  } reaper{children};
  // Every child is forked before the parent's own thread starts (no thread
  // of it exists at a fork), and after any background hash has ended.
  WaitForBackgroundHashes();
  for (size_t i = 0; i < works.size(); ++i) {
    int fds[2];
    if (pipe2(fds, O_CLOEXEC) != 0) {
      throw Error(ErrorCode::kOther, name + ": cannot create a pipe for the guarded reader (" +
                                         std::strerror(errno) + ")");
    }
    const pid_t pid = fork();
    if (pid < 0) {
      const int err = errno;
      close(fds[0]);
      close(fds[1]);
      throw Error(ErrorCode::kOther,
                  name + ": cannot fork the guarded reader (" + std::strerror(err) + ")");
    }
    if (pid == 0) {
      close(fds[0]);
      // The read ends of the earlier children's pipes are the parent's
      // business (their write ends were closed before this fork).
      for (size_t j = 0; j < i; ++j) close(children[j].pipe);
      ChildMain(fds[1], results[i].fd(), options.heap_bytes, works[i]);
    }
    close(fds[1]);
    children[i].pid = pid;
    children[i].pipe = fds[0];
  }

  // The parent's own work beside the children, joined however this ends.
  std::exception_ptr beside_failure;
  std::thread beside;
  const auto run_beside = [&] {
    try {
      options.beside_child();
    } catch (...) {
      beside_failure = std::current_exception();
    }
  };
  bool beside_pending = static_cast<bool>(options.beside_child);
  if (beside_pending) {
    try {
      beside = std::thread(run_beside);
      beside_pending = false;
    } catch (const std::system_error&) {
      // No thread to be had: the work runs after the children, below.
    }
  }
  struct Joiner {
    std::thread& t;
    ~Joiner() {
      if (t.joinable()) t.join();
    }
  } joiner{beside};

  const auto stall = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(std::max(0.001, options.stall_seconds)));
  for (Child& c : children) {
    c.deadline = Clock::now() + stall;
    // The child's activity at (about) its last progress, sampled at most
    // every 100 ms: /proc costs microseconds a read and the child reports
    // every chunk; the stall's figures are then high by at most 0.1 s.
    c.at_progress = Activity::Of(c.pid);
    c.sampled = Clock::now();
  }
  std::vector<char> buffer(1 << 16);
  // Stops the children after `failed`: an earlier failure is reported
  // before theirs, whatever they would have found.
  const auto stop_after = [&](size_t failed) {
    for (size_t j = failed + 1; j < children.size(); ++j) {
      Child& later = children[j];
      if (later.pipe >= 0) {
        close(later.pipe);
        later.pipe = -1;
        later.stopped = true;
        kill(later.pid, SIGKILL);
      }
    }
  };
  bool stalled = false;
  while (!stalled) {
    std::vector<pollfd> polls;
    std::vector<size_t> which;
    auto next_deadline = Clock::time_point::max();
    for (size_t i = 0; i < children.size(); ++i) {
      if (children[i].pipe < 0) continue;
      polls.push_back({children[i].pipe, POLLIN, 0});
      which.push_back(i);
      next_deadline = std::min(next_deadline, children[i].deadline);
    }
    if (polls.empty()) break;  // every child is at its end
    // Half a stall without progress: the sample the verdict starts from.
    auto next_wake = next_deadline;
    for (size_t i : which) {
      Child& c = children[i];
      const auto half = c.deadline - stall / 2;
      if (c.halfway) continue;
      if (Clock::now() >= half) {
        c.halfway = Activity::Of(c.pid);
        c.halfway_at = Clock::now();
      } else {
        next_wake = std::min(next_wake, half);
      }
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(next_deadline - Clock::now());
    if (left.count() <= 0) {
      for (size_t i : which) {
        Child& c = children[i];
        const auto now = Clock::now();
        if (c.deadline > now) continue;
        // What the child did while it made no progress: a loop is
        // runnable, a wait (a stalled file system, a lock held when it was
        // forked) is not.
        c.stalled = true;
        const Activity at_end = Activity::Of(c.pid);
        c.in_stall = c.halfway ? at_end.Since(*c.halfway) : at_end.Since(c.at_progress);
        c.in_stall_seconds = c.halfway ? std::chrono::duration<double>(now - c.halfway_at).count()
                                       : options.stall_seconds;
      }
      stalled = true;
      break;
    }
    const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(next_wake - Clock::now());
    const int ready = poll(polls.data(), polls.size(),
                           static_cast<int>(std::clamp<std::int64_t>(wait.count() + 1, 0, 1 << 30)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) continue;  // the deadline check above decides
    for (size_t k = 0; k < polls.size(); ++k) {
      if (polls[k].revents == 0) continue;
      Child& c = children[which[k]];
      if (c.pipe < 0) continue;  // stopped meanwhile
      const ssize_t n = read(c.pipe, buffer.data(), buffer.size());
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        // End of file: the child is done or dead.
        close(c.pipe);
        c.pipe = -1;
        if (c.Failed() || c.report.empty()) stop_after(which[k]);
        continue;
      }
      const auto now = Clock::now();
      c.deadline = now + stall;
      c.halfway.reset();
      if (now - c.sampled >= std::chrono::milliseconds(100)) {
        c.at_progress = Activity::Of(c.pid);
        c.sampled = now;
      }
      ssize_t first = 0;
      if (c.report.empty()) {
        while (first < n && buffer[static_cast<size_t>(first)] == kProgress) ++first;
      }
      c.report.append(buffer.data() + first, static_cast<size_t>(n - first));
    }
  }
  // Reaps every child (those still running when one stalled are killed).
  for (Child& c : children) {
    if (c.pipe >= 0) {
      close(c.pipe);
      c.pipe = -1;
      if (!c.stalled) c.stopped = true;
      kill(c.pid, SIGKILL);
    } else if (c.stalled) {
      kill(c.pid, SIGKILL);
    }
    c.status = WaitFor(c.pid);
    c.pid = -1;
  }
  // The verdict of the first child, in the order of the works, that did
  // not finish; a child stopped because another failed or stalled has none.
  for (const Child& c : children) {
    if (c.stopped) continue;
    if (c.stalled) ThrowStall(name, options, c.in_stall, c.in_stall_seconds);
    if (!c.Done()) ThrowFailure(name, options, c);
  }
  if (beside.joinable()) beside.join();
  if (beside_pending) run_beside();
  if (beside_failure) std::rethrow_exception(beside_failure);
  return results;
}

ChildResult RunInGuardedChild(const std::string& name, const GuardedChildOptions& options,
                              const GuardedWork& work) {
  std::vector<ChildResult> results = RunInGuardedChildren(name, options, {work});
  return std::move(results.front());
}

}  // namespace calib::io::detail
