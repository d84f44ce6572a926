// How the guarded child (io/src/guarded_child.hpp) hands what it read to the
// calib process: a memory file (memfd) of raw arrays in the types the file
// stores them (float32 stays float32), no HDF5. The child writes each
// dataset's chunks straight into it; the calib process converts each column
// into Detections and frees the memory file's pages behind it, so the data
// exist about once in memory, not twice or three times.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "calib/detections.hpp"

namespace calib::io::detail {

// Element types on the wire.
enum class WireType : std::uint64_t { kU8 = 1, kI32 = 2, kI64 = 3, kF32 = 4, kF64 = 5 };

// The datasets of /detections, in the order of DESIGN section 3.
enum class WireColumn : std::uint64_t {
  kSample, kLabel, kLogit, kMatched, kCenterDist, kEgoDist, kDensity, kZDens,
  kMean, kVar, kGt, kScoreCalibrated, kVarCalibrated,
  kEnd,  // marks the end of the columns
};

// Writes the encoding to `fd` (a memory file) with pwrite: attributes first,
// then columns, each a small record followed by its values at a page
// boundary (so that the reader can free whole pages). Box columns are
// column-major, as BoxArray stores them. Throws Error(kOther) when a write
// fails.
class WireWriter {
 public:
  explicit WireWriter(int fd) : fd_(fd) {}
  void Attributes(const Detections& d);
  // Starts a column of rows x cols values of `type`; Values fills it.
  void BeginColumn(WireColumn column, WireType type, std::uint64_t rows, std::uint64_t cols);
  // Values [first, first + count) of the current column in its element
  // order (column-major for boxes).
  void Values(std::uint64_t first, const void* data, std::uint64_t count);
  void End();

 private:
  void Put(const void* data, size_t size, std::uint64_t offset);
  void Count(std::uint64_t n);
  void Text(const std::string& s);
  int fd_;
  std::uint64_t at_ = 0;          // end of what is written
  std::uint64_t column_at_ = 0;   // offset of the current column's values
  std::uint64_t element_ = 0;     // its element size
};

// Reads the encoding from `fd`, freeing the memory file's pages as it goes.
// Bytes that are not such an encoding (a truncated report) give an Error with
// ErrorCode::kOther naming `name`.
// With `float32_boxes`, float32 mean, var and gt go to Detections::f32.
// Reads the wires of one read's parts (the first holds the required
// columns; the others hold box columns and the same attributes).
Detections ReadWire(const std::vector<int>& fds, const std::string& name, bool float32_boxes);

}  // namespace calib::io::detail
