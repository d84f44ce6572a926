#include "report/scan.hpp"

#include <algorithm>
#include <fstream>
#include <map>
#include <set>

#include "calib/definitions/maps.hpp"
#include "calib/error.hpp"
#include "commands/sweep_fingerprint.hpp"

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
    r.data_sha256 = in.value("sha256", std::string());
    if (in.contains("source") && in["source"].is_object()) r.data_source = in["source"];
    if (in.contains("calib_fraction") && in["calib_fraction"].is_number())
      r.calib_fraction = in["calib_fraction"].get<double>();
  }
  // Detection quality (DESIGN section 12), in percent as the tables show it.
  if (j.contains("detection") && j["detection"].is_object()) {
    const json& q = j["detection"];
    for (const auto& [key, name] : {std::pair{"mean_ap", "map"}, std::pair{"nd_score", "nds"}}) {
      if (!q.contains(key) || q[key].is_null()) continue;
      if (!q[key].is_number()) Bad(file, std::string("detection.") + key + " is neither a number nor null");
      r.metrics[name] = 100 * q[key].get<double>();
    }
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
  r.bootstrap = BootstrapFiguresFromJson(j, file);
  r.refit = RefitFiguresFromJson(j, file);
  return r;
}

namespace {

// The last sweep's manifest (commands/sweep_fingerprint.hpp): the metrics
// files it makes and their fingerprints.
json ReadManifest(const fs::path& dir) {
  const fs::path path = dir / app::kSweepRunFile;
  std::ifstream in(path);
  if (!in)
    ThrowInvalidData(dir.string() + ": has no " + app::kSweepRunFile +
                     " (the manifest calib sweep writes, which says which results belong to its "
                     "last run); run calib sweep on this folder again with the same flags: it keeps "
                     "every result whose fingerprint matches and writes the manifest");
  json j;
  try {
    j = json::parse(in);
  } catch (const std::exception&) {
    ThrowInvalidData(path.string() + ": not valid JSON; run calib sweep on this folder again to rewrite it");
  }
  if (!j.is_object() || j.value("schema", std::string()) != app::kSweepRunSchema ||
      !j.contains("outputs") || !j["outputs"].is_object())
    ThrowInvalidData(path.string() + ": not a manifest of calib sweep (schema " +
                     std::string(app::kSweepRunSchema) + " with an 'outputs' object); run calib "
                     "sweep on this folder again to rewrite it");
  if (!j.contains("schema_version") || !j["schema_version"].is_number_integer() ||
      j["schema_version"].get<std::int64_t>() != 1)
    ThrowInvalidData(path.string() + ": schema_version must be 1; this calib reads version 1 manifests");
  return j;
}

// "a, b, c and 4 more": a bounded list of file names for a note.
std::string NameList(const std::vector<std::string>& names) {
  constexpr size_t kShown = 8;
  std::string out;
  for (size_t i = 0; i < names.size() && i < kShown; ++i) out += (i ? ", " : "") + names[i];
  if (names.size() > kShown) out += " and " + std::to_string(names.size() - kShown) + " more";
  return out;
}

std::string Joined(const std::vector<std::string>& parts) {
  std::string out;
  for (const auto& p : parts) out += (out.empty() ? "" : "; ") + p;
  return out;
}

}  // namespace

Scan ScanResults(const fs::path& dir) {
  const fs::path metrics = dir / "metrics";
  if (!fs::is_directory(metrics))
    ThrowInvalidData(dir.string() + ": no metrics/ folder; give the --out folder of calib sweep");
  const json manifest = ReadManifest(dir);
  const json& outputs = manifest["outputs"];
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(metrics))
    if (e.path().extension() == ".json") files.push_back(e.path());
  std::sort(files.begin(), files.end());  // directory order varies between file systems
  Scan scan;
  size_t without_curves = 0;
  // Files of other runs, by why they are not this run's.
  std::map<std::string, std::vector<std::string>> left_out;
  std::set<std::string> found;
  for (const auto& path : files) {
    const std::string name = path.filename().string();
    if (!outputs.contains(name)) {
      left_out["not asked for by the last sweep (another method, scope, gamma or split)"].push_back(name);
      continue;
    }
    std::ifstream in(path);
    json j;
    try {
      j = json::parse(in);
    } catch (const std::exception&) {
      left_out["unreadable (a run stopped while writing it? re-run calib sweep)"].push_back(name);
      continue;
    }
    const json stored = j.is_object() && j.contains("fingerprint") ? j["fingerprint"] : json();
    const std::vector<std::string> why = app::FingerprintDifferences(stored, outputs[name]);
    if (stored.is_null() || !why.empty()) {
      left_out["from another run (" + (stored.is_null() ? std::string("no fingerprint") : Joined(why)) +
               "; re-run calib sweep to redo it)"]
          .push_back(name);
      continue;
    }
    found.insert(name);
    scan.results.push_back(ResultFromJson(j, path));
    if (scan.results.back().pooled_curves.is_null()) ++without_curves;
  }
  for (const auto& [why, names] : left_out)
    scan.notes.push_back(std::to_string(names.size()) + " metrics file" + (names.size() > 1 ? "s" : "") +
                         " left out, " + why + ": " + NameList(names));
  std::vector<std::string> missing;
  for (const auto& [name, fingerprint] : outputs.items())
    if (!found.count(name)) missing.push_back(name);
  if (!missing.empty())
    scan.notes.push_back(std::to_string(missing.size()) + " of the last sweep's " +
                         std::to_string(outputs.size()) + " results are not there yet (a shard not run, or "
                         "a run stopped; calib sweep resumes): " + NameList(missing));
  if (scan.results.empty())
    ThrowInvalidData(dir.string() + ": metrics/ holds no results of the last sweep yet; run calib sweep");
  if (without_curves > 0)
    scan.notes.push_back(std::to_string(without_curves) +
                         " metrics files have no pooled_curves (written by an older calib): their curves are "
                         "left out; re-run calib sweep into a fresh --out folder to draw them");
  return scan;
}

}  // namespace calib::report
