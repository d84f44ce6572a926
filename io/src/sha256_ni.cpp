#include "sha256_ni.hpp"

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#include <immintrin.h>
#define CALIB_SHA_NI_POSSIBLE 1
#else
#define CALIB_SHA_NI_POSSIBLE 0
#endif

namespace calib::io::detail {

#if CALIB_SHA_NI_POSSIBLE

namespace {

// FIPS 180-4, 4.2.2: the first 32 bits of the fractional parts of the cube
// roots of the first 64 primes.
alignas(16) constexpr std::uint32_t kRound[64] = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

}  // namespace

bool CpuHasShaNi() {
  static const bool has = [] {
    unsigned a = 0, b = 0, c = 0, d = 0;
    if (!__get_cpuid(1, &a, &b, &c, &d)) return false;
    const bool ssse3 = (c >> 9) & 1u, sse41 = (c >> 19) & 1u;
    if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return false;
    const bool sha = (b >> 29) & 1u;
    return ssse3 && sse41 && sha;
  }();
  return has;
}

__attribute__((target("sha,ssse3,sse4.1"))) void ShaNiCompress(std::uint32_t state[8],
                                                              const unsigned char* data,
                                                              std::size_t blocks) {
  // The instructions keep the eight words in two registers, (a, b, e, f)
  // and (c, d, g, h), highest lane first; sha256rnds2 runs two rounds and
  // returns the new (a, b, e, f), the old one becoming (c, d, g, h).
  const __m128i abcd = _mm_loadu_si128(reinterpret_cast<const __m128i*>(state));
  const __m128i efgh = _mm_loadu_si128(reinterpret_cast<const __m128i*>(state + 4));
  const __m128i badc = _mm_shuffle_epi32(abcd, 0xB1);  // lanes b, a, d, c
  const __m128i hgfe = _mm_shuffle_epi32(efgh, 0x1B);  // lanes h, g, f, e
  __m128i abef = _mm_alignr_epi8(badc, hgfe, 8);        // lanes f, e, b, a
  __m128i cdgh = _mm_blend_epi16(hgfe, badc, 0xF0);     // lanes h, g, d, c
  // Message words are big-endian: reverse the bytes of each 32-bit lane.
  const __m128i byte_swap = _mm_set_epi64x(0x0c0d0e0f08090a0bLL, 0x0405060700010203LL);

  for (std::size_t block = 0; block < blocks; ++block, data += 64) {
    const __m128i abef_in = abef, cdgh_in = cdgh;
    // w[g % 4] holds message words 4g .. 4g + 3 of the group of four rounds g.
    __m128i w[4];
    for (int g = 0; g < 16; ++g) {
      __m128i& current = w[g % 4];
      if (g < 4) {
        current = _mm_shuffle_epi8(
            _mm_loadu_si128(reinterpret_cast<const __m128i*>(data + 16 * g)), byte_swap);
      } else {
        // W[t] = s1(W[t-2]) + W[t-7] + s0(W[t-15]) + W[t-16] for t = 4g .. 4g + 3:
        // msg1 adds s0 of the next words to W[t-16..], the alignr brings
        // W[t-7..t-4], and msg2 adds s1 of the two words before each.
        const __m128i older = w[(g + 1) % 4], previous = w[(g + 2) % 4], last = w[(g + 3) % 4];
        const __m128i partial =
            _mm_add_epi32(_mm_sha256msg1_epu32(current, older), _mm_alignr_epi8(last, previous, 4));
        current = _mm_sha256msg2_epu32(partial, last);
      }
      const __m128i wk =
          _mm_add_epi32(current, _mm_load_si128(reinterpret_cast<const __m128i*>(kRound + 4 * g)));
      // Rounds 4g, 4g + 1: the new (a, b, e, f) lands in cdgh, whose old
      // content is no longer needed, and abef's becomes (c, d, g, h).
      // Rounds 4g + 2, 4g + 3 swap them back.
      cdgh = _mm_sha256rnds2_epu32(cdgh, abef, wk);
      abef = _mm_sha256rnds2_epu32(abef, cdgh, _mm_shuffle_epi32(wk, 0x0E));
    }
    abef = _mm_add_epi32(abef, abef_in);
    cdgh = _mm_add_epi32(cdgh, cdgh_in);
  }

  const __m128i feba = _mm_shuffle_epi32(abef, 0x1B);  // lanes a, b, e, f
  const __m128i dchg = _mm_shuffle_epi32(cdgh, 0xB1);  // lanes g, h, c, d
  _mm_storeu_si128(reinterpret_cast<__m128i*>(state), _mm_blend_epi16(feba, dchg, 0xF0));
  _mm_storeu_si128(reinterpret_cast<__m128i*>(state + 4), _mm_alignr_epi8(dchg, feba, 8));
}

#else

bool CpuHasShaNi() { return false; }

void ShaNiCompress(std::uint32_t*, const unsigned char*, std::size_t) {}

#endif

}  // namespace calib::io::detail
