// libhdf5's shuffle filter (H5Z_FILTER_SHUFFLE, h5py's shuffle=True) with
// its reverse pass, the one every read of a shuffled dataset runs, done 16
// elements at a time with SSE2 for 4- and 8-byte elements. libhdf5's own
// loop moves one byte at a time; it was 3 % of `calib evaluate` on raw
// predictions, all of it in the guarded child, where nothing else runs
// (docs/choices.md, "Unshuffling 16 elements at a time"). Everything else
// (the forward pass that writes, other element sizes, can_apply, set_local,
// the name) is libhdf5's own, so a file written in this process has the
// same bytes either way.
#pragma once

#include <cstddef>

namespace calib::io::detail {

// Replaces libhdf5's shuffle filter in this process by the one above; once
// per process, safe to call again. Returns false, leaving libhdf5's own
// filter in place, when libhdf5 refuses the registration (or calib was
// built without H5Z_register: deflate_filter.hpp).
bool UseFastUnshuffle();

// The filter function itself, with libhdf5's H5Z_func_t signature, for the
// tests: `flags` with H5Z_FLAG_REVERSE unshuffles *buf (nbytes of it,
// elements of cd_values[0] bytes) into a new buffer; otherwise libhdf5's
// own filter runs. Returns the length, 0 on failure (*buf unchanged).
std::size_t ShuffleFilter(unsigned flags, std::size_t cd_nelmts, const unsigned cd_values[], std::size_t nbytes,
                          std::size_t* buf_size, void** buf);

// The reverse pass alone: `planes` holds `count` elements of `size` bytes
// as `size` planes of `count` bytes (byte j of every element, then byte j +
// 1, ...); writes the elements to `out`.
void Unshuffle(const unsigned char* planes, std::size_t count, std::size_t size, unsigned char* out);

}  // namespace calib::io::detail
