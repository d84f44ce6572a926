// The density passes for avx2 (flags in kernels/CMakeLists.txt).
#define CALIB_KERNEL_ISA avx2
#define CALIB_KERNEL_ISA_NAME "avx2"
#include "simd/density_impl.hpp"
