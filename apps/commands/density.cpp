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
#include "calib/io/features_file.hpp"
#include "calib/io/sha256.hpp"
#include "commands/commands.hpp"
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
  std::string model, data, features, out;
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
  density::DensityFitRequest request;
  request.estimator = estimator;
  request.settings = SettingsFromFlags(*estimator, f);
  request.seed = f.seed;
  const io::QueryFeatures features = io::ReadTrainingFeatures(f.features);
  request.class_names = features.class_names;
  request.source = features.source;
  density::DensityModel model = density::FitDensityModel(features.queries, features.labels, request);
  model.input.path = f.features;
  model.input.sha256 = io::Sha256OfFile(f.features);
  io::WriteDensityModel(f.out, model);
  if (!f.quiet) PrintModel(model, f.out);
  return 0;
}

// The detections' classes must be the model's: the same names, or as many
// classes when the model's training file named none ("0", "1", ...).
void CheckClasses(const density::DensityModel& m, const Detections& d, const std::string& data,
                  const std::string& model_path) {
  bool numbered = true;
  for (int c = 0; c < m.num_classes(); ++c) numbered = numbered && m.class_names[static_cast<size_t>(c)] == std::to_string(c);
  const bool same = numbered ? d.num_classes() == m.num_classes() : d.class_names == m.class_names;
  if (same) return;
  auto list = [](const std::vector<std::string>& names) {
    std::string out;
    for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
    return out;
  };
  ThrowInvalidData(data + ": root attribute 'class_names' (" + list(d.class_names) + ") is not the classes of " +
                   model_path + " (" + list(m.class_names) +
                   "); score detections of the detector and classes the model was fitted on");
}

int RunDensityScore(const DensityScoreFlags& f) {
  const auto limit = ThreadLimit(f.threads);
  // --out may be --data itself: the in-place update keeps every dataset.
  RefuseOutputOverInput(f.out, "--out", f.model, "--model");
  if (!f.features.empty()) RefuseOutputOverInput(f.out, "--out", f.features, "--features");
  const density::DensityModel model = io::ReadDensityModel(f.model);
  io::ReadOptions options;
  options.datasets = io::OptionalDatasets::None();
  options.datasets.z_dens = true;
  const Detections d = io::ReadDetections(f.data, options);
  CheckClasses(model, d, f.data, f.model);
  const io::QueryFeatures queries = io::ReadDetectionQueries(
      f.data, d.size(), f.features.empty() ? std::nullopt : std::optional<std::filesystem::path>(f.features));
  const std::vector<int> labels(d.label.data(), d.label.data() + d.size());
  const Eigen::VectorXd density = density::NormalizedDensity(model, queries.queries, labels, queries.source);
  io::WriteDensityCopy(f.data, f.out, density.array(), d.z_dens.has_value());
  if (f.quiet) return 0;
  const Eigen::Index n = density.size();
  std::cout << "calib density score: wrote " << f.out << " (" << n << " detections, density";
  if (n > 0) {
    std::cout << std::setprecision(4) << " mean " << density.mean() << ", "
              << 100.0 * static_cast<double>((density.array() == 0).count()) / static_cast<double>(n) << " % at 0, "
              << 100.0 * static_cast<double>((density.array() == 1).count()) / static_cast<double>(n) << " % at 1";
  }
  std::cout << ")\n";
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
  app.add_option("--data", f.data, "detections file whose queries are scored")->required();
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
