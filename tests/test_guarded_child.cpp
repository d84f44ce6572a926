// The guarded child's stall verdict (io/src/guarded_child.cpp, an internal
// header of calib_io): a child that loops is a file libhdf5 cannot read
// (exit 3); a child that waits says nothing about the file (exit 1).
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <string>

#include "../io/src/guarded_child.hpp"
#include "calib/error.hpp"

namespace calib {
namespace {

Error StallOf(void (*work)()) {
  io::detail::GuardedChildOptions options;
  options.stall_seconds = 1;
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
  CHECK(loop_message.rfind("stall.h5: libhdf5 hung while reading the file (no progress for 1 s, ", 0) == 0);
  CHECK(loop_message.find(" s of CPU in that time; the process was stopped); the file is corrupt") !=
        std::string::npos);

  const Error waited = StallOf([] { sleep(60); });
  INFO(waited.what());
  CHECK(waited.code() == ErrorCode::kOther);
  const std::string wait_message = waited.what();
  CHECK(wait_message.rfind("stall.h5: the guarded reader made no progress while reading the file "
                           "for 1 s and used ",
                           0) == 0);
  CHECK(wait_message.find(" s of CPU in that time: it was waiting, not computing") !=
        std::string::npos);
  CHECK(wait_message.find("raise CALIB_HDF5_STALL_SECONDS") != std::string::npos);
  // Each child is stopped at its stall limit, not at the end of its work.
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  CHECK(seconds < 20.0);
}

}  // namespace
}  // namespace calib
