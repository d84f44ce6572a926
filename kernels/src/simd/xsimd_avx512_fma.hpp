// Fused multiply-add for xsimd 8.1's AVX-512 batches.
//
// xsimd 8.1 gives its avx2 architecture FMA kernels (fma3<avx2>), but its
// avx512f architecture derives from `generic`, whose fma(x, y, z) is x * y + z
// in two roundings (and the build contracts nothing: -ffp-contract=off). Every
// polynomial inside xsimd's exp, log1p, tanh and expm1 is Horner's rule over
// fma, so on AVX-512 they ran twice the instructions they need: perf of the
// TS NLL pass showed its hot loop as vmulpd/vaddpd pairs.
//
// The overloads below give avx512f the same four kernels xsimd gives
// fma3<avx2>, as single-rounding vfmadd/vfmsub/vfnmadd/vfnmsub. They must be
// declared after xsimd's architecture kernels and before its public API
// (xsimd_api.hpp), whose xsimd::fma calls kernel::fma<A>(x, y, z, A{}) by
// qualified name. So this header includes the batch types (which pull in
// every kernel), declares the overloads, then includes <xsimd/xsimd.hpp>;
// it must come before any other inclusion of xsimd in the translation unit
// (kernels_avx512.cpp includes it first).
//
// Only xsimd's own calls of fma change: the map definitions' expressions stay
// separate multiplications and additions, so the passes keep the same bits
// wherever a row sits in its batch, and TS's and Depth's variance maps (no
// transcendental function) keep the scalar maps' bits.
#pragma once

#if defined(XSIMD_HPP)
#error "xsimd_avx512_fma.hpp must be included before <xsimd/xsimd.hpp>"
#endif

// xsimd.hpp's own order, up to (not including) its API; the macro as
// xsimd.hpp defines it (an identical redefinition there is allowed).
#if defined(__GNUC__)
#define XSIMD_NO_DISCARD __attribute__((warn_unused_result))
#else
#define XSIMD_NO_DISCARD
#endif
#include <xsimd/config/xsimd_config.hpp>
#include <xsimd/arch/xsimd_scalar.hpp>
#include <xsimd/memory/xsimd_aligned_allocator.hpp>
#include <xsimd/types/xsimd_batch.hpp>
#include <xsimd/types/xsimd_batch_constant.hpp>
#include <xsimd/types/xsimd_traits.hpp>

#if !XSIMD_WITH_AVX512F
#error "xsimd_avx512_fma.hpp needs AVX-512F (compile with -mavx512f)"
#endif

namespace xsimd::kernel {

template <class A>
inline batch<float, A> fma(batch<float, A> const& x, batch<float, A> const& y,
                           batch<float, A> const& z, requires_arch<avx512f>) noexcept {
  return _mm512_fmadd_ps(x, y, z);
}
template <class A>
inline batch<double, A> fma(batch<double, A> const& x, batch<double, A> const& y,
                            batch<double, A> const& z, requires_arch<avx512f>) noexcept {
  return _mm512_fmadd_pd(x, y, z);
}
template <class A>
inline batch<float, A> fms(batch<float, A> const& x, batch<float, A> const& y,
                           batch<float, A> const& z, requires_arch<avx512f>) noexcept {
  return _mm512_fmsub_ps(x, y, z);
}
template <class A>
inline batch<double, A> fms(batch<double, A> const& x, batch<double, A> const& y,
                            batch<double, A> const& z, requires_arch<avx512f>) noexcept {
  return _mm512_fmsub_pd(x, y, z);
}
template <class A>
inline batch<float, A> fnma(batch<float, A> const& x, batch<float, A> const& y,
                            batch<float, A> const& z, requires_arch<avx512f>) noexcept {
  return _mm512_fnmadd_ps(x, y, z);
}
template <class A>
inline batch<double, A> fnma(batch<double, A> const& x, batch<double, A> const& y,
                             batch<double, A> const& z, requires_arch<avx512f>) noexcept {
  return _mm512_fnmadd_pd(x, y, z);
}
template <class A>
inline batch<float, A> fnms(batch<float, A> const& x, batch<float, A> const& y,
                            batch<float, A> const& z, requires_arch<avx512f>) noexcept {
  return _mm512_fnmsub_ps(x, y, z);
}
template <class A>
inline batch<double, A> fnms(batch<double, A> const& x, batch<double, A> const& y,
                             batch<double, A> const& z, requires_arch<avx512f>) noexcept {
  return _mm512_fnmsub_pd(x, y, z);
}

}  // namespace xsimd::kernel

#include <xsimd/xsimd.hpp>
