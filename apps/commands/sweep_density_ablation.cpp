#include "commands/sweep_density_ablation.hpp"

#include <algorithm>
#include <fstream>
#include <iostream>
#include <set>

#include "calib/error.hpp"
#include "calib/fitters/fit_settings.hpp"
#include "calib/fitters/setting_text.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/io/density_model_file.hpp"
#include "calib/io/detections_source.hpp"
#include "calib/io/sha256.hpp"
#include "calib/version.hpp"
#include "commands/density_scoring.hpp"
#include "commands/sweep_fingerprint.hpp"

namespace calib::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kModelRecordSchema = "calib.sweep-density-model";
constexpr const char* kScoredRecordSchema = "calib.sweep-density-score";

// A record beside a cached output says what made it and the output's
// sha256: kept only when the stored record equals the wanted one and the
// file still has the recorded digest (a file changed by hand is redone).
// Why the output at `file` with its record at `record` cannot be kept
// against `wanted` ("" when it can).
std::string WhyRedo(const fs::path& file, const fs::path& record, const json& wanted) {
  const json stored = ReadRecordOrNull(record);
  if (stored.is_null() || !fs::exists(file)) return "nothing cached";
  std::vector<std::string> why;
  for (const auto& [key, value] : wanted.items())
    if (!stored.contains(key) || stored[key] != value) why.push_back(key + " changed");
  if (why.empty() && io::Sha256OfFile(file) != stored.value("output_sha256", std::string()))
    why.push_back("the file changed since it was written (sha256)");
  std::string out;
  for (const auto& w : why) out += (out.empty() ? "" : "; ") + w;
  return out;
}

void WriteRecord(const fs::path& file, const fs::path& record, json wanted) {
  wanted["output_sha256"] = io::Sha256OfFile(file);
  io::WriteTextAtomically(record, wanted.dump(1) + "\n");
}

// A sweep.log line as the match cache's: time, kept | done | redone, what, why.
void LogLine(const fs::path& log, const std::string& what, const std::string& why) {
  const std::string status = why.empty() ? "kept" : why == "nothing cached" ? "done" : "redone";
  std::ofstream(log, std::ios::app) << Timestamp() << " " << status << " " << what
                                    << (why.empty() || status == "done" ? "" : ": " + why) << "\n";
}

void CreateFolder(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(ErrorCode::kOther, dir.string() + ": cannot create the folder (" + ec.message() + ")");
}

// The estimator's model under DIR/estimators/<name>/model.h5, fitted unless
// its record still fits (same calib, training features, settings and seed).
fs::path ObtainModel(const DensityAblationPlan::Estimator& e, const std::string& features,
                     const std::string& features_sha, const fs::path& folder, std::uint64_t seed,
                     const fs::path& log) {
  const fs::path model = folder / "model.h5", record = folder / "model.json";
  json settings = json::object();
  for (const density::SettingSpec* s : e.settings.specs()) settings[std::string(s->name)] = e.settings.Text(s->name);
  const json wanted = {{"schema", kModelRecordSchema},         {"calib_version", std::string(Version())},
                       {"estimator", std::string(e.definition->name)}, {"settings", settings},
                       {"seed", seed},                              {"train_features_sha256", features_sha}};
  const std::string why = WhyRedo(model, record, wanted);
  if (!why.empty()) {
    std::error_code ec;
    fs::remove(record, ec);  // no record vouches for a model being replaced
    io::WriteDensityModel(model, FitModelOnFile(features, *e.definition, e.settings, seed));
    WriteRecord(model, record, wanted);
  }
  LogLine(log, "density:" + std::string(e.definition->name) + " " + model.string(), why);
  return model;
}

// One split's detections file as the sweep read it: the file given, or for
// a raw source the sweep's matched file (DIR/matched/).
fs::path DetectionsFileOf(const SweepSource& s) {
  return io::FormOf(s.source) == io::SourceForm::kDetectionsFile ? s.source.data : s.cache.file;
}

