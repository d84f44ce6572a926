// Where the density deviation z of a density-aware map comes from, defined
// once (DESIGN sections 4 and 13), beside the maps: each source says how it
// is fitted, how it computes z, what it stores in the artefact and what an
// export (C++ header, minimal JSON, ONNX graph) carries for it. Fit, apply,
// evaluate, the golden vectors, the runtime, the exporters and Python take
// it from here; no other test of where z comes from exists.
//
// Header-only C++17, standard library only.
#pragma once

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "calib/definitions/scalar.hpp"

namespace calib::maps {

enum class ZSource {
  kGiven,         // the file's z_dens, used as is
  kStandardised,  // the file's density, standardised per class on the calibration part
  kScored,        // the same, on a density a density model scored from the queries
};

struct ZSourceTraits {
  // The artefact's `density_source` of the fits of this source.
  const char* name = "";
  // The /detections dataset (and Python keyword) z is computed from.
  const char* dataset = "";
  // What an export's density input holds: "z_dens" (used as is) or "raw"
  // (standardised inside the export): the header's kDensityInput, the
  // minimal JSON's golden `density_input`, the runtime's density_input(),
  // the ONNX metadata `density_input`.
  const char* density_input = "";
  // The ONNX model's input tensor of the density.
  const char* onnx_input = "";
  // Fitted: per class, mu and sigma of the dataset over the calibration
  // detections at the threshold (DESIGN section 4). Stored in the artefact
  // (fits[k].density, density_pooled), exported as per-class tables
  // (kDensityMu / kDensitySigma, Gathers in the ONNX graph).
  bool standardised = false;
  // The artefact records the density model's fingerprint (the model file's
  // sha256 and estimator, `density_model`), and so does every export
  // (kDensityModelSha256, the ONNX metadata `density_model_sha256`, the
  // minimal JSON's `density_model`); a file is calibrated only with a
  // density scored by that model.
  bool records_model = false;
  // For people: how it is fitted and how it computes z.
  const char* fitted = "";
  const char* computes = "";
};

inline constexpr std::array<ZSourceTraits, 3> kZSources = {{
    {"z_dens", "z_dens", "z_dens", "z_dens", false, false, "nothing: the deviation is given",
     "z = z_dens"},
    {"density", "density", "raw", "density", true, false,
     "mu_c, sigma_c of density over the calibration detections of class c at the threshold",
     "z = (density - mu_c) / sigma_c"},
    {"model", "density", "raw", "density", true, true,
     "as density, on the density `calib density score` (or `calib match --density-model`) wrote "
     "from the queries; the model's sha256 is recorded",
     "z = (density - mu_c) / sigma_c, density = clip((log q(query) - Q_0.001) / (Q_0.999 - "
     "Q_0.001), 0, 1) under the recorded model"},
}};

constexpr const ZSourceTraits& TraitsOf(ZSource s) { return kZSources[static_cast<std::size_t>(s)]; }

constexpr std::array<ZSource, kZSources.size()> AllZSources() {
  std::array<ZSource, kZSources.size()> out{};
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = static_cast<ZSource>(i);
  return out;
}

// The source an artefact's `density_source` names, or nullopt.
inline std::optional<ZSource> FindZSource(std::string_view name) {
  for (ZSource s : AllZSources())
    if (name == TraitsOf(s).name) return s;
  return std::nullopt;
}

// The source a fit takes from a file: z_dens where the file has it (it
// takes precedence, DESIGN section 4), else its density, scored by a model
// where the file records one.
constexpr ZSource ZSourceOfFile(bool has_z_dens, bool density_records_model) {
  if (has_z_dens) return ZSource::kGiven;
  return density_records_model ? ZSource::kScored : ZSource::kStandardised;
}

// z of one detection from the value of its source's dataset: as is, or
// standardised with its class's (mu, sigma). A template on the value and
// statistic types, like the maps (the ONNX exporter computes it on graph
// values).
template <typename X, typename S>
X Deviation(ZSource source, const X& value, const S& mu, const S& sigma) {
  if (!TraitsOf(source).standardised) return value;
  return StandardisedDensity(value, mu, sigma);
}

// "z_dens, density, model": for messages.
inline std::string ZSourceNameList(const char* separator = ", ") {
  std::string out;
  for (ZSource s : AllZSources()) {
    if (!out.empty()) out += separator;
    out += TraitsOf(s).name;
  }
  return out;
}

}  // namespace calib::maps
