// calib runtime: applies a calib artefact (DESIGN section 8) inside a
// perception stack, one detection at a time.
//
// Header-only C++17; depends on the standard library and nlohmann-json only.
// Loading parses and checks the artefact and throws calib::runtime::LoadError
// with a message that names the source, the member and the fix. After that,
// every Calibrate call is noexcept, allocates nothing and reads flat tables:
// an out-of-range label or a NaN input gives NaN, never a crash.
//
// The formulas and their floating-point evaluation order are those of
// libcalib (calib apply), so the outputs agree to the last bit when built as
// calib is: without -ffast-math and with -ffp-contract=off (GCC fuses
// multiply-adds by default where the target has FMA, e.g. -march=native or
// aarch64, which moves results by an ulp or so).
//
//   auto cls = calib::runtime::ConfidenceCalibrator::FromFile("DA-TS.json", {0.3});
//   double s = cls.Calibrate(logit, label, density);
//   auto reg = calib::runtime::VarianceCalibrator::FromFile("reg.json", {0.3});
//   reg.Calibrate(var7, label, ego_dist, density, calibrated7);
#pragma once

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <limits>
#include <locale>
#include <nlohmann/json.hpp>

#include "calib/runtime_kernels.hpp"
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace calib::runtime {

// The artefact schema this runtime reads.
inline constexpr const char* kArtefactSchema = "calib.artefact";
inline constexpr int kArtefactSchemaVersion = 1;

// The seven regression outputs, in the order of every variance array.
inline constexpr int kNumOutputs = 7;
inline constexpr std::array<const char*, kNumOutputs> kOutputNames = {"x", "y", "z", "l",
                                                                       "w", "h", "yaw"};
// Calibrated variances are floored here, as libcalib does, to stay positive.
inline constexpr double kMinCalibratedVariance = 1e-12;

// A file or document that is not a usable artefact, or a threshold that is
// not in its grid. The message names the source and the member.
class LoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Task { kClassification, kRegression };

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

using nlohmann::json;

// Method names as libcalib parses them: case-insensitive, '-' and '_' ignored.
inline std::string MethodKey(const std::string& text) {
  std::string key;
  for (char c : text)
    if (c != '-' && c != '_') key += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return key;
}

// Reads one artefact with messages that name the source and the member.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const std::string& where, const std::string& what) const {
    throw LoadError(source_ + ": " + (where.empty() ? "" : where + ": ") + what);
  }

  const json& Member(const json& j, const std::string& where, const std::string& key) const {
    if (!j.is_object() || !j.contains(key)) Fail(where, "missing '" + key + "'");
    return j.at(key);
  }

  double Number(const json& j, const std::string& where) const {
    if (!j.is_number()) Fail(where, "must be a number");
    const double v = j.get<double>();
    if (!std::isfinite(v)) Fail(where, "must be finite");
    return v;
  }

  std::string String(const json& j, const std::string& where) const {
    if (!j.is_string()) Fail(where, "must be a string");
    return j.get<std::string>();
  }

  std::vector<double> Numbers(const json& j, const std::string& where) const {
    if (!j.is_array()) Fail(where, "must be an array of numbers");
    std::vector<double> out;
    out.reserve(j.size());
    for (std::size_t i = 0; i < j.size(); ++i)
      out.push_back(Number(j[i], where + "[" + std::to_string(i) + "]"));
    return out;
  }

  const std::string& source() const { return source_; }

 private:
  std::string source_;
};

struct DensityStats {
  double mu = 0.0, sigma = 1.0;
};

// What both calibrators read before their method's parameters.
struct Common {
  Task task = Task::kClassification;
  std::string method;      // as written
  std::string method_key;  // MethodKey of the method name
  bool classwise = false;
  double gamma = 0.0;
  std::vector<std::string> class_names;
  const json* fits = nullptr;  // the document's fits (only while loading)
  std::size_t chosen = 0;      // the index of the fit LoadOptions selects
  const json* fit = nullptr;   // the fit being read (only while loading)
  std::string fit_where;       // "fits[k]"
  double threshold = 0.0;
  DensityInput density_input = DensityInput::kIgnored;
  std::vector<DensityStats> density;  // per class where kRaw
};

