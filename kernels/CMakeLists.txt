# The per-row SIMD passes: the fit objectives' sums and the application of a
# fitted map to many rows, evaluated from the map definitions
# (calib/definitions/maps.hpp) on xsimd batches. A layer of its own beneath
# libcalib (which applies artefacts with it) and the objectives (which sum
# losses with it); it knows only the definitions.
#
# The passes (src/simd/) are compiled once per instruction set from one
# template text and chosen at run time (kernel_dispatch.cpp): on x86-64 the
# baseline SSE2, AVX2 with FMA, and AVX-512 (F, CD, DQ, BW, VL); elsewhere
# the compiler's default target. No file is built with -march=native.
find_package(xsimd 8 REQUIRED)

# The density passes (density_<isa>.cpp, calib/kernels/density_kernels.hpp)
# are compiled the same way, beside them.
set(calib_kernel_sources src/simd/kernel_dispatch.cpp src/simd/density_dispatch.cpp)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  list(APPEND calib_kernel_sources src/simd/kernels_sse2.cpp src/simd/kernels_avx2.cpp
       src/simd/kernels_avx512.cpp src/simd/density_sse2.cpp src/simd/density_avx2.cpp
       src/simd/density_avx512.cpp)
  set_source_files_properties(src/simd/kernels_avx2.cpp src/simd/density_avx2.cpp PROPERTIES
    COMPILE_OPTIONS "${CALIB_AVX2_FLAGS}")
  # GCC 12's own avx512fintrin.h trips -W(maybe-)uninitialized in
  # _mm512_sqrt_pd and the shifts (their _mm512_undefined_* pass-through): not our code.
  set_source_files_properties(src/simd/kernels_avx512.cpp src/simd/density_avx512.cpp PROPERTIES
    COMPILE_OPTIONS "${CALIB_AVX512_FLAGS};-Wno-maybe-uninitialized;-Wno-uninitialized")
  set(calib_kernels_x86 ON)
else()
  list(APPEND calib_kernel_sources src/simd/kernels_generic.cpp src/simd/density_generic.cpp)
  set(calib_kernels_x86 OFF)
endif()

add_library(calib_kernels ${calib_kernel_sources})
add_library(calib::kernels ALIAS calib_kernels)
target_include_directories(calib_kernels PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(calib_kernels PUBLIC calib::definitions)
# Headers only: Debian's xsimd target names xtl as a link library, which
# xsimd does not need here (and xtl ships no library to link).
target_include_directories(calib_kernels SYSTEM PRIVATE ${xsimd_INCLUDE_DIRS})
if(calib_kernels_x86)
  target_compile_definitions(calib_kernels PRIVATE CALIB_KERNELS_X86)
endif()
set_target_properties(calib_kernels PROPERTIES EXPORT_NAME kernels)
