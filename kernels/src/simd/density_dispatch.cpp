// The density passes of the instruction set the objective passes use
// (kernel_dispatch.cpp chooses it: the widest the CPU runs, or CALIB_SIMD).
#include "calib/kernels/density_kernels.hpp"
#include "calib/kernels/kernels.hpp"

namespace calib::kernels {

#if defined(CALIB_KERNELS_X86)
namespace avx512 { const DensityKernelTable& DensityTable(); }
namespace avx2 { const DensityKernelTable& DensityTable(); }
namespace sse2 { const DensityKernelTable& DensityTable(); }
#else
namespace generic { const DensityKernelTable& DensityTable(); }
#endif

std::vector<const DensityKernelTable*> AvailableDensityKernels() {
  std::vector<const DensityKernelTable*> out;
  for (const KernelTable* t : AvailableKernels()) {
#if defined(CALIB_KERNELS_X86)
    if (t->isa == "avx512") out.push_back(&avx512::DensityTable());
    if (t->isa == "avx2") out.push_back(&avx2::DensityTable());
    if (t->isa == "sse2") out.push_back(&sse2::DensityTable());
#else
    (void)t;
    out.push_back(&generic::DensityTable());
#endif
  }
  return out;
}

const DensityKernelTable& ActiveDensityKernels() {
  static const DensityKernelTable& table = [&]() -> const DensityKernelTable& {
    const std::string_view isa = ActiveKernels().isa;
    for (const DensityKernelTable* t : AvailableDensityKernels()) {
      if (t->isa == isa) return *t;
    }
    return *AvailableDensityKernels().back();
  }();
  return table;
}

}  // namespace calib::kernels