// The fewest digits (up to 17) that read back as v: 0.1, not 0.10000000000000001.
// Streams in the classic locale, and no exceptions (a subnormal or huge v just
// takes more digits).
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

inline std::string Grid(const json& fits) {
  std::string out;
  for (std::size_t k = 0; k < fits.size(); ++k) {
    if (k) out += ",";
    if (fits[k].is_object() && fits[k].contains("threshold") && fits[k]["threshold"].is_number())
      out += Digits(fits[k]["threshold"].get<double>());
  }
  return out;
}

inline Common ReadCommon(const json& j, const Reader& r, const LoadOptions& options,
                         Task expected_task) {
  std::string invalid;
  if (!options.IsValid(&invalid)) r.Fail("LoadOptions", invalid);
  if (!j.is_object()) r.Fail("", "is not a JSON object; is it an artefact written by calib fit?");
  const std::string schema =
      j.contains("schema") && j["schema"].is_string() ? j["schema"].get<std::string>() : "";
  if (schema != kArtefactSchema)
    r.Fail("schema", "is '" + schema + "', not 'calib.artefact': this is not a calib artefact");
  const json& version = r.Member(j, "", "schema_version");
  if (!version.is_number_integer()) r.Fail("schema_version", "must be an integer");
  if (version.get<std::int64_t>() > kArtefactSchemaVersion)
    r.Fail("schema_version", "is " + version.dump() +
                                 ", newer than this runtime reads (1); update calib/runtime.hpp");
  if (version.get<std::int64_t>() < 1) r.Fail("schema_version", "must be >= 1");

  Common c;
  const std::string task = r.String(r.Member(j, "", "task"), "task");
  if (task == "classification") c.task = Task::kClassification;
  else if (task == "regression") c.task = Task::kRegression;
  else r.Fail("task", "is '" + task + "'; expected classification or regression");
  if (c.task != expected_task) {
    r.Fail("task", "is " + task + "; load it with " +
                       (c.task == Task::kClassification ? "ConfidenceCalibrator"
                                                        : "VarianceCalibrator"));
  }
  c.method = r.String(r.Member(j, "", "method"), "method");
  c.method_key = MethodKey(c.method);
  const std::string scope = r.String(r.Member(j, "", "scope"), "scope");
  if (scope == "classwise") c.classwise = true;
  else if (scope != "global") r.Fail("scope", "is '" + scope + "'; expected global or classwise");
  c.gamma = r.Number(r.Member(j, "", "gamma"), "gamma");
  if (!(c.gamma >= 0.0 && c.gamma < 1.0))
    r.Fail("gamma", "must lie in [0, 1) so that phi stays positive");
  const json& names = r.Member(j, "", "class_names");
  if (!names.is_array() || names.empty()) r.Fail("class_names", "must be a non-empty array");
  for (const auto& n : names) c.class_names.push_back(r.String(n, "class_names"));

  const json& fits = r.Member(j, "", "fits");
  if (!fits.is_array() || fits.empty()) r.Fail("fits", "must be a non-empty array");
  c.fits = &fits;
  std::vector<double> thresholds;
  for (std::size_t k = 0; k < fits.size(); ++k) {
    const std::string where = "fits[" + std::to_string(k) + "]";
    const double t = r.Number(r.Member(fits[k], where, "threshold"), where + ".threshold");
    if (std::find(thresholds.begin(), thresholds.end(), t) != thresholds.end())
      r.Fail(where + ".threshold", "repeats an earlier threshold");
    thresholds.push_back(t);
  }
  if (!options.threshold) {
    if (fits.size() != 1)
      r.Fail("fits", "holds " + std::to_string(fits.size()) +
                         " thresholds; choose one with LoadOptions::threshold (grid " + Grid(fits) +
                         ")");
    c.chosen = 0;
  } else {
    c.chosen = fits.size();
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < fits.size(); ++k) {
      const double gap = std::fabs(thresholds[k] - *options.threshold);
      if (gap <= options.threshold_tolerance && gap < best) {
        best = gap;
        c.chosen = k;
      }
    }
    if (c.chosen == fits.size()) {
      r.Fail("fits", "has no fit at threshold " + Digits(*options.threshold) + "; its grid is " +
                         Grid(fits));
    }
  }
  return c;
}