// `source` scored by `m` into `out`, unless its record still fits (same
// calib, input and model).
void ObtainScored(const ScoringModel& m, const SweepSource& s, const fs::path& out, const std::string& estimator,
                  const fs::path& log) {
  const fs::path input = DetectionsFileOf(s);
  // A matched raw split names its predictions' rows (prediction_index); the
  // queries are the predictions file's /predictions/query at those rows.
  std::optional<fs::path> features;
  if (io::FormOf(s.source) == io::SourceForm::kPredictionsHdf5) features = s.source.data;
  const fs::path record = fs::path(out).replace_extension(".json");
  const json wanted = {{"schema", kScoredRecordSchema},
                       {"calib_version", std::string(Version())},
                       {"input_sha256", io::Sha256OfFile(input)},
                       {"features_sha256", features ? io::Sha256OfFile(*features) : std::string()},
                       {"model_sha256", m.ref.sha256}};
  const std::string why = WhyRedo(out, record, wanted);
  if (!why.empty()) {
    std::error_code ec;
    fs::remove(record, ec);
    io::DetectionsRequest request;
    request.datasets = io::OptionalDatasets::None();
    request.datasets.z_dens = true;
    const io::LoadedDetections loaded = io::LoadDetections(io::DetectionsSource{input, "", ""}, request);
    CreateFolder(out.parent_path());
    ScoreIntoCopy(m, loaded.detections, input, input.string(), features, out);
    WriteRecord(out, record, wanted);
  }
  LogLine(log, "density:" + estimator + ":" + s.name + " " + out.string(), why);
}

// The estimator settings the sweep takes a flag for, each one estimator's.
struct SettingFlag {
  const char* flag;
  const char* estimator;
  const char* setting;
  std::optional<std::string> DensityAblationFlags::*value;
};
const SettingFlag kSettingFlags[] = {
    {"--flow-epochs", "flow", "epochs", &DensityAblationFlags::flow_epochs},
    {"--gmm-components", "gmm", "n_components", &DensityAblationFlags::gmm_components},
};

// Sets the settings `flags` gives for estimator `e` (usage errors naming
// the flag for a value that is not a plain number in range).
void ApplySettingFlags(const DensityAblationFlags& flags, DensityAblationPlan::Estimator* e) {
  for (const SettingFlag& s : kSettingFlags) {
    const std::optional<std::string>& text = flags.*s.value;
    if (!text || e->definition->name != s.estimator) continue;
    if (!IsPlainDecimal(*text, false)) ThrowUsage(std::string(s.flag) + ": '" + *text + "' is not a plain decimal number");
    e->settings.Set(s.setting, *text, s.flag);
  }
}

}  // namespace

fs::path EstimatorSweepDir(const fs::path& dir, const std::string& estimator) {
  return dir / "estimators" / estimator;
}

void AddDensityAblationFlags(CLI::App& app, DensityAblationFlags* flags) {
  app.add_option("--density-estimators", flags->estimators,
                 "estimator ablation: for each of these (" + density::EstimatorNames() +
                     ") a density model fitted on --train-features scores every split, and the density-aware "
                     "methods are swept on them into DIR/estimators/<name>/");
  app.add_option("--train-features", flags->train_features,
                 "training queries of the ablation's density models (as calib density fit --features)");
  app.add_option("--flow-epochs", flags->flow_epochs, "the ablation's flow: epochs of training (default 60)");
  app.add_option("--gmm-components", flags->gmm_components,
                 "the ablation's gmm: components per class (default 1, which is gda up to --reg-covar)");
  app.add_option("--ablation-methods", flags->methods,
                 "the ablation's methods, some of the sweep's density-aware ones, e.g. cls:DA-PS,cls:DA-IR "
                 "(default: all of them)");
  app.add_option("--ablation-gamma", flags->gammas,
                 "the ablation's gammas (default: 0.2 classification, 0.3 regression)");
}

// The ablation scores queries of detections files and calib.predictions
// files; a results JSON's query rows are another file's /query, which
// calib density score does not read.
void RefuseResultsJson(const SweepSourceFlags& inputs) {
  std::vector<std::pair<std::string, std::string>> given = {{"--data", inputs.data}};
  for (const auto& s : inputs.shifts) given.emplace_back("--shift", s);
  for (const auto& [flag, path] : given)
    if (fs::is_regular_file(path) && io::DataFormOf(path) == io::SourceForm::kNuScenesJson)
      ThrowUsage("--density-estimators: " + flag + " " + path + " is a nuScenes results JSON, whose queries "
                 "the ablation cannot score; give detections files with /detections/query, or calib.predictions "
                 "files with /predictions/query");
}

