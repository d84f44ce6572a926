// calib runtime: applies a calib artefact (DESIGN section 8) inside a
// perception stack, one detection at a time.
//
// Header-only C++17; depends on the standard library and nlohmann-json only.
// Loading parses and checks the artefact with calib's own parser
// (calib/definitions/artefact_reader.hpp) and throws
// calib::runtime::LoadError with a message that names the source, the member
// and the fix. After that, every Calibrate call is noexcept, allocates
// nothing and reads flat tables: an out-of-range label or a NaN input gives
// NaN, never a crash.
//
// The maps are calib's one definition (calib/definitions/maps.hpp), so the
// outputs agree with `calib apply` to the last bit when built as calib is:
// without -ffast-math and with -ffp-contract=off (GCC fuses multiply-adds by
// default where the target has FMA, e.g. -march=native or aarch64, which
// moves results by an ulp or so).
//
//   auto cls = calib::runtime::ConfidenceCalibrator::FromFile("DA-TS.json", {0.3});
//   double s = cls.Calibrate(logit, label, density);
//   auto reg = calib::runtime::VarianceCalibrator::FromFile("reg.json", {0.3});
//   reg.Calibrate(var7, label, ego_dist, density, calibrated7);
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <limits>
#include <locale>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "calib/definitions/artefact_reader.hpp"
#include "calib/definitions/maps.hpp"

namespace calib::runtime {

using calib::kArtefactSchema;
using calib::kArtefactSchemaVersion;
using calib::kNumOutputs;
using calib::kOutputNames;
using calib::maps::kMinCalibratedVariance;
using Task = calib::maps::Task;

// A file or document that is not a usable artefact, or a threshold that is
// not in its grid. The message names the source and the member.
class LoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// What the `density` argument of Calibrate means for a loaded artefact.
enum class DensityInput {
  kIgnored,       // the method does not use density
  kRaw,           // the detector's normalised density q'; standardised with the
                  // artefact's per-class calibration statistics
  kStandardised,  // z_dens itself: the artefact was fitted on a file carrying z_dens
};

struct LoadOptions {
  // The fit to load. Unset: the artefact must hold exactly one fit.
  std::optional<double> threshold;
  // A requested threshold matches a fit within this distance, so that 0.1 + 0.2
  // finds the fit at 0.3. Grids are rounded to 1e-12, so any value below half
  // their spacing is safe; 0 demands the exact double, as `calib apply` does.
  double threshold_tolerance = 1e-9;
  // The sha256 of the density model (calib density fit) the deployment
  // scores its queries with. Set: an artefact whose density-aware fit was
  // fitted on another model's density, or on a density no model scored, is
  // refused. Unset: not checked (density_model_sha256() tells).
  std::optional<std::string> density_model_sha256{};

