#include "calib/io/background_sha256.hpp"

#include <condition_variable>
#include <mutex>
#include <utility>

#include "background_hashes.hpp"
#include "calib/io/sha256.hpp"

namespace calib::io {
namespace {

std::mutex running_mutex;
std::condition_variable running_ended;
int running = 0;

}  // namespace

void detail::WaitForBackgroundHashes() {
  std::unique_lock<std::mutex> lock(running_mutex);
  running_ended.wait(lock, [] { return running == 0; });
}

BackgroundSha256::BackgroundSha256(std::filesystem::path path) {
  {
    const std::lock_guard<std::mutex> lock(running_mutex);
    ++running;
  }
  const auto body = [this, path = std::move(path)] {
    try {
      digest_ = Sha256OfFile(path);
    } catch (...) {
      failure_ = std::current_exception();
    }
    const std::lock_guard<std::mutex> lock(running_mutex);
    --running;
    running_ended.notify_all();
  };
  try {
    thread_ = std::thread(body);
  } catch (const std::system_error&) {
    // No thread to be had: hash here and now.
    body();
  }
}

BackgroundSha256::~BackgroundSha256() {
  if (thread_.joinable()) thread_.join();
}

std::string BackgroundSha256::Get() {
  if (thread_.joinable()) thread_.join();
  if (failure_) std::rethrow_exception(std::exchange(failure_, nullptr));
  return std::move(digest_);
}

}  // namespace calib::io
