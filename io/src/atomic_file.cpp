#include "calib/io/atomic_file.hpp"

#include <unistd.h>

#include <atomic>
#include <fstream>
#include <system_error>

#include "calib/error.hpp"

namespace calib::io {

void WriteAtomically(const std::filesystem::path& path,
                     const std::function<void(const std::filesystem::path&)>& write) {
  static std::atomic<unsigned> counter{0};
  std::filesystem::path tmp = path;
  tmp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  try {
    write(tmp);
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) {
      throw Error(ErrorCode::kOther, path.string() + ": cannot move the finished output into "
                                         "place (" + ec.message() + ")");
    }
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw;
  }
}

void WriteTextAtomically(const std::filesystem::path& path, const std::string& text) {
  WriteAtomically(path, [&](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    out.flush();
    if (!out) {
      throw Error(ErrorCode::kOther,
                  path.string() + ": cannot write (is the folder writable and the disk not full?)");
    }
  });
}

}  // namespace calib::io
