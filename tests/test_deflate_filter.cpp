// calib's deflate filter (io/src/deflate_filter.cpp, an internal header of
// calib_io) against libhdf5's own (H5Z_DEFLATE, exported by libhdf5 1.10):
// the same bytes out, or the same failure, in both directions.
#include <hdf5.h>

#include <catch2/catch.hpp>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include <zlib.h>

#include "../io/src/deflate_filter.hpp"
#include "hdf5_filter_run.hpp"

extern "C" {
extern const H5Z_class2_t H5Z_DEFLATE[1];
}

namespace {

using calib::test::Filtered;

Filtered Run(H5Z_func_t filter, unsigned flags, unsigned level, const std::vector<unsigned char>& input) {
  Filtered out = calib::test::RunFilter(filter, flags, level, input);
  // libhdf5's own deflate reports the input's size as the buffer's (smaller
  // than an incompressible output); calib's the size allocated.
  if (out.length > 0 && filter != H5Z_DEFLATE->filter) REQUIRE(out.buf_size >= out.length);
  return out;
}

void SameAsLibhdf5(unsigned flags, unsigned level, const std::vector<unsigned char>& input) {
  const Filtered theirs = Run(H5Z_DEFLATE->filter, flags, level, input);
  const Filtered ours = Run(&calib::io::detail::DeflateFilter, flags, level, input);
  CHECK(ours.length == theirs.length);
  CHECK(ours.bytes == theirs.bytes);
}

std::vector<unsigned char> Compress(const std::vector<unsigned char>& raw, int level) {
  uLongf n = compressBound(static_cast<uLong>(raw.size()));
  std::vector<unsigned char> out(n);
  REQUIRE(compress2(out.data(), &n, raw.data(), static_cast<uLong>(raw.size()), level) == Z_OK);
  out.resize(n);
  return out;
}

// Chunk-like contents: float32 values with a shuffle's byte planes, zeros
// (a ratio above 1,000, so that the output outgrows every first guess), and
// random bytes (incompressible).
std::vector<std::vector<unsigned char>> Contents() {
  std::mt19937 rng(7);
  std::vector<std::vector<unsigned char>> all;
  std::vector<float> values(65536);
  std::normal_distribution<float> normal(0.0f, 3.0f);
  for (float& v : values) v = normal(rng);
  std::vector<unsigned char> floats(values.size() * 4);
  for (std::size_t i = 0; i < values.size(); ++i) {
    unsigned char b[4];
    std::memcpy(b, &values[i], 4);
    for (int k = 0; k < 4; ++k) floats[k * values.size() + i] = b[k];  // shuffled
  }
  all.push_back(floats);
  all.emplace_back(std::size_t{1} << 20, 0);
  std::vector<unsigned char> noise(100003);
  for (auto& c : noise) c = static_cast<unsigned char>(rng());
  all.push_back(noise);
  all.push_back({42});
  return all;
}

}  // namespace

TEST_CASE("the deflate filter inflates and deflates as libhdf5's own", "[io][deflate]") {
  for (const auto& raw : Contents()) {
    for (const unsigned level : {1u, 4u, 9u}) {
      SameAsLibhdf5(0, level, raw);                            // deflate
      SameAsLibhdf5(H5Z_FLAG_REVERSE, level, Compress(raw, static_cast<int>(level)));
    }
    const std::vector<unsigned char> stream = Compress(raw, 6);
    // Bytes after the end of the stream are ignored by both.
    std::vector<unsigned char> trailing = stream;
    trailing.insert(trailing.end(), {1, 2, 3, 4, 5, 6, 7});
    SameAsLibhdf5(H5Z_FLAG_REVERSE, 6, trailing);
    // Failures: a truncated stream, a wrong checksum, a wrong header, no
    // bytes at all, an invalid level.
    std::vector<unsigned char> truncated(stream.begin(), stream.begin() + stream.size() / 2);
    REQUIRE(stream.size() > 6);  // a zlib header, some data, a 4-byte checksum
    std::vector<unsigned char> bad_sum = stream;
    bad_sum[stream.size() - 1] ^= 0x5a;
    std::vector<unsigned char> bad_header = stream;
    bad_header[0] = 0x00;
    for (const auto& corrupt : {truncated, bad_sum, bad_header, std::vector<unsigned char>{}}) {
      const Filtered ours = Run(&calib::io::detail::DeflateFilter, H5Z_FLAG_REVERSE, 6, corrupt);
      CHECK(ours.length == 0);
      CHECK(Run(H5Z_DEFLATE->filter, H5Z_FLAG_REVERSE, 6, corrupt).length == 0);
    }
    CHECK(Run(&calib::io::detail::DeflateFilter, 0, 10, raw).length == 0);
  }
}

TEST_CASE("the deflate filter replaces libhdf5's in this build", "[io][deflate]") {
  // CMake finds libhdf5's H5Z_register on Debian 12 (CALIB_HAVE_H5Z_REGISTER).
  // Every read of a compressed file in the other tests goes through it.
  REQUIRE(calib::io::detail::UseLibdeflateForDeflate());
  CHECK(calib::io::detail::UseLibdeflateForDeflate());  // once per process
  CHECK(H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0);
}
