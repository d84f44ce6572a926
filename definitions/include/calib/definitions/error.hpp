// Expected failures (bad files, bad flags, fits that cannot succeed) travel as
// calib::Error, an exception carrying a category that maps to the documented
// exit status of the command line: the one error type of every calib library
// (usage errors are raised by apps/ and by Options::IsValid checks only).
// Programmer errors are assertions, which never change a Release result.
// Header-only C++17, standard library only.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace calib {

// Exit statuses of DESIGN section 9; the numeric values are the exit codes.
enum class ErrorCode {
  kOther = 1,        // anything else (I/O failure, internal inconsistency)
  kUsage = 2,        // bad flag or argument
  kInvalidData = 3,  // input file breaks the schema or a validation rule
  kFitFailed = 4,    // a fit could not produce a result
};

class Error : public std::runtime_error {
 public:
  Error(ErrorCode code, const std::string& message)
      : std::runtime_error(message), code_(code) {}
  ErrorCode code() const { return code_; }
  int exit_status() const { return static_cast<int>(code_); }

 private:
  ErrorCode code_;
};

// A value quoted in a message: at most kQuotedCharacters bytes of it (cut
// at a UTF-8 character boundary), then how long it was, so that a 50 MB
// string never becomes a 50 MB message.
inline constexpr std::size_t kQuotedCharacters = 200;
inline std::string Quoted(const std::string& value) {
  if (value.size() <= kQuotedCharacters) return value;
  std::size_t cut = kQuotedCharacters;
  while (cut > 0 && (static_cast<unsigned char>(value[cut]) & 0xC0) == 0x80) --cut;
  return value.substr(0, cut) + "... (" + std::to_string(value.size()) + " bytes)";
}

[[noreturn]] inline void ThrowUsage(const std::string& message) {
  throw Error(ErrorCode::kUsage, message);
}
[[noreturn]] inline void ThrowInvalidData(const std::string& message) {
  throw Error(ErrorCode::kInvalidData, message);
}

}  // namespace calib
