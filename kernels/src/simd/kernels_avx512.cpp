// The objective passes for avx512 (flags in kernels/CMakeLists.txt).
#define CALIB_KERNEL_ISA avx512
#define CALIB_KERNEL_ISA_NAME "avx512"
#include "simd/kernels_impl.hpp"