inline DensityStats ReadStats(const json& j, const Reader& r, const std::string& where) {
  DensityStats s;
  s.mu = r.Number(r.Member(j, where, "mu"), where + ".mu");
  s.sigma = r.Number(r.Member(j, where, "sigma"), where + ".sigma");
  if (!(s.sigma > 0.0)) r.Fail(where + ".sigma", "must be > 0");
  return s;
}

// Points `c` at fit k and reads what every method of it shares: the
// threshold, the fit record and, for density-aware methods, the density
// statistics (a class marked "pooled" uses density_pooled, as calib does).
inline void ReadFit(Common& c, const Reader& r, std::size_t k, bool density_aware) {
  c.fit = &(*c.fits)[k];
  c.fit_where = "fits[" + std::to_string(k) + "]";
  const json& f = *c.fit;
  c.threshold = r.Number(r.Member(f, c.fit_where, "threshold"), c.fit_where + ".threshold");
  const json& record = r.Member(f, c.fit_where, "fit");
  r.String(r.Member(record, c.fit_where + ".fit", "fitter"), c.fit_where + ".fit.fitter");
  r.String(r.Member(record, c.fit_where + ".fit", "objective"), c.fit_where + ".fit.objective");
  c.density_input = DensityInput::kIgnored;
  c.density.clear();
  if (!density_aware) return;
  const std::string src = f.contains("density_source")
                              ? r.String(f["density_source"], c.fit_where + ".density_source")
                              : std::string("density");
  if (src == "z_dens") {
    c.density_input = DensityInput::kStandardised;
  } else if (src == "density") {
    c.density_input = DensityInput::kRaw;
    const DensityStats pooled =
        ReadStats(r.Member(f, c.fit_where, "density_pooled"), r, c.fit_where + ".density_pooled");
    const json& per_class = r.Member(f, c.fit_where, "density");
    for (const auto& name : c.class_names) {
      const std::string w = c.fit_where + ".density." + name;
      if (!per_class.is_object() || !per_class.contains(name))
        r.Fail(c.fit_where + ".density", "missing class '" + name + "'");
      const json& entry = per_class[name];
      bool is_pooled = false;
      if (entry.is_object() && entry.contains("pooled")) {
        if (!entry["pooled"].is_boolean()) r.Fail(w + ".pooled", "must be true or false");
        is_pooled = entry["pooled"].get<bool>();
      }
      c.density.push_back(is_pooled ? pooled : ReadStats(entry, r, w));
    }
  } else {
    r.Fail(c.fit_where + ".density_source", "must be density or z_dens");
  }
}

// The global parameter object of the fit being read.
inline const json& GlobalSet(const Common& c, const Reader& r, std::string* where) {
  *where = c.fit_where + ".global";
  return r.Member(*c.fit, c.fit_where, "global");
}

// The parameter object of class c: the class's own in class-wise scope.
inline const json& ParameterSet(const Common& c, const Reader& r, std::size_t cls,
                                std::string* where) {
  if (!c.classwise) return GlobalSet(c, r, where);
  const json& classes = r.Member(*c.fit, c.fit_where, "classes");
  const std::string& name = c.class_names[cls];
  if (!classes.is_object() || !classes.contains(name))
    r.Fail(c.fit_where + ".classes", "missing class '" + name + "'");
  *where = c.fit_where + ".classes." + name;
  return classes[name];
}

inline double DeviationOf(DensityInput input, const DensityStats* stats, int label,
                          double density) noexcept {
  switch (input) {
    case DensityInput::kRaw: {
      const DensityStats& s = stats[label];
      return (density - s.mu) / s.sigma;
    }
    case DensityInput::kStandardised: return density;
    case DensityInput::kIgnored: return 0.0;
  }
  return 0.0;
}