  bool IsValid(std::string* error) const {
    if (threshold && !std::isfinite(*threshold)) {
      if (error) *error = "threshold must be finite";
      return false;
    }
    if (!(threshold_tolerance >= 0.0) || !std::isfinite(threshold_tolerance)) {
      if (error) *error = "threshold_tolerance must be finite and >= 0";
      return false;
    }
    return true;
  }
};

namespace detail {

// The fewest digits (up to 17) that read back as v: 0.1, not 0.10000000000000001.
inline std::string Digits(double v) {
  for (int precision = 1;; ++precision) {
    std::ostringstream out;
    out.imbue(std::locale::classic());
    out.precision(precision);
    out << v;
    std::istringstream in(out.str());
    in.imbue(std::locale::classic());
    double back = 0.0;
    in >> back;
    if (precision >= 17 || (!in.fail() && back == v)) return out.str();
  }
}

inline std::string Grid(const Artefact& a) {
  std::string out;
  for (const ThresholdFit& f : a.fits) {
    // Appended piecewise: `"," + string` trips GCC 12's -Wrestrict false positive.
    if (!out.empty()) out += ',';
    out += Digits(f.threshold);
  }
  return out;
}

// Parses and checks the document as calib does, for the task expected.
inline Artefact Load(const nlohmann::json& j, const std::string& source, const LoadOptions& options,
                     Task expected) {
  std::string invalid;
  if (!options.IsValid(&invalid)) throw LoadError(source + ": LoadOptions: " + invalid);
  // The task first: a document for the other calibrator says so, whatever else it holds.
  const auto task = j.is_object() ? j.find("task") : j.end();
  if (task != j.end() && task->is_string()) {
    const std::string text = task->get<std::string>();
    const Task other = expected == Task::kClassification ? Task::kRegression : Task::kClassification;
    if (text == TaskName(other))
      throw LoadError(source + ": task: is " + text + "; load it with " +
                      (other == Task::kClassification ? "ConfidenceCalibrator" : "VarianceCalibrator"));
  }
  Artefact a;
  try {
    a = calib::ArtefactFromJson(j, source);
  } catch (const calib::Error& e) {
    throw LoadError(e.what());
  } catch (const nlohmann::json::exception& e) {
    throw LoadError(source + ": malformed artefact (" + e.what() + ")");
  }
  return a;
}

// Refuses a density-aware fit whose density another model scored than the
// one LoadOptions::density_model_sha256 names.
inline void CheckDensityModel(const Artefact& a, const ThresholdFit& f, const LoadOptions& options,
                              const std::string& source) {
  if (!options.density_model_sha256 || !a.DensityAware()) return;
  const std::string& want = *options.density_model_sha256;
  if (!maps::TraitsOf(f.z_source).records_model || !a.density_model)
    throw LoadError(source + ": density_source: is " + maps::TraitsOf(f.z_source).name +
                    ", a density no model scored, but LoadOptions::density_model_sha256 expects the "
                    "density of model " + want + "; fit the artefact on that model's density");
  if (a.density_model->sha256 != want)
    throw LoadError(source + ": density_model.sha256: is " + a.density_model->sha256 +
                    ", but the deployed density model is " + want +
                    "; fit the artefact on the density of the deployed model");
}

// The fit LoadOptions selects: the one fit, or the nearest within tolerance.
inline const ThresholdFit& Choose(const Artefact& a, const LoadOptions& options,
                                  const std::string& source) {
  if (!options.threshold) {
    if (a.fits.size() != 1)
      throw LoadError(source + ": fits: holds " + std::to_string(a.fits.size()) +
                      " thresholds; choose one with LoadOptions::threshold (grid " + Grid(a) + ")");
    return a.fits.front();
  }
  const ThresholdFit* chosen = nullptr;
  double best = std::numeric_limits<double>::infinity();
  for (const ThresholdFit& f : a.fits) {
    const double gap = std::fabs(f.threshold - *options.threshold);
    if (gap <= options.threshold_tolerance && gap < best) {
      best = gap;
      chosen = &f;
    }
  }
  if (!chosen)
    throw LoadError(source + ": fits: has no fit at threshold " + Digits(*options.threshold) +
                    "; its grid is " + Grid(a));
  return *chosen;
}

// What both calibrators tell of the fit they loaded.
class FitInfo {
 public:
  bool classwise() const { return classwise_; }
  double gamma() const { return gamma_; }
  // The fit's threshold: detections with sigmoid(logit) >= threshold took part.
  double threshold() const { return threshold_; }
  DensityInput density_input() const { return density_input_; }
  // Where the fit's density is scored by a density model: that model file's
  // sha256 (the deployment must score its queries with it); else empty.
  const std::string& density_model_sha256() const { return density_model_sha256_; }
  const std::vector<std::string>& class_names() const { return class_names_; }
  int num_classes() const { return static_cast<int>(class_names_.size()); }
  // The label of a class name, or -1.
  int LabelOf(const std::string& name) const {
    const auto it = std::find(class_names_.begin(), class_names_.end(), name);
    return it == class_names_.end() ? -1 : static_cast<int>(it - class_names_.begin());
  }

