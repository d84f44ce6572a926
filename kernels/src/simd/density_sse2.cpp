// The density passes for sse2 (flags in kernels/CMakeLists.txt).
#define CALIB_KERNEL_ISA sse2
#define CALIB_KERNEL_ISA_NAME "sse2"
#include "simd/density_impl.hpp"
