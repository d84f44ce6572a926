// A file's SHA-256 computed in a thread of its own while the caller goes on
// (calib fit hashes its input while it fits: docs/choices.md, "The input's
// hash beside the fit").
#pragma once

#include <exception>
#include <filesystem>
#include <string>
#include <thread>

namespace calib::io {

class BackgroundSha256 {
 public:
  // Starts hashing `path` (Sha256OfFile). A guarded read forks its children
  // only once every background hash has ended (a thread running at a fork
  // can hold a lock the child then waits on), so one may run past a read.
  explicit BackgroundSha256(std::filesystem::path path);
  // Waits for the hash; a failure nobody asked for is dropped.
  ~BackgroundSha256();
  BackgroundSha256(const BackgroundSha256&) = delete;
  BackgroundSha256& operator=(const BackgroundSha256&) = delete;

  // The lower-case hex digest, once the hash has ended; rethrows its Error
  // (the file could not be opened or read). Call at most once.
  std::string Get();

 private:
  std::string digest_;
  std::exception_ptr failure_;
  std::thread thread_;
};

}  // namespace calib::io