 protected:
  void Init(const Artefact& a, const ThresholdFit& f) {
    classwise_ = a.scope == Scope::kClasswise;
    gamma_ = a.gamma;
    threshold_ = f.threshold;
    class_names_ = a.class_names;
    const maps::ZSourceTraits& z = maps::TraitsOf(f.z_source);
    density_input_ = !a.DensityAware() ? DensityInput::kIgnored
                     : z.standardised  ? DensityInput::kRaw
                                       : DensityInput::kStandardised;
    density_model_sha256_ = a.DensityAware() && z.records_model && a.density_model ? a.density_model->sha256 : "";
    stats_.clear();
    if (density_input_ == DensityInput::kRaw)
      for (int c = 0; c < num_classes(); ++c) stats_.push_back(f.density->StatsOf(c));
  }
  // z of a detection of class `label` (valid) as density_input() says.
  double Deviation(int label, double density) const noexcept {
    switch (density_input_) {
      case DensityInput::kRaw: {
        const DensityStats& s = stats_[static_cast<std::size_t>(label)];
        return maps::StandardisedDensity(density, s.mu, s.sigma);
      }
      case DensityInput::kStandardised: return density;
      case DensityInput::kIgnored: return 0.0;
    }
    return 0.0;
  }
  bool ValidLabel(int label) const noexcept { return label >= 0 && label < num_classes(); }

  bool classwise_ = false;
  double gamma_ = 0.0, threshold_ = 0.0;
  std::vector<std::string> class_names_;
  DensityInput density_input_ = DensityInput::kIgnored;
  std::string density_model_sha256_;
  std::vector<DensityStats> stats_;  // per class where kRaw
};

}  // namespace detail

inline nlohmann::json ReadArtefactFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw LoadError(path + ": cannot open the artefact (does it exist?)");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw LoadError(path + ": not valid JSON (" + e.what() +
                    "); the artefact is corrupted or truncated");
  }
}

// Calibrated confidences of a classification artefact at one threshold.
class ConfidenceCalibrator : public detail::FitInfo {
 public:
  using Method = calib::ClsMethod;

  // Checks every fit of the artefact, as calib does, and keeps the one
  // `options` selects.
  static ConfidenceCalibrator FromJson(const nlohmann::json& artefact, const LoadOptions& options = {},
                                       const std::string& source = "artefact") {
    const Artefact a = detail::Load(artefact, source, options, Task::kClassification);
    const ThresholdFit& f = detail::Choose(a, options, source);
    detail::CheckDensityModel(a, f, options, source);
    ConfidenceCalibrator out;
    out.Init(a, f);
    out.method_ = std::get<Method>(a.method);
    for (int c = 0; c < out.num_classes(); ++c) {
      const auto& set = std::get<ClassificationCalibrator>(f.SetFor(a.scope, c));
      const maps::TableView t = set.Table();
      Entry e;
      e.params = out.params_.size();
      e.x = out.x_.size();
      e.x_size = t.x_size;
      out.params_.insert(out.params_.end(), set.params.begin(), set.params.end());
      out.x_.insert(out.x_.end(), t.x, t.x + t.x_size);
      e.y = out.y_.size();
      const maps::FitKind kind = maps::TraitsOf(out.method_).kind;
      const std::size_t y_size = kind == maps::FitKind::kSmooth      ? 0
                                 : kind == maps::FitKind::kHistogram ? t.x_size + 1
                                                                     : t.x_size;
      out.y_.insert(out.y_.end(), t.y, t.y + y_size);
      out.entries_.push_back(e);
    }
    return out;
  }

  static ConfidenceCalibrator FromFile(const std::string& path, const LoadOptions& options = {}) {
    return FromJson(ReadArtefactFile(path), options, path);
  }

  // The calibrated confidence of one detection. `density` is read as
  // density_input() says (ignored by the density-free methods). NaN where the
  // label is not in [0, num_classes()) or an input is NaN.
  double Calibrate(double logit, int label, double density = 0.0) const noexcept {
    if (!ValidLabel(label)) return std::numeric_limits<double>::quiet_NaN();
    const Entry& e = entries_[static_cast<std::size_t>(label)];
    const maps::TableView table{x_.data() + e.x, e.x_size, y_.data() + e.y};
    return maps::CalibratedConfidence(method_, params_.data() + e.params, table, logit,
                                      Deviation(label, density), gamma_);
  }

  // n detections at once; `density` may be null where density_input() is kIgnored.
  void CalibrateBatch(std::size_t n, const double* logit, const int* label, const double* density,
                      double* out) const noexcept {
    for (std::size_t i = 0; i < n; ++i)
      out[i] = Calibrate(logit[i], label[i], density ? density[i] : 0.0);
  }

  Method method() const { return method_; }
  // The method's name as calib writes it ("TS", "DA-PS", ...).
  const char* method_name() const { return MethodName(method_); }
  static const char* MethodName(Method m) { return maps::TraitsOf(m).name; }