// What both calibrators tell of the fit they loaded.
class FitInfo {
 public:
  bool classwise() const { return common_.classwise; }
  double gamma() const { return common_.gamma; }
  // The fit's threshold: detections with sigmoid(logit) >= threshold took part.
  double threshold() const { return common_.threshold; }
  DensityInput density_input() const { return common_.density_input; }
  const std::vector<std::string>& class_names() const { return common_.class_names; }
  int num_classes() const { return static_cast<int>(common_.class_names.size()); }
  // The label of a class name, or -1.
  int LabelOf(const std::string& name) const {
    const auto& n = common_.class_names;
    const auto it = std::find(n.begin(), n.end(), name);
    return it == n.end() ? -1 : static_cast<int>(it - n.begin());
  }

 protected:
  Common common_;
};

}  // namespace detail

// The JSON document of an artefact file.
inline nlohmann::json ReadArtefactFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw LoadError(path + ": cannot open the artefact (does it exist?)");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw LoadError(path + ": not valid JSON (" + e.what() +
                    "); the artefact is corrupted or truncated");
  }
}

// Calibrated confidences of a classification artefact at one threshold.
class ConfidenceCalibrator : public detail::FitInfo {
 public:
  enum class Method { kTS, kPS, kIR, kHB, kDATS, kDAPS, kDAIR };

  // Checks every fit of the artefact, as calib does, and keeps the one
  // `options` selects.
  static ConfidenceCalibrator FromJson(const nlohmann::json& artefact, const LoadOptions& options = {},
                                       const std::string& source = "artefact") {
    const detail::Reader r(source);
    detail::Common c = detail::ReadCommon(artefact, r, options, Task::kClassification);
    const Method method = ParseMethod(c, r);
    ConfidenceCalibrator chosen;
    for (std::size_t k = 0; k < c.fits->size(); ++k) {
      detail::ReadFit(c, r, k, method == Method::kDATS || method == Method::kDAPS ||
                                   method == Method::kDAIR);
      ConfidenceCalibrator candidate = Build(method, c, r);
      if (k == c.chosen) chosen = std::move(candidate);
    }
    chosen.common_.fits = chosen.common_.fit = nullptr;  // the document may not outlive it
    return chosen;
  }

  static ConfidenceCalibrator FromFile(const std::string& path, const LoadOptions& options = {}) {
    return FromJson(ReadArtefactFile(path), options, path);
  }

  // The calibrated confidence of one detection. `density` is read as
  // density_input() says (ignored by TS, PS, IR and HB). NaN where the label
  // is not in [0, num_classes()) or an input is NaN.
  double Calibrate(double logit, int label, double density = 0.0) const noexcept {
    if (label < 0 || static_cast<std::size_t>(label) >= entries_.size())
      return std::numeric_limits<double>::quiet_NaN();
    const Entry& e = entries_[static_cast<std::size_t>(label)];
    const double* p = e.params.data();
    const double z =
        detail::DeviationOf(common_.density_input, common_.density.data(), label, density);
    const double g = common_.gamma;
    switch (method_) {
      case Method::kTS: return detail::Sigmoid(logit / p[0]);
      case Method::kPS: return detail::Sigmoid(p[0] * logit + p[1]);
      case Method::kDATS: return detail::Sigmoid(logit / (p[0] * detail::Phi(g, p[1] * z)));
      case Method::kDAPS:
        return detail::Sigmoid(p[0] * logit * detail::Phi(g, p[2] * z) +
                               p[1] * detail::Phi(g, p[3] * z));
      case Method::kIR:
        return detail::Interpolate(table_x_.data() + e.begin, table_y_.data() + e.begin, e.size,
                                   detail::Sigmoid(logit));
      case Method::kHB:
        return detail::BinValue(table_x_.data() + e.begin, e.size, table_y_.data() + e.begin,
                                detail::Sigmoid(logit));
      case Method::kDAIR:
        return detail::Interpolate(table_x_.data() + e.begin, table_y_.data() + e.begin, e.size,
                                   p[0] * detail::Sigmoid(logit) + p[1] * z + p[2]);
    }
    return std::numeric_limits<double>::quiet_NaN();
  }

