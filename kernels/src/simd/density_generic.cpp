// The density passes for generic (flags in kernels/CMakeLists.txt).
#define CALIB_KERNEL_ISA generic
#define CALIB_KERNEL_ISA_NAME "generic"
#include "simd/density_impl.hpp"
