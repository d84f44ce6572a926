// Chooses the objective passes' instruction set at run time: the build holds
// one table per instruction set (kernels_<isa>.cpp); the widest the CPU runs
// is used unless CALIB_SIMD names a narrower one.
#include <cstdlib>
#include <string>

#include "calib/definitions/error.hpp"
#include "calib/kernels/kernels.hpp"

namespace calib::kernels {

#if defined(CALIB_KERNELS_X86)
namespace avx512 { const KernelTable& Table(); }
namespace avx2 { const KernelTable& Table(); }
namespace sse2 { const KernelTable& Table(); }
#else
namespace generic { const KernelTable& Table(); }
#endif

std::vector<const KernelTable*> AvailableKernels() {
  std::vector<const KernelTable*> out;
#if defined(CALIB_KERNELS_X86)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
      __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx512bw") &&
      __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("fma")) {
    out.push_back(&avx512::Table());
  }
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) out.push_back(&avx2::Table());
  out.push_back(&sse2::Table());  // the x86-64 baseline
#else
  out.push_back(&generic::Table());
#endif
  return out;
}

namespace {

const KernelTable& Choose() {
  const std::vector<const KernelTable*> available = AvailableKernels();
  const char* wanted = std::getenv("CALIB_SIMD");
  if (wanted == nullptr || *wanted == '\0') return *available.front();
  std::string names;
  for (const KernelTable* t : available) {
    if (t->isa == wanted) return *t;
    names += (names.empty() ? "" : ", ") + std::string(t->isa);
  }
  throw Error(ErrorCode::kUsage, std::string("CALIB_SIMD=") + wanted +
                                     " names no instruction set this build runs on this CPU; "
                                     "use one of: " + names + " (or unset it)");
}

}  // namespace

const KernelTable& ActiveKernels() {
  static const KernelTable& table = Choose();
  return table;
}

}  // namespace calib::kernels
