// Which code computes a SHA-256 (sha256.cpp), for the tests that compare them.
#pragma once

#include <string>
#include <string_view>

namespace calib::io::detail {

enum class Sha256Engine {
  kAuto,       // the SHA extensions where the CPU has them, else libcrypto
  kShaNi,      // calib's own, on the SHA extensions (CpuHasShaNi() only)
  kLibcrypto,  // OpenSSL's
};

// Lower-case hex digest of `bytes` by `engine`.
std::string Sha256HexWith(Sha256Engine engine, std::string_view bytes);

}  // namespace calib::io::detail
