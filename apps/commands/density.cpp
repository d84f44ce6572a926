// calib density fit | score (DESIGN section 13): the query-density model
// fitted on matched training queries, and the normalised density it gives
// the queries of a detections file.
#include <tbb/global_control.h>

#include <iomanip>
#include <optional>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include "calib/density/model.hpp"
#include "calib/error.hpp"
#include "calib/io/density_model_file.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/detections_source.hpp"
#include "calib/io/features_file.hpp"
#include "calib/io/sha256.hpp"
#include "commands/commands.hpp"
#include "commands/density_scoring.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

using density::EstimatorDefinition;

struct DensityFitFlags {
  std::string features, estimator, out;
  std::uint64_t seed = 0;
  int threads = 0;
  bool quiet = false;
  // Setting name -> flag text, for every setting flag given.
  std::map<std::string, std::string> settings;
};

struct DensityScoreFlags {
  std::string model, data, ground_truth, query, features, out;
  int threads = 0;
  bool quiet = false;
};

// Every estimator's settings and the common ones, each once.
std::vector<const density::SettingSpec*> AllSettingSpecs() {
  std::vector<const density::SettingSpec*> out;
  std::set<std::string_view> seen;
  auto add = [&](const density::SettingSpec& s) {
    if (seen.insert(s.name).second) out.push_back(&s);
  };
  for (const auto& s : density::CommonSettingSpecs()) add(s);
  for (const EstimatorDefinition* e : density::Estimators())
    for (const auto& s : e->settings) add(s);
  return out;
}

std::string SettingHelp(const density::SettingSpec& spec) {
  std::string owners;
  bool common = false;
  for (const auto& s : density::CommonSettingSpecs()) common = common || s.name == spec.name;
  if (!common) {
    for (const EstimatorDefinition* e : density::Estimators())
      for (const auto& s : e->settings)
        if (s.name == spec.name) owners += (owners.empty() ? "" : ", ") + std::string(e->name);
  }
  std::ostringstream help;
  help << spec.help;
  if (spec.kind == density::SettingKind::kChoice) {
    help << " (";
    for (size_t k = 0; k < spec.choices.size(); ++k) help << (k ? "|" : "") << spec.choices[k];
    help << "; default " << spec.default_choice << ")";
  } else {
    help << " (default " << spec.default_number << ")";
  }
  if (!owners.empty()) help << " [" << owners << "]";
  return help.str();
}

density::Settings SettingsFromFlags(const EstimatorDefinition& estimator, const DensityFitFlags& f) {
  density::Settings settings = density::DefaultSettings(estimator);
  for (const auto& [name, text] : f.settings) {
    const std::string flag = density::FlagOf(name);
    if (!settings.Has(name)) {
      ThrowUsage(flag + " does not apply here: --estimator " + f.estimator + " has no setting '" + name + "'");
    }
    const density::SettingSpec* spec = nullptr;
    for (const density::SettingSpec* s : settings.specs()) spec = s->name == name ? s : spec;
    // Numbers are plain decimal, as every flag's (flag_text.hpp).
    if (spec->kind != density::SettingKind::kChoice && !IsPlainDecimal(text, spec->min < 0)) {
      ThrowUsage(flag + ": '" + text + "' is not a plain decimal number");
    }
    settings.Set(name, text, flag);
  }
  return settings;
}

std::string NoteText(const std::vector<density::FitNote>& notes) {
  std::ostringstream out;
  out << std::setprecision(6);
  for (size_t k = 0; k < notes.size(); ++k) out << (k ? ", " : "") << notes[k].name << " " << notes[k].value;
  return out.str();
}

