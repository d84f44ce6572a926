#include "fit_common.hpp"

#include <tbb/parallel_for.h>

#include <limits>

#include "calib/error.hpp"
#include "calib/math.hpp"
#include "calib/objectives/kernels.hpp"

namespace calib::fit_internal {

std::uint64_t DeriveFitSeed(std::uint64_t seed, size_t threshold_index, int label, int output) {
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL * (threshold_index + 1) +
                    0xbf58476d1ce4e5b9ULL * static_cast<std::uint64_t>(label + 2) +
                    0x94d049bb133111ebULL * static_cast<std::uint64_t>(output + 1);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

void AddRouteSettings(Fitter fitter, const DeOptions& de, const NloptOptions& nlopt,
                      const CeresOptions& ceres, bool smooth, Settings* s) {
  // The objective passes' instruction set: their sums differ in the last
  // bits between sets (docs/choices.md), so the record says which ran.
  (*s)["simd"] = std::string(kernels::ActiveKernels().isa);
  switch (fitter) {
    case Fitter::kDe:
      (*s)["strategy"] = std::string(DeStrategyName(de.strategy));
      (*s)["popsize"] = static_cast<std::int64_t>(de.popsize);
      (*s)["mutation_lo"] = de.mutation_lo;
      (*s)["mutation_hi"] = de.mutation_hi;
      (*s)["recombination"] = de.recombination;
      (*s)["tol"] = de.tol;
      (*s)["atol"] = de.atol;
      (*s)["maxiter"] = static_cast<std::int64_t>(de.maxiter);
      (*s)["init"] = std::string(DeInitName(de.init));
      (*s)["updating"] = std::string(DeUpdatingName(de.updating));
      (*s)["polish"] = std::string(de.polish && smooth ? "ceres" : "none");
      break;
    case Fitter::kNlopt:
      (*s)["algorithm"] = std::string(NloptAlgorithmName(nlopt.algorithm));
      (*s)["max_evaluations"] = static_cast<std::int64_t>(nlopt.max_evaluations);
      (*s)["ftol_rel"] = nlopt.ftol_rel;
      (*s)["xtol_rel"] = nlopt.xtol_rel;
      (*s)["polish"] = std::string(nlopt.polish && smooth ? "LD_LBFGS" : "none");
      break;
    case Fitter::kCeres:
      (*s)["max_iterations"] = static_cast<std::int64_t>(ceres.max_iterations);
      (*s)["function_tolerance"] = ceres.function_tolerance;
      (*s)["gradient_tolerance"] = ceres.gradient_tolerance;
      break;
  }
}

std::vector<Eigen::Index> RowsAtThreshold(const Detections& d, const std::vector<Eigen::Index>& rows,
                                          double t) {
  std::vector<Eigen::Index> selected;
  for (Eigen::Index i : rows)
    if (math::Sigmoid(d.logit(i)) >= t) selected.push_back(i);
  return selected;
}

std::vector<double> StandardiseDensity(const Detections& d, const std::vector<Eigen::Index>& selected,
                                       ThresholdFit* fit) {
  std::vector<double> z(selected.size(), 0.0);
  if (d.z_dens) {
    fit->density_from_file = true;
    for (size_t j = 0; j < selected.size(); ++j) z[j] = (*d.z_dens)(selected[j]);
    return z;
  }
  std::vector<int> labels;
  std::vector<double> q;
  for (Eigen::Index i : selected) {
    labels.push_back(d.label(i));
    q.push_back((*d.density)(i));
  }
  fit->density = FitDensityStandardiser(labels, q, d.num_classes());
  for (size_t j = 0; j < selected.size(); ++j) z[j] = fit->density->Z(labels[j], q[j]);
  return z;
}

void FitEachThreshold(size_t count, bool parallel, const std::string& path,
                      const std::function<void(size_t)>& fit_one) {
  try {
    if (parallel) {
      tbb::parallel_for(size_t{0}, count, fit_one);
    } else {
      for (size_t k = 0; k < count; ++k) fit_one(k);
    }
  } catch (const Error& e) {
    if (e.code() != ErrorCode::kFitFailed || path.empty()) throw;
    throw Error(e.code(), path + ": " + e.what());
  }
}

void FitClasses(const Detections& d, const std::vector<Eigen::Index>& rows,
                const std::vector<double>& z, int min_samples,
                const std::function<void(ClassFit*)>& use_global, const ClassFitter& fit_class,
                ThresholdFit* fit) {
  fit->classes.resize(static_cast<size_t>(d.num_classes()));
  double weighted = 0.0, fitted = 0.0;
  for (int c = 0; c < d.num_classes(); ++c) {
    std::vector<Eigen::Index> class_rows;
    std::vector<double> class_z;
    for (size_t j = 0; j < rows.size(); ++j) {
      if (d.label(rows[j]) == c) {
        class_rows.push_back(rows[j]);
        class_z.push_back(z[j]);
      }
    }
    ClassFit& cf = fit->classes[static_cast<size_t>(c)];
    cf.n = static_cast<std::int64_t>(class_rows.size());
    if (cf.n < min_samples) {
      cf.fallback = true;
      use_global(&cf);
      continue;
    }
    FitRecord record = fit_class(c, class_rows, class_z, &cf);
    fit->fit.evaluations += record.evaluations;
    fit->fit.generations += record.generations;
    fit->fit.seconds += record.seconds;
    fit->fit.converged = fit->fit.converged && record.converged;
    weighted += record.objective_value * static_cast<double>(cf.n);
    fitted += static_cast<double>(cf.n);
    cf.fit = std::move(record);
  }
  if (fitted > 0) fit->fit.objective_value = weighted / fitted;
}

PolishFunction TwoStartPolish(std::function<FitResult(const std::vector<double>&)> refine,
                              std::vector<double> start) {
  // A refinement that fails leaves the point it started from: as scipy keeps
  // DE's result when its polish does not succeed.
  auto attempt = [refine](const std::vector<double>& from) {
    try {
      return refine(from);
    } catch (const Error& e) {
      if (e.code() != ErrorCode::kFitFailed) throw;
      FitResult failed;
      failed.x = from;
      failed.value = std::numeric_limits<double>::infinity();
      failed.message = e.what();
      return failed;
    }
  };
  return [attempt, start = std::move(start)](const std::vector<double>& x0) {
    FitResult best = attempt(x0);
    const FitResult other = attempt(start);
    const std::int64_t evaluations = best.evaluations + other.evaluations;
    if (other.value < best.value) best = other;
    best.evaluations = evaluations;
    return best;
  };
}

}  // namespace calib::fit_internal
