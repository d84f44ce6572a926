#include "guarded_child.hpp"

#include <fcntl.h>
#include <malloc.h>
#include <poll.h>
#include <signal.h>
#include <sys/mman.h>  // memfd_create
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <new>
#include <sstream>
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
[[noreturn]] void ChildMain(int fd, int result_fd,
                            const std::function<void(const Heartbeat&, int)>& work) {
  signal(SIGPIPE, SIG_IGN);
  // libhdf5 allocates and frees a buffer of about a chunk per chunk read;
  // glibc would map each afresh and hand it back, and every first touch of a
  // page is a fault (about 10 us on a virtual machine, the fixed cost of a
  // read). Keeping freed memory in the heap lets the next chunk reuse it.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  // The heap a read of 65,536-row chunks needs (the compressed chunk, the
  // inflated one, the conversion buffer), faulted in by one call rather than
  // page by page, and kept: freed, it stays in the heap for libhdf5.
  constexpr size_t kHeap = 16 << 20;
  if (void* heap = malloc(kHeap)) {
#ifdef MADV_POPULATE_WRITE
    constexpr std::uintptr_t kPage = 4096;
    const auto begin = (reinterpret_cast<std::uintptr_t>(heap) + kPage - 1) / kPage * kPage;
    const auto end = (reinterpret_cast<std::uintptr_t>(heap) + kHeap) / kPage * kPage;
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

ChildResult RunInGuardedChild(const std::string& name, const GuardedChildOptions& options,
                              const std::function<void(const Heartbeat&, int)>& work) {
  // Closes the memory file however this function ends, unless returned.
  ChildResult result = MakeResultFile(name);
  const int result_fd = result.fd();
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
    ChildMain(fds[1], result_fd, work);
  }
  close(fds[1]);
  const int fd = fds[0];

  using Clock = std::chrono::steady_clock;
  const auto stall = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(std::max(0.001, options.stall_seconds)));
  auto deadline = Clock::now() + stall;
  std::string report;  // from the first byte that is not kProgress
  bool stalled = false;
  std::vector<char> buffer(1 << 16);
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) {
      stalled = true;
      break;
    }
    pollfd p{fd, POLLIN, 0};
    const int ready = poll(&p, 1, static_cast<int>(std::min<std::int64_t>(left.count() + 1, 1 << 30)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready == 0) continue;  // the deadline check above decides
    const ssize_t n = read(fd, buffer.data(), buffer.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // end of file: the child is done or dead
    deadline = Clock::now() + stall;
    ssize_t first = 0;
    if (report.empty()) {
      while (first < n && buffer[static_cast<size_t>(first)] == kProgress) ++first;
    }
    report.append(buffer.data() + first, static_cast<size_t>(n - first));
  }
  close(fd);
  if (stalled) kill(pid, SIGKILL);
  const int status = WaitFor(pid);

  if (stalled) {
    std::ostringstream msg;
    msg << name << ": libhdf5 hung while " << options.activity << " the file (no progress for "
        << options.stall_seconds << " s; the process was stopped); the file is corrupt";
    ThrowInvalidData(msg.str());
  }
  const bool exited_cleanly = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  if (exited_cleanly && report.size() == 1 && report[0] == kDone) return result;
  if (exited_cleanly && report.size() >= 2 && report[0] == kFailed) {
    const int code = static_cast<unsigned char>(report[1]);
    const bool known = code >= static_cast<int>(ErrorCode::kOther) &&
                       code <= static_cast<int>(ErrorCode::kFitFailed);
    throw Error(known ? static_cast<ErrorCode>(code) : ErrorCode::kOther, report.substr(2));
  }
  ThrowInvalidData(name + ": libhdf5 " + Describe(status) + " while " + options.activity +
                   " the file; the file is corrupt");
}

}  // namespace calib::io::detail
