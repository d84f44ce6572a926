// calib sweep: every method x scope (x gamma) fitted on the calibration part
// of a validation file and evaluated on its test part and on shifted files.
// Results are files under DIR, each written atomically with the fingerprint
// of what made it; a re-run keeps those whose fingerprint matches and redoes
// the rest, saying why. --shard K/N runs a fixed slice of the jobs.
#include <tbb/task_arena.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <ctime>
#include <functional>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <variant>

#include "calib/error.hpp"
#include "calib/artefact.hpp"
#include "calib/bootstrap_cost.hpp"
#include "calib/evaluate_artefact.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_cost.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/fitters/schedule.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/evaluation_json.hpp"
#include "calib/split.hpp"
#include "calib/version.hpp"
#include "commands/bootstrap_flags.hpp"
#include "commands/commands.hpp"
#include "commands/sweep_bootstrap.hpp"
#include "commands/sweep_detection.hpp"
#include "commands/sweep_fingerprint.hpp"
#include "commands/sweep_inputs.hpp"
#include "options/fit_options.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct SweepFlags {
  SweepSourceFlags inputs;  // --data, --shift and their raw partners
  std::string out;
  std::string methods = "all";
  std::string scopes = "global,classwise";
  std::optional<std::string> gammas;  // absent: 0.2 for cls, 0.3 for reg
  std::string shard = "1/1";
  int jobs = 1;
  // --thresholds, --fitter, --seed, --da-ir-search and --calib-fraction,
  // from the fit settings' table; the other settings keep their defaults.
  FitSettingFlags settings;
  bool full_curves = false;
  BootstrapFlags bootstrap;  // intervals and paired comparisons in the metrics
  // From `settings`, resolved before the run (SweepSettings).
  std::vector<double> grid;
  double calib_fraction = 0.4;
  std::string fitter;
  std::uint64_t seed = 0;
};

// The table's value of sweep setting `name`: the text given, else the default.
std::string SweepSettingText(const SweepFlags& f, std::string_view name) {
  const std::string* text = f.settings.Text(name);
  return text ? *text : SettingDefault(FitSettingNamed(name));
}

// Resolves the settings every job shares, checked by the table.
void SweepSettings(SweepFlags* f) {
  f->grid = ParseThresholdGrid(SweepSettingText(*f, "thresholds"), "--thresholds");
  f->calib_fraction = CheckedReal("calib-fraction", SettingInput::Text(SweepSettingText(*f, "calib-fraction")),
                                  Spelling::kFlag);
  f->fitter = SweepSettingText(*f, "fitter");
  ParseFitter(f->fitter, "--fitter");
  f->seed = std::get<std::uint64_t>(CheckedSetting(
      FitSettingNamed("seed"), SettingInput::Text(SweepSettingText(*f, "seed")), Spelling::kFlag));
}

struct FitJob {
  Task task;
  std::string method;
  Scope scope;
  double gamma;
  std::string id;  // file stem
};

std::string GammaText(double g) {
  std::ostringstream s;
  s << g;
  return s.str();
}

// The jobs in their canonical order (the order shards slice).
std::vector<FitJob> PlanFits(const SweepFlags& f) {
  std::vector<std::pair<Task, std::string>> methods;
  if (f.methods == "all") {
    for (ClsMethod m : kAllClsMethods) methods.emplace_back(Task::kClassification, std::string(ClsMethodName(m)));
    for (RegMethod m : kAllRegMethods) methods.emplace_back(Task::kRegression, std::string(RegMethodName(m)));
  } else {
    for (const auto& item : ParseList(f.methods, "--methods")) {
      const auto colon = item.find(':');
      const std::string task = colon == std::string::npos ? "" : item.substr(0, colon);
      const std::string name = colon == std::string::npos ? item : item.substr(colon + 1);
      if (task == "cls" && ParseClsMethod(name)) {
        methods.emplace_back(Task::kClassification, std::string(ClsMethodName(*ParseClsMethod(name))));
      } else if (task == "reg" && ParseRegMethod(name)) {
        methods.emplace_back(Task::kRegression, std::string(RegMethodName(*ParseRegMethod(name))));
      } else {
        ThrowUsage("--methods: '" + item + "' must be cls:NAME or reg:NAME (e.g. cls:DA-TS,reg:TS), or all");
      }
    }
    for (size_t a = 0; a < methods.size(); ++a)
      for (size_t b = 0; b < a; ++b)
        if (methods[a] == methods[b]) ThrowUsage("--methods: " + methods[a].second + " is listed twice");
  }
  std::vector<Scope> scopes;
  for (const auto& s : ParseList(f.scopes, "--scopes")) scopes.push_back(ParseScope(s, "--scopes"));
  std::vector<double> gammas;
  if (f.gammas) {
    for (const auto& g : ParseList(*f.gammas, "--gamma"))
      gammas.push_back(CheckedReal("gamma", SettingInput::Text(g), Spelling::kFlag));
    for (size_t a = 0; a < gammas.size(); ++a)
      for (size_t b = 0; b < a; ++b)
        if (GammaText(gammas[a]) == GammaText(gammas[b]))
          ThrowUsage("--gamma: " + GammaText(gammas[a]) + " is listed twice (to 6 digits, as in the file names)");
  }
  std::vector<FitJob> jobs;
  bool any_density_aware = false;
  for (const auto& [task, method] : methods) {
    const bool cls = task == Task::kClassification;
    const maps::MethodTraits& traits = cls ? maps::TraitsOf(*ParseClsMethod(method))
                                           : maps::TraitsOf(*ParseRegMethod(method));
    const bool density_aware = traits.density_aware;
    any_density_aware = any_density_aware || density_aware;
    // A map gamma does not change (DA-IR) is fitted once, at the task's
    // default gamma, whatever --gamma lists: its fits at other gammas would
    // be the same fits again.
    std::vector<double> use = maps::UsesGamma(traits) && !gammas.empty()
                                  ? gammas
                                  : std::vector<double>{cls ? 0.2 : 0.3};
    for (Scope scope : scopes) {
      for (double g : use) {
        std::string id = std::string(cls ? "cls" : "reg") + "-" + method + "-" + std::string(ScopeName(scope));
        if (density_aware) id += "-g" + GammaText(g);
        jobs.push_back({task, method, scope, g, id});
      }
    }
  }
  if (f.gammas && !any_density_aware)
    ThrowUsage("--gamma does not apply here: no method of --methods uses the density");
  return jobs;
}