  // n detections at once; `density` may be null where density_input() is kIgnored.
  void CalibrateBatch(std::size_t n, const double* logit, const int* label, const double* density,
                      double* out) const noexcept {
    for (std::size_t i = 0; i < n; ++i)
      out[i] = Calibrate(logit[i], label[i], density ? density[i] : 0.0);
  }

  Method method() const { return method_; }
  // "TS", "PS", "IR", "HB", "DA-TS", "DA-PS", "DA-IR".
  const char* method_name() const { return MethodName(method_); }

  static const char* MethodName(Method m) {
    switch (m) {
      case Method::kTS: return "TS";
      case Method::kPS: return "PS";
      case Method::kIR: return "IR";
      case Method::kHB: return "HB";
      case Method::kDATS: return "DA-TS";
      case Method::kDAPS: return "DA-PS";
      case Method::kDAIR: return "DA-IR";
    }
    return "?";
  }

 private:
  struct Entry {
    std::array<double, 4> params{};
    std::size_t begin = 0, size = 0;  // the class's knots or bins in the tables
  };

  // The calibrator of the fit `c` points at; in class-wise scope the global
  // set is checked too (classes that fall back carry a copy of it).
  static ConfidenceCalibrator Build(Method method, const detail::Common& c, const detail::Reader& r) {
    ConfidenceCalibrator out;
    out.method_ = method;
    out.common_ = c;
    std::string where;
    if (c.classwise) {
      ConfidenceCalibrator scratch;
      scratch.method_ = method;
      scratch.ParseSet(detail::GlobalSet(c, r, &where), where, r);
    }
    for (std::size_t cls = 0; cls < c.class_names.size(); ++cls) {
      const nlohmann::json& set = detail::ParameterSet(c, r, cls, &where);
      out.entries_.push_back(out.ParseSet(set, where, r));
    }
    return out;
  }

  // One parameter set; its isotonic knots or histogram bins go to the tables.
  Entry ParseSet(const nlohmann::json& set, const std::string& where, const detail::Reader& r) {
    Entry e;
    const auto& names = ParameterNames(method_);
    const nlohmann::json& params = r.Member(set, where, "params");
    for (std::size_t p = 0; p < names.size(); ++p)
      e.params[p] = r.Number(r.Member(params, where + ".params", names[p]),
                             where + ".params." + names[p]);
    if ((method_ == Method::kTS || method_ == Method::kDATS) && !(e.params[0] > 0.0))
      r.Fail(where + ".params.T", "temperature must be > 0");
    if (method_ == Method::kIR || method_ == Method::kDAIR) {
      const nlohmann::json& iso = r.Member(set, where, "isotonic");
      const auto x = r.Numbers(r.Member(iso, where + ".isotonic", "x"), where + ".isotonic.x");
      const auto y = r.Numbers(r.Member(iso, where + ".isotonic", "y"), where + ".isotonic.y");
      if (x.empty() || x.size() != y.size())
        r.Fail(where + ".isotonic", "x and y must be non-empty and of equal length");
      for (std::size_t i = 0; i < y.size(); ++i) {
        if (!(y[i] >= 0.0 && y[i] <= 1.0)) r.Fail(where + ".isotonic.y", "values must lie in [0, 1]");
        if (i > 0 && (x[i] < x[i - 1] || y[i] < y[i - 1]))
          r.Fail(where + ".isotonic", "x and y must be non-decreasing");
      }
      e.begin = table_x_.size();
      table_x_.insert(table_x_.end(), x.begin(), x.end());
      table_y_.insert(table_y_.end(), y.begin(), y.end());
      e.size = x.size();
    }
    if (method_ == Method::kHB) {
      const nlohmann::json& h = r.Member(set, where, "histogram");
      const auto edges =
          r.Numbers(r.Member(h, where + ".histogram", "edges"), where + ".histogram.edges");
      const auto values =
          r.Numbers(r.Member(h, where + ".histogram", "values"), where + ".histogram.values");
      for (double v : values)
        if (!(v >= 0.0 && v <= 1.0)) r.Fail(where + ".histogram.values", "values must lie in [0, 1]");
      if (values.size() != edges.size() + 1)
        r.Fail(where + ".histogram", "needs one more value than inner edges");
      for (std::size_t i = 1; i < edges.size(); ++i)
        if (edges[i] < edges[i - 1]) r.Fail(where + ".histogram.edges", "must be non-decreasing");
      // Edges go to table_x_ and values to table_y_, both from `begin`;
      // table_x_ gets one padding entry so that the two stay aligned.
      e.begin = table_x_.size();
      table_x_.insert(table_x_.end(), edges.begin(), edges.end());
      table_x_.push_back(0.0);
      table_y_.insert(table_y_.end(), values.begin(), values.end());
      e.size = edges.size();
    }
    return e;
  }