void PrintModel(const density::DensityModel& m, const std::string& out) {
  std::cout << "calib density fit: wrote " << out << " (" << m.estimator->name << ", " << m.num_classes()
            << " classes, D = " << m.dims << ", " << m.input.rows << " queries)\n";
  std::cout << std::setprecision(6);
  for (int c = 0; c < m.num_classes(); ++c) {
    const density::ClassModel& cm = m.classes[static_cast<size_t>(c)];
    std::cout << "  " << m.class_names[static_cast<size_t>(c)] << ": " << cm.samples << " queries, prior "
              << std::exp(cm.log_prior) << ", Q_0.001 " << cm.quantiles.lo << ", Q_0.999 " << cm.quantiles.hi;
    if (cm.fallback) {
      std::cout << "; fewer than the " << m.settings.Integer("min_class_samples")
                << " (or D + 1) its estimator needs: uses the fit on all classes' queries";
    } else if (!cm.notes.empty()) {
      std::cout << "; " << NoteText(cm.notes);
    }
    std::cout << "\n";
    for (const auto& n : cm.notes) {
      if (n.name == "converged" && n.value == 0) {
        std::cout << "  warning: " << m.class_names[static_cast<size_t>(c)]
                  << ": EM did not converge within --max-iter iterations (as scikit-learn, the last "
                     "parameters are kept)\n";
      }
    }
  }
  if (m.pooled) std::cout << "  the fit on all classes' queries: " << NoteText(m.pooled_notes) << "\n";
}

// At most `threads` threads for the work (0: every core). The results do not
// depend on it.
std::optional<tbb::global_control> ThreadLimit(int threads) {
  if (threads <= 0) return std::nullopt;
  return std::optional<tbb::global_control>(std::in_place, tbb::global_control::max_allowed_parallelism,
                                            static_cast<size_t>(threads));
}

int RunDensityFit(const DensityFitFlags& f) {
  const auto limit = ThreadLimit(f.threads);
  RefuseOutputOverInput(f.out, "--out", f.features, "--features");
  const EstimatorDefinition* estimator = density::FindEstimator(f.estimator);
  if (!estimator) {
    ThrowUsage("--estimator " + f.estimator + ": unknown; use one of " + density::EstimatorNames());
  }
  const density::DensityModel model = FitModelOnFile(f.features, *estimator, SettingsFromFlags(*estimator, f), f.seed);
  io::WriteDensityModel(f.out, model);
  if (!f.quiet) PrintModel(model, f.out);
  return 0;
}

int RunDensityScore(const DensityScoreFlags& f) {
  const auto limit = ThreadLimit(f.threads);
  // --out may be --data itself: the in-place update keeps every dataset.
  RefuseOutputOverInput(f.out, "--out", f.model, "--model");
  if (!f.features.empty()) RefuseOutputOverInput(f.out, "--out", f.features, "--features");
  const ScoringModel model = ReadScoringModel(f.model);
  // Raw predictions are matched, and the output is the matched detections
  // file with the density (so it may not replace an input).
  const io::DetectionsSource source{f.data, f.ground_truth, f.query};
  const io::SourceForm form = io::FormOf(source);
  const bool raw = form != io::SourceForm::kDetectionsFile;
  io::DetectionsRequest request;
  if (!raw) {
    request.datasets = io::OptionalDatasets::None();
    request.datasets.z_dens = true;
  }
  request.truth = request.query = raw;
  for (const auto& [flag, path] : source.Given())
    if (raw) RefuseOutputOverInput(f.out, "--out", path.string(), flag);
  const io::LoadedDetections loaded = io::LoadDetections(source, form, request);
  const Detections& d = loaded.detections;
  CheckModelClasses(model, d.class_names, f.data);  // before the queries' absence: the first thing to fix
  if (raw && !loaded.query && f.features.empty()) {
    ThrowInvalidData(f.data + ": the predictions carry no query features (/predictions/query, or query_index keys "
                     "with --query); give --features with the file that holds them");
  }
  std::optional<io::MatchedFile> matched;
  if (raw) matched.emplace(loaded);
  const std::filesystem::path data = matched ? matched->path() : std::filesystem::path(f.data);
  const Eigen::ArrayXd density = ScoreIntoCopy(
      model, d, data, f.data, f.features.empty() ? std::nullopt : std::optional<std::filesystem::path>(f.features),
      f.out);
  if (f.quiet) return 0;
  const Eigen::Index n = density.size();
  std::cout << "calib density score: wrote " << f.out << " (" << n << " detections, density";
  if (n > 0) {
    std::cout << std::setprecision(4) << " mean " << density.mean() << ", "
              << 100.0 * static_cast<double>((density.array() == 0).count()) / static_cast<double>(n) << " % at 0, "
              << 100.0 * static_cast<double>((density.array() == 1).count()) / static_cast<double>(n) << " % at 1";
  }
  std::cout << "; " << model.ref.estimator << " model " << model.ref.sha256 << ")\n";
  if (d.z_dens) {
    std::cout << "  removed /detections/z_dens: it would take precedence over the new density in "
                 "every density-aware fit\n";
  }
  return 0;
}

