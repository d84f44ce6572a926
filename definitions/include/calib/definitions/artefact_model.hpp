// A fitted calibrator over a threshold grid (DESIGN section 8) as plain
// data: what `calib fit` produces, the artefact file holds, and `calib apply`,
// the runtime and the exporter use. The task is in the type: every parameter
// set is either a ClassificationCalibrator or a RegressionCalibrator, never a
// pair of both. Header-only C++17, standard library only.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "calib/definitions/maps.hpp"

namespace calib {

using maps::ClsMethod;
using maps::RegMethod;
using maps::Task;

enum class Scope { kGlobal, kClasswise };

inline constexpr int kNumOutputs = 7;  // x y z l w h yaw
inline constexpr std::array<std::string_view, kNumOutputs> kOutputNames = {"x", "y", "z", "l",
                                                                           "w", "h", "yaw"};

using SettingValue = std::variant<bool, std::int64_t, std::uint64_t, double, std::string>;
using Settings = std::map<std::string, SettingValue>;

// What a fit did: DESIGN section 7's record.
// One local search of the auto route: where it started (the start's name:
// "warm", "naive", "identity", "sobol-1", ...), the objective value it ended
// at, its evaluations, whether it converged, and whether its result is the
// one kept. `output` names the regression output (x ... yaw) it fitted;
// empty for a confidence fit.
struct StartRecord {
  std::string output;
  std::string start;
  double objective_value = 0.0;
  std::int64_t evaluations = 0;
  bool converged = false;
  bool kept = false;
};

struct FitRecord {
  std::string fitter;     // "auto", "de", "nlopt", "ceres", "pava", "binning"
  std::string objective;  // "nll", "brier", "mca", "gaussian-nll"
  Settings settings;
  std::uint64_t seed = 0;
  std::int64_t evaluations = 0;
  std::int64_t generations = 0;
  double objective_value = 0.0;
  bool converged = false;
  double seconds = 0.0;
  std::string message;
  // Regression: the objective value of each output (x y z l w h yaw).
  std::vector<double> output_values;
  // The auto route's local searches in the order they ran (all outputs'
  // for regression); empty for the other routes.
  std::vector<StartRecord> starts;
};

struct DensityStats {
  double mu = 0.0;
  double sigma = 1.0;
};

// The density standardisation of one fit (DESIGN section 4).
struct DensityStandardiser {
  // Per class; std::nullopt where the class had fewer than two calibration
  // detections or zero spread, which then use `pooled`.
  std::vector<std::optional<DensityStats>> per_class;
  // Over all calibration detections at the threshold.
  DensityStats pooled;

  // The statistics class `label` is standardised with: its own, or pooled.
  const DensityStats& StatsOf(int label) const {
    const auto& s = per_class[static_cast<std::size_t>(label)];
    return s ? *s : pooled;
  }
  double Z(int label, double density) const {
    const DensityStats& use = StatsOf(label);
    return maps::StandardisedDensity(density, use.mu, use.sigma);
  }
};

// Isotonic knots, with scikit-learn's IsotonicRegression(out_of_bounds="clip")
// prediction: linear interpolation, clipped to the end values.
struct IsotonicMap {
  std::vector<double> x, y;
  double Predict(double v) const { return maps::Interpolate(x.data(), y.data(), x.size(), v); }
};

// Histogram binning: `edges` are the B - 1 inner bin edges (a value v falls
// in bin #edges <= v), `values` the calibrated confidence of each bin.
struct HistogramMap {
  std::vector<double> edges, values;
  double Predict(double p) const {
    return maps::BinValue(edges.data(), edges.size(), values.data(), p);
  }
};

// One fitted confidence map: what a calibrator needs at run time.
struct ClassificationCalibrator {
  ClsMethod method = ClsMethod::kTS;
  double gamma = 0.2;
  std::vector<double> params;  // in the order of the method's traits
  IsotonicMap isotonic;        // methods of kind kIsotonic
  HistogramMap histogram;      // methods of kind kHistogram

  maps::TableView Table() const {
    switch (maps::TraitsOf(method).kind) {
      case maps::FitKind::kIsotonic: return {isotonic.x.data(), isotonic.x.size(), isotonic.y.data()};
      case maps::FitKind::kHistogram:
        return {histogram.edges.data(), histogram.edges.size(), histogram.values.data()};
      case maps::FitKind::kSmooth: break;
    }
    return {};
  }
  // Calibrated confidence of a detection with logit `l` and standardised
  // density deviation `z` (ignored by the density-free methods).
  double Apply(double l, double z) const {
    return maps::CalibratedConfidence(method, params.data(), Table(), l, z, gamma);
  }
};

// One fitted variance map: a parameter set per regression output.
struct RegressionCalibrator {
  RegMethod method = RegMethod::kTS;
  double gamma = 0.3;
  std::array<std::vector<double>, kNumOutputs> params;

  // Calibrated sigma^2 (or kappa for yaw) of output k.
  double Apply(int k, double v, double ego_dist, double z) const {
    return maps::CalibratedVariance(method, params[static_cast<std::size_t>(k)].data(), v,
                                    ego_dist, z, gamma);
  }
};

// A parameter set of either task.
using ParameterSet = std::variant<ClassificationCalibrator, RegressionCalibrator>;

struct ClassFit {
  ParameterSet set;               // the global one where fallback
  std::int64_t n = 0;             // calibration detections of the class
  bool fallback = false;          // too small: uses the global set
  std::optional<FitRecord> fit;   // absent where fallback
};

struct ThresholdFit {
  double threshold = 0.0;
  std::optional<DensityStandardiser> density;  // density-aware methods on raw density
  bool density_from_file = false;              // z_dens used as is
  ParameterSet global;
  std::int64_t n = 0;             // calibration detections (true positives for regression)
  std::vector<ClassFit> classes;  // class-wise scope: one per class
  FitRecord fit;                  // the global fit (aggregate for class-wise)

  // The parameter set that calibrates class `label` under `scope`.
  const ParameterSet& SetFor(Scope scope, int label) const {
    return scope == Scope::kClasswise ? classes[static_cast<std::size_t>(label)].set : global;
  }
};

struct ArtefactInput {
  std::string path, sha256, part;
  double calib_fraction = 0.4;
  std::int64_t n_detections = 0;
};

struct Artefact {
  std::string calib_version;
  std::variant<ClsMethod, RegMethod> method = ClsMethod::kTS;  // the task is its type
  Scope scope = Scope::kGlobal;
  double gamma = 0.2;
  std::vector<std::string> class_names;
  ArtefactInput input;
  std::vector<ThresholdFit> fits;

  Task task() const {
    return std::holds_alternative<ClsMethod>(method) ? Task::kClassification : Task::kRegression;
  }
  const maps::MethodTraits& traits() const {
    return std::visit([](auto m) -> const maps::MethodTraits& { return maps::TraitsOf(m); },
                      method);
  }
  std::string_view MethodName() const { return traits().name; }
  bool DensityAware() const { return traits().density_aware; }
  // The fit at exactly `threshold`, or nullptr.
  const ThresholdFit* FitAt(double threshold) const {
    for (const auto& f : fits)
      if (f.threshold == threshold) return &f;
    return nullptr;
  }
};

inline std::string_view ScopeName(Scope s) { return s == Scope::kGlobal ? "global" : "classwise"; }
inline std::string_view TaskName(Task t) {
  return t == Task::kClassification ? "classification" : "regression";
}

}  // namespace calib