// --fitter names the route of the smooth objectives; IR and HB are closed
// form, DA-IR and the MCA fits cannot use Ceres and run DE instead.
Fitter SweepFitter(const FitJob& job, Fitter requested) {
  if (requested != Fitter::kCeres) return requested;
  if (job.task == Task::kRegression) return Fitter::kDe;  // MCA is not smooth
  const ClsMethod m = *ParseClsMethod(job.method);
  return IsSmooth(m) || maps::TraitsOf(m).num_params == 0 ? requested : Fitter::kDe;
}

// The settings of one job: what the sweep was given, its target and gain,
// and its route (SweepFitter).
FitSettingInputs JobSettings(const SweepFlags& f, const FitJob& job, Fitter requested) {
  FitSettingInputs in = f.settings.Given();
  in.Give("task", SettingInput::Text(job.task == Task::kClassification ? "cls" : "reg"));
  in.Give("method", SettingInput::Text(job.method));
  in.Give("scope", SettingInput::Text(std::string(ScopeName(job.scope))));
  in.Give("gamma", SettingInput::Real(job.gamma));
  in.Give("fitter", SettingInput::Text(std::string(FitterName(SweepFitter(job, requested)))));
  return in;
}

// A setting given to the sweep that none of its jobs uses is a usage error,
// with the reason the first job gives (--da-ir-search without DA-IR).
void RefuseUnusedSweepSettings(const SweepFlags& f, const std::vector<FitJob>& jobs, Fitter requested) {
  for (const FitSetting& s : FitSettingTable()) {
    if (f.settings.Text(s.name) == nullptr || jobs.empty()) continue;
    std::string first_reason;
    bool used = false;
    for (const FitJob& job : jobs) {
      const FitRequest r = MakeFitRequest(JobSettings(f, job, requested), Spelling::kFlag, UnusedSettings::kIgnore);
      const FitContext c = r.task == Task::kClassification ? ContextOf(r.classification) : ContextOf(r.regression);
      const std::string why = UnusedBecause(s, c, Spelling::kFlag);
      used = used || why.empty();
      if (first_reason.empty()) first_reason = why;
    }
    if (!used)
      ThrowUsage(SettingLabel(s, Spelling::kFlag) + " does not apply here: no job of the sweep uses it (" +
                 first_reason + ")");
  }
}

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

// Whether an output is kept, and why not; records the reasons of a redo.
struct Verdict {
  bool keep = false;
  bool existed = false;
  std::vector<std::string> why;
};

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

// Expected seconds of evaluating one artefact of `task` (none: the
// uncalibrated detector) on a split of `rows` detections at `thresholds`
// thresholds (metrics and curves at each), in the units of fit_cost.hpp.
// Calibrated on the same measured sweep as fit_cost.cpp (25 splits of 1.05 M
// detections in all, 12 thresholds): the uncalibrated job took 1.6 s, a
// classification job 1.7 to 2.2 s beyond its fits, a regression one 3.9 s.
double ExpectedEvaluationSeconds(std::int64_t rows, size_t thresholds, std::optional<Task> task) {
  const double per_row_and_threshold = !task                            ? 1.3e-7
                                       : *task == Task::kClassification ? 1.5e-7
                                                                        : 3.1e-7;
  return per_row_and_threshold * static_cast<double>(rows) * static_cast<double>(thresholds);
}

std::string Duration(double seconds) {
  std::ostringstream s;
  const auto total = static_cast<long>(seconds);
  if (total >= 3600) s << total / 3600 << "h";
  if (total >= 60) s << (total / 60) % 60 << "m";
  s << std::setw(total >= 60 ? 2 : 1) << std::setfill('0') << total % 60 << "s";
  return s.str();
}

