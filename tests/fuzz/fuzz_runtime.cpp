// libFuzzer harness: the deployment runtime's artefact loader, both
// calibrators. Text that is not JSON is skipped; a document must load or
// throw LoadError, and a loaded calibrator is applied to a few inputs
// (Calibrate is noexcept: it must not crash whatever it loaded).
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "calib/runtime.hpp"

namespace rt = calib::runtime;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;
  rt::LoadOptions options;
  options.threshold = 0.3;
  volatile double sink = 0;
  try {
    const auto cls = rt::ConfidenceCalibrator::FromJson(j, options, "fuzz");
    for (int label : {-1, 0, 1, 9, 1000})
      for (double logit : {-40.0, -1.0, 0.0, 2.5, 40.0}) sink = sink + cls.Calibrate(logit, label, 3.0);
  } catch (const rt::LoadError&) {
  }
  try {
    const auto reg = rt::VarianceCalibrator::FromJson(j, options, "fuzz");
    const double var[rt::kNumOutputs] = {0.1, 0.2, 0.3, 1e-6, 4.0, 0.5, 0.01};
    double out[rt::kNumOutputs];
    for (int label : {-1, 0, 3, 1000}) {
      reg.Calibrate(var, label, 25.0, 3.0, out);
      sink = sink + out[0];
    }
  } catch (const rt::LoadError&) {
  }
  (void)sink;
  return 0;
}
