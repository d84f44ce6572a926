// Fitting a confidence calibrator over a threshold grid, global or class-wise
// (DESIGN sections 4, 6 and 7), into an Artefact.
#pragma once

#include <map>
#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include "calib/artefact.hpp"
#include "calib/detections.hpp"
#include "calib/fitters/ceres_refine.hpp"
#include "calib/fitters/differential_evolution.hpp"
#include "calib/fitters/multi_start.hpp"
#include "calib/fitters/nlopt_search.hpp"
#include "calib/objectives/confidence_objectives.hpp"

namespace calib {

// auto (the default): local Newton solves from several starts for the
// smooth objectives, the fastest method found to reach DE's optimum or
// better for the others (docs/fitting.md); de: the paper's protocol.
enum class Fitter { kDe, kNlopt, kCeres, kAuto };
// Every route with its name, in the order help and messages list them:
// FitterName, ParseFitter and the settings table read this list, so a new
// route is its enum value and one line here.
inline constexpr std::pair<Fitter, std::string_view> kFitterNames[] = {
    {Fitter::kAuto, "auto"}, {Fitter::kDe, "de"}, {Fitter::kNlopt, "nlopt"}, {Fitter::kCeres, "ceres"}};
std::string_view FitterName(Fitter f);  // "auto", "de", "nlopt", "ceres"

// How an isotonic map of a feature linear in its parameters (DA-IR) searches
// them: over the angle of its two weights alone (the loss does not change
// under any increasing affine map of the feature, so this is the same
// minimum in one dimension instead of three; docs/fitting.md), or over all
// parameters in their box (calib before 2026-12-16).
enum class FeatureSearch { kAngle, kFull };
std::string_view FeatureSearchName(FeatureSearch s);  // "angle", "full"
// Whether the angle search applies to the method at all (its traits give a
// linear feature with an intercept and two weights).
bool HasAngleSearch(ClsMethod method);

// Search bounds of each parameter (documented in docs/fitting.md).
Bounds DefaultClassificationBounds(ClsMethod method);
// The identity map: T = 1, a = 1, b = 0, s_* = 0 (DA-IR: w_s = 1, w_d = 0, b = 0).
std::vector<double> IdentityParameters(ClsMethod method);

struct ClassificationFitOptions {
  ClsMethod method = ClsMethod::kTS;
  Scope scope = Scope::kGlobal;
  // phi_gamma gain of the density-aware methods, fixed during the fit.
  double gamma = 0.2;
  std::vector<double> thresholds;  // empty: the paper's 0.05..0.60 grid
  Fitter fitter = Fitter::kAuto;
  ConfidenceLoss loss = ConfidenceLoss::kNll;
  // Classes with fewer calibration detections at a threshold use the global
  // parameter set (class-wise scope).
  int min_class_samples = 50;
  // Equal-mass bins of histogram binning.
  int hb_bins = 15;
  // Replaces DefaultClassificationBounds per parameter name.
  std::map<std::string, std::pair<double, double>> bounds;
  // de.polish: polish DE's result with Ceres (smooth methods only).
  DeOptions de;
  NloptOptions nlopt;
  CeresOptions ceres;
  // The auto route's local solves and starts (DA-IR: its angle search by DE
  // with the settings above).
  MultiStartOptions multi_start;
  // Every (threshold, class) fit derives its own seed from this one, so the
  // artefact does not depend on the order the fits run in.
  std::uint64_t seed = 0;
  // DA-IR: search the angle of (w_s, w_d) (default) or all three parameters.
  FeatureSearch feature_search = FeatureSearch::kAngle;
  // Fit thresholds in parallel (each fit is seeded independently).
  bool parallel_thresholds = true;
  // Class-wise: the global fits taken from this global artefact instead of
  // being fitted again (calib sweep passes its global job's artefact of the
  // same method and gamma). A class-wise fit's global fit is the global
  // artefact's fit, bit for bit (both seeded by threshold and label alone),
  // so the artefact is the same. It is used only when it matches (method,
  // gamma, input, thresholds, rows, density, seed and settings:
  // fit_internal::CanReuseGlobal); otherwise the global fits are fitted as
  // if it were null.
  const Artefact* global_fits = nullptr;

  bool IsValid(std::string* error) const;
};

// One fit of a parametric method or DA-IR on a slice by the chosen route:
// what FitClassificationArtefact runs for each threshold and class. DE's
// polish (Ceres) starts from DE's best member and from the identity map.
// `warm` (auto only; may be empty): the neighbouring threshold's local
// minima (its FitResult::minima), the first starts tried; `naive_from`
// (auto only; may be empty): its naive optimum (FitResult::naive), where
// the naive start begins.
FitResult FitConfidenceMap(const ClassificationFitOptions& options, const ConfidenceSlice& slice,
                           std::uint64_t seed, const std::vector<std::vector<double>>& warm = {},
                           const std::vector<double>& naive_from = {});

// Fits on `rows` of `d` (the calibration part). Throws Error: kInvalidData
// when a density-aware method meets a file without density or z_dens,
// kFitFailed when a threshold leaves no calibration detection or a fitter
// fails, kUsage for a fitter that does not apply to the method.
Artefact FitClassificationArtefact(const Detections& d, const std::vector<Eigen::Index>& rows,
                                   const ClassificationFitOptions& options,
                                   const ArtefactInput& input);

}  // namespace calib
