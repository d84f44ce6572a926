// A fitted calibrator over a threshold grid (DESIGN section 8), as data.
// io/ reads and writes it as JSON; libcalib applies it.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "calib/calibrators.hpp"
#include "calib/density.hpp"
#include "calib/detections.hpp"
#include "calib/variance_maps.hpp"

namespace calib {

enum class Task { kClassification, kRegression };
enum class Scope { kGlobal, kClasswise };

using SettingValue = std::variant<bool, std::int64_t, std::uint64_t, double, std::string>;
using Settings = std::map<std::string, SettingValue>;

// What a fit did: DESIGN section 7's record.
struct FitRecord {
  std::string fitter;     // "de", "nlopt", "ceres", "closed-form"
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
};

struct ClassFit {
  ClassificationCalibrator calibrator;  // the global one where fallback
  RegressionCalibrator reg;             // regression artefacts
  std::int64_t n = 0;                   // calibration detections of the class
  bool fallback = false;                // too small: uses the global set
  std::optional<FitRecord> fit;         // absent where fallback
};

struct ThresholdFit {
  double threshold = 0.0;
  std::optional<DensityStandardiser> density;  // density-aware methods only
  bool density_from_file = false;              // z_dens used as is
  ClassificationCalibrator global;
  RegressionCalibrator reg_global;  // regression artefacts
  std::int64_t n = 0;               // calibration detections (true positives for regression)
  std::vector<ClassFit> classes;  // class-wise scope: one per class
  FitRecord fit;                  // the global fit (aggregate for class-wise)
};

struct ArtefactInput {
  std::string path, sha256, part;
  double calib_fraction = 0.4;
  std::int64_t n_detections = 0;
};

struct Artefact {
  std::string calib_version;
  Task task = Task::kClassification;
  ClsMethod method = ClsMethod::kTS;     // classification artefacts
  RegMethod reg_method = RegMethod::kTS;  // regression artefacts
  Scope scope = Scope::kGlobal;
  double gamma = 0.2;
  std::vector<std::string> class_names;
  ArtefactInput input;
  std::vector<ThresholdFit> fits;

  // The fit at exactly `threshold`, or nullptr.
  const ThresholdFit* FitAt(double threshold) const;
  // "DA-TS" etc. of the task's method.
  std::string_view MethodName() const;
  bool DensityAware() const;
};

// The calibrated confidence of one detection under the fit `f`: picks the
// class's parameter set (class-wise scope) and standardises the density
// with the fit's statistics unless `z_from_file` is given.
double ApplyClassification(const Artefact& a, const ThresholdFit& f, int label, double logit,
                           std::optional<double> density, std::optional<double> z_from_file);

// Calibrated confidences of `rows` of `d` under fit `f`. Throws a kInvalidData
// Error (naming `source`) when a density-aware artefact meets a file without
// density or z_dens, or the class names differ from the artefact's.
Eigen::ArrayXd CalibratedConfidences(const Artefact& a, const ThresholdFit& f, const Detections& d,
                                     const std::vector<Eigen::Index>& rows,
                                     const std::string& source);

// Calibrated variances (kappa in column 6) of `rows` of `d` under the
// regression fit `f`. Throws kInvalidData (naming `source`) when the file
// lacks `var`, `ego_dist` (Depth) or density (DA-TS).
BoxArray CalibratedVariances(const Artefact& a, const ThresholdFit& f, const Detections& d,
                             const std::vector<Eigen::Index>& rows, const std::string& source);

// Checks that the artefact was fitted for the classes of `d`.
void CheckSameClasses(const Artefact& a, const Detections& d, const std::string& source);

std::string_view ScopeName(Scope s);
std::string_view TaskName(Task t);

}  // namespace calib
