#include "calib/io/artefact_json.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "calib/error.hpp"
#include "calib/io/atomic_file.hpp"

namespace calib::io {
namespace {

using nlohmann::json;

json SettingsToJson(const Settings& s) {
  json out = json::object();
  for (const auto& [key, value] : s) {
    std::visit([&](const auto& v) { out[key] = v; }, value);
  }
  return out;
}

json FitRecordToJson(const FitRecord& r) {
  return {{"fitter", r.fitter},
          {"objective", r.objective},
          {"settings", SettingsToJson(r.settings)},
          {"seed", r.seed},
          {"evaluations", r.evaluations},
          {"generations", r.generations},
          {"objective_value", r.objective_value},
          {"converged", r.converged},
          {"seconds", r.seconds},
          {"message", r.message}};
}

json FitRecordToJsonWithOutputs(const FitRecord& r) {
  json out = FitRecordToJson(r);
  if (!r.output_values.empty()) {
    json outputs = json::object();
    for (size_t k = 0; k < r.output_values.size(); ++k)
      outputs[std::string(kOutputNames[k])] = r.output_values[k];
    out["outputs"] = outputs;
  }
  return out;
}

json RegressionToJson(const RegressionCalibrator& c) {
  json params = json::object();
  const auto& names = ParameterNames(c.method);
  for (int k = 0; k < kBoxDims; ++k) {
    json p = json::object();
    for (size_t j = 0; j < names.size(); ++j) p[names[j]] = c.params[static_cast<size_t>(k)][j];
    params[std::string(kOutputNames[k])] = p;
  }
  return {{"params", params}};
}

json CalibratorToJson(const ClassificationCalibrator& c) {
  json out = json::object();
  json params = json::object();
  const auto& names = ParameterNames(c.method);
  for (size_t j = 0; j < names.size(); ++j) params[names[j]] = c.params[j];
  out["params"] = params;
  if (c.method == ClsMethod::kIR || c.method == ClsMethod::kDAIR)
    out["isotonic"] = {{"x", c.isotonic.x}, {"y", c.isotonic.y}};
  if (c.method == ClsMethod::kHB)
    out["histogram"] = {{"edges", c.histogram.edges}, {"values", c.histogram.values}};
  return out;
}

json StatsToJson(const DensityStats& s) { return {{"mu", s.mu}, {"sigma", s.sigma}}; }

// --- reading ------------------------------------------------------------------

class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const std::string& where, const std::string& what) const {
    ThrowInvalidData(source_ + ": " + (where.empty() ? "" : where + ": ") + what);
  }

  const json& Member(const json& j, const std::string& where, const char* key) const {
    if (!j.is_object() || !j.contains(key)) Fail(where, std::string("missing '") + key + "'");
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
    for (size_t i = 0; i < j.size(); ++i) out.push_back(Number(j[i], where + "[" + std::to_string(i) + "]"));
    return out;
  }

  ClassificationCalibrator Calibrator(const json& j, const std::string& where, ClsMethod m,
                                      double gamma) const {
    ClassificationCalibrator c;
    c.method = m;
    c.gamma = gamma;
    const json& params = Member(j, where, "params");
    for (const auto& name : ParameterNames(m)) {
      if (!params.contains(name)) Fail(where + ".params", "missing '" + name + "'");
      c.params.push_back(Number(params.at(name), where + ".params." + name));
    }
    if (m == ClsMethod::kTS || m == ClsMethod::kDATS) {
      if (!(c.params[0] > 0.0)) Fail(where + ".params.T", "temperature must be > 0");
    }
    if (m == ClsMethod::kIR || m == ClsMethod::kDAIR) {
      const json& iso = Member(j, where, "isotonic");
      c.isotonic.x = Numbers(Member(iso, where + ".isotonic", "x"), where + ".isotonic.x");
      c.isotonic.y = Numbers(Member(iso, where + ".isotonic", "y"), where + ".isotonic.y");
      if (c.isotonic.x.empty() || c.isotonic.x.size() != c.isotonic.y.size())
        Fail(where + ".isotonic", "x and y must be non-empty and of equal length");
      for (double v : c.isotonic.y)
        if (!(v >= 0.0 && v <= 1.0)) Fail(where + ".isotonic.y", "values must lie in [0, 1]");
      for (size_t i = 1; i < c.isotonic.x.size(); ++i) {
        if (c.isotonic.x[i] < c.isotonic.x[i - 1] || c.isotonic.y[i] < c.isotonic.y[i - 1])
          Fail(where + ".isotonic", "x and y must be non-decreasing");
      }
    }
    if (m == ClsMethod::kHB) {
      const json& h = Member(j, where, "histogram");
      c.histogram.edges = Numbers(Member(h, where + ".histogram", "edges"), where + ".histogram.edges");
      c.histogram.values = Numbers(Member(h, where + ".histogram", "values"), where + ".histogram.values");
      for (double v : c.histogram.values)
        if (!(v >= 0.0 && v <= 1.0)) Fail(where + ".histogram.values", "values must lie in [0, 1]");
      if (c.histogram.values.size() != c.histogram.edges.size() + 1)
        Fail(where + ".histogram", "needs one more value than inner edges");
      for (size_t i = 1; i < c.histogram.edges.size(); ++i)
        if (c.histogram.edges[i] < c.histogram.edges[i - 1])
          Fail(where + ".histogram.edges", "must be non-decreasing");
    }
    return c;
  }

