// Pieces shared by the classification and regression fits over a threshold
// grid (private to fitters/).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "calib/artefact.hpp"
#include "calib/detections.hpp"
#include "calib/fitters/fit_classification.hpp"

namespace calib::fit_internal {

// The seed of one fit (threshold, class, output; -1 for global / all),
// a splitmix64 hash, so that results do not depend on the order fits run in.
std::uint64_t DeriveFitSeed(std::uint64_t seed, size_t threshold_index, int label, int output = -1);

// The settings of the chosen route, recorded in every fit record. `polish`
// names the polish that runs ("ceres", "LD_LBFGS" or "none").
void AddRouteSettings(Fitter fitter, const DeOptions& de, const NloptOptions& nlopt,
                      const CeresOptions& ceres, bool smooth, Settings* settings);

// Rows of `rows` whose detector score sigmoid(logit) is at least t.
std::vector<Eigen::Index> RowsAtThreshold(const Detections& d, const std::vector<Eigen::Index>& rows,
                                          double t);

// Standardised density deviations of `selected` (DESIGN section 4): z_dens as
// is where the file has it, else per-class statistics of `selected`, stored
// in `fit`.
std::vector<double> StandardiseDensity(const Detections& d, const std::vector<Eigen::Index>& selected,
                                       ThresholdFit* fit);

// Runs fit_one(k) for every threshold index k of a grid of `count`, in
// parallel or in order, and prefixes a kFitFailed error with `path` (the file
// the fit ran on).
void FitEachThreshold(size_t count, bool parallel, const std::string& path,
                      const std::function<void(size_t)>& fit_one);

// The class-wise part of a threshold fit. For each class, its rows of `rows`
// (with their z) are fitted by `fit_class`, which fills the ClassFit's
// calibrator and returns the fit record; a class with fewer than
// `min_samples` rows is marked fallback and handed to `use_global`. The
// records' totals go into fit->fit, whose objective_value becomes the
// row-weighted mean over the classes fitted.
using ClassFitter = std::function<FitRecord(int label, const std::vector<Eigen::Index>& rows,
                                            const std::vector<double>& z, ClassFit* out)>;
void FitClasses(const Detections& d, const std::vector<Eigen::Index>& rows,
                const std::vector<double>& z, int min_samples,
                const std::function<void(ClassFit*)>& use_global, const ClassFitter& fit_class,
                ThresholdFit* fit);

// A DE polish that refines from DE's best member and from `start`, keeping
// the better (see docs/fitting.md for why two starts).
PolishFunction TwoStartPolish(std::function<FitResult(const std::vector<double>&)> refine,
                              std::vector<double> start);

}  // namespace calib::fit_internal
