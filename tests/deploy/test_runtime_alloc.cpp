// The runtime allocates nothing per detection: the global operator new of
// this test program counts, and thousands of Calibrate calls must not move it.
#include <catch2/catch.hpp>
#include <atomic>
#include <cstdlib>
#include <new>

#include "calib/runtime.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

// GCC 12 takes the free() in a replaced operator delete for a mismatch with
// operator new once both are inlined; pairing them is what replacement means.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

// AddressSanitizer owns operator new and delete: replacing them there mixes
// its allocations with free(). Under it the count is not taken; the Release
// suite takes it.
#ifndef __SANITIZE_ADDRESS__
void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#endif

TEST_CASE("runtime: calibrating a frame allocates nothing") {
#ifdef __SANITIZE_ADDRESS__
  WARN("not counted under AddressSanitizer (it owns operator new); the Release suite counts");
  return;
#endif
  const std::string dir = CALIB_DEPLOY_DIR;
  calib::runtime::LoadOptions at;
  at.threshold = 0.3;
  const auto cls = calib::runtime::ConfidenceCalibrator::FromFile(dir + "/cls_da_ir_classwise.json", at);
  const auto hb = calib::runtime::ConfidenceCalibrator::FromFile(dir + "/cls_hb_classwise.json", at);
  const auto reg = calib::runtime::VarianceCalibrator::FromFile(dir + "/reg_da_ts_classwise.json", at);
  constexpr int kFrame = 5000;
  static double logit[kFrame], density[kFrame], ego[kFrame], var[kFrame * 7], out[kFrame * 7];
  static int label[kFrame];
  for (int i = 0; i < kFrame; ++i) {
    logit[i] = -6.0 + 12.0 * i / kFrame;
    label[i] = i % cls.num_classes();
    density[i] = (i % 97) / 97.0;
    ego[i] = 1.0 + i % 60;
    for (int k = 0; k < 7; ++k) var[7 * i + k] = 0.01 + 0.001 * k + 1e-5 * i;
  }
  const long before = g_allocations.load();
  cls.CalibrateBatch(kFrame, logit, label, density, out);
  hb.CalibrateBatch(kFrame, logit, label, nullptr, out + kFrame);
  reg.CalibrateBatch(kFrame, var, label, ego, density, out);
  double sum = 0.0;
  for (int i = 0; i < kFrame; ++i) sum += cls.Calibrate(logit[i], label[i], density[i]);
  const long after = g_allocations.load();
  CHECK(after == before);
  CHECK(sum > 0.0);
  // The loader itself does allocate: the counter sees it.
  const auto again = calib::runtime::ConfidenceCalibrator::FromFile(dir + "/cls_ts_global.json", at);
  CHECK(g_allocations.load() > after);
}
