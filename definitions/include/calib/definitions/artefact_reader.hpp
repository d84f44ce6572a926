// The one artefact parser (DESIGN section 8), shared by calib's io layer and
// the deployment runtime: a JSON document in, a checked calib::Artefact out.
//
// Every rule is checked here once: schema and version (newer is rejected),
// task, method (from the method table), scope, gamma, class names, every
// fit's threshold, density statistics, parameter sets (names and domains
// from the method's traits, isotonic knots, histogram bins) and fit record,
// and that no parameter set gives a non-finite output on probe inputs (a
// degenerate fit is refused when read, not when applied). Failures throw
// calib::Error with ErrorCode::kInvalidData and a message naming the source,
// the member and the rule.
//
// Header-only C++17; standard library and nlohmann-json.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <locale>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "calib/definitions/artefact_model.hpp"
#include "calib/definitions/error.hpp"

namespace calib {

inline constexpr const char* kArtefactSchema = "calib.artefact";
inline constexpr int kArtefactSchemaVersion = 1;

namespace artefact_reader {

using nlohmann::json;

// Reads one document with messages that name the source and the member.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const std::string& where, const std::string& what) const {
    throw Error(ErrorCode::kInvalidData,
                source_ + ": " + (where.empty() ? "" : where + ": ") + what);
  }

  const json& Member(const json& j, const std::string& where, const std::string& key) const {
    if (!j.is_object()) Fail(where, "must be a JSON object");
    const auto it = j.find(key);
    if (it == j.end()) Fail(where, "missing '" + key + "'");
    return *it;
  }
  const json* Optional(const json& j, const std::string& key) const {
    const auto it = j.find(key);
    return it == j.end() || it->is_null() ? nullptr : &*it;
  }

  double Number(const json& j, const std::string& where) const {
    if (!j.is_number()) Fail(where, "must be a number");
    const double v = j.get<double>();
    if (!std::isfinite(v)) Fail(where, "must be finite");
    return v;
  }
  std::int64_t Count(const json& j, const std::string& where) const {
    if (!j.is_number_integer() || (j.is_number_unsigned() && j.get<std::uint64_t>() >
                                                             static_cast<std::uint64_t>(
                                                                 std::numeric_limits<std::int64_t>::max())))
      Fail(where, "must be an integer");
    const std::int64_t v = j.get<std::int64_t>();
    if (v < 0) Fail(where, "must be >= 0");
    return v;
  }
  std::string String(const json& j, const std::string& where) const {
    if (!j.is_string()) Fail(where, "must be a string");
    return j.get<std::string>();
  }
  bool Boolean(const json& j, const std::string& where) const {
    if (!j.is_boolean()) Fail(where, "must be true or false");
    return j.get<bool>();
  }
  std::vector<double> Numbers(const json& j, const std::string& where) const {
    if (!j.is_array()) Fail(where, "must be an array of numbers");
    std::vector<double> out;
    out.reserve(j.size());
    for (std::size_t i = 0; i < j.size(); ++i)
      out.push_back(Number(j[i], where + "[" + std::to_string(i) + "]"));
    return out;
  }

 private:
  std::string source_;
};

// The interval each parameter of a set must lie in: the bounds its fit
// searched. Bounds that scale with the fitting data (regression's
// BoundScale, docs/fitting.md) are known here only by sign: a zero bound
// stays zero, a negative one negative and a positive one positive.
struct ParameterLimits {
  std::vector<double> lower, upper;
};

