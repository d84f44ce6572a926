// The guarded child's stall verdict (io/src/guarded_child.cpp, an internal
// header of calib_io): a child that loops is a file libhdf5 cannot read
// (exit 3); a child that waits says nothing about the file (exit 1).
#include <unistd.h>

#include <catch2/catch.hpp>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <string>
#include <vector>

#include "../io/src/guarded_child.hpp"
#include "calib/error.hpp"
#include "support.hpp"

namespace calib {
namespace {

Error StallOf(void (*work)()) {
  io::detail::GuardedChildOptions options;
  options.stall_seconds = 2;
  try {
    io::detail::RunInGuardedChild("stall.h5", options,
                                  [work](const io::detail::Heartbeat&, int) { work(); });
  } catch (const Error& e) {
    return e;
  }
  FAIL("the stalled child was not reported");
  return Error(ErrorCode::kOther, "");
}

TEST_CASE("a guarded child that stalls in a loop is a corrupt file, one that waits is not",
          "[io][guard]") {
  const auto start = std::chrono::steady_clock::now();
  const Error looped = StallOf([] {
    volatile unsigned long spin = 0;
    for (;;) spin = spin + 1;
  });
  INFO(looped.what());
  CHECK(looped.code() == ErrorCode::kInvalidData);
  const std::string loop_message = looped.what();
  CHECK(loop_message.rfind("stall.h5: libhdf5 hung while reading the file (no progress for 2 s, in the last ",
                           0) == 0);
  CHECK(loop_message.find(" s of it it used ") != std::string::npos);
  CHECK(loop_message.find(" s of CPU and was runnable for ") != std::string::npos);
  CHECK(loop_message.find(" s; the process was stopped); the file is corrupt") != std::string::npos);

  const Error waited = StallOf([] { sleep(60); });
  INFO(waited.what());
  CHECK(waited.code() == ErrorCode::kOther);
  const std::string wait_message = waited.what();
  CHECK(wait_message.rfind("stall.h5: the guarded reader made no progress while reading the file "
                           "for 2 s and in the last ",
                           0) == 0);
  CHECK(wait_message.find(" s of CPU and was runnable for 0.0 s: it was waiting, not computing") !=
        std::string::npos);
  CHECK(wait_message.find("raise CALIB_HDF5_STALL_SECONDS") != std::string::npos);
  // Each child is stopped at its stall limit, not at the end of its work.
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  CHECK(seconds < 20.0);
}

TEST_CASE("a looping child starved of CPU is still a corrupt file, a waiting one still a wait",
          "[io][guard]") {
  const test::CompetingLoops load;
  const Error looped = StallOf([] {
    volatile unsigned long spin = 0;
    for (;;) spin = spin + 1;
  });
  INFO(looped.what());
  CHECK(looped.code() == ErrorCode::kInvalidData);
  const Error waited = StallOf([] { sleep(60); });
  INFO(waited.what());
  CHECK(waited.code() == ErrorCode::kOther);
}

}  // namespace
}  // namespace calib

namespace calib {
namespace {

// The parent's work beside the child (GuardedChildOptions::beside_child)
// runs while the child works, in a thread that starts after the fork: the
// child sees no trace of it, and its failure comes after the child's own.
TEST_CASE("the parent's work beside a guarded child runs during the child's and is joined",
          "[io][guard]") {
  io::detail::GuardedChildOptions options;
  options.stall_seconds = 10;
  std::atomic<bool> beside_done{false};
  std::atomic<bool> beside_saw_child_running{false};
  // The child waits (with heartbeats) until the parent's work has started:
  // a pipe carries the go-ahead, since memory is not shared after the fork.
  int go[2];
  REQUIRE(pipe(go) == 0);
  options.beside_child = [&] {
    // The child cannot finish before this write: it ran while this did.
    const char byte = 'g';
    beside_saw_child_running = write(go[1], &byte, 1) == 1;
    beside_done = true;
  };
  io::detail::ChildResult result = io::detail::RunInGuardedChild(
      "beside.h5", options, [&](const io::detail::Heartbeat& heartbeat, int result_fd) {
        char byte = 0;
        // Blocks until the parent's thread writes: the child runs while it does.
        while (read(go[0], &byte, 1) != 1) heartbeat();
        const char out = byte;
        if (write(result_fd, &out, 1) != 1) throw Error(ErrorCode::kOther, "write");
      });
  close(go[0]);
  close(go[1]);
  CHECK(beside_done);  // joined before RunInGuardedChild returned
  CHECK(beside_saw_child_running);
  char got = 0;
  REQUIRE(pread(result.fd(), &got, 1, 0) == 1);
  CHECK(got == 'g');

  SECTION("a failure of the work beside is thrown after a child that succeeded") {
    io::detail::GuardedChildOptions failing;
    failing.beside_child = [] { throw Error(ErrorCode::kOther, "beside failed"); };
    try {
      io::detail::RunInGuardedChild("beside.h5", failing, [](const io::detail::Heartbeat&, int) {});
      FAIL("the failure beside was not thrown");
    } catch (const Error& e) {
      CHECK(std::string(e.what()) == "beside failed");
    }
  }
  SECTION("a child's failure comes first") {
    io::detail::GuardedChildOptions failing;
    failing.beside_child = [] { throw Error(ErrorCode::kOther, "beside failed"); };
    try {
      io::detail::RunInGuardedChild("beside.h5", failing, [](const io::detail::Heartbeat&, int) {
        throw Error(ErrorCode::kInvalidData, "child failed");
      });
      FAIL("nothing was thrown");
    } catch (const Error& e) {
      CHECK(e.code() == ErrorCode::kInvalidData);
      CHECK(std::string(e.what()) == "child failed");
    }
  }
}

}  // namespace
}  // namespace calib

namespace calib {
namespace {

// Several children at once: the verdict is the first failing work's in the
// works' order; a failure stops the works after it without waiting for them.
TEST_CASE("guarded children report the first failure in their order", "[io][guard]") {
  io::detail::GuardedChildOptions options;
  options.stall_seconds = 30;
  const io::detail::GuardedWork ok = [](const io::detail::Heartbeat&, int fd) {
    if (write(fd, "a", 1) != 1) throw Error(ErrorCode::kOther, "write");
  };
  const io::detail::GuardedWork fails = [](const io::detail::Heartbeat&, int) {
    throw Error(ErrorCode::kInvalidData, "first part failed");
  };
  const io::detail::GuardedWork crashes = [](const io::detail::Heartbeat&, int) { abort(); };
  const io::detail::GuardedWork waits = [](const io::detail::Heartbeat&, int) { sleep(60); };
  const auto verdict = [&](const std::vector<io::detail::GuardedWork>& works) -> std::string {
    try {
      const auto results = io::detail::RunInGuardedChildren("parts.h5", options, works);
      CHECK(results.size() == works.size());
      return "ok";
    } catch (const Error& e) {
      return std::string(e.what());
    }
  };
  CHECK(verdict({ok, ok}) == "ok");
  const auto start = std::chrono::steady_clock::now();
  // The waiting second child is stopped at once, not at its stall limit.
  CHECK(verdict({fails, waits}) == "first part failed");
  CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < 10.0);
  CHECK(verdict({ok, crashes}).find("parts.h5: libhdf5 crashed (signal 6") == 0);
  // An earlier failure wins over a later crash, whichever ends first.
  CHECK(verdict({fails, crashes}) == "first part failed");
  CHECK(verdict({crashes, fails}).find("crashed") != std::string::npos);
}

}  // namespace
}  // namespace calib
