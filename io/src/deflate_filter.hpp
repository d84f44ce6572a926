// libhdf5's deflate filter (H5Z_FILTER_DEFLATE, gzip in h5py) with its
// decompression done by libdeflate, which inflates 1.9 (one shuffled
// float32 chunk, BM_InflateChunk_*) to 3.6 times (all datasets of a synth
// file) as fast as zlib (docs/choices.md, "Inflating with libdeflate"). Compression stays
// zlib's, as libhdf5 does it, so a file calib writes has the same bytes.
#pragma once

#include <cstddef>

namespace calib::io::detail {

// Replaces libhdf5's deflate filter in this process by the one above; once
// per process, safe to call again. Returns false, leaving libhdf5's own
// filter in place, when libhdf5 refuses the registration.
bool UseLibdeflateForDeflate();

// The filter function itself, with libhdf5's H5Z_func_t signature, for the
// tests: `flags` with H5Z_FLAG_REVERSE inflates *buf (nbytes of it) into a
// new buffer from H5allocate_memory, otherwise deflates at level
// cd_values[0]; the result replaces *buf (the old buffer is freed), its
// allocated size goes to *buf_size, and its length is returned. 0 means
// failure and leaves *buf as it was.
std::size_t DeflateFilter(unsigned flags, std::size_t cd_nelmts, const unsigned cd_values[],
                          std::size_t nbytes, std::size_t* buf_size, void** buf);

}  // namespace calib::io::detail