// The method's default bounds, with those that `bounds` names ("T=0.05:20,
// s_T=-10:10", as a fit records its search bounds) in their place.
inline ParameterLimits LimitsOf(const Reader& r, const maps::MethodTraits& t, const std::string& bounds,
                                const std::string& where) {
  ParameterLimits l;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (int j = 0; j < t.num_params; ++j) {
    const maps::ParameterTraits& p = t.params[static_cast<std::size_t>(j)];
    const bool fixed = p.scale == maps::BoundScale::kFixed;
    l.lower.push_back(fixed ? p.lower : p.lower > 0.0 ? 0.0 : p.lower < 0.0 ? -kInf : 0.0);
    l.upper.push_back(fixed ? p.upper : p.upper > 0.0 ? kInf : p.upper < 0.0 ? 0.0 : 0.0);
  }
  std::size_t begin = 0;
  while (begin < bounds.size()) {
    std::size_t end = bounds.find(',', begin);
    if (end == std::string::npos) end = bounds.size();
    const std::string item = bounds.substr(begin, end - begin);
    begin = end + 1;
    const std::size_t eq = item.find('='), colon = item.find(':', eq == std::string::npos ? 0 : eq);
    double lo = 0.0, hi = 0.0;
    bool ok = eq != std::string::npos && colon != std::string::npos;
    if (ok) {
      std::istringstream lo_in(item.substr(eq + 1, colon - eq - 1)), hi_in(item.substr(colon + 1));
      lo_in.imbue(std::locale::classic());
      hi_in.imbue(std::locale::classic());
      ok = static_cast<bool>(lo_in >> lo) && lo_in.eof() && static_cast<bool>(hi_in >> hi) && hi_in.eof() &&
           std::isfinite(lo) && std::isfinite(hi) && lo < hi;
    }
    if (!ok) r.Fail(where, "'" + Quoted(item) + "' is not name=lo:hi with finite lo < hi");
    const std::string name = item.substr(0, eq);
    int index = -1;
    for (int j = 0; j < t.num_params; ++j)
      if (name == t.params[static_cast<std::size_t>(j)].name) index = j;
    if (index < 0) r.Fail(where, "'" + Quoted(name) + "' is not a parameter of " + t.name);
    l.lower[static_cast<std::size_t>(index)] = lo;
    l.upper[static_cast<std::size_t>(index)] = hi;
  }
  return l;
}

// The parameters of method m from `params` (an object keyed by name), each
// checked against its domain and its limits. A fit's last step may land a
// rounding error outside its bounds (lo + (hi - lo) s with s -> 1), so the
// limits allow 1e-12 of the interval's width.
inline std::vector<double> Parameters(const Reader& r, const json& params, const std::string& where,
                                      const maps::MethodTraits& t, const ParameterLimits& limits) {
  std::vector<double> out;
  for (int j = 0; j < t.num_params; ++j) {
    const maps::ParameterTraits& p = t.params[static_cast<std::size_t>(j)];
    const std::string w = where + "." + p.name;
    const double v = r.Number(r.Member(params, where, p.name), w);
    if (p.domain == maps::Domain::kPositive && !(v > 0.0))
      r.Fail(w, std::string("must be > 0 (") + p.name + " of " + t.name + ")");
    if (p.domain == maps::Domain::kNonNegative && !(v >= 0.0))
      r.Fail(w, std::string("must be >= 0 (") + p.name + " of " + t.name + ")");
    const double lo = limits.lower[static_cast<std::size_t>(j)], hi = limits.upper[static_cast<std::size_t>(j)];
    const double slack = std::isfinite(hi - lo) ? 1e-12 * (hi - lo) : 0.0;
    if (!(v >= lo - slack && v <= hi + slack)) {
      std::ostringstream msg;
      msg.precision(17);
      msg << "is " << v << ", outside the bounds [" << lo << ", " << hi << "] of " << p.name << " of "
          << t.name << " (the fit's search bounds" << (p.scale == maps::BoundScale::kFixed ? "" : ", by sign: they scale with the data")
          << "); the artefact is corrupt or hand-edited: refit it";
      r.Fail(w, msg.str());
    }
    out.push_back(v);
  }
  return out;
}

