#include "shuffle_filter.hpp"

#include <hdf5.h>

#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#if CALIB_HAVE_H5Z_REGISTER
// libhdf5's registration of a filter class (deflate_filter.cpp says why the
// internal one) and its own shuffle class, both exported by libhdf5 1.10.
extern "C" herr_t H5Z_register(const H5Z_class2_t* cls);
extern "C" const H5Z_class2_t H5Z_SHUFFLE[1];
#endif

namespace calib::io::detail {
namespace {

#if defined(__SSE2__)
// 16 elements of 4 bytes from 4 planes: two rounds of byte, then 16-bit,
// interleaving put byte j of element i at 4 i + j.
void Unshuffle4x16(const unsigned char* planes, std::size_t count, std::size_t i, unsigned char* out) {
  const auto load = [&](std::size_t j) {
    return _mm_loadu_si128(reinterpret_cast<const __m128i*>(planes + j * count + i));
  };
  const __m128i b0 = load(0), b1 = load(1), b2 = load(2), b3 = load(3);
  const __m128i lo01 = _mm_unpacklo_epi8(b0, b1), hi01 = _mm_unpackhi_epi8(b0, b1);
  const __m128i lo23 = _mm_unpacklo_epi8(b2, b3), hi23 = _mm_unpackhi_epi8(b2, b3);
  auto* o = reinterpret_cast<__m128i*>(out + 4 * i);
  _mm_storeu_si128(o + 0, _mm_unpacklo_epi16(lo01, lo23));
  _mm_storeu_si128(o + 1, _mm_unpackhi_epi16(lo01, lo23));
  _mm_storeu_si128(o + 2, _mm_unpacklo_epi16(hi01, hi23));
  _mm_storeu_si128(o + 3, _mm_unpackhi_epi16(hi01, hi23));
}

// 16 elements of 8 bytes from 8 planes: byte, 16-bit, then 32-bit rounds.
void Unshuffle8x16(const unsigned char* planes, std::size_t count, std::size_t i, unsigned char* out) {
  __m128i b[8];
  for (std::size_t j = 0; j < 8; ++j) b[j] = _mm_loadu_si128(reinterpret_cast<const __m128i*>(planes + j * count + i));
  __m128i w[8];  // bytes j, j + 1 of elements 0-7 (lo) and 8-15 (hi)
  for (std::size_t j = 0; j < 4; ++j) {
    w[2 * j] = _mm_unpacklo_epi8(b[2 * j], b[2 * j + 1]);
    w[2 * j + 1] = _mm_unpackhi_epi8(b[2 * j], b[2 * j + 1]);
  }
  // d[4 h .. 4 h + 3], elements 8 h .. 8 h + 7: bytes 0-3 of the first
  // four, of the last four, then bytes 4-7 of each four.
  __m128i d[8];
  for (std::size_t half = 0; half < 2; ++half) {
    const __m128i a = w[half], c = w[2 + half], e = w[4 + half], g = w[6 + half];
    d[4 * half + 0] = _mm_unpacklo_epi16(a, c);
    d[4 * half + 1] = _mm_unpackhi_epi16(a, c);
    d[4 * half + 2] = _mm_unpacklo_epi16(e, g);
    d[4 * half + 3] = _mm_unpackhi_epi16(e, g);
  }
  auto* o = reinterpret_cast<__m128i*>(out + 8 * i);
  for (std::size_t q = 0; q < 2; ++q) {  // elements 8 q .. 8 q + 7
    const __m128i lo_a = d[4 * q + 0], lo_b = d[4 * q + 1], hi_a = d[4 * q + 2], hi_b = d[4 * q + 3];
    _mm_storeu_si128(o + 4 * q + 0, _mm_unpacklo_epi32(lo_a, hi_a));
    _mm_storeu_si128(o + 4 * q + 1, _mm_unpackhi_epi32(lo_a, hi_a));
    _mm_storeu_si128(o + 4 * q + 2, _mm_unpacklo_epi32(lo_b, hi_b));
    _mm_storeu_si128(o + 4 * q + 3, _mm_unpackhi_epi32(lo_b, hi_b));
  }
}
#endif

std::size_t ReverseShuffle(std::size_t size, std::size_t nbytes, std::size_t* buf_size, void** buf) {
  void* out = H5allocate_memory(nbytes, false);
  if (out == nullptr) return 0;
  const std::size_t count = nbytes / size;
  Unshuffle(static_cast<const unsigned char*>(*buf), count, size, static_cast<unsigned char*>(out));
  // Bytes past the last whole element are kept as they are, as libhdf5 does.
  std::memcpy(static_cast<unsigned char*>(out) + count * size, static_cast<const unsigned char*>(*buf) + count * size,
              nbytes - count * size);
  H5free_memory(*buf);
  *buf = out;
  *buf_size = nbytes;
  return nbytes;
}

}  // namespace

void Unshuffle(const unsigned char* planes, std::size_t count, std::size_t size, unsigned char* out) {
  std::size_t i = 0;
#if defined(__SSE2__)
  if (size == 4)
    for (; i + 16 <= count; i += 16) Unshuffle4x16(planes, count, i, out);
  if (size == 8)
    for (; i + 16 <= count; i += 16) Unshuffle8x16(planes, count, i, out);
#endif
  for (; i < count; ++i)
    for (std::size_t j = 0; j < size; ++j) out[i * size + j] = planes[j * count + i];
}

std::size_t ShuffleFilter(unsigned flags, std::size_t cd_nelmts, const unsigned cd_values[], std::size_t nbytes,
                          std::size_t* buf_size, void** buf) {
  const bool fast = (flags & H5Z_FLAG_REVERSE) && cd_nelmts == 1 && (cd_values[0] == 4 || cd_values[0] == 8) &&
                    buf != nullptr && *buf != nullptr && nbytes > cd_values[0];
  // (libhdf5 leaves a buffer of one element or less as it is; so does its filter here.)
  if (fast) return ReverseShuffle(cd_values[0], nbytes, buf_size, buf);
#if CALIB_HAVE_H5Z_REGISTER
  return H5Z_SHUFFLE->filter(flags, cd_nelmts, cd_values, nbytes, buf_size, buf);
#else
  return 0;
#endif
}

bool UseFastUnshuffle() {
#if !CALIB_HAVE_H5Z_REGISTER
  return false;
#else
  static const bool registered = [] {
    // A public call first initialises the filter table (deflate_filter.cpp).
    if (H5Zfilter_avail(H5Z_FILTER_SHUFFLE) <= 0) return false;
    // libhdf5's class but for the function; it must outlive every use.
    static H5Z_class2_t filter = H5Z_SHUFFLE[0];
    filter.filter = &ShuffleFilter;
    return H5Z_register(&filter) >= 0;
  }();
  return registered;
#endif
}

}  // namespace calib::io::detail
