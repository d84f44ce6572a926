// Fitting a variance calibrator over a threshold grid, global or class-wise,
// each of the seven outputs separately on true positives (DESIGN sections 4,
// 6 and 7), into an Artefact of task regression.
#pragma once

#include <vector>

#include "calib/artefact.hpp"
#include "calib/detections.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/objectives/variance_objectives.hpp"

namespace calib {

struct RegressionFitOptions {
  RegMethod method = RegMethod::kTS;
  Scope scope = Scope::kGlobal;
  // phi_gamma gain of DA-TS, fixed during the fit.
  double gamma = 0.3;
  std::vector<double> thresholds;  // empty: 0.05..0.60
  Fitter fitter = Fitter::kAuto;
  VarianceLoss loss = VarianceLoss::kMca;
  McaVariant mca_variant = McaVariant::kDesign;
  // Classes with fewer true positives at a threshold use the global set.
  int min_class_samples = 50;
  DeOptions de;
  NloptOptions nlopt;
  CeresOptions ceres;
  // The auto route's local solves and starts (Gaussian NLL).
  MultiStartOptions multi_start;
  std::uint64_t seed = 0;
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

// Search bounds of one output, scaled by the data (docs/fitting.md): with
// v_med the median predicted output and d_med the median ego distance of the
// slice, TS: T in [0.01, 100]; DA-TS: s in [0.01, 100], b in [0, 10 v_med],
// s_sigma in [-10, 10]; Depth: a in [-20, 20] v_med / d_med, b in
// [-20, 20] v_med.
Bounds VarianceBounds(RegMethod method, const VarianceSlice& slice);
// The starting point: the uncalibrated output (T = 1; s = 1, b = 0,
// s_sigma = 0) or, for Depth, the constant v_med.
std::vector<double> VarianceStart(RegMethod method, const VarianceSlice& slice);

// One output's fit by the chosen route; `warm` (auto only; may be empty):
// the neighbouring threshold's local minima of the output, the first starts.
FitResult FitVarianceMap(const RegressionFitOptions& options, const VarianceSlice& slice,
                         std::uint64_t seed, const std::vector<std::vector<double>>& warm = {});

// Throws Error: kInvalidData when the file lacks var/mean/gt, ego_dist
// (Depth) or density (DA-TS); kFitFailed when a threshold leaves no true
// positive; kUsage for a route that does not apply (ceres with MCA).
Artefact FitRegressionArtefact(const Detections& d, const std::vector<Eigen::Index>& rows,
                               const RegressionFitOptions& options, const ArtefactInput& input);

}  // namespace calib