  RegressionCalibrator Regression(const json& j, const std::string& where, RegMethod m,
                                  double gamma) const {
    RegressionCalibrator c;
    c.method = m;
    c.gamma = gamma;
    const json& params = Member(j, where, "params");
    for (int k = 0; k < kBoxDims; ++k) {
      const std::string output(kOutputNames[k]);
      const std::string wo = where + ".params." + output;
      if (!params.is_object() || !params.contains(output)) Fail(where + ".params", "missing output '" + output + "'");
      for (const auto& name : ParameterNames(m)) {
        if (!params[output].contains(name)) Fail(wo, "missing '" + name + "'");
        c.params[static_cast<size_t>(k)].push_back(Number(params[output][name], wo + "." + name));
      }
      if (m == RegMethod::kTS && !(c.params[static_cast<size_t>(k)][0] > 0.0))
        Fail(wo + ".T", "temperature must be > 0");
    }
    return c;
  }

  DensityStats Stats(const json& j, const std::string& where) const {
    DensityStats s;
    s.mu = Number(Member(j, where, "mu"), where + ".mu");
    s.sigma = Number(Member(j, where, "sigma"), where + ".sigma");
    if (!(s.sigma > 0.0)) Fail(where + ".sigma", "must be > 0");
    return s;
  }

  FitRecord Record(const json& j, const std::string& where) const {
    FitRecord r;
    r.fitter = String(Member(j, where, "fitter"), where + ".fitter");
    r.objective = String(Member(j, where, "objective"), where + ".objective");
    if (j.contains("settings") && j["settings"].is_object()) {
      for (const auto& [key, value] : j["settings"].items()) {
        if (value.is_boolean()) r.settings[key] = value.get<bool>();
        else if (value.is_number_unsigned()) r.settings[key] = value.get<std::uint64_t>();
        else if (value.is_number_integer()) r.settings[key] = value.get<std::int64_t>();
        else if (value.is_number()) r.settings[key] = value.get<double>();
        else if (value.is_string()) r.settings[key] = value.get<std::string>();
      }
    }
    r.seed = j.value("seed", std::uint64_t{0});
    r.evaluations = j.value("evaluations", std::int64_t{0});
    r.generations = j.value("generations", std::int64_t{0});
    r.objective_value = j.value("objective_value", 0.0);
    r.converged = j.value("converged", false);
    r.seconds = j.value("seconds", 0.0);
    r.message = j.value("message", std::string());
    if (j.contains("outputs") && j["outputs"].is_object()) {
      for (const auto& name : kOutputNames)
        if (j["outputs"].contains(std::string(name)))
          r.output_values.push_back(Number(j["outputs"][std::string(name)], where + ".outputs"));
    }
    return r;
  }

 private:
  std::string source_;
};

}  // namespace

