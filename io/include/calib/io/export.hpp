// Deployment exports of an artefact (`calib export`): a minimal JSON artefact
// for calib/runtime.hpp, or a self-contained C++17 header with the fit as
// constexpr tables. Both carry golden vectors (inputs and the outputs that
// `calib apply` gives them).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/artefact.hpp"
#include "calib/golden_vectors.hpp"

namespace calib::io {

// Where the exported fit came from; recorded in the export.
struct ExportSource {
  std::string path;    // the artefact file as given
  std::string sha256;  // of its bytes
};

// What an export's `density` argument is for fit `f`: "raw" (the detector's
// normalised density, standardised with the fit's statistics), "z_dens"
// (already standardised) or "ignored" (a density-free method).
const char* DensityInputName(const Artefact& a, const ThresholdFit& f);

// The golden vectors of fit `f`. Throws a kInvalidData Error naming the
// artefact when one of their outputs is not finite (parameters so extreme
// that the map overflows): such a fit is not fit to deploy.
GoldenVectors ExportGoldenVectors(const Artefact& a, const ThresholdFit& f, const ExportSource& source);

// A schema_version 1 artefact with only what applying needs: the selected
// fits with their parameters, maps and density statistics, a fit record
// reduced to fitter, objective, seed, objective value and convergence, and
// a "golden" member per fit. `calib apply`, `calib evaluate` and the runtime
// read it like the full artefact.
nlohmann::json MinimalArtefactJson(const Artefact& a, const std::vector<const ThresholdFit*>& fits,
                                   const ExportSource& source);

struct HeaderOptions {
  // The C++ namespace of the header's tables and functions ("a" or "a::b").
  // Distinct namespaces let several exports live in one program.
  std::string name_space = "calib_export";
};

// True where `name` is usable as HeaderOptions::name_space: identifiers
// joined by "::", none a C++ keyword, reserved (leading underscore, double
// underscore) or "std", and not inside calib's own namespace (whose
// calib::runtime::detail the header would collide with).
bool IsValidNamespace(const std::string& name);

// One fit as a header: constexpr tables, an inline noexcept Calibrate and
// kGolden with GoldenMaxError() to check a build against calib's outputs.
std::string CHeaderExport(const Artefact& a, const ThresholdFit& f, const ExportSource& source,
                          const HeaderOptions& options);

}  // namespace calib::io