// Progress on stderr and the log. The estimate of the time left comes from
// the jobs' expected costs (fit_cost.hpp plus the evaluations), not from
// job counts: s, the seconds a job took per unit of expected cost, is
// measured on the jobs finished; the time left is s x (the expected cost of
// the jobs not started, plus what remains of the running ones) divided by
// the jobs running at once.
class Progress {
 public:
  Progress(const std::vector<double>& costs, int parallel, fs::path log)
      : total_(costs.size()), parallel_(std::max(parallel, 1)), log_(std::move(log)),
        tty_(isatty(STDERR_FILENO)) {
    for (double c : costs) not_started_ += c;
    start_ = std::chrono::steady_clock::now();
  }

  void Start(size_t job, double cost) {
    std::lock_guard<std::mutex> lock(mutex_);
    not_started_ -= cost;
    running_[job] = {cost, std::chrono::steady_clock::now()};
  }

  // `spent`: the expected cost of what the job ran (0 when it kept every
  // output), so that s stays seconds per unit of work done.
  void Done(size_t job, const std::string& id, const std::string& status, double seconds, double spent,
            const std::vector<std::string>& why) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++done_;
    running_.erase(job);
    seconds_ += seconds;
    spent_ += spent;
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    std::string reasons;
    for (const auto& w : why) reasons += (reasons.empty() ? ": " : "; ") + w;
    std::ofstream(log_, std::ios::app) << Timestamp() << " " << status << " " << id << " "
                                       << std::fixed << std::setprecision(2) << seconds << " s" << reasons
                                       << "\n";
    double eta = 0.0;
    if (spent_ > 0) {
      const double per_cost = seconds_ / spent_;
      double left = per_cost * not_started_;
      for (const auto& [j, r] : running_)
        left += std::max(0.0, per_cost * r.cost - std::chrono::duration<double>(now - r.start).count());
      eta = left / parallel_;
    }
    std::cerr << (tty_ ? "\r" : "") << "sweep: " << done_ << "/" << total_ << " jobs done, "
              << Duration(elapsed) << " elapsed, ETA " << Duration(eta) << "  " << (tty_ ? "" : "\n")
              << std::flush;
  }

  void Finish() {
    if (tty_) std::cerr << "\n";
  }

 private:
  static std::string Timestamp() {
    const std::time_t now = std::time(nullptr);
    char buffer[32];
    std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    return buffer;
  }

  struct Running {
    double cost;
    std::chrono::steady_clock::time_point start;
  };
  size_t total_, done_ = 0;
  int parallel_;
  double not_started_ = 0.0, seconds_ = 0.0, spent_ = 0.0;
  std::map<size_t, Running> running_;
  fs::path log_;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
  std::mutex mutex_;
};

struct Split {
  std::string name;  // "val-test", or the shifted file's stem
  std::string path;
  Part part;
  std::shared_ptr<const Detections> data;
  std::vector<Eigen::Index> rows;
  std::string sha256;
  // The evaluation input of `rows`, built once for every job (it does not
  // depend on the artefact): a shifted file's arrays are taken from `data`
  // into it, but for those artefacts read again (ArtefactInputs).
  std::shared_ptr<const EvaluationInput> input;
  nlohmann::json source;  // a raw source's record (io::SourceRecord), else null
  std::shared_ptr<const SplitDetectionQuality> detection;
};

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

// The global artefact of one method and gamma that the sweep also fits
// class-wise (RunSweep, "shared_global").
struct SharedGlobal {
  std::once_flag once;
  std::optional<Artefact> artefact;
  Verdict verdict;
};

// A job's evaluation of a split (the detector's, or a naive job's that its
// density-aware jobs compare with), computed once by the first job
// that needs it.
struct SharedEvaluation {
  std::once_flag once;
  std::optional<Evaluation> evaluation;
};

// What a sweep was asked for, as its manifest shows it to a reader.
json SweepSettingsSummary(const SweepFlags& f, const std::vector<double>& grid) {
  json summary = {{"data", f.inputs.data},
                  {"shifts", f.inputs.shifts},
                  {"methods", f.methods},
                  {"scopes", f.scopes},
                  {"thresholds", grid},
                  {"gamma", f.gammas ? json(*f.gammas) : json("default")},
                  {"fitter", f.fitter},
                  {"seed", f.seed},
                  {"calib_fraction", f.calib_fraction},
                  {"bootstrap", f.bootstrap.bootstrap}};
  // Raw sources' partners, where given.
  if (!f.inputs.ground_truth.empty()) summary["gt"] = f.inputs.ground_truth;
  if (!f.inputs.query.empty()) summary["query"] = f.inputs.query;
  if (!f.inputs.shift_ground_truths.empty()) summary["shift_gt"] = f.inputs.shift_ground_truths;
  if (!f.inputs.shift_queries.empty()) summary["shift_query"] = f.inputs.shift_queries;
  return summary;
}

// Whether a job's outputs were all kept, written anew, or redone, and why.
struct JobOutcome {
  std::string status;
  std::vector<std::string> why;
};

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