inline ClassificationCalibrator Confidence(const Reader& r, const json& j, const std::string& where,
                                           ClsMethod m, double gamma, const ParameterLimits& limits) {
  const maps::MethodTraits& t = maps::TraitsOf(m);
  ClassificationCalibrator c;
  c.method = m;
  c.gamma = gamma;
  c.params = Parameters(r, r.Member(j, where, "params"), where + ".params", t, limits);
  if (t.kind == maps::FitKind::kIsotonic) {
    const std::string w = where + ".isotonic";
    const json& iso = r.Member(j, where, "isotonic");
    c.isotonic.x = r.Numbers(r.Member(iso, w, "x"), w + ".x");
    c.isotonic.y = r.Numbers(r.Member(iso, w, "y"), w + ".y");
    if (c.isotonic.x.empty() || c.isotonic.x.size() != c.isotonic.y.size())
      r.Fail(w, "x and y must be non-empty and of equal length");
    for (std::size_t i = 0; i < c.isotonic.y.size(); ++i) {
      if (!(c.isotonic.y[i] >= 0.0 && c.isotonic.y[i] <= 1.0)) r.Fail(w + ".y", "values must lie in [0, 1]");
      if (i > 0 && (c.isotonic.x[i] < c.isotonic.x[i - 1] || c.isotonic.y[i] < c.isotonic.y[i - 1]))
        r.Fail(w, "x and y must be non-decreasing");
    }
  }
  if (t.kind == maps::FitKind::kHistogram) {
    const std::string w = where + ".histogram";
    const json& h = r.Member(j, where, "histogram");
    c.histogram.edges = r.Numbers(r.Member(h, w, "edges"), w + ".edges");
    c.histogram.values = r.Numbers(r.Member(h, w, "values"), w + ".values");
    for (double v : c.histogram.values)
      if (!(v >= 0.0 && v <= 1.0)) r.Fail(w + ".values", "values must lie in [0, 1]");
    if (c.histogram.values.size() != c.histogram.edges.size() + 1)
      r.Fail(w, "needs one more value than inner edges");
    for (std::size_t i = 1; i < c.histogram.edges.size(); ++i)
      if (c.histogram.edges[i] < c.histogram.edges[i - 1]) r.Fail(w + ".edges", "must be non-decreasing");
  }
  return c;
}

inline RegressionCalibrator Variance(const Reader& r, const json& j, const std::string& where,
                                     RegMethod m, double gamma, const ParameterLimits& limits) {
  const maps::MethodTraits& t = maps::TraitsOf(m);
  RegressionCalibrator c;
  c.method = m;
  c.gamma = gamma;
  const json& params = r.Member(j, where, "params");
  for (int k = 0; k < kNumOutputs; ++k) {
    const std::string output(kOutputNames[static_cast<std::size_t>(k)]);
    c.params[static_cast<std::size_t>(k)] =
        Parameters(r, r.Member(params, where + ".params", output), where + ".params." + output, t, limits);
  }
  return c;
}

inline DensityStats Stats(const Reader& r, const json& j, const std::string& where) {
  DensityStats s;
  s.mu = r.Number(r.Member(j, where, "mu"), where + ".mu");
  s.sigma = r.Number(r.Member(j, where, "sigma"), where + ".sigma");
  if (!(s.sigma > 0.0)) r.Fail(where + ".sigma", "must be > 0");
  // Densities lie in [0, 1]: both ends must standardise to finite values.
  if (!std::isfinite((0.0 - s.mu) / s.sigma) || !std::isfinite((1.0 - s.mu) / s.sigma))
    r.Fail(where, "mu and sigma standardise density in [0, 1] to a non-finite value; the "
                  "statistics are degenerate: refit the artefact");
  return s;
}

