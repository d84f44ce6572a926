// libFuzzer harness: calib's artefact reader (DESIGN section 8) on any text.
// Text that is not JSON at all is skipped; everything else must either load
// or be refused with invalid data. Any other exception escapes and is a
// finding.
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "calib/error.hpp"
#include "calib/io/artefact_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;
  try {
    calib::io::ArtefactFromJson(j, "fuzz");
  } catch (const calib::Error& e) {
    if (e.code() != calib::ErrorCode::kInvalidData) __builtin_trap();
  }
  return 0;
}