int RunSweep(const SweepFlags& f) {
  const auto [shard, shards] = ParseShard(f.shard, "--shard");
  const std::vector<double>& grid = f.grid;
  const Fitter fitter = ParseFitter(f.fitter, "--fitter");
  const std::vector<FitJob> fits = PlanFits(f);
  RefuseUnusedSweepSettings(f, fits, fitter);
  const BootstrapOptions bootstrap_options = BootstrapOptionsOf(f.bootstrap);
  const fs::path dir(f.out);
  const std::vector<SweepSource> sources = PlanSweepSources(f.inputs, dir);

  // The options of each fit, built as calib fit builds them (and checked
  // before any work starts).
  auto cls_options = [&](const FitJob& job) {
    return MakeFitRequest(JobSettings(f, job, fitter), Spelling::kFlag, UnusedSettings::kIgnore).classification;
  };
  auto reg_options = [&](const FitJob& job) {
    return MakeFitRequest(JobSettings(f, job, fitter), Spelling::kFlag, UnusedSettings::kIgnore).regression;
  };
  auto fingerprint = [&](const FitJob& job, const FitData& data) {
    return job.task == Task::kClassification ? FitFingerprint(cls_options(job), data)
                                             : FitFingerprint(reg_options(job), data);
  };
  for (const FitJob& job : fits) fingerprint(job, {});

  std::error_code ec;
  for (const char* sub : {"artefacts", "metrics", "fingerprints"}) fs::create_directories(dir / sub, ec);
  if (ec) throw Error(ErrorCode::kOther, "--out " + f.out + ": cannot create the folder (" + ec.message() + ")");

  // The validation source serves the fits (calibration part) and the
  // test-part evaluation; every shifted source is evaluated whole. Each is
  // hashed once, and a raw one matched once (sweep_inputs.hpp). Detection
  // quality's inputs are gathered before the evaluation input takes the
  // arrays.
  const fs::path log = dir / "sweep.log";
  auto detection_of = [&](const Detections& d, const std::optional<DetectionTruth>& truth,
                          const std::vector<Eigen::Index>& rows, Part part, const std::string& path) {
    std::string absent;
    std::optional<DetectionInput> in;
    if (truth) in = MakeDetectionInput(d, *truth, rows, part, f.calib_fraction, path, &absent);
    return std::make_shared<const SplitDetectionQuality>(std::move(in), std::move(absent));
  };
  io::LoadedDetections val_read = LoadSweepSource(sources[0], log);
  const nlohmann::json val_source = io::SourceRecord(val_read, io::DetectionsRequest{}.match);
  auto val = std::make_shared<const Detections>(std::move(val_read.detections));
  const std::string val_sha = std::move(val_read.sha256);
  std::vector<Eigen::Index> test_rows =
      SelectNonEmptyPart(val->sample, Part::kTest, f.calib_fraction, "--calib-fraction", f.inputs.data);
  auto val_detection = detection_of(*val, val_read.truth, test_rows, Part::kTest, f.inputs.data);
  val_read.truth.reset();
  // With --bootstrap, each split's resamples (of its frames and of its ground
  // truth's, as calib evaluate draws them; drawn before an input takes the
  // `sample` column), one set of figures for each job (0 the uncalibrated
  // detector): splits[s]'s are boots[s]'s.
  std::vector<std::shared_ptr<EvaluateBootstrap>> boots;
  const auto draw_resamples = [&](const Detections& d, const std::vector<Eigen::Index>& rows,
                                  const SplitDetectionQuality& quality) {
    boots.push_back(bootstrap_options.replicates > 0
                        ? std::make_shared<EvaluateBootstrap>(d.sample, rows, bootstrap_options, fits.size() + 1,
                                                              quality.TruthFrames())
                        : nullptr);
  };
  draw_resamples(*val, test_rows, *val_detection);
  auto test_input = std::make_shared<const EvaluationInput>(MakeEvaluationInput(*val, test_rows));
  std::vector<Split> splits = {{"val-test", f.inputs.data, Part::kTest, val, std::move(test_rows), val_sha,
                                std::move(test_input), val_source, std::move(val_detection)}};
  for (size_t k = 1; k < sources.size(); ++k) {
    const SweepSource& source = sources[k];
    const std::string path = source.source.data.string();
    io::LoadedDetections read = LoadSweepSource(source, log);
    std::vector<Eigen::Index> all(static_cast<size_t>(read.detections.size()));
    for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<Eigen::Index>(i);
    auto detection = detection_of(read.detections, read.truth, all, Part::kAll, path);
    read.truth.reset();
    draw_resamples(read.detections, all, *detection);
    auto input = std::make_shared<const EvaluationInput>(
        MakeEvaluationInput(read.detections, all, ArtefactInputs{true, true}));
    auto d = std::make_shared<const Detections>(std::move(read.detections));
    splits.push_back({source.name, path, Part::kAll, d, std::move(all), std::move(read.sha256), std::move(input),
                      io::SourceRecord(read, io::DetectionsRequest{}.match), std::move(detection)});
  }
  const std::vector<Eigen::Index> calib_rows = SelectPart(val->sample, Part::kCalib, f.calib_fraction);

  // A job: the uncalibrated evaluations, or one fit with its evaluations.
  // Shards slice the canonical order; each shard runs its jobs longest
  // expected first (docs/sweep.md, "Order and time estimate").
  const size_t total_jobs = fits.size() + 1;
  std::vector<size_t> mine;
  for (size_t j = 0; j < total_jobs; ++j)
    if (static_cast<int>(j % static_cast<size_t>(shards)) == shard - 1) mine.push_back(j);
  // The expected cost of job j's evaluation of split s (job 0: the
  // uncalibrated detector), its bootstrap included.
  auto evaluate_cost = [&](size_t j, size_t s) {
    const auto rows = static_cast<std::int64_t>(splits[s].rows.size());
    const std::optional<Task> task = j == 0 ? std::nullopt : std::optional<Task>(fits[j - 1].task);
    return ExpectedEvaluationSeconds(rows, grid.size(), task) +
           ExpectedBootstrapSeconds(rows, grid.size(), bootstrap_options.replicates, task);
  };
  // The global artefact of each method and gamma the sweep also fits
  // class-wise, obtained once by whichever of its two jobs asks first (the
  // class-wise one, as the larger, usually): the class-wise fit takes its
  // global fits from it, the global job writes it (when in this shard) and
  // evaluates it. Obtained in an isolated region, so that a thread waiting
  // inside it for its own fits never starts the other job, which would wait
  // on the same flag.
  // By job id: these global jobs, and with --bootstrap the naive jobs below.
  std::map<std::string, SharedGlobal> shared_globals;
  std::map<std::string, const FitJob*> global_sibling;  // class-wise id -> global job
  std::map<std::string, size_t> classwise_job;           // global id -> its class-wise job
  for (const FitJob& job : fits) {
    if (job.scope != Scope::kGlobal) continue;
    for (size_t c = 0; c < fits.size(); ++c) {
      const FitJob& other = fits[c];
      if (other.scope == Scope::kClasswise && other.task == job.task && other.method == job.method &&
          other.gamma == job.gamma) {
        global_sibling[other.id] = &job;
        classwise_job[job.id] = c + 1;  // job numbers count the uncalibrated one as 0
        shared_globals[job.id];
      }
    }
  }
  // With --bootstrap, each density-aware job's naive job (the job number of
  // its method's baseline of the same task and scope; 0 for none), whose
  // artefact and evaluations it compares with on the same resamples: that
  // artefact is shared as the global ones are (obtained by whichever job
  // asks first).
  std::vector<size_t> naive_job(total_jobs, 0);
  for (size_t j = 1; bootstrap_options.replicates > 0 && j < total_jobs; ++j) {
    const FitJob& aware = fits[j - 1];
    const maps::MethodTraits& traits = aware.task == Task::kClassification
                                           ? maps::TraitsOf(*ParseClsMethod(aware.method))
                                           : maps::TraitsOf(*ParseRegMethod(aware.method));
    if (!traits.density_aware) continue;
    for (size_t n = 1; n < total_jobs; ++n) {
      const FitJob& naive = fits[n - 1];
      if (naive.task == aware.task && naive.method == traits.baseline && naive.scope == aware.scope) {
        naive_job[j] = n;
        shared_globals[naive.id];
      }
    }
  }
  std::vector<double> fit_cost(mine.size(), 0.0), cost(mine.size());
  for (size_t k = 0; k < mine.size(); ++k) {
    if (mine[k] > 0) {
      const FitJob& job = fits[mine[k] - 1];
      fit_cost[k] = job.task == Task::kClassification ? ExpectedArtefactSeconds(*val, calib_rows, cls_options(job))
                                                      : ExpectedArtefactSeconds(*val, calib_rows, reg_options(job));
      // Its fits are expected to come from its class-wise job (the larger,
      // so started first) when that is in this shard.
      const auto sibling = classwise_job.find(job.id);
      if (sibling != classwise_job.end() && std::count(mine.begin(), mine.end(), sibling->second) > 0)
        fit_cost[k] = 0.0;
    }
    cost[k] = fit_cost[k];
    for (size_t s = 0; s < splits.size(); ++s) cost[k] += evaluate_cost(mine[k], s);
  }
  Progress progress(cost, f.jobs, dir / "sweep.log");

  EvaluationOptions options;
  options.keep_curves = true;

  // Each split's evaluation without an artefact: the uncalibrated job's
  // metrics, and the family every artefact leaves alone (a classification
  // artefact's regression metrics are the detector's, and the reverse), so
  // that family is computed once per split instead of once per job
  // (EvaluateOnGrid's `detector`). Kept likewise, with --bootstrap: a naive
  // job's evaluations, which its density-aware jobs compare with. Computed
  // in an isolated region, as the shared global fits below, so that a thread
  // waiting inside it never starts another job that would wait on the same
  // flag. Job j's evaluation of split s is shared_evaluations[j][s].
  std::vector<bool> shared_evaluation(total_jobs, false);
  shared_evaluation[0] = true;
  for (size_t n : naive_job)
    if (n > 0) shared_evaluation[n] = true;
  std::vector<std::vector<SharedEvaluation>> shared_evaluations(total_jobs);
  for (size_t j = 0; j < total_jobs; ++j)
    if (shared_evaluation[j]) shared_evaluations[j] = std::vector<SharedEvaluation>(splits.size());
  const auto split_index = [&](const Split& s) { return static_cast<size_t>(&s - splits.data()); };
  std::function<const Evaluation&(size_t, const Artefact*, const std::string&, const Split&)> job_evaluation;
  const auto compute_evaluation = [&](size_t j, const Artefact* a, const std::string& path, const Split& s) {
    std::optional<GridBootstrap> boot;
    if (boots[split_index(s)]) boot.emplace(boots[split_index(s)]->For(j));
    if (j == 0)
      return EvaluateOnGrid(*s.input, {*s.data, s.path, s.rows}, nullptr, "", grid, options, nullptr,
                            boot ? &*boot : nullptr);
    const Evaluation& detector = job_evaluation(0, nullptr, "", s);
    return EvaluateOnGrid(*s.input, {*s.data, s.path, s.rows}, a, path, grid, options, &detector,
                          boot ? &*boot : nullptr);
  };
  // Job j's evaluation of split s: the shared one where others read it,
  // else `scratch` holds it.
  const auto evaluation_of = [&](size_t j, const Artefact* a, const std::string& path, const Split& s,
                                 std::optional<Evaluation>* scratch) -> const Evaluation& {
    if (shared_evaluation[j]) return job_evaluation(j, a, path, s);
    return scratch->emplace(compute_evaluation(j, a, path, s));
  };
  job_evaluation = [&](size_t j, const Artefact* a, const std::string& path, const Split& s) -> const Evaluation& {
    SharedEvaluation& shared = shared_evaluations[j][split_index(s)];
    std::call_once(shared.once, [&] {
      tbb::this_task_arena::isolate([&] { shared.evaluation = compute_evaluation(j, a, path, s); });
    });
    return *shared.evaluation;
  };

  // The fingerprint of job `id`'s metrics file of split s; `method` is the
  // artefact's (none for the detector as is), `fit` its fit's fingerprint.
  using MethodId = std::variant<ClsMethod, RegMethod>;
  auto metrics_fingerprint = [&](size_t j, const std::optional<MethodId>& method, const Fingerprint& fit,
                                 const Split& s) {
    Fingerprint wanted = EvaluationFingerprint(
        {s.sha256, std::string(PartName(s.part)), f.calib_fraction}, grid, options, fit);
    wanted["full_curves"] = f.full_curves;  // what the file holds
    // Detection quality where the split has ground truth, and the fit whose
    // confidences re-rank it (sweep_detection.hpp).
    wanted["detection"] = s.detection->available() ? json{{"fit_threshold", grid.front()}} : json(nullptr);
    // The instruction set (or "scalar") that the last bits of the artefact's
    // outputs depend on, where they depend on one (calib/artefact.hpp).
    if (method) {
      const std::string application = MapApplicationOf(*method);
      if (!application.empty()) wanted["evaluation"]["map_application"] = application;
    }
    if (bootstrap_options.replicates > 0) {
      const size_t n = naive_job[j];
      wanted["bootstrap"] = SweepBootstrapFingerprint(
          bootstrap_options, n > 0 ? fits[n - 1].id : "",
          n > 0 ? fingerprint(fits[n - 1], {val_sha, f.calib_fraction}) : json(nullptr));
    }
    return wanted;
  };
  auto metrics_name = [](const std::string& id, const Split& s) { return id + "__" + s.name + ".json"; };
  auto method_of = [](const FitJob& job) -> MethodId {
    if (job.task == Task::kClassification) return *ParseClsMethod(job.method);
    return *ParseRegMethod(job.method);
  };

  // The run's manifest: every metrics file this sweep (all its shards)
  // makes, with its fingerprint, so that `calib report` shows this run's
  // results and no other's. Written before any job, so a run stopped early
  // still says what it was to make.
  {
    json outputs = json::object();
    for (const Split& s : splits) outputs[metrics_name("uncalibrated", s)] = metrics_fingerprint(0, std::nullopt, nullptr, s);
    for (size_t j = 1; j < total_jobs; ++j) {
      const FitJob& job = fits[j - 1];
      const Fingerprint fit = fingerprint(job, {val_sha, f.calib_fraction});
      for (const Split& s : splits)
        outputs[metrics_name(job.id, s)] = metrics_fingerprint(j, method_of(job), fit, s);
    }
    json manifest = {{"schema", kSweepRunSchema},
                     {"schema_version", 1},
                     {"calib_version", std::string(Version())},
                     {"settings", SweepSettingsSummary(f, grid)},
                     {"outputs", std::move(outputs)}};
    io::WriteTextAtomically(dir / kSweepRunFile, manifest.dump(1) + "\n");
  }

  // Writes the metrics file unless one with the same fingerprint is there.
  auto artefact_path = [&](const FitJob& job) { return dir / "artefacts" / (job.id + ".json"); };
  // The artefact of a job another job also reads (shared_globals), obtained
  // once (assigned below).
  std::function<SharedGlobal&(const FitJob&)> shared_global;

  // Writes the metrics file of job `job` (0: the detector), of artefact `a`.
  auto evaluate = [&](size_t job, const Artefact* a, const std::string& path_of_a, const Fingerprint& fit,
                      const std::string& id, const Split& s) {
    const fs::path out = dir / "metrics" / metrics_name(id, s);
    const Fingerprint wanted =
        metrics_fingerprint(job, a ? std::optional<MethodId>(a->method) : std::nullopt, fit, s);
    const json stored = StoredFingerprint(out, "calib.evaluation");
    Verdict v = Judge(stored, wanted);
    if (v.keep) return v;
    if (stored.is_object()) v.why = MetricsDifferences(stored, wanted, s.name);
    const EvaluationInput& base = *s.input;
    std::optional<Evaluation> scratch;
    const Evaluation& e = evaluation_of(job, a, path_of_a, s, &scratch);
    io::EvaluationContext ctx;
    ctx.path = s.path;
    ctx.sha256 = s.sha256;
    ctx.part = std::string(PartName(s.part));
    ctx.calib_fraction = f.calib_fraction;
    ctx.n_detections = static_cast<Eigen::Index>(s.rows.size());
    ctx.label = id;
    ctx.confidence_source = a && a->task() == Task::kClassification ? "artefact" : base.confidence_source;
    ctx.variance_source = a && a->task() == Task::kRegression ? "artefact" : base.variance_source;
    ctx.regression_absent_reason = base.regression_absent_reason;
    ctx.curves = f.full_curves ? io::CurveDetail::kPerClass : io::CurveDetail::kPooled;
    ctx.source = s.source;
    json j = io::EvaluationToJson(e, s.data->class_names, ctx);
    j["split"] = s.name;
    if (s.detection->available()) j["detection"] = s.detection->Member(a, path_of_a, grid.front(), *s.data, s.rows);
    if (a) {
      j["artefact"] = {{"id", id}, {"task", std::string(TaskName(a->task()))},
                       {"method", std::string(a->MethodName())}, {"scope", std::string(ScopeName(a->scope))},
                       {"gamma", a->gamma}};
    }
    if (const EvaluateBootstrap* boot = boots[split_index(s)].get()) {
      NaiveEvaluation naive;
      if (const size_t n = naive_job[job]; n > 0) {
        const FitJob& naive_fit = fits[n - 1];
        naive.index = n;
        naive.id = naive_fit.id;
        naive.artefact = &*shared_global(naive_fit).artefact;
        naive.evaluation = &job_evaluation(n, naive.artefact, artefact_path(naive_fit).string(), s);
      }
      AddSweepBootstrapToJson(*boot, job, id, a, e, job_evaluation(0, nullptr, "", s),
                              naive.artefact ? &naive : nullptr, &j);
    }
    j["fingerprint"] = wanted;
    io::WriteTextAtomically(out, j.dump() + "\n");  // compact: no indentation
    return v;
  };

  // The artefact of a job: the stored one when its fingerprint matches and
  // it reads back with a fit at every threshold, else a new fit (v->keep
  // says which; store() writes a new one). `global_fits`, when there is one,
  // gives a class-wise job's global artefact of the same method and gamma,
  // whose fits it takes instead of fitting them again
  // (RegressionFitOptions::global_fits); it is asked only for a new fit.
  const ArtefactInput input{f.inputs.data, val_sha, "calib", f.calib_fraction,
                            static_cast<std::int64_t>(calib_rows.size()),
                            val_source.is_null() ? std::string() : val_source.dump()};
  auto fingerprint_path_of = [&](const FitJob& job) { return dir / "fingerprints" / (job.id + ".json"); };
  auto obtain = [&](const FitJob& job, const Fingerprint& wanted, Verdict* v,
                    const std::function<const Artefact*()>& global_fits) {
    const fs::path path = artefact_path(job);
    const fs::path fingerprint_path = fingerprint_path_of(job);
    std::optional<Artefact> a;
    std::error_code no_throw;
    if (fs::exists(path, no_throw)) {
      *v = Judge(StoredFingerprint(fingerprint_path, "calib.fingerprint"), wanted);
      v->existed = true;
      if (v->why.empty() && !v->keep) v->why = {"no fingerprint stored"};
      try {
        if (v->keep) a = io::ReadArtefact(path);
      } catch (const Error&) {
        v->why = {"artefact unreadable"};
      }
      if (a && !HasFitsAt(*a, grid)) v->why = {"artefact lacks a fit of the grid"};
      if (!v->why.empty()) a.reset();
    }
    v->keep = a.has_value();
    if (a) return std::move(*a);
    if (job.task == Task::kClassification) {
      ClassificationFitOptions o = cls_options(job);
      o.global_fits = global_fits ? global_fits() : nullptr;
      return FitClassificationArtefact(*val, calib_rows, o, input);
    }
    RegressionFitOptions o = reg_options(job);
    o.global_fits = global_fits ? global_fits() : nullptr;
    return FitRegressionArtefact(*val, calib_rows, o, input);
  };
  auto store = [&](const FitJob& job, const Fingerprint& wanted, const Artefact& fresh) {
    const fs::path path = artefact_path(job);
    const fs::path fingerprint_path = fingerprint_path_of(job);
    // The old fingerprint goes first: a run killed before the new one is
    // written leaves an artefact that no fingerprint vouches for.
    std::error_code no_throw;
    fs::remove(fingerprint_path, no_throw);
    io::WriteArtefact(path, fresh);
    io::WriteTextAtomically(
        fingerprint_path,
        json{{"schema", "calib.fingerprint"}, {"id", job.id}, {"fingerprint", wanted}}.dump(1) + "\n");
  };

  // A class-wise job's global fits: its global sibling's artefact.
  auto global_fits_of = [&](const FitJob& job) {
    std::function<const Artefact*()> global_fits;
    const auto sibling = global_sibling.find(job.id);
    if (sibling != global_sibling.end())
      global_fits = [&, sibling] { return &*shared_global(*sibling->second).artefact; };
    return global_fits;
  };
  shared_global = [&](const FitJob& job) -> SharedGlobal& {
    SharedGlobal& g = shared_globals.at(job.id);
    std::call_once(g.once, [&] {
      tbb::this_task_arena::isolate([&] {
        g.artefact = obtain(job, fingerprint(job, {val_sha, f.calib_fraction}), &g.verdict, global_fits_of(job));
      });
    });
    return g;
  };

  auto run_job = [&](size_t k) {
    const size_t j = mine[k];
    progress.Start(k, cost[k]);
    const auto t0 = std::chrono::steady_clock::now();
    std::string id = "uncalibrated";
    std::vector<Verdict> verdicts;
    if (j == 0) {
      for (const Split& s : splits) verdicts.push_back(evaluate(0, nullptr, "", nullptr, id, s));
    } else {
      const FitJob& job = fits[j - 1];
      id = job.id;
      const Fingerprint wanted = fingerprint(job, {val_sha, f.calib_fraction});
      Verdict v;
      std::optional<Artefact> own;
      const Artefact* a = nullptr;
      if (shared_globals.count(job.id)) {
        SharedGlobal& g = shared_global(job);
        v = g.verdict;
        a = &*g.artefact;
      } else {
        own = obtain(job, wanted, &v, global_fits_of(job));
        a = &*own;
      }
      if (!v.keep) store(job, wanted, *a);
      verdicts.push_back(v);
      const std::string path = artefact_path(job).string();
      for (const Split& s : splits) verdicts.push_back(evaluate(j, a, path, wanted, job.id, s));
    }
    // The expected cost of what ran: the fit unless its artefact was kept,
    // and each evaluation not kept.
    double spent = j > 0 && !verdicts.front().keep ? fit_cost[k] : 0.0;
    const size_t first_split = j > 0 ? 1 : 0;
    for (size_t s = 0; s < splits.size(); ++s)
      if (!verdicts[first_split + s].keep) spent += evaluate_cost(j, s);
    const JobOutcome outcome = Outcome(verdicts);
    progress.Done(k, id, outcome.status,
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), spent,
                  outcome.why);
  };
  tbb::task_arena arena(f.jobs);
  arena.execute([&] { RunLargestFirst(cost, true, run_job); });
  progress.Finish();
  std::cout << "calib sweep: shard " << shard << "/" << shards << " ran " << mine.size() << " of " << total_jobs
            << " jobs; results in " << dir.string() << " (log " << (dir / "sweep.log").string() << ")\n";
  return 0;
}

}  // namespace