json ArtefactToJson(const Artefact& a) {
  json out;
  out["schema"] = kArtefactSchema;
  out["schema_version"] = kArtefactSchemaVersion;
  out["calib_version"] = a.calib_version;
  out["task"] = std::string(TaskName(a.task));
  out["method"] = std::string(a.MethodName());
  out["scope"] = std::string(ScopeName(a.scope));
  out["gamma"] = a.gamma;
  out["class_names"] = a.class_names;
  out["input"] = {{"path", a.input.path},
                  {"sha256", a.input.sha256},
                  {"part", a.input.part},
                  {"calib_fraction", a.input.calib_fraction},
                  {"n_detections", a.input.n_detections}};
  json fits = json::array();
  for (const ThresholdFit& f : a.fits) {
    json jf;
    jf["threshold"] = f.threshold;
    jf["n"] = f.n;
    // DESIGN section 8: density holds {mu, sigma} per class. A class without
    // statistics of its own carries the pooled ones, marked "pooled".
    json density = json::object();
    if (a.DensityAware()) {
      jf["density_source"] = f.density_from_file ? "z_dens" : "density";
      if (f.density) {
        for (size_t c = 0; c < a.class_names.size(); ++c) {
          const auto& s = f.density->per_class[c];
          json entry = StatsToJson(f.density->StatsOf(static_cast<int>(c)));
          if (!s) entry["pooled"] = true;
          density[a.class_names[c]] = std::move(entry);
        }
        jf["density_pooled"] = StatsToJson(f.density->pooled);
      }
    }
    jf["density"] = std::move(density);
    const bool regression = a.task == Task::kRegression;
    jf["global"] = regression ? RegressionToJson(f.reg_global) : CalibratorToJson(f.global);
    json classes = json::object();
    if (a.scope == Scope::kClasswise) {
      for (size_t c = 0; c < f.classes.size(); ++c) {
        const ClassFit& cf = f.classes[c];
        json jc = regression ? RegressionToJson(cf.reg) : CalibratorToJson(cf.calibrator);
        jc["n"] = cf.n;
        jc["fallback"] = cf.fallback ? json("global") : json(nullptr);
        if (cf.fit) jc["fit"] = FitRecordToJsonWithOutputs(*cf.fit);
        classes[a.class_names[c]] = std::move(jc);
      }
    }
    jf["classes"] = std::move(classes);
    jf["fit"] = FitRecordToJsonWithOutputs(f.fit);
    fits.push_back(std::move(jf));
  }
  out["fits"] = std::move(fits);
  return out;
}

