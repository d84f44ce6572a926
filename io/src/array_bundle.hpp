// How a guarded child (guarded_child.hpp) hands named arrays back to the
// calib process: a memory file of records, each a name, an element type, a
// shape and the values (or a list of strings). The raw-prediction readers
// use it; the detections reader has its own column wire (detections_wire.hpp)
// tuned for its fixed datasets. Nothing in a bundle is trusted: the reader
// checks every record against the file's size, and the calib process checks
// every value afterwards.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace calib::io::detail {

// kF64Columns: a [rows, cols] array of doubles stored column by column (as
// Eigen's column-major arrays hold it), so that the reader copies it once.
enum class BundleType : std::uint64_t { kI64 = 1, kI32 = 2, kF64 = 3, kF32 = 4, kStrings = 5, kF64Columns = 6 };

class BundleWriter {
 public:
  explicit BundleWriter(int fd) : fd_(fd) {}
  // Starts an array of rows x cols elements of `type`; Values fills it.
  void Begin(const std::string& name, BundleType type, std::uint64_t rows, std::uint64_t cols);
  // Elements [first, first + count) of the current array, in its order
  // (row-major; column by column for kF64Columns).
  void Values(std::uint64_t first, const void* data, std::uint64_t count);
  void Strings(const std::string& name, const std::vector<std::string>& values);

 private:
  void Put(const void* data, std::uint64_t size, std::uint64_t offset);
  void Count(std::uint64_t n);
  int fd_;
  std::uint64_t at_ = 0;
  std::uint64_t values_at_ = 0, element_ = 0;
};

struct BundleRecord {
  BundleType type = BundleType::kI64;
  std::uint64_t rows = 0, cols = 0;
  std::uint64_t offset = 0;             // of the values in the memory file
  int fd = -1;                          // the memory file that holds them
  std::vector<std::string> strings;     // kStrings
};

class BundleReader {
 public:
  // Indexes every record of `fd`; bytes that are not a bundle give an Error
  // with ErrorCode::kOther naming `name`.
  BundleReader(int fd, std::string name);
  // The records of several memory files (the parts of one read, each from a
  // child of its own); a key in two of them is malformed.
  BundleReader(const std::vector<int>& fds, std::string name);
  bool Has(const std::string& key) const { return records_.count(key) != 0; }
  const BundleRecord& At(const std::string& key) const;
  // Copies a record's values into `out` (rows * cols elements of its type),
  // large records in blocks on every core.
  void Copy(const std::string& key, void* out) const;

 private:
  void Index(int fd);
  std::string name_;
  std::map<std::string, BundleRecord> records_;
};

std::uint64_t ElementSize(BundleType type);

}  // namespace calib::io::detail
