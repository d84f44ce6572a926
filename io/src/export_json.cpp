#include <cmath>
#include <sstream>

#include "calib/error.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/export.hpp"

namespace calib::io {
namespace {

using nlohmann::json;

json Rows(const BoxArray& a) {
  json out = json::array();
  for (Eigen::Index i = 0; i < a.rows(); ++i) {
    json row = json::array();
    for (int k = 0; k < kBoxDims; ++k) row.push_back(a(i, k));
    out.push_back(std::move(row));
  }
  return out;
}

template <typename Array>
json Values(const Array& a) {
  json out = json::array();
  for (Eigen::Index i = 0; i < a.size(); ++i) out.push_back(a(i));
  return out;
}

json GoldenJson(const Artefact& a, const ThresholdFit& f, const ExportSource& source) {
  const GoldenVectors g = ExportGoldenVectors(a, f, source);
  json inputs = {{"label", Values(g.label)}, {"density", Values(g.density)}};
  json expected;
  if (a.task() == Task::kClassification) {
    inputs["logit"] = Values(g.logit);
    expected["confidence"] = Values(g.confidence);
  } else {
    inputs["ego_dist"] = Values(g.ego_dist);
    inputs["var"] = Rows(g.var);
    expected["var_calibrated"] = Rows(g.variance);
  }
  return {{"density_input", DensityInputName(a, f)},
          {"n", g.size()},
          {"inputs", std::move(inputs)},
          {"expected", std::move(expected)}};
}

json ReducedRecord(const json& record) {
  json out = json::object();
  for (const char* key : {"fitter", "objective", "seed", "objective_value", "converged"})
    if (record.contains(key)) out[key] = record[key];
  return out;
}

}  // namespace

const char* DensityInputName(const Artefact& a, const ThresholdFit& f) {
  if (!a.DensityAware()) return "ignored";
  return maps::TraitsOf(f.z_source).density_input;
}

GoldenVectors ExportGoldenVectors(const Artefact& a, const ThresholdFit& f, const ExportSource& source) {
  GoldenVectors g = MakeGoldenVectors(a, f);
  const bool classification = a.task() == Task::kClassification;
  for (Eigen::Index i = 0; i < g.size(); ++i) {
    const bool finite = classification ? std::isfinite(g.confidence(i)) : g.variance.row(i).isFinite().all();
    if (!finite) {
      std::ostringstream msg;
      msg << source.path << ": the fit at threshold " << f.threshold << " gives a non-finite output for "
          << a.class_names[static_cast<size_t>(g.label(i))]
          << " detections (golden vector " << i << "): its parameters overflow double arithmetic; "
          << "refit with tighter --bounds before deploying it";
      ThrowInvalidData(msg.str());
    }
  }
  return g;
}

json MinimalArtefactJson(const Artefact& a, const std::vector<const ThresholdFit*>& fits,
                         const ExportSource& source) {
  Artefact selected = a;
  selected.fits.clear();
  for (const ThresholdFit* f : fits) selected.fits.push_back(*f);
  json out = ArtefactToJson(selected);
  // The file's path is the fitting machine's; the digest identifies it anywhere.
  out["input"].erase("path");
  out["exported_from"] = {{"sha256", source.sha256}, {"calib_version", a.calib_version}};
  for (size_t k = 0; k < fits.size(); ++k) {
    json& jf = out["fits"][k];
    jf["fit"] = ReducedRecord(jf["fit"]);
    for (auto& [name, jc] : jf["classes"].items()) {
      (void)name;
      jc.erase("fit");
    }
    jf["golden"] = GoldenJson(a, *fits[k], source);
  }
  return out;
}

}  // namespace calib::io