Artefact ArtefactFromJson(const json& j, const std::string& source) {
  const Reader r(source);
  if (!j.is_object()) r.Fail("", "is not a JSON object; is it an artefact written by calib fit?");
  const std::string schema = j.contains("schema") && j["schema"].is_string() ? j["schema"].get<std::string>() : "";
  if (schema != kArtefactSchema) {
    r.Fail("schema", "is '" + schema + "', not 'calib.artefact': this is not a calib artefact");
  }
  const json& version = r.Member(j, "", "schema_version");
  if (!version.is_number_integer()) r.Fail("schema_version", "must be an integer");
  if (version.get<std::int64_t>() > kArtefactSchemaVersion) {
    r.Fail("schema_version", "is " + version.dump() +
                                 ", newer than this calib reads (1); upgrade calib to use it");
  }
  if (version.get<std::int64_t>() < 1) r.Fail("schema_version", "must be >= 1");
  Artefact a;
  a.calib_version = j.value("calib_version", std::string());
  const std::string task = r.String(r.Member(j, "", "task"), "task");
  if (task == "classification") {
    a.task = Task::kClassification;
  } else if (task == "regression") {
    a.task = Task::kRegression;
  } else {
    r.Fail("task", "is '" + task + "'; expected classification or regression");
  }
  const std::string method = r.String(r.Member(j, "", "method"), "method");
  if (a.task == Task::kClassification) {
    const auto m = ParseClsMethod(method);
    if (!m) r.Fail("method", "'" + method + "' is not a classification method");
    a.method = *m;
  } else {
    const auto m = ParseRegMethod(method);
    if (!m) r.Fail("method", "'" + method + "' is not a regression method (Depth, TS, DA-TS)");
    a.reg_method = *m;
  }
  const std::string scope = r.String(r.Member(j, "", "scope"), "scope");
  if (scope == "global") a.scope = Scope::kGlobal;
  else if (scope == "classwise") a.scope = Scope::kClasswise;
  else r.Fail("scope", "is '" + scope + "'; expected global or classwise");
  a.gamma = r.Number(r.Member(j, "", "gamma"), "gamma");
  if (!(a.gamma >= 0.0 && a.gamma < 1.0)) r.Fail("gamma", "must lie in [0, 1) so that phi stays positive");
  const json& names = r.Member(j, "", "class_names");
  if (!names.is_array() || names.empty()) r.Fail("class_names", "must be a non-empty array");
  for (const auto& n : names) a.class_names.push_back(r.String(n, "class_names"));
  if (j.contains("input") && j["input"].is_object()) {
    const json& in = j["input"];
    a.input.path = in.value("path", std::string());
    a.input.sha256 = in.value("sha256", std::string());
    a.input.part = in.value("part", std::string());
    a.input.calib_fraction = in.value("calib_fraction", 0.4);
    a.input.n_detections = in.value("n_detections", std::int64_t{0});
  }
  const json& fits = r.Member(j, "", "fits");
  if (!fits.is_array() || fits.empty()) r.Fail("fits", "must be a non-empty array");
  for (size_t k = 0; k < fits.size(); ++k) {
    const std::string where = "fits[" + std::to_string(k) + "]";
    const json& jf = fits[k];
    ThresholdFit f;
    f.threshold = r.Number(r.Member(jf, where, "threshold"), where + ".threshold");
    if (a.FitAt(f.threshold)) r.Fail(where + ".threshold", "repeats an earlier threshold");
    f.n = jf.value("n", std::int64_t{0});
    if (a.DensityAware()) {
      const std::string src = jf.contains("density_source")
                                  ? r.String(jf["density_source"], where + ".density_source")
                                  : std::string("density");
      if (src == "z_dens") {
        f.density_from_file = true;
      } else if (src == "density") {
        DensityStandardiser s;
        s.pooled = r.Stats(r.Member(jf, where, "density_pooled"), where + ".density_pooled");
        const json& pc = r.Member(jf, where, "density");
        for (const auto& name : a.class_names) {
          if (!pc.contains(name)) r.Fail(where + ".density", "missing class '" + name + "'");
          if (pc[name].value("pooled", false)) {
            s.per_class.emplace_back(std::nullopt);
          } else {
            s.per_class.emplace_back(r.Stats(pc[name], where + ".density." + name));
          }
        }
        f.density = std::move(s);
      } else {
        r.Fail(where + ".density_source", "must be density or z_dens");
      }
    }
    const bool regression = a.task == Task::kRegression;
    if (regression) {
      f.reg_global = r.Regression(r.Member(jf, where, "global"), where + ".global", a.reg_method, a.gamma);
    } else {
      f.global = r.Calibrator(r.Member(jf, where, "global"), where + ".global", a.method, a.gamma);
    }
    if (a.scope == Scope::kClasswise) {
      const json& classes = r.Member(jf, where, "classes");
      for (const auto& name : a.class_names) {
        const std::string wc = where + ".classes." + name;
        if (!classes.contains(name)) r.Fail(where + ".classes", "missing class '" + name + "'");
        const json& jc = classes[name];
        ClassFit cf;
        if (regression) {
          cf.reg = r.Regression(jc, wc, a.reg_method, a.gamma);
        } else {
          cf.calibrator = r.Calibrator(jc, wc, a.method, a.gamma);
        }
        cf.n = jc.value("n", std::int64_t{0});
        cf.fallback = jc.contains("fallback") && !jc["fallback"].is_null();
        if (jc.contains("fit")) cf.fit = r.Record(jc["fit"], wc + ".fit");
        f.classes.push_back(std::move(cf));
      }
    }
    f.fit = r.Record(r.Member(jf, where, "fit"), where + ".fit");
    a.fits.push_back(std::move(f));
  }
  return a;
}

void WriteArtefact(const std::filesystem::path& path, const Artefact& a) {
  WriteTextAtomically(path, ArtefactToJson(a).dump(1) + "\n");
}

Artefact ReadArtefact(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) ThrowInvalidData(path.string() + ": cannot open the artefact (does it exist?)");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::parse_error& e) {
    ThrowInvalidData(path.string() + ": not valid JSON (" + e.what() +
                     "); the artefact is corrupted or truncated");
  }
  try {
    return ArtefactFromJson(j, path.string());
  } catch (const json::exception& e) {
    ThrowInvalidData(path.string() + ": malformed artefact (" + e.what() + ")");
  }
}

}  // namespace calib::io
