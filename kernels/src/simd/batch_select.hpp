// Select(c, a, b) of the map definitions on xsimd batches: a blend of both
// lanes (the definitions evaluate both arguments, as a blend does).
#pragma once

#include <xsimd/xsimd.hpp>

#include "calib/definitions/scalar.hpp"

namespace calib::maps {

template <typename T, typename A>
struct SelectOps<xsimd::batch_bool<T, A>, xsimd::batch<T, A>> {
  static xsimd::batch<T, A> Do(const xsimd::batch_bool<T, A>& c, const xsimd::batch<T, A>& a,
                               const xsimd::batch<T, A>& b) {
    return xsimd::select(c, a, b);
  }
};

}  // namespace calib::maps
