// The objective passes for sse2 (flags in kernels/CMakeLists.txt).
#define CALIB_KERNEL_ISA sse2
#define CALIB_KERNEL_ISA_NAME "sse2"
#include "simd/kernels_impl.hpp"