inline FitRecord Record(const Reader& r, const json& j, const std::string& where) {
  FitRecord rec;
  rec.fitter = r.String(r.Member(j, where, "fitter"), where + ".fitter");
  rec.objective = r.String(r.Member(j, where, "objective"), where + ".objective");
  if (const json* s = r.Optional(j, "settings")) {
    if (!s->is_object()) r.Fail(where + ".settings", "must be an object");
    for (const auto& [key, value] : s->items()) {
      if (value.is_boolean()) rec.settings[key] = value.get<bool>();
      else if (value.is_number_unsigned()) rec.settings[key] = value.get<std::uint64_t>();
      else if (value.is_number_integer()) rec.settings[key] = value.get<std::int64_t>();
      else if (value.is_number_float()) rec.settings[key] = value.get<double>();
      else if (value.is_string()) rec.settings[key] = value.get<std::string>();
      else r.Fail(where + ".settings." + key, "must be a boolean, number or string");
    }
  }
  if (const json* v = r.Optional(j, "seed")) {
    if (!v->is_number_unsigned() && !(v->is_number_integer() && v->get<std::int64_t>() >= 0))
      r.Fail(where + ".seed", "must be an unsigned integer");
    rec.seed = v->get<std::uint64_t>();
  }
  if (const json* v = r.Optional(j, "evaluations")) rec.evaluations = r.Count(*v, where + ".evaluations");
  if (const json* v = r.Optional(j, "generations")) rec.generations = r.Count(*v, where + ".generations");
  if (const json* v = r.Optional(j, "objective_value"))
    rec.objective_value = v->is_number() ? v->get<double>() : r.Number(*v, where + ".objective_value");
  if (const json* v = r.Optional(j, "converged")) rec.converged = r.Boolean(*v, where + ".converged");
  if (const json* v = r.Optional(j, "seconds")) rec.seconds = r.Number(*v, where + ".seconds");
  if (const json* v = r.Optional(j, "message")) rec.message = r.String(*v, where + ".message");
  if (const json* outputs = r.Optional(j, "outputs")) {
    for (const auto& name : kOutputNames)
      rec.output_values.push_back(
          r.Number(r.Member(*outputs, where + ".outputs", std::string(name)),
                   where + ".outputs." + std::string(name)));
  }
  if (const json* starts = r.Optional(j, "starts")) {
    if (!starts->is_array()) r.Fail(where + ".starts", "must be an array");
    for (std::size_t k = 0; k < starts->size(); ++k) {
      const json& s = (*starts)[k];
      const std::string at = where + ".starts[" + std::to_string(k) + "]";
      StartRecord one;
      if (const json* v = r.Optional(s, "output")) one.output = r.String(*v, at + ".output");
      one.start = r.String(r.Member(s, at, "start"), at + ".start");
      const json& value = r.Member(s, at, "objective_value");
      one.objective_value = value.is_number() ? value.get<double>() : r.Number(value, at + ".objective_value");
      one.evaluations = r.Count(r.Member(s, at, "evaluations"), at + ".evaluations");
      one.converged = r.Boolean(r.Member(s, at, "converged"), at + ".converged");
      one.kept = r.Boolean(r.Member(s, at, "kept"), at + ".kept");
      rec.starts.push_back(std::move(one));
    }
  }
  return rec;
}

// Probe inputs that every fitted set must map to finite outputs.
inline constexpr double kProbeLogits[] = {-30.0, -4.0, -1.0, 0.0, 1.0, 4.0, 30.0};
inline constexpr double kProbeVariances[] = {1e-6, 1e-2, 1.0, 1e2, 1e4};
inline constexpr double kProbeDistances[] = {0.0, 1.0, 50.0, 200.0};

// z values a set meets: standardised densities 0, 0.5 and 1, or z_dens -5..5.
inline std::vector<double> ProbeDeviations(const ThresholdFit& f, int label, bool density_aware) {
  if (!density_aware) return {0.0};
  if (!maps::TraitsOf(f.z_source).standardised || !f.density) return {-5.0, 0.0, 5.0};
  return {f.density->Z(label, 0.0), f.density->Z(label, 0.5), f.density->Z(label, 1.0)};
}