 private:
  struct Entry {
    std::size_t params = 0;          // the class's parameters in params_
    std::size_t x = 0, x_size = 0;   // its knots or inner edges in x_
    std::size_t y = 0;               // its knot values or bin values in y_
  };

  Method method_ = Method::kTS;
  std::vector<Entry> entries_;  // one per class
  std::vector<double> params_, x_, y_;
};

// Calibrated variances (kappa for yaw) of a regression artefact at one threshold.
class VarianceCalibrator : public detail::FitInfo {
 public:
  using Method = calib::RegMethod;

  // Checks every fit of the artefact, as calib does, and keeps the one
  // `options` selects.
  static VarianceCalibrator FromJson(const nlohmann::json& artefact, const LoadOptions& options = {},
                                     const std::string& source = "artefact") {
    const Artefact a = detail::Load(artefact, source, options, Task::kRegression);
    const ThresholdFit& f = detail::Choose(a, options, source);
    detail::CheckDensityModel(a, f, options, source);
    VarianceCalibrator out;
    out.Init(a, f);
    out.method_ = std::get<Method>(a.method);
    out.num_params_ = static_cast<std::size_t>(maps::TraitsOf(out.method_).num_params);
    for (int c = 0; c < out.num_classes(); ++c) {
      const auto& set = std::get<RegressionCalibrator>(f.SetFor(a.scope, c));
      for (const auto& p : set.params) out.params_.insert(out.params_.end(), p.begin(), p.end());
    }
    return out;
  }

  static VarianceCalibrator FromFile(const std::string& path, const LoadOptions& options = {}) {
    return FromJson(ReadArtefactFile(path), options, path);
  }

  // Calibrates the seven outputs of one detection: `var` holds sigma^2 of
  // x, y, z, l, w, h and the yaw concentration kappa; `out` receives the
  // calibrated ones (may alias `var`). `var` is not read by methods that
  // ignore it (Depth), `ego_dist` only by methods that use it, `density` as
  // density_input() says. NaN outputs where the label is not in [0, num_classes()).
  void Calibrate(const double* var, int label, double ego_dist, double density,
                 double* out) const noexcept {
    if (!ValidLabel(label)) {
      for (int k = 0; k < kNumOutputs; ++k) out[k] = std::numeric_limits<double>::quiet_NaN();
      return;
    }
    const double z = Deviation(label, density);
    const bool reads_var = !maps::TraitsOf(method_).ignores_variance;
    const double* p = params_.data() + static_cast<std::size_t>(label) * kNumOutputs * num_params_;
    for (int k = 0; k < kNumOutputs; ++k)
      out[k] = maps::CalibratedVariance(method_, p + static_cast<std::size_t>(k) * num_params_,
                                        reads_var ? var[k] : 0.0, ego_dist, z, gamma_);
  }

  // n detections at once; `var` and `out` are row-major n x 7. `ego_dist`
  // may be null for methods that do not use it, `density` where
  // density_input() is kIgnored.
  void CalibrateBatch(std::size_t n, const double* var, const int* label, const double* ego_dist,
                      const double* density, double* out) const noexcept {
    for (std::size_t i = 0; i < n; ++i)
      Calibrate(var + kNumOutputs * i, label[i], ego_dist ? ego_dist[i] : 0.0,
                density ? density[i] : 0.0, out + kNumOutputs * i);
  }

  Method method() const { return method_; }
  const char* method_name() const { return MethodName(method_); }
  static const char* MethodName(Method m) { return maps::TraitsOf(m).name; }

 private:
  Method method_ = Method::kTS;
  std::size_t num_params_ = 0;
  std::vector<double> params_;  // class, output, parameter
};

// The task of an artefact document, to choose the calibrator that loads it.
inline Task ArtefactTask(const nlohmann::json& artefact, const std::string& source = "artefact") {
  const auto it = artefact.is_object() ? artefact.find("task") : artefact.end();
  const std::string task = it != artefact.end() && it->is_string() ? it->get<std::string>() : "";
  if (task == "classification") return Task::kClassification;
  if (task == "regression") return Task::kRegression;
  throw LoadError(source + ": task: is '" + task + "'; expected classification or regression");
}

}  // namespace calib::runtime
