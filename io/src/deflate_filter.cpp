#include "deflate_filter.hpp"

#include <hdf5.h>
#include <libdeflate.h>
#include <zlib.h>

#include <atomic>
#include <memory>

// libhdf5's own registration of a filter class. Its public wrapper,
// H5Zregister, refuses the predefined filter identifiers (below 256), deflate
// among them; the library function it wraps replaces an identifier's class
// (H5Z.c, "Replace old contents"). Exported by the shared and static
// libhdf5 1.10 of Debian 12 and by 1.12 and 1.14; CMake checks that it
// links (CALIB_HAVE_H5Z_REGISTER) and otherwise leaves libhdf5's filter.
#if CALIB_HAVE_H5Z_REGISTER
extern "C" herr_t H5Z_register(const H5Z_class2_t* cls);
#endif

namespace calib::io::detail {
namespace {

// libhdf5 stores a chunk's size in 32 bits: no chunk inflates to more.
constexpr std::size_t kMaxChunkBytes = std::size_t{1} << 32;

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

libdeflate_decompressor* ThreadDecompressor() {
  thread_local std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> decompressor(
      libdeflate_alloc_decompressor());
  return decompressor.get();
}

// The inflated size of the last chunk: the next chunk, usually of the same
// dataset, inflates to as much, so that its first attempt fits.
std::atomic<std::size_t> last_inflated{0};

// libdeflate needs room for the whole output up front, and a zlib stream does
// not say how long its output is. Like libhdf5's loop over zlib's inflate,
// start from the buffer libhdf5 offers and grow; unlike it, a too small
// buffer means inflating again from the start, so start from the last chunk's
// size and grow fourfold.
std::size_t Inflate(std::size_t nbytes, std::size_t* buf_size, void** buf) {
  libdeflate_decompressor* decompressor = ThreadDecompressor();
  if (decompressor == nullptr) return 0;
  std::size_t nalloc = *buf_size;
  const std::size_t hint = last_inflated.load(std::memory_order_relaxed);
  if (hint > nalloc) nalloc = hint;
  if (nalloc == 0) nalloc = nbytes > 0 ? nbytes : 1;
  for (;;) {
    void* out = H5allocate_memory(nalloc, false);
    if (out == nullptr) return 0;
    std::size_t used_in = 0, produced = 0;
    const libdeflate_result result = libdeflate_zlib_decompress_ex(
        decompressor, *buf, nbytes, out, nalloc, &used_in, &produced);
    if (result == LIBDEFLATE_SUCCESS && produced > 0) {
      last_inflated.store(produced, std::memory_order_relaxed);
      // A buffer grown past the output gives back what the output left
      // untouched (realloc shrinks in place).
      if (nalloc - produced > (std::size_t{64} << 10)) {
        if (void* fitted = H5resize_memory(out, produced)) {
          out = fitted;
          nalloc = produced;
        }
      }
      H5free_memory(*buf);
      *buf = out;
      *buf_size = nalloc;
      return produced;
    }
    H5free_memory(out);
    // An empty output is a failure to libhdf5 (0 is its failure value), as
    // with zlib; corrupt data (a bad code, a bad checksum, a truncated
    // stream) fails at once.
    if (result != LIBDEFLATE_INSUFFICIENT_SPACE || nalloc >= kMaxChunkBytes) return 0;
    nalloc = nalloc > kMaxChunkBytes / 4 ? kMaxChunkBytes : nalloc * 4;
  }
}

// What libhdf5 1.10's own filter does on write: zlib's compress2 at the
// given level into a buffer of compressBound bytes, so the bytes written are
// the same whichever filter is registered.
std::size_t Deflate(int level, std::size_t nbytes, std::size_t* buf_size, void** buf) {
  if (nbytes > static_cast<std::size_t>(static_cast<uLong>(-1))) return 0;
  uLongf out_bytes = compressBound(static_cast<uLong>(nbytes));
  void* out = H5allocate_memory(out_bytes, false);
  if (out == nullptr) return 0;
  const std::size_t allocated = out_bytes;
  if (compress2(static_cast<Bytef*>(out), &out_bytes, static_cast<const Bytef*>(*buf),
                static_cast<uLong>(nbytes), level) != Z_OK) {
    H5free_memory(out);
    return 0;
  }
  H5free_memory(*buf);
  *buf = out;
  *buf_size = allocated;
  return out_bytes;
}

}  // namespace

std::size_t DeflateFilter(unsigned flags, std::size_t cd_nelmts, const unsigned cd_values[],
                          std::size_t nbytes, std::size_t* buf_size, void** buf) {
  // The one parameter is the level, 0 to 9, as libhdf5 checks it.
  if (cd_nelmts != 1 || cd_values[0] > 9 || buf == nullptr || *buf == nullptr) return 0;
  if (flags & H5Z_FLAG_REVERSE) return Inflate(nbytes, buf_size, buf);
  return Deflate(static_cast<int>(cd_values[0]), nbytes, buf_size, buf);
}

bool UseLibdeflateForDeflate() {
#if !CALIB_HAVE_H5Z_REGISTER
  return false;
#else
  static const bool registered = [] {
    // Must outlive every use: libhdf5 keeps the pointers, not a copy of the
    // name.
    static const H5Z_class2_t filter = {
        H5Z_CLASS_T_VERS,
        H5Z_FILTER_DEFLATE,
        1,  // encoder present
        1,  // decoder present
        "deflate (inflated by libdeflate)",
        nullptr,  // can_apply: none, as libhdf5's
        nullptr,  // set_local: none, as libhdf5's
        &DeflateFilter,
    };
    // A public call of the filter interface first: it initialises the
    // library and the filter table (which registers libhdf5's own deflate),
    // so that nothing registers over this one later.
    if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) <= 0) return false;
    return H5Z_register(&filter) >= 0;
  }();
  return registered;
#endif
}

}  // namespace calib::io::detail
