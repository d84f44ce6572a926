// Runs an HDF5 filter function (H5Z_func_t) on a copy of some bytes, as
// libhdf5 runs it on a chunk, for the filter tests (test_deflate_filter,
// test_shuffle_filter).
#pragma once

#include <hdf5.h>

#include <cstring>
#include <vector>

namespace calib::test {

struct Filtered {
  std::size_t length = 0;            // the filter's return: 0 is failure
  std::size_t buf_size = 0;          // the buffer's size it reported
  std::vector<unsigned char> bytes;  // the first `length` bytes of its buffer
};

// The filter with one parameter (`cd_value`) on a buffer from
// H5allocate_memory holding `input`.
inline Filtered RunFilter(H5Z_func_t filter, unsigned flags, unsigned cd_value,
                          const std::vector<unsigned char>& input) {
  std::size_t buf_size = input.empty() ? 1 : input.size();
  void* buf = H5allocate_memory(buf_size, false);
  if (!input.empty()) std::memcpy(buf, input.data(), input.size());
  const unsigned cd[1] = {cd_value};
  Filtered out;
  out.length = filter(flags, 1, cd, input.size(), &buf_size, &buf);
  out.buf_size = buf_size;
  if (out.length > 0) {
    const auto* p = static_cast<const unsigned char*>(buf);
    out.bytes.assign(p, p + out.length);
  }
  H5free_memory(buf);
  return out;
}

}  // namespace calib::test