Command RegisterSweep(CLI::App& app) {
  auto f = std::make_shared<SweepFlags>();
  app.add_option("--data", f->inputs.data,
                 "validation split: fits on its calibration part, evaluates its test part; a detections file, or "
                 "raw predictions (a calib.predictions file, or a nuScenes results JSON with --gt), matched once "
                 "into DIR/matched/")
      ->required();
  app.add_option("--gt", f->inputs.ground_truth, "ground truth of raw --data (as calib match --gt)");
  app.add_option("--query", f->inputs.query, "HDF5 file of the query rows of a results JSON --data");
  app.add_option("--shift", f->inputs.shifts, "shifted splits, each evaluated whole (detections files or raw predictions)");
  app.add_option("--shift-gt", f->inputs.shift_ground_truths,
                 "ground truth of raw --shift files: once (for every one) or once per --shift, in their order");
  app.add_option("--shift-query", f->inputs.shift_queries,
                 "query rows of results JSON --shift files: once, or once per --shift");
  app.add_option("--out", f->out, "results folder (artefacts/, fingerprints/, metrics/, sweep.log)")->required();
  app.add_option("--methods", f->methods, "all, or cls:NAME,reg:NAME,...")->capture_default_str();
  app.add_option("--scopes", f->scopes, "global,classwise")->capture_default_str();
  app.add_option("--gamma", f->gammas,
                 "gammas in [0, 1) for the density-aware methods, e.g. 0.1,0.2,0.3 (default 0.2 cls, 0.3 reg)");
  app.add_option("--jobs", f->jobs, "threads of the sweep: jobs at once, and the fits inside them")->check(IntegerIn(1, 1024))->capture_default_str();
  app.add_option("--shard", f->shard, "K/N: run the K-th of N fixed slices of the jobs")->capture_default_str();
  f->settings.Register(app, {"thresholds", "fitter", "da-ir-search", "seed", "calib-fraction"});
  app.add_flag("--full-curves", f->full_curves,
               "also write every class's reliability bins and coverage curves at every threshold");
  AddBootstrapFlags(app, &f->bootstrap);
  return [f]() {
    SweepSettings(f.get());
    return RunSweep(*f);
  };
}

}  // namespace calib::app
