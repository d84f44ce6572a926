// The density passes for avx512 (flags in kernels/CMakeLists.txt).
#define CALIB_KERNEL_ISA avx512
#define CALIB_KERNEL_ISA_NAME "avx512"
// First: xsimd's polynomials fused on AVX-512, as the objective passes do.
#include "simd/xsimd_avx512_fma.hpp"
#include "simd/density_impl.hpp"