void RegisterDensityFit(CLI::App& app, DensityFitFlags& f) {
  app.add_option("--features", f.features, "training queries (HDF5: /features/query [N,D], /features/label [N])")->required();
  app.add_option("--estimator", f.estimator, density::EstimatorNames())->required();
  app.add_option("--out", f.out, "density model to write (HDF5)")->required();
  app.add_option("--seed", f.seed, "seed of every random draw")->check(Seed())->capture_default_str();
  app.add_option("--threads", f.threads, "at most this many threads (0: every core); the model does not depend on it")
      ->check(IntegerIn(0, 1024))
      ->capture_default_str();
  for (const density::SettingSpec* spec : AllSettingSpecs()) {
    const std::string name(spec->name);
    app.add_option_function<std::string>(
        density::FlagOf(name), [&f, name](const std::string& text) { f.settings[name] = text; },
        SettingHelp(*spec));
  }
  app.add_flag("--quiet", f.quiet, "print nothing on success");
}

void RegisterDensityScore(CLI::App& app, DensityScoreFlags& f) {
  app.add_option("--model", f.model, "density model (calib density fit)")->required();
  app.add_option("--data", f.data,
                 "detections file whose queries are scored, or raw predictions (a calib.predictions file, or a "
                 "nuScenes results JSON with --gt), matched first")
      ->required();
  app.add_option("--gt", f.ground_truth,
                 "ground truth of raw --data: a file holding /ground_truth, or the devkit's EvalBoxes JSON");
  app.add_option("--query", f.query, "HDF5 file whose /query rows a results JSON's query_index keys name");
  app.add_option("--features", f.features,
                 "the queries, from this file's /features/query or /predictions/query, row "
                 "/detections/prediction_index of each detection (default: /detections/query of --data)");
  app.add_option("--out", f.out, "a copy of --data with /detections/density (--data itself updates it in place)")->required();
  app.add_option("--threads", f.threads, "at most this many threads (0: every core)")->check(IntegerIn(0, 1024))->capture_default_str();
  app.add_flag("--quiet", f.quiet, "print nothing on success");
}

}  // namespace

Command RegisterDensity(CLI::App& app) {
  auto fit_flags = std::make_shared<DensityFitFlags>();
  auto score_flags = std::make_shared<DensityScoreFlags>();
  CLI::App* fit = app.add_subcommand("fit", "fit the per-class query-density model on training queries");
  CLI::App* score = app.add_subcommand("score", "write the normalised query density into a detections file");
  RegisterDensityFit(*fit, *fit_flags);
  RegisterDensityScore(*score, *score_flags);
  app.require_subcommand(1);
  return [fit, score, fit_flags, score_flags]() {
    if (fit->parsed()) return RunDensityFit(*fit_flags);
    if (score->parsed()) return RunDensityScore(*score_flags);
    ThrowUsage("calib density: give fit or score");
  };
}

}  // namespace calib::app
