// The objective passes for avx512 (flags in kernels/CMakeLists.txt).
#define CALIB_KERNEL_ISA avx512
#define CALIB_KERNEL_ISA_NAME "avx512"
// First: xsimd's polynomials fused on AVX-512, as on AVX2 (see the header).
#include "simd/xsimd_avx512_fma.hpp"
#include "simd/kernels_impl.hpp"
