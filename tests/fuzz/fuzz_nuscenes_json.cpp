// libFuzzer harness: calib's nuScenes JSON reader (DESIGN section 11) on any
// bytes, as a results file and as a ground-truth file. Everything must either
// read or be refused with invalid data (calib::Error kInvalidData); any
// other exception, crash or sanitizer report is a finding.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "calib/error.hpp"
#include "calib/io/nuscenes_json.hpp"
#include "calib/matching.hpp"
#include "calib/simulate.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  for (const bool ground_truth : {false, true}) {
    calib::RawDetections raw;
    raw.class_names = calib::NuScenesClassNames();
    // The seeds' samples, so that a ground-truth document gets past the
    // check that its samples are the results'.
    if (ground_truth) raw.sample_tokens = {"s-a", "s-b", "bc", "v1", "z1", "z2", "z3"};
    try {
      calib::io::ParseNuScenesJson(text, "fuzz", ground_truth, raw);
      // What was read must also pass the checks before matching, or be
      // refused by them as invalid data.
      if (!ground_truth) calib::FindPredictionViolation(raw.predictions, 10, 8);
    } catch (const calib::Error& e) {
      if (e.code() != calib::ErrorCode::kInvalidData) __builtin_trap();
    }
  }
  return 0;
}
