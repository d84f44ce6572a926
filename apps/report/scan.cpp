#include "report/scan.hpp"

#include <algorithm>
#include <fstream>

#include "calib/definitions/maps.hpp"
#include "calib/error.hpp"

namespace calib::report {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The traits of a calibrated result's method; null for the detector as is
// or a name the method table does not hold.
const maps::MethodTraits* TraitsOfResult(const Result& r) {
  if (!r.calibrated) return nullptr;
  if (r.task == "classification") {
    if (const auto m = maps::FindMethod<maps::ClsMethod>(r.method)) return &maps::TraitsOf(*m);
  } else if (r.task == "regression") {
    if (const auto m = maps::FindMethod<maps::RegMethod>(r.method)) return &maps::TraitsOf(*m);
  }
  return nullptr;
}

}  // namespace

bool Result::DensityAware() const {
  const maps::MethodTraits* t = TraitsOfResult(*this);
  return t != nullptr && t->density_aware;
}

bool Result::UsesGamma() const {
  const maps::MethodTraits* t = TraitsOfResult(*this);
  return t != nullptr && maps::UsesGamma(*t);
}

std::optional<double> Result::Metric(const std::string& name) const {
  const auto it = metrics.find(name);
  if (it == metrics.end()) return std::nullopt;
  return it->second;
}

namespace {

[[noreturn]] void Bad(const fs::path& file, const std::string& what) {
  ThrowInvalidData(file.string() + ": " + what +
                   "; it is not a metrics file of calib sweep (re-run calib sweep into a fresh --out folder)");
}

std::string Text(const json& j, const char* key, const fs::path& file) {
  if (!j.contains(key) || !j[key].is_string()) Bad(file, std::string("member '") + key + "' is missing or not text");
  return j[key].get<std::string>();
}

}  // namespace

Result ResultFromJson(const json& j, const fs::path& file) {
  if (!j.is_object() || j.value("schema", std::string()) != "calib.evaluation")
    Bad(file, "member 'schema' is not \"calib.evaluation\"");
  Result r;
  r.file = file;
  r.id = Text(j, "label", file);
  r.split = Text(j, "split", file);
  if (!j.contains("metrics") || !j["metrics"].is_object()) Bad(file, "member 'metrics' is missing");
  for (const auto& [name, value] : j["metrics"].items()) {
    if (value.is_number()) r.metrics[name] = value.get<double>();
    else if (!value.is_null()) Bad(file, "metrics." + name + " is neither a number nor null");
  }
  if (!j.contains("thresholds") || !j["thresholds"].is_array() || j["thresholds"].empty())
    Bad(file, "member 'thresholds' is missing or empty");
  for (const auto& t : j["thresholds"]) {
    if (!t.is_number()) Bad(file, "member 'thresholds' holds a non-number");
    r.thresholds.push_back(t.get<double>());
  }
  if (j.contains("pooled_curves")) r.pooled_curves = j["pooled_curves"];
  if (j.contains("input") && j["input"].is_object()) {
    const json& in = j["input"];
    r.data_path = in.value("path", std::string());
    r.data_part = in.value("part", std::string());
    if (in.contains("calib_fraction") && in["calib_fraction"].is_number())
      r.calib_fraction = in["calib_fraction"].get<double>();
  }
  if (j.contains("artefact")) {
    const json& a = j["artefact"];
    if (!a.is_object()) Bad(file, "member 'artefact' is not an object");
    r.calibrated = true;
    r.task = Text(a, "task", file);
    r.method = Text(a, "method", file);
    r.scope = Text(a, "scope", file);
    if (r.task != "classification" && r.task != "regression")
      Bad(file, "artefact.task '" + r.task + "' is neither classification nor regression");
    if (a.contains("gamma") && a["gamma"].is_number()) r.gamma = a["gamma"].get<double>();
  }
  return r;
}

Scan ScanResults(const fs::path& dir) {
  const fs::path metrics = dir / "metrics";
  if (!fs::is_directory(metrics))
    ThrowInvalidData(dir.string() + ": no metrics/ folder; give the --out folder of calib sweep");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(metrics))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());  // directory order varies between file systems
  Scan scan;
  size_t without_curves = 0;
  for (const auto& path : files) {
    std::ifstream in(path);
    json j;
    try {
      j = json::parse(in);
    } catch (const std::exception&) {
      ThrowInvalidData(path.string() + ": not valid JSON; re-run calib sweep to redo it");
    }
    scan.results.push_back(ResultFromJson(j, path));
    if (scan.results.back().pooled_curves.is_null()) ++without_curves;
  }
  if (scan.results.empty())
    ThrowInvalidData(dir.string() + ": metrics/ holds no results yet; run calib sweep");
  if (without_curves > 0)
    scan.notes.push_back(std::to_string(without_curves) +
                         " metrics files have no pooled_curves (written by an older calib): their curves are "
                         "left out; re-run calib sweep into a fresh --out folder to draw them");
  return scan;
}

}  // namespace calib::report