inline void CheckFiniteOutputs(const Reader& r, const ParameterSet& set, const ThresholdFit& f,
                               int label, bool density_aware, const std::string& where) {
  const std::vector<double> zs = ProbeDeviations(f, label, density_aware);
  if (const auto* c = std::get_if<ClassificationCalibrator>(&set)) {
    for (double z : zs)
      for (double l : kProbeLogits) {
        const double s = c->Apply(l, z);
        if (!(s >= 0.0 && s <= 1.0))
          r.Fail(where, "the parameters give a confidence outside [0, 1] (" + std::to_string(s) +
                            " at logit " + std::to_string(l) + ", z " + std::to_string(z) +
                            "): the fit is degenerate; refit the artefact");
      }
    return;
  }
  const auto& v = std::get<RegressionCalibrator>(set);
  for (int k = 0; k < kNumOutputs; ++k)
    for (double z : zs)
      for (double var : kProbeVariances)
        for (double d : kProbeDistances) {
          const double w = v.Apply(k, var, d, z);
          if (!(std::isfinite(w) && w > 0.0))
            r.Fail(where + ".params." + std::string(kOutputNames[static_cast<std::size_t>(k)]),
                   "the parameters give a non-finite or non-positive output (" + std::to_string(w) +
                       " at input " + std::to_string(var) + ", ego distance " + std::to_string(d) +
                       ", z " + std::to_string(z) + "): the fit is degenerate; refit the artefact");
        }
}