  static Method ParseMethod(const detail::Common& c, const detail::Reader& r) {
    for (Method m : {Method::kTS, Method::kPS, Method::kIR, Method::kHB, Method::kDATS,
                     Method::kDAPS, Method::kDAIR})
      if (detail::MethodKey(MethodName(m)) == c.method_key) return m;
    r.Fail("method", "'" + c.method + "' is not a classification method (TS, PS, IR, HB, DA-TS, DA-PS, DA-IR)");
  }

  static const std::vector<std::string>& ParameterNames(Method m) {
    static const std::vector<std::string> ts = {"T"}, ps = {"a", "b"}, none = {},
                                          dats = {"T", "s_T"}, daps = {"a", "b", "s_a", "s_b"},
                                          dair = {"w_s", "w_d", "b"};
    switch (m) {
      case Method::kTS: return ts;
      case Method::kPS: return ps;
      case Method::kDATS: return dats;
      case Method::kDAPS: return daps;
      case Method::kDAIR: return dair;
      case Method::kIR:
      case Method::kHB: return none;
    }
    return none;
  }

  Method method_ = Method::kTS;
  std::vector<Entry> entries_;         // one per class
  std::vector<double> table_x_, table_y_;  // isotonic knots, or histogram edges and values
};

// Calibrated variances (kappa for yaw) of a regression artefact at one threshold.
class VarianceCalibrator : public detail::FitInfo {
 public:
  enum class Method { kDepth, kTS, kDATS };

  // Checks every fit of the artefact, as calib does, and keeps the one
  // `options` selects.
  static VarianceCalibrator FromJson(const nlohmann::json& artefact, const LoadOptions& options = {},
                                     const std::string& source = "artefact") {
    const detail::Reader r(source);
    detail::Common c = detail::ReadCommon(artefact, r, options, Task::kRegression);
    Method method = Method::kTS;
    if (c.method_key == "DEPTH") method = Method::kDepth;
    else if (c.method_key == "TS") method = Method::kTS;
    else if (c.method_key == "DATS") method = Method::kDATS;
    else r.Fail("method", "'" + c.method + "' is not a regression method (Depth, TS, DA-TS)");
    VarianceCalibrator chosen;
    for (std::size_t k = 0; k < c.fits->size(); ++k) {
      detail::ReadFit(c, r, k, method == Method::kDATS);
      VarianceCalibrator candidate;
      candidate.method_ = method;
      candidate.common_ = c;
      std::string where;
      if (c.classwise) candidate.ParseSet(detail::GlobalSet(c, r, &where), where, r);
      for (std::size_t cls = 0; cls < c.class_names.size(); ++cls) {
        const nlohmann::json& set = detail::ParameterSet(c, r, cls, &where);
        candidate.entries_.push_back(candidate.ParseSet(set, where, r));
      }
      if (k == c.chosen) chosen = std::move(candidate);
    }
    chosen.common_.fits = chosen.common_.fit = nullptr;  // the document may not outlive it
    return chosen;
  }

  static VarianceCalibrator FromFile(const std::string& path, const LoadOptions& options = {}) {
    return FromJson(ReadArtefactFile(path), options, path);
  }

