// calib sweep's keep-or-redo verdicts (sweep_outputs.hpp).
#include "commands/sweep_outputs.hpp"

#include <algorithm>
#include <fstream>

namespace calib::app {

namespace fs = std::filesystem;
using nlohmann::json;

// The fingerprint stored in a JSON file of `schema` at `path`: null when the
// file is absent, a string saying why it cannot be used otherwise.
json StoredFingerprint(const fs::path& path, const char* schema) {
  std::ifstream in(path);
  if (!in) return nullptr;
  try {
    const json j = json::parse(in);
    if (j.value("schema", std::string()) != schema) return "unreadable";
    return j.contains("fingerprint") ? j["fingerprint"] : json("no fingerprint stored");
  } catch (const std::exception&) {
    return "unreadable";
  }
}

Verdict Judge(const json& stored, const Fingerprint& wanted) {
  Verdict v;
  if (stored.is_null()) return v;
  v.existed = true;
  if (stored.is_string()) {
    v.why = {stored.get<std::string>()};
    return v;
  }
  v.why = FingerprintDifferences(stored, wanted);
  v.keep = v.why.empty();
  return v;
}

// Why a metrics file is redone: its split's own members named with the split
// ("fog-1: data changed (sha256)"), its fit's as they are (the same phrases
// as the artefact's, so the job's log line gives them once).
std::vector<std::string> MetricsDifferences(const json& stored, const Fingerprint& wanted, const std::string& split) {
  json stored_split = stored, wanted_split = wanted;
  stored_split.erase("fit");
  wanted_split.erase("fit");
  std::vector<std::string> why;
  for (const auto& w : FingerprintDifferences(stored_split, wanted_split)) why.push_back(split + ": " + w);
  const json stored_fit = stored.value("fit", json());
  if (stored_fit != wanted["fit"]) {
    const auto fit_why = wanted["fit"].is_object() ? FingerprintDifferences(stored_fit, wanted["fit"])
                                                   : std::vector<std::string>{split + ": fit changed"};
    why.insert(why.end(), fit_why.begin(), fit_why.end());
  }
  return why;
}

JobOutcome Outcome(const std::vector<Verdict>& verdicts) {
  bool wrote = false, redone = false;
  JobOutcome out;
  for (const Verdict& v : verdicts) {
    wrote = wrote || !v.keep;
    redone = redone || (!v.keep && v.existed);
    if (v.keep) continue;
    for (const auto& w : v.why)
      if (std::find(out.why.begin(), out.why.end(), w) == out.why.end()) out.why.push_back(w);
  }
  out.status = !wrote ? "kept" : redone ? "redone" : "done";
  return out;
}

}  // namespace calib::app