// The density model's fingerprint: a sha256 (64 lowercase hexadecimal
// digits) and the estimator's name.
inline DensityModelRef ModelRef(const Reader& r, const json& j) {
  DensityModelRef m;
  m.sha256 = r.String(r.Member(j, "density_model", "sha256"), "density_model.sha256");
  bool hex = m.sha256.size() == 64;
  for (char c : m.sha256) hex = hex && ((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'));
  if (!hex) r.Fail("density_model.sha256", "must be 64 lowercase hexadecimal digits (a model file's sha256)");
  m.estimator = r.String(r.Member(j, "density_model", "estimator"), "density_model.estimator");
  if (m.estimator.empty()) r.Fail("density_model.estimator", "must name the estimator (gda, gmm, flow, ...)");
  return m;
}

// The entry of class `name` in a per-class object.
inline const json& ClassMember(const Reader& r, const json& j, const std::string& where,
                               const std::string& name) {
  if (!j.is_object()) r.Fail(where, "must be a JSON object keyed by class name");
  const auto it = j.find(name);
  if (it == j.end()) r.Fail(where, "missing class '" + Quoted(name) + "'");
  return *it;
}

inline ParameterSet ReadSet(const Reader& r, const json& j, const std::string& where,
                            const Artefact& a, const ParameterLimits& limits) {
  if (const auto* m = std::get_if<ClsMethod>(&a.method)) return Confidence(r, j, where, *m, a.gamma, limits);
  return Variance(r, j, where, std::get<RegMethod>(a.method), a.gamma, limits);
}

// The limits of a fit's parameter sets: its record's search bounds (a
// classification fit records them as settings.bounds), else the method's.
inline ParameterLimits LimitsOfFit(const Reader& r, const FitRecord& record, const Artefact& a,
                                   const std::string& where) {
  std::string bounds;
  const auto it = record.settings.find("bounds");
  if (a.task() == Task::kClassification && it != record.settings.end()) {
    const auto* text = std::get_if<std::string>(&it->second);
    if (text == nullptr) r.Fail(where + ".fit.settings.bounds", "must be text such as T=0.05:20");
    bounds = *text;
  }
  return LimitsOf(r, a.traits(), bounds, where + ".fit.settings.bounds");
}

inline ThresholdFit ReadFit(const Reader& r, const json& jf, const std::string& where,
                            const Artefact& a) {
  ThresholdFit f;
  f.threshold = r.Number(r.Member(jf, where, "threshold"), where + ".threshold");
  if (!(f.threshold >= 0.0 && f.threshold <= 1.0))
    r.Fail(where + ".threshold", "must lie in [0, 1]: thresholds select on sigmoid(logit)");
  if (const json* n = r.Optional(jf, "n")) f.n = r.Count(*n, where + ".n");
  const bool density_aware = a.DensityAware();
  if (density_aware) {
    const json* source = r.Optional(jf, "density_source");
    const std::string src = source ? r.String(*source, where + ".density_source") : "density";
    const std::optional<ZSource> z_source = maps::FindZSource(src);
    if (!z_source)
      r.Fail(where + ".density_source", "is '" + Quoted(src) + "'; must be one of " + maps::ZSourceNameList());
    f.z_source = *z_source;
    if (maps::TraitsOf(f.z_source).records_model && !a.density_model)
      r.Fail(where + ".density_source", "is '" + src + "', but the artefact has no 'density_model' (the "
                                        "fingerprint of the model that scored the density); refit it");
    if (maps::TraitsOf(f.z_source).standardised) {
      DensityStandardiser s;
      s.pooled = Stats(r, r.Member(jf, where, "density_pooled"), where + ".density_pooled");
      const json& per_class = r.Member(jf, where, "density");
      for (const auto& name : a.class_names) {
        const std::string w = where + ".density." + Quoted(name);
        const json& entry = ClassMember(r, per_class, where + ".density", name);
        const json* pooled = entry.is_object() ? r.Optional(entry, "pooled") : nullptr;
        if (pooled && r.Boolean(*pooled, w + ".pooled")) s.per_class.emplace_back(std::nullopt);
        else s.per_class.emplace_back(Stats(r, entry, w));
      }
      f.density = std::move(s);
    }
  }
  f.fit = Record(r, r.Member(jf, where, "fit"), where + ".fit");
  const ParameterLimits limits = LimitsOfFit(r, f.fit, a, where);
  f.global = ReadSet(r, r.Member(jf, where, "global"), where + ".global", a, limits);
  if (a.scope == Scope::kClasswise) {
    const json& classes = r.Member(jf, where, "classes");
    for (const std::string& name : a.class_names) {
      const std::string wc = where + ".classes." + Quoted(name);
      const json& jc = ClassMember(r, classes, where + ".classes", name);
      ClassFit cf;
      cf.set = ReadSet(r, jc, wc, a, limits);
      if (const json* n = r.Optional(jc, "n")) cf.n = r.Count(*n, wc + ".n");
      if (const json* fb = r.Optional(jc, "fallback")) {
        if (!fb->is_string() || fb->get<std::string>() != "global")
          r.Fail(wc + ".fallback", "must be null or \"global\"");
        cf.fallback = true;
      }
      if (const json* rec = r.Optional(jc, "fit")) cf.fit = Record(r, *rec, wc + ".fit");
      f.classes.push_back(std::move(cf));
    }
  }
  // Every set, on the densities of every class it may calibrate.
  for (std::size_t c = 0; c < a.class_names.size(); ++c) {
    const int label = static_cast<int>(c);
    CheckFiniteOutputs(r, f.global, f, label, density_aware, where + ".global");
    if (a.scope == Scope::kClasswise)
      CheckFiniteOutputs(r, f.classes[c].set, f, label, density_aware,
                         where + ".classes." + Quoted(a.class_names[c]));
  }
  return f;
}

}  // namespace artefact_reader

// Parses and checks an artefact document; `source` names it in messages.
inline Artefact ArtefactFromJson(const nlohmann::json& j, const std::string& source) {
  using artefact_reader::json;
  const artefact_reader::Reader r(source);
  if (!j.is_object()) r.Fail("", "is not a JSON object; is it an artefact written by calib fit?");
  const json* schema = r.Optional(j, "schema");
  const std::string schema_text = schema && schema->is_string() ? schema->get<std::string>() : "";
  if (schema_text != kArtefactSchema)
    r.Fail("schema", "is '" + Quoted(schema_text) + "', not 'calib.artefact': this is not a calib artefact");
  const json& version = r.Member(j, "", "schema_version");
  if (!version.is_number_integer()) r.Fail("schema_version", "must be an integer");
  if (version.is_number_unsigned() ? version.get<std::uint64_t>() > kArtefactSchemaVersion
                                   : version.get<std::int64_t>() > kArtefactSchemaVersion)
    r.Fail("schema_version", "is " + version.dump() +
                                 ", newer than this reader reads (1); upgrade calib (or "
                                 "calib/runtime.hpp) to use it");
  if (version.get<std::int64_t>() != kArtefactSchemaVersion)
    r.Fail("schema_version", "is " + version.dump() + "; artefact versions start at 1");

  Artefact a;
  if (const json* v = r.Optional(j, "calib_version")) a.calib_version = r.String(*v, "calib_version");
  const std::string task = r.String(r.Member(j, "", "task"), "task");
  const std::string method = r.String(r.Member(j, "", "method"), "method");
  if (task == "classification") {
    const auto m = maps::FindMethod<ClsMethod>(method);
    if (!m)
      r.Fail("method", "'" + Quoted(method) + "' is not a classification method (" +
                           maps::MethodNameList<ClsMethod>() + ")");
    a.method = *m;
  } else if (task == "regression") {
    const auto m = maps::FindMethod<RegMethod>(method);
    if (!m)
      r.Fail("method", "'" + Quoted(method) + "' is not a regression method (" +
                           maps::MethodNameList<RegMethod>() + ")");
    a.method = *m;
  } else {
    r.Fail("task", "is '" + Quoted(task) + "'; expected classification or regression");
  }
  const std::string scope = r.String(r.Member(j, "", "scope"), "scope");
  if (scope == "global") a.scope = Scope::kGlobal;
  else if (scope == "classwise") a.scope = Scope::kClasswise;
  else r.Fail("scope", "is '" + Quoted(scope) + "'; expected global or classwise");
  a.gamma = r.Number(r.Member(j, "", "gamma"), "gamma");
  if (!maps::IsAdmissibleGain(a.gamma))
    r.Fail("gamma", std::string("must lie in ") + maps::kGainRangeText + " so that phi stays positive");
  const json& names = r.Member(j, "", "class_names");
  if (!names.is_array() || names.empty()) r.Fail("class_names", "must be a non-empty array");
  for (std::size_t i = 0; i < names.size(); ++i)
    a.class_names.push_back(r.String(names[i], "class_names[" + std::to_string(i) + "]"));
  if (const json* in = r.Optional(j, "input")) {
    if (!in->is_object()) r.Fail("input", "must be an object");
    if (const json* v = r.Optional(*in, "path")) a.input.path = r.String(*v, "input.path");
    if (const json* v = r.Optional(*in, "sha256")) a.input.sha256 = r.String(*v, "input.sha256");
    if (const json* v = r.Optional(*in, "part")) a.input.part = r.String(*v, "input.part");
    if (const json* v = r.Optional(*in, "calib_fraction"))
      a.input.calib_fraction = r.Number(*v, "input.calib_fraction");
    if (const json* v = r.Optional(*in, "n_detections"))
      a.input.n_detections = r.Count(*v, "input.n_detections");
  }
  if (const json* m = r.Optional(j, "density_model")) a.density_model = artefact_reader::ModelRef(r, *m);
  const json& fits = r.Member(j, "", "fits");
  if (!fits.is_array() || fits.empty()) r.Fail("fits", "must be a non-empty array");
  for (std::size_t k = 0; k < fits.size(); ++k) {
    const std::string where = "fits[" + std::to_string(k) + "]";
    ThresholdFit f = artefact_reader::ReadFit(r, fits[k], where, a);
    if (a.FitAt(f.threshold)) r.Fail(where + ".threshold", "repeats an earlier threshold");
    a.fits.push_back(std::move(f));
  }
  if (a.density_model) {
    bool scored = false;
    for (const ThresholdFit& f : a.fits) scored = scored || (a.DensityAware() && maps::TraitsOf(f.z_source).records_model);
    if (!scored)
      r.Fail("density_model", "is given, but no fit takes its density from a model (density_source "
                              "'model'); the artefact is corrupt or hand-edited: refit it");
  }
  return a;
}

// Parses JSON text and checks it as an artefact. Any JSON error (syntax, a
// number out of double's range such as 1e999) is invalid data.
inline Artefact ArtefactFromText(std::string_view text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text.begin(), text.end());
  } catch (const nlohmann::json::exception& e) {
    throw Error(ErrorCode::kInvalidData, source + ": not valid JSON (" + e.what() +
                                             "); the artefact is corrupted or truncated");
  }
  try {
    return ArtefactFromJson(j, source);
  } catch (const nlohmann::json::exception& e) {
    throw Error(ErrorCode::kInvalidData, source + ": malformed artefact (" + e.what() + ")");
  }
}

}  // namespace calib
