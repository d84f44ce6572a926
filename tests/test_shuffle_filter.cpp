// calib's shuffle filter (io/src/shuffle_filter.cpp, an internal header of
// calib_io) against libhdf5's own (H5Z_SHUFFLE, exported by libhdf5 1.10):
// the same bytes out of the reverse pass for every element size and every
// length around its 16-element blocks, and libhdf5's forward pass undone.
#include <hdf5.h>

#include <catch2/catch.hpp>
#include <cstring>
#include <random>
#include <vector>

#include "../io/src/shuffle_filter.hpp"
#include "hdf5_filter_run.hpp"

extern "C" {
extern const H5Z_class2_t H5Z_SHUFFLE[1];
}

using calib::test::Filtered;
constexpr auto Run = &calib::test::RunFilter;

TEST_CASE("the shuffle filter's reverse pass equals libhdf5's, and undoes its forward pass", "[io][shuffle]") {
  std::mt19937 rng(17);
  for (const unsigned element : {1u, 2u, 3u, 4u, 8u, 16u}) {
    for (const std::size_t elements : {std::size_t{0}, std::size_t{1}, std::size_t{15}, std::size_t{16},
                                       std::size_t{17}, std::size_t{31}, std::size_t{32}, std::size_t{1000},
                                       std::size_t{65536}}) {
      for (const std::size_t extra : {std::size_t{0}, std::size_t{1}, std::size_t{element - 1}}) {
        std::vector<unsigned char> data(elements * element + extra);
        for (auto& c : data) c = static_cast<unsigned char>(rng());
        INFO(element << "-byte elements, " << elements << " of them and " << extra << " bytes more");
        const Filtered theirs = Run(H5Z_SHUFFLE->filter, H5Z_FLAG_REVERSE, element, data);
        const Filtered ours = Run(&calib::io::detail::ShuffleFilter, H5Z_FLAG_REVERSE, element, data);
        CHECK(ours.length == theirs.length);
        CHECK(ours.bytes == theirs.bytes);
        // libhdf5's forward pass, then ours back: the input again.
        const Filtered shuffled = Run(H5Z_SHUFFLE->filter, 0, element, data);
        if (data.empty()) continue;  // 0 bytes: both passes fail alike
        const Filtered back = Run(&calib::io::detail::ShuffleFilter, H5Z_FLAG_REVERSE, element, shuffled.bytes);
        CHECK(back.bytes == data);
        // Our forward pass is libhdf5's.
        CHECK(Run(&calib::io::detail::ShuffleFilter, 0, element, data).bytes == shuffled.bytes);
      }
    }
  }
}

TEST_CASE("the shuffle filter replaces libhdf5's in this build", "[io][shuffle]") {
  REQUIRE(calib::io::detail::UseFastUnshuffle());
  CHECK(calib::io::detail::UseFastUnshuffle());  // once per process
  CHECK(H5Zfilter_avail(H5Z_FILTER_SHUFFLE) > 0);
  // Byte j of element i at j * count + i: the planes of four 4-byte elements.
  const unsigned char planes[16] = {0, 4, 8, 12, 1, 5, 9, 13, 2, 6, 10, 14, 3, 7, 11, 15};
  unsigned char out[16];
  calib::io::detail::Unshuffle(planes, 4, 4, out);
  for (int i = 0; i < 16; ++i) CHECK(out[i] == i);
}