  // Calibrates the seven outputs of one detection: `var` holds sigma^2 of
  // x, y, z, l, w, h and the yaw concentration kappa; `out` receives the
  // calibrated ones (may alias `var`). `ego_dist` is read by Depth only,
  // `density` as density_input() says. NaN outputs where the label is not in
  // [0, num_classes()).
  void Calibrate(const double* var, int label, double ego_dist, double density,
                 double* out) const noexcept {
    if (label < 0 || static_cast<std::size_t>(label) >= entries_.size()) {
      for (int k = 0; k < kNumOutputs; ++k) out[k] = std::numeric_limits<double>::quiet_NaN();
      return;
    }
    const Entry& e = entries_[static_cast<std::size_t>(label)];
    const double z =
        detail::DeviationOf(common_.density_input, common_.density.data(), label, density);
    for (int k = 0; k < kNumOutputs; ++k) {
      const double* p = e.params[static_cast<std::size_t>(k)].data();
      double v = 0.0;
      switch (method_) {
        case Method::kDepth: v = p[0] * ego_dist + p[1]; break;
        case Method::kTS: v = var[k] / p[0]; break;
        case Method::kDATS: v = (p[0] * var[k] + p[1]) * detail::Phi(common_.gamma, p[2] * z); break;
      }
      out[k] = std::max(v, kMinCalibratedVariance);
    }
  }

  // n detections at once; `var` and `out` are row-major n x 7. `ego_dist`
  // may be null except for Depth, `density` where density_input() is kIgnored.
  void CalibrateBatch(std::size_t n, const double* var, const int* label, const double* ego_dist,
                      const double* density, double* out) const noexcept {
    for (std::size_t i = 0; i < n; ++i)
      Calibrate(var + kNumOutputs * i, label[i], ego_dist ? ego_dist[i] : 0.0,
                density ? density[i] : 0.0, out + kNumOutputs * i);
  }

  Method method() const { return method_; }
  // "Depth", "TS", "DA-TS".
  const char* method_name() const { return MethodName(method_); }

  static const char* MethodName(Method m) {
    switch (m) {
      case Method::kDepth: return "Depth";
      case Method::kTS: return "TS";
      case Method::kDATS: return "DA-TS";
    }
    return "?";
  }

 private:
  struct Entry {
    std::array<std::array<double, 3>, kNumOutputs> params{};
  };

  // One parameter set: the method's parameters for each of the seven outputs.
  Entry ParseSet(const nlohmann::json& set, const std::string& where, const detail::Reader& r) const {
    Entry e;
    const auto& names = ParameterNames(method_);
    const nlohmann::json& params = r.Member(set, where, "params");
    for (std::size_t k = 0; k < static_cast<std::size_t>(kNumOutputs); ++k) {
      const std::string output = kOutputNames[k];
      const std::string wo = where + ".params." + output;
      const nlohmann::json& po = r.Member(params, where + ".params", output);
      for (std::size_t p = 0; p < names.size(); ++p)
        e.params[k][p] = r.Number(r.Member(po, wo, names[p]), wo + "." + names[p]);
      if (method_ == Method::kTS && !(e.params[k][0] > 0.0)) r.Fail(wo + ".T", "temperature must be > 0");
    }
    return e;
  }

  static const std::vector<std::string>& ParameterNames(Method m) {
    static const std::vector<std::string> depth = {"a", "b"}, ts = {"T"},
                                          dats = {"s", "b", "s_sigma"};
    switch (m) {
      case Method::kDepth: return depth;
      case Method::kTS: return ts;
      case Method::kDATS: return dats;
    }
    return ts;
  }

  Method method_ = Method::kTS;
  std::vector<Entry> entries_;  // one per class
};

// The task of an artefact document, to choose the calibrator that loads it.
inline Task ArtefactTask(const nlohmann::json& artefact, const std::string& source = "artefact") {
  const detail::Reader r(source);
  const std::string task = r.String(r.Member(artefact, "", "task"), "task");
  if (task == "classification") return Task::kClassification;
  if (task == "regression") return Task::kRegression;
  r.Fail("task", "is '" + task + "'; expected classification or regression");
}

}  // namespace calib::runtime