DensityAblationPlan PlanDensityAblation(const DensityAblationFlags& flags, const std::string& density_aware_methods,
                                        const SweepSourceFlags& inputs) {
  DensityAblationPlan plan;
  if (!flags.Requested()) {
    for (const auto& [given, name] : {std::pair{!flags.train_features.empty(), "--train-features"},
                                      std::pair{flags.flow_epochs.has_value(), "--flow-epochs"},
                                      std::pair{flags.gmm_components.has_value(), "--gmm-components"},
                                      std::pair{flags.gammas.has_value(), "--ablation-gamma"},
                                      std::pair{flags.methods.has_value(), "--ablation-methods"}})
      if (given) ThrowUsage(std::string(name) + " does not apply here: it belongs to --density-estimators");
    return plan;
  }
  std::set<std::string> seen;
  for (const std::string& name : ParseList(flags.estimators, "--density-estimators")) {
    const density::EstimatorDefinition* e = density::FindEstimator(name);
    if (!e) ThrowUsage("--density-estimators: '" + name + "' is not an estimator; use some of " + density::EstimatorNames());
    if (!seen.insert(name).second) ThrowUsage("--density-estimators: " + name + " is listed twice");
    DensityAblationPlan::Estimator item{e, density::DefaultSettings(*e)};
    ApplySettingFlags(flags, &item);
    plan.estimators.push_back(std::move(item));
  }
  for (const SettingFlag& s : kSettingFlags)
    if ((flags.*s.value).has_value() && !seen.count(s.estimator))
      ThrowUsage(std::string(s.flag) + " does not apply here: --density-estimators names no " + s.estimator);
  if (flags.train_features.empty())
    ThrowUsage("--density-estimators needs --train-features FILE: the training queries its density models are "
               "fitted on (/features/query, /features/label; calib synth --query-features writes "
               "features/train.h5)");
  if (!fs::is_regular_file(flags.train_features))
    ThrowUsage("--train-features " + flags.train_features + ": no such file (give the training queries' HDF5 file)");
  if (density_aware_methods.empty())
    ThrowUsage("--density-estimators does not apply here: no method of --methods uses the density (add e.g. "
               "cls:DA-TS)");
  RefuseResultsJson(inputs);
  // Each value checked as --gamma's are, under this flag's name (the
  // sub-sweeps would name --gamma).
  if (flags.gammas) {
    for (const std::string& g : ParseList(*flags.gammas, "--ablation-gamma")) {
      try {
        CheckedReal("gamma", SettingInput::Text(g), Spelling::kFlag);
      } catch (const Error& e) {
        std::string why = e.what();
        if (why.rfind("--gamma: ", 0) == 0) why.erase(0, 9);
        ThrowUsage("--ablation-gamma: not a gamma: " + why);
      }
    }
  }
  plan.methods = density_aware_methods;
  if (flags.methods) {
    const std::vector<std::string> swept = ParseList(density_aware_methods, "--methods");
    for (const std::string& m : ParseList(*flags.methods, "--ablation-methods"))
      if (std::find(swept.begin(), swept.end(), m) == swept.end())
        ThrowUsage("--ablation-methods: '" + m + "' is not a density-aware method of this sweep (" +
                   density_aware_methods + ")");
    plan.methods = *flags.methods;
  }
  return plan;
}

json DensityAblationSummary(const DensityAblationFlags& flags) {
  json s = {{"estimators", ParseList(flags.estimators, "--density-estimators")},
            {"train_features", flags.train_features},
            // The report shows an estimator's sub-sweep only when its model was fitted on these.
            {"train_features_sha256", io::Sha256OfFile(flags.train_features)}};
  for (const SettingFlag& f : kSettingFlags)
    if ((flags.*f.value).has_value()) s[std::string(f.flag).substr(2)] = *(flags.*f.value);
  s["gamma"] = flags.gammas ? json(*flags.gammas) : json("default");
  s["methods"] = flags.methods ? json(*flags.methods) : json("density-aware");
  return s;
}

int RunDensityAblation(const DensityAblationPlan& plan, const DensityAblationFlags& flags,
                       const SweepSourceFlags& inputs, const fs::path& dir, std::uint64_t seed, const SubSweep& run) {
  const std::vector<SweepSource> sources = PlanSweepSources(inputs, dir);
  const fs::path log = dir / "sweep.log";
  const std::string features_sha = io::Sha256OfFile(flags.train_features);
  for (const DensityAblationPlan::Estimator& e : plan.estimators) {
    const std::string name(e.definition->name);
    const fs::path folder = EstimatorSweepDir(dir, name);
    CreateFolder(folder);
    const ScoringModel model = ReadScoringModel(
        ObtainModel(e, flags.train_features, features_sha, folder, seed, log).string());
    SweepSourceFlags scored;
    for (size_t k = 0; k < sources.size(); ++k) {
      const fs::path out = k == 0 ? folder / "scored" / "val.h5" : folder / "scored" / "shift" / (sources[k].name + ".h5");
      ObtainScored(model, sources[k], out, name, log);
      if (k == 0) scored.data = out.string();
      else scored.shifts.push_back(out.string());
    }
    std::cout << "calib sweep: density estimator " << name << " (model " << model.ref.sha256.substr(0, 12)
              << "): the density-aware methods on its scored splits, into " << folder.string() << "\n";
    if (const int status = run(scored, folder.string(), plan.methods, flags.gammas); status != 0) return status;
  }
  return 0;
}

}  // namespace calib::app
