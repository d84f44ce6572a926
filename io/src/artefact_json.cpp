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
  // Not a structured binding: clang 14 (the fuzz build) cannot capture one.
  for (const auto& entry : s) {
    const std::string& key = entry.first;
    std::visit([&](const auto& v) { out[key] = v; }, entry.second);
  }
  return out;
}

json StartsToJson(const std::vector<StartRecord>& starts) {
  json out = json::array();
  for (const StartRecord& s : starts) {
    json one = json::object();
    if (!s.output.empty()) one["output"] = s.output;
    one["start"] = s.start;
    one["objective_value"] = s.objective_value;
    one["evaluations"] = s.evaluations;
    one["converged"] = s.converged;
    one["kept"] = s.kept;
    out.push_back(std::move(one));
  }
  return out;
}

json FitRecordToJson(const FitRecord& r) {
  json out = {{"fitter", r.fitter},
              {"objective", r.objective},
              {"settings", SettingsToJson(r.settings)},
              {"seed", r.seed},
              {"evaluations", r.evaluations},
              {"generations", r.generations},
              {"objective_value", r.objective_value},
              {"converged", r.converged},
              {"seconds", r.seconds},
              {"message", r.message}};
  if (!r.starts.empty()) out["starts"] = StartsToJson(r.starts);
  return out;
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
  const maps::MethodTraits& t = maps::TraitsOf(c.method);
  for (int k = 0; k < kBoxDims; ++k) {
    json p = json::object();
    for (int j = 0; j < t.num_params; ++j)
      p[t.params[static_cast<size_t>(j)].name] = c.params[static_cast<size_t>(k)][static_cast<size_t>(j)];
    params[std::string(kOutputNames[k])] = p;
  }
  return {{"params", params}};
}

json CalibratorToJson(const ClassificationCalibrator& c) {
  json out = json::object();
  json params = json::object();
  const maps::MethodTraits& t = maps::TraitsOf(c.method);
  for (int j = 0; j < t.num_params; ++j)
    params[t.params[static_cast<size_t>(j)].name] = c.params[static_cast<size_t>(j)];
  out["params"] = params;
  if (t.kind == maps::FitKind::kIsotonic) out["isotonic"] = {{"x", c.isotonic.x}, {"y", c.isotonic.y}};
  if (t.kind == maps::FitKind::kHistogram)
    out["histogram"] = {{"edges", c.histogram.edges}, {"values", c.histogram.values}};
  return out;
}

json SetToJson(const ParameterSet& set) {
  if (const auto* c = std::get_if<ClassificationCalibrator>(&set)) return CalibratorToJson(*c);
  return RegressionToJson(std::get<RegressionCalibrator>(set));
}

json StatsToJson(const DensityStats& s) { return {{"mu", s.mu}, {"sigma", s.sigma}}; }

}  // namespace

json ArtefactToJson(const Artefact& a) {
  json out;
  out["schema"] = kArtefactSchema;
  out["schema_version"] = kArtefactSchemaVersion;
  out["calib_version"] = a.calib_version;
  out["task"] = std::string(TaskName(a.task()));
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
    jf["global"] = SetToJson(f.global);
    json classes = json::object();
    if (a.scope == Scope::kClasswise) {
      for (size_t c = 0; c < f.classes.size(); ++c) {
        const ClassFit& cf = f.classes[c];
        json jc = SetToJson(cf.set);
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
  try {
    return calib::ArtefactFromJson(j, source);
  } catch (const json::exception& e) {
    ThrowInvalidData(source + ": malformed artefact (" + e.what() + ")");
  }
}

void WriteArtefact(const std::filesystem::path& path, const Artefact& a) {
  WriteTextAtomically(path, ArtefactToJson(a).dump(1) + "\n");
}

Artefact ReadArtefact(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInvalidData(path.string() + ": cannot open the artefact (does it exist?)");
  std::ostringstream text;
  text << in.rdbuf();
  return ArtefactFromText(text.str(), path.string());
}

}  // namespace calib::io
