// One run of calib sweep (sweep_run.hpp), as a SweepRun whose members are
// its steps in the order they run: plan the jobs, load the splits, plan the
// shared fits and naive pairs, estimate the costs, write the manifest, then
// run every job of this shard (each: obtain its artefact, evaluate it on
// every split).
#include "commands/sweep_run.hpp"

#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <variant>

#include "calib/artefact.hpp"
#include "calib/bootstrap_cost.hpp"
#include "calib/error.hpp"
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
#include "commands/sweep_bootstrap.hpp"
#include "commands/sweep_detection.hpp"
#include "commands/sweep_fingerprint.hpp"
#include "commands/sweep_inputs.hpp"
#include "commands/sweep_outputs.hpp"
#include "commands/sweep_progress.hpp"
#include "commands/sweep_refit.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using MethodId = std::variant<ClsMethod, RegMethod>;
// A job's refits (--refit-bootstrap), fitted when its first metrics file
// that needs them is written.
using Refits = std::optional<std::vector<Artefact>>;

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

// The global artefact of one method and gamma that the sweep also fits
// class-wise (SweepRun::SharedGlobalOf).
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

MethodId MethodOf(const FitJob& job) {
  if (job.task == Task::kClassification) return *ParseClsMethod(job.method);
  return *ParseRegMethod(job.method);
}

std::string MetricsName(const std::string& id, const Split& s) { return id + "__" + s.name + ".json"; }

// Job numbers count the uncalibrated detector as job 0: job j > 0 is fit
// fits_[j - 1]. Every member a job reads is set before the jobs run; what
// jobs share while they run (shared_globals_, shared_evaluations_, the
// bootstraps' figures, progress_) is guarded by once flags or locks.
class SweepRun {
 public:
  explicit SweepRun(const SweepFlags& f);
  int Run();

 private:
  // Steps before the jobs, in the order Run calls them.
  void PlanJobs();
  void LoadSplits();
  void LoadValidationSplit();
  void LoadShiftedSplit(const SweepSource& source);
  std::shared_ptr<const SplitDetectionQuality> DetectionOf(const Detections& d,
                                                           const std::optional<DetectionTruth>& truth,
                                                           const std::vector<Eigen::Index>& rows, Part part,
                                                           const std::string& path) const;
  void DrawResamples(const Detections& d, const std::vector<Eigen::Index>& rows,
                     const SplitDetectionQuality& quality);
  void PlanSharedFits();
  void PlanNaivePairs();
  void PlanSharedEvaluations();
  void EstimateCosts();
  void WriteManifest() const;
  void WriteRefitDraws() const;

  // A job's fit: its options, as calib fit builds them, and fingerprint.
  ClassificationFitOptions ClsOptions(const FitJob& job) const;
  RegressionFitOptions RegOptions(const FitJob& job) const;
  Fingerprint FitFingerprintOf(const FitJob& job, const FitData& data) const;
  Fingerprint FitFingerprintOf(const FitJob& job) const { return FitFingerprintOf(job, {val_sha_, f_.calib_fraction}); }
  double EvaluateCost(size_t j, size_t s) const;
  double RefitCost(size_t j) const;

  // Evaluations of a split, shared or not.
  size_t SplitIndex(const Split& s) const { return static_cast<size_t>(&s - splits_.data()); }
  Evaluation ComputeEvaluation(size_t j, const Artefact* a, const std::string& path, const Split& s);
  const Evaluation& SharedJobEvaluation(size_t j, const Artefact* a, const std::string& path, const Split& s);
  const Evaluation& EvaluationOf(size_t j, const Artefact* a, const std::string& path, const Split& s,
                                 std::optional<Evaluation>* scratch);

  // A metrics file: its fingerprint, its document, and writing it.
  Fingerprint MetricsFingerprint(size_t j, const std::optional<MethodId>& method, const Fingerprint& fit,
                                 const Split& s) const;
  json MetricsJson(const Evaluation& e, const Artefact* a, const std::string& path_of_a, const std::string& id,
                   const Split& s) const;
  void AddBootstrap(size_t job, const Artefact* a, const std::string& id, const Evaluation& e, const Split& s,
                    json* doc);
  Verdict EvaluateOnSplit(size_t job, const Artefact* a, const std::string& path_of_a, const Fingerprint& fit,
                          const std::string& id, const Split& s, Refits* refits = nullptr);

  // --refit-bootstrap: a job's refits, and the spread of their figures.
  const std::vector<Artefact>& RefitsOf(const FitJob& job, Refits* refits) const;
  json RefitSpread(const FitJob& job, Refits* refits, const Split& s);

  // A job's artefact: kept, or fitted anew and stored.
  fs::path ArtefactPath(const FitJob& job) const { return dir_ / "artefacts" / (job.id + ".json"); }
  fs::path FingerprintPath(const FitJob& job) const { return dir_ / "fingerprints" / (job.id + ".json"); }
  std::optional<Artefact> KeptArtefact(const FitJob& job, const Fingerprint& wanted, Verdict* v) const;
  Artefact Obtain(const FitJob& job, const Fingerprint& wanted, Verdict* v,
                  const std::function<const Artefact*()>& global_fits) const;
  void Store(const FitJob& job, const Fingerprint& wanted, const Artefact& fresh) const;
  std::function<const Artefact*()> GlobalFitsOf(const FitJob& job);
  SharedGlobal& SharedGlobalOf(const FitJob& job);

  // The jobs.
  std::vector<Verdict> RunFitJob(size_t j);
  void RunJob(size_t k);

  const SweepFlags& f_;
  const std::vector<double>& grid_;
  int shard_ = 1, shards_ = 1;
  Fitter fitter_ = Fitter::kAuto;
  std::vector<FitJob> fits_;
  BootstrapOptions bootstrap_options_;
  RefitOptions refit_options_;
  fs::path dir_;
  std::vector<SweepSource> sources_;

  // The splits (LoadSplits): the validation source serves the fits (its
  // calibration part, calib_rows_) and its test part's evaluation.
  std::shared_ptr<const Detections> val_;
  std::string val_sha_;
  json val_source_;
  std::vector<Split> splits_;
  std::vector<Eigen::Index> calib_rows_;
  // With --bootstrap, each split's resamples, one set of figures for each
  // job: splits_[s]'s are boots_[s]'s.
  std::vector<std::shared_ptr<EvaluateBootstrap>> boots_;
  // With --refit-bootstrap, the calibration part's resamples.
  std::optional<RefitResamples> refit_resamples_;

  // This shard's jobs and their expected costs (EstimateCosts).
  size_t total_jobs_ = 0;
  std::vector<size_t> mine_;
  std::vector<double> fit_cost_, refit_cost_, cost_;
  std::optional<Progress> progress_;

  // What jobs share (PlanSharedFits, PlanNaivePairs, PlanSharedEvaluations).
  std::map<std::string, SharedGlobal> shared_globals_;    // by job id
  std::map<std::string, const FitJob*> global_sibling_;  // class-wise id -> global job
  std::map<std::string, size_t> classwise_job_;           // global id -> its class-wise job
  std::vector<size_t> naive_job_;                         // job -> its naive job, 0 for none
  std::vector<bool> shared_evaluation_;
  std::vector<std::vector<SharedEvaluation>> shared_evaluations_;  // [job][split]

  EvaluationOptions options_;
  ArtefactInput artefact_input_;  // what every fit records of its data
};

SweepRun::SweepRun(const SweepFlags& f) : f_(f), grid_(f.grid) {
  options_.keep_curves = true;
}

int SweepRun::Run() {
  PlanJobs();
  LoadSplits();
  PlanSharedFits();
  PlanNaivePairs();
  EstimateCosts();
  PlanSharedEvaluations();
  WriteManifest();
  WriteRefitDraws();
  artefact_input_ = {f_.inputs.data, val_sha_, "calib", f_.calib_fraction,
                     static_cast<std::int64_t>(calib_rows_.size()),
                     val_source_.is_null() ? std::string() : val_source_.dump()};
  tbb::task_arena arena(f_.jobs);
  arena.execute([&] { RunLargestFirst(cost_, true, [&](size_t k) { RunJob(k); }); });
  progress_->Finish();
  std::cout << "calib sweep: shard " << shard_ << "/" << shards_ << " ran " << mine_.size() << " of " << total_jobs_
            << " jobs; results in " << dir_.string() << " (log " << (dir_ / "sweep.log").string() << ")\n";
  return 0;
}

// Every flag is checked, and every fit's options built once, before any
// file is read or written.
void SweepRun::PlanJobs() {
  std::tie(shard_, shards_) = ParseShard(f_.shard, "--shard");
  fitter_ = ParseFitter(f_.fitter, "--fitter");
  fits_ = PlanFits(f_);
  RefuseUnusedSweepSettings(f_, fits_, fitter_);
  bootstrap_options_ = BootstrapOptionsOf(f_.bootstrap);
  refit_options_ = RefitOptionsOf(f_.refit);
  dir_ = fs::path(f_.out);
  sources_ = PlanSweepSources(f_.inputs, dir_);
  for (const FitJob& job : fits_) FitFingerprintOf(job, {});

  std::error_code ec;
  for (const char* sub : {"artefacts", "metrics", "fingerprints"}) fs::create_directories(dir_ / sub, ec);
  if (ec) throw Error(ErrorCode::kOther, "--out " + f_.out + ": cannot create the folder (" + ec.message() + ")");

  // Shards slice the canonical order; each shard runs its jobs longest
  // expected first (docs/sweep.md, "Order and time estimate").
  total_jobs_ = fits_.size() + 1;
  for (size_t j = 0; j < total_jobs_; ++j)
    if (static_cast<int>(j % static_cast<size_t>(shards_)) == shard_ - 1) mine_.push_back(j);
}

ClassificationFitOptions SweepRun::ClsOptions(const FitJob& job) const {
  return MakeFitRequest(JobSettings(f_, job, fitter_), Spelling::kFlag, UnusedSettings::kIgnore).classification;
}

RegressionFitOptions SweepRun::RegOptions(const FitJob& job) const {
  return MakeFitRequest(JobSettings(f_, job, fitter_), Spelling::kFlag, UnusedSettings::kIgnore).regression;
}

Fingerprint SweepRun::FitFingerprintOf(const FitJob& job, const FitData& data) const {
  return job.task == Task::kClassification ? FitFingerprint(ClsOptions(job), data)
                                           : FitFingerprint(RegOptions(job), data);
}

// The validation source serves the fits (calibration part) and the
// test-part evaluation; every shifted source is evaluated whole. Each is
// hashed once, and a raw one matched once (sweep_inputs.hpp).
void SweepRun::LoadSplits() {
  LoadValidationSplit();
  for (size_t k = 1; k < sources_.size(); ++k) LoadShiftedSplit(sources_[k]);
  calib_rows_ = SelectPart(val_->sample, Part::kCalib, f_.calib_fraction);
  if (refit_options_.replicates > 0) refit_resamples_.emplace(val_->sample, calib_rows_, refit_options_);
}

// Detection quality's inputs are gathered before the evaluation input takes
// the arrays.
std::shared_ptr<const SplitDetectionQuality> SweepRun::DetectionOf(const Detections& d,
                                                                   const std::optional<DetectionTruth>& truth,
                                                                   const std::vector<Eigen::Index>& rows,
                                                                   Part part, const std::string& path) const {
  std::string absent;
  std::optional<DetectionInput> in;
  if (truth) in = MakeDetectionInput(d, *truth, rows, part, f_.calib_fraction, path, &absent);
  return std::make_shared<const SplitDetectionQuality>(std::move(in), std::move(absent));
}

// With --bootstrap, a split's resamples (of its frames and of its ground
// truth's, as calib evaluate draws them; drawn before an input takes the
// `sample` column), one set of figures for each job (0 the uncalibrated
// detector).
void SweepRun::DrawResamples(const Detections& d, const std::vector<Eigen::Index>& rows,
                             const SplitDetectionQuality& quality) {
  boots_.push_back(bootstrap_options_.replicates > 0
                       ? std::make_shared<EvaluateBootstrap>(d.sample, rows, bootstrap_options_, fits_.size() + 1,
                                                             quality.TruthFrames())
                       : nullptr);
}

void SweepRun::LoadValidationSplit() {
  io::LoadedDetections val_read = LoadSweepSource(sources_[0], dir_ / "sweep.log");
  val_source_ = io::SourceRecord(val_read, io::DetectionsRequest{}.match);
  val_ = std::make_shared<const Detections>(std::move(val_read.detections));
  val_sha_ = std::move(val_read.sha256);
  std::vector<Eigen::Index> test_rows =
      SelectNonEmptyPart(val_->sample, Part::kTest, f_.calib_fraction, "--calib-fraction", f_.inputs.data);
  auto val_detection = DetectionOf(*val_, val_read.truth, test_rows, Part::kTest, f_.inputs.data);
  val_read.truth.reset();
  DrawResamples(*val_, test_rows, *val_detection);
  auto test_input = std::make_shared<const EvaluationInput>(MakeEvaluationInput(*val_, test_rows));
  splits_.push_back({"val-test", f_.inputs.data, Part::kTest, val_, std::move(test_rows), val_sha_,
                     std::move(test_input), val_source_, std::move(val_detection)});
}

void SweepRun::LoadShiftedSplit(const SweepSource& source) {
  const std::string path = source.source.data.string();
  io::LoadedDetections read = LoadSweepSource(source, dir_ / "sweep.log");
  std::vector<Eigen::Index> all(static_cast<size_t>(read.detections.size()));
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<Eigen::Index>(i);
  auto detection = DetectionOf(read.detections, read.truth, all, Part::kAll, path);
  read.truth.reset();
  DrawResamples(read.detections, all, *detection);
  auto input = std::make_shared<const EvaluationInput>(
      MakeEvaluationInput(read.detections, all, ArtefactInputs{true, true}));
  auto d = std::make_shared<const Detections>(std::move(read.detections));
  splits_.push_back({source.name, path, Part::kAll, d, std::move(all), std::move(read.sha256), std::move(input),
                     io::SourceRecord(read, io::DetectionsRequest{}.match), std::move(detection)});
}

// The global artefact of each method and gamma the sweep also fits
// class-wise, obtained once by whichever of its two jobs asks first (the
// class-wise one, as the larger, usually): the class-wise fit takes its
// global fits from it, the global job writes it (when in this shard) and
// evaluates it.
void SweepRun::PlanSharedFits() {
  for (const FitJob& job : fits_) {
    if (job.scope != Scope::kGlobal) continue;
    for (size_t c = 0; c < fits_.size(); ++c) {
      const FitJob& other = fits_[c];
      if (other.scope == Scope::kClasswise && other.task == job.task && other.method == job.method &&
          other.gamma == job.gamma) {
        global_sibling_[other.id] = &job;
        classwise_job_[job.id] = c + 1;
        shared_globals_[job.id];
      }
    }
  }
}

// With --bootstrap, each density-aware job's naive job (the job number of
// its method's baseline of the same task and scope; 0 for none), whose
// artefact and evaluations it compares with on the same resamples: that
// artefact is shared as the global ones are (obtained by whichever job
// asks first).
void SweepRun::PlanNaivePairs() {
  naive_job_.assign(total_jobs_, 0);
  for (size_t j = 1; bootstrap_options_.replicates > 0 && j < total_jobs_; ++j) {
    const FitJob& aware = fits_[j - 1];
    const maps::MethodTraits& traits = TraitsOfMethod(aware.task, aware.method);
    if (!traits.density_aware) continue;
    for (size_t n = 1; n < total_jobs_; ++n) {
      const FitJob& naive = fits_[n - 1];
      if (naive.task == aware.task && naive.method == traits.baseline && naive.scope == aware.scope) {
        naive_job_[j] = n;
        shared_globals_[naive.id];
      }
    }
  }
}

// The expected cost of job j's evaluation of split s (job 0: the
// uncalibrated detector), its bootstrap included.
double SweepRun::EvaluateCost(size_t j, size_t s) const {
  const auto rows = static_cast<std::int64_t>(splits_[s].rows.size());
  const std::optional<Task> task = j == 0 ? std::nullopt : std::optional<Task>(fits_[j - 1].task);
  return ExpectedEvaluationSeconds(rows, grid_.size(), task) +
         ExpectedBootstrapSeconds(rows, grid_.size(), bootstrap_options_.replicates, task);
}

// With --refit-bootstrap, R more fits of job j (each a whole fit: refits
// share no global fits) and R more evaluations of every split.
double SweepRun::RefitCost(size_t j) const {
  if (j == 0 || refit_options_.replicates == 0) return 0.0;
  const FitJob& job = fits_[j - 1];
  double one = job.task == Task::kClassification ? ExpectedArtefactSeconds(*val_, calib_rows_, ClsOptions(job))
                                                 : ExpectedArtefactSeconds(*val_, calib_rows_, RegOptions(job));
  for (size_t s = 0; s < splits_.size(); ++s) one += EvaluateCost(j, s);
  return refit_options_.replicates * one;
}

void SweepRun::EstimateCosts() {
  fit_cost_.assign(mine_.size(), 0.0);
  refit_cost_.assign(mine_.size(), 0.0);
  cost_.assign(mine_.size(), 0.0);
  for (size_t k = 0; k < mine_.size(); ++k) {
    if (mine_[k] > 0) {
      const FitJob& job = fits_[mine_[k] - 1];
      fit_cost_[k] = job.task == Task::kClassification ? ExpectedArtefactSeconds(*val_, calib_rows_, ClsOptions(job))
                                                       : ExpectedArtefactSeconds(*val_, calib_rows_, RegOptions(job));
      // Its fits are expected to come from its class-wise job (the larger,
      // so started first) when that is in this shard.
      const auto sibling = classwise_job_.find(job.id);
      if (sibling != classwise_job_.end() && std::count(mine_.begin(), mine_.end(), sibling->second) > 0)
        fit_cost_[k] = 0.0;
    }
    refit_cost_[k] = RefitCost(mine_[k]);
    cost_[k] = fit_cost_[k] + refit_cost_[k];
    for (size_t s = 0; s < splits_.size(); ++s) cost_[k] += EvaluateCost(mine_[k], s);
  }
  progress_.emplace(cost_, f_.jobs, dir_ / "sweep.log");
}

// Each split's evaluation without an artefact: the uncalibrated job's
// metrics, and the family every artefact leaves alone (a classification
// artefact's regression metrics are the detector's, and the reverse), so
// that family is computed once per split instead of once per job
// (EvaluateOnGrid's `detector`). Kept likewise, with --bootstrap: a naive
// job's evaluations, which its density-aware jobs compare with.
void SweepRun::PlanSharedEvaluations() {
  shared_evaluation_.assign(total_jobs_, false);
  shared_evaluation_[0] = true;
  for (size_t n : naive_job_)
    if (n > 0) shared_evaluation_[n] = true;
  shared_evaluations_.resize(total_jobs_);
  for (size_t j = 0; j < total_jobs_; ++j)
    if (shared_evaluation_[j]) shared_evaluations_[j] = std::vector<SharedEvaluation>(splits_.size());
}

// The run's manifest: every metrics file this sweep (all its shards)
// makes, with its fingerprint, so that `calib report` shows this run's
// results and no other's. Written before any job, so a run stopped early
// still says what it was to make.
void SweepRun::WriteManifest() const {
  json outputs = json::object();
  for (const Split& s : splits_) outputs[MetricsName("uncalibrated", s)] = MetricsFingerprint(0, std::nullopt, nullptr, s);
  for (size_t j = 1; j < total_jobs_; ++j) {
    const FitJob& job = fits_[j - 1];
    const Fingerprint fit = FitFingerprintOf(job);
    for (const Split& s : splits_) outputs[MetricsName(job.id, s)] = MetricsFingerprint(j, MethodOf(job), fit, s);
  }
  json manifest = {{"schema", kSweepRunSchema},
                   {"schema_version", 1},
                   {"calib_version", std::string(Version())},
                   {"settings", SweepSettingsSummary(f_, grid_)},
                   {"outputs", std::move(outputs)}};
  io::WriteTextAtomically(dir_ / kSweepRunFile, manifest.dump(1) + "\n");
}

Evaluation SweepRun::ComputeEvaluation(size_t j, const Artefact* a, const std::string& path, const Split& s) {
  std::optional<GridBootstrap> boot;
  if (boots_[SplitIndex(s)]) boot.emplace(boots_[SplitIndex(s)]->For(j));
  if (j == 0)
    return EvaluateOnGrid(*s.input, {*s.data, s.path, s.rows}, nullptr, "", grid_, options_, nullptr,
                          boot ? &*boot : nullptr);
  const Evaluation& detector = SharedJobEvaluation(0, nullptr, "", s);
  return EvaluateOnGrid(*s.input, {*s.data, s.path, s.rows}, a, path, grid_, options_, &detector,
                        boot ? &*boot : nullptr);
}

// Computed in an isolated region, as the shared global fits are, so that a
// thread waiting inside it never starts another job that would wait on the
// same flag.
const Evaluation& SweepRun::SharedJobEvaluation(size_t j, const Artefact* a, const std::string& path,
                                                const Split& s) {
  SharedEvaluation& shared = shared_evaluations_[j][SplitIndex(s)];
  std::call_once(shared.once, [&] {
    tbb::this_task_arena::isolate([&] { shared.evaluation = ComputeEvaluation(j, a, path, s); });
  });
  return *shared.evaluation;
}

// Job j's evaluation of split s: the shared one where others read it,
// else `scratch` holds it.
const Evaluation& SweepRun::EvaluationOf(size_t j, const Artefact* a, const std::string& path, const Split& s,
                                         std::optional<Evaluation>* scratch) {
  if (shared_evaluation_[j]) return SharedJobEvaluation(j, a, path, s);
  return scratch->emplace(ComputeEvaluation(j, a, path, s));
}

// The fingerprint of job j's metrics file of split s; `method` is the
// artefact's (none for the detector as is), `fit` its fit's fingerprint.
Fingerprint SweepRun::MetricsFingerprint(size_t j, const std::optional<MethodId>& method, const Fingerprint& fit,
                                         const Split& s) const {
  Fingerprint wanted =
      EvaluationFingerprint({s.sha256, std::string(PartName(s.part)), f_.calib_fraction}, grid_, options_, fit);
  wanted["full_curves"] = f_.full_curves;  // what the file holds
  // Detection quality where the split has ground truth, and the fit whose
  // confidences re-rank it (sweep_detection.hpp).
  wanted["detection"] = s.detection->available() ? json{{"fit_threshold", grid_.front()}} : json(nullptr);
  // The instruction set (or "scalar") that the last bits of the artefact's
  // outputs depend on, where they depend on one (calib/artefact.hpp).
  if (method) {
    const std::string application = MapApplicationOf(*method);
    if (!application.empty()) wanted["evaluation"]["map_application"] = application;
  }
  // The refits' settings; their fits' are the fit's own (`fit`).
  if (method && refit_options_.replicates > 0) wanted["refit_bootstrap"] = RefitFingerprint(refit_options_);
  if (bootstrap_options_.replicates > 0) {
    const size_t n = naive_job_[j];
    wanted["bootstrap"] = SweepBootstrapFingerprint(bootstrap_options_, n > 0 ? fits_[n - 1].id : "",
                                                    n > 0 ? FitFingerprintOf(fits_[n - 1]) : json(nullptr));
  }
  return wanted;
}

// The metrics document of evaluation `e` of artefact `a` (null: the
// detector) on split s, but for its bootstrap members and fingerprint.
json SweepRun::MetricsJson(const Evaluation& e, const Artefact* a, const std::string& path_of_a,
                           const std::string& id, const Split& s) const {
  const EvaluationInput& base = *s.input;
  io::EvaluationContext ctx;
  ctx.path = s.path;
  ctx.sha256 = s.sha256;
  ctx.part = std::string(PartName(s.part));
  ctx.calib_fraction = f_.calib_fraction;
  ctx.n_detections = static_cast<Eigen::Index>(s.rows.size());
  ctx.label = id;
  ctx.confidence_source = a && a->task() == Task::kClassification ? "artefact" : base.confidence_source;
  ctx.variance_source = a && a->task() == Task::kRegression ? "artefact" : base.variance_source;
  ctx.regression_absent_reason = base.regression_absent_reason;
  ctx.curves = f_.full_curves ? io::CurveDetail::kPerClass : io::CurveDetail::kPooled;
  ctx.source = s.source;
  json j = io::EvaluationToJson(e, s.data->class_names, ctx);
  j["split"] = s.name;
  if (s.detection->available()) j["detection"] = s.detection->Member(a, path_of_a, grid_.front(), *s.data, s.rows);
  if (a) {
    j["artefact"] = {{"id", id}, {"task", std::string(TaskName(a->task()))},
                     {"method", std::string(a->MethodName())}, {"scope", std::string(ScopeName(a->scope))},
                     {"gamma", a->gamma}};
  }
  return j;
}

// With --bootstrap: the intervals and the paired comparisons (against the
// detector, and a density-aware job's against its naive job's evaluation
// of the same split, obtained once for every job that compares with it).
void SweepRun::AddBootstrap(size_t job, const Artefact* a, const std::string& id, const Evaluation& e,
                            const Split& s, json* doc) {
  const EvaluateBootstrap* boot = boots_[SplitIndex(s)].get();
  if (!boot) return;
  NaiveEvaluation naive;
  if (const size_t n = naive_job_[job]; n > 0) {
    const FitJob& naive_fit = fits_[n - 1];
    naive.index = n;
    naive.id = naive_fit.id;
    naive.artefact = &*SharedGlobalOf(naive_fit).artefact;
    naive.evaluation = &SharedJobEvaluation(n, naive.artefact, ArtefactPath(naive_fit).string(), s);
  }
  AddSweepBootstrapToJson(*boot, job, id, a, e, SharedJobEvaluation(0, nullptr, "", s),
                          naive.artefact ? &naive : nullptr, doc);
}

// Refit r of a job: its fit's options on resample r's rows of the
// validation file (no global fits shared: a class-wise refit fits its own,
// as calib fit does), recorded as a fit of the calibration part.
const std::vector<Artefact>& SweepRun::RefitsOf(const FitJob& job, Refits* refits) const {
  if (*refits) return **refits;
  refits->emplace();
  for (int r = 0; r < refit_options_.replicates; ++r) {
    const std::vector<Eigen::Index> rows = refit_resamples_->Rows(r);
    ArtefactInput input = artefact_input_;
    input.n_detections = static_cast<std::int64_t>(rows.size());
    try {
      if (job.task == Task::kClassification)
        (*refits)->push_back(FitClassificationArtefact(*val_, rows, ClsOptions(job), input));
      else
        (*refits)->push_back(FitRegressionArtefact(*val_, rows, RegOptions(job), input));
    } catch (const Error& e) {
      // Which refit failed, so that it can be redone by hand (refit-draws.json).
      throw Error(e.code(), job.id + ", refit " + std::to_string(r) + " of --refit-bootstrap (frames in " +
                                (dir_ / kRefitDrawsFile).string() + "): " + e.what());
    }
  }
  return **refits;
}

// The `refit_spread` member of job's metrics file of split s: each refit
// evaluated as the job's own artefact is (the detector's family shared).
json SweepRun::RefitSpread(const FitJob& job, Refits* refits, const Split& s) {
  const Evaluation& detector = SharedJobEvaluation(0, nullptr, "", s);
  const std::string label = ArtefactPath(job).string() + " (refit)";
  std::vector<MetricValues> figures;
  for (const Artefact& refit : RefitsOf(job, refits))
    figures.push_back(
        EvaluateOnGrid(*s.input, {*s.data, s.path, s.rows}, &refit, label, grid_, options_, &detector).metrics);
  return RefitSpreadJson(figures, job.task, refit_options_);
}

// DIR/refit-draws.json: which frames each refit drew, for a reader who
// wants to redo one; none without --refit-bootstrap (an old one would
// describe no result of this run).
void SweepRun::WriteRefitDraws() const {
  const fs::path path = dir_ / kRefitDrawsFile;
  if (!refit_resamples_) {
    std::error_code no_throw;
    fs::remove(path, no_throw);
    return;
  }
  io::WriteTextAtomically(path, refit_resamples_->DrawsJson().dump() + "\n");
}

// Writes the metrics file of job `job` (0: the detector), of artefact `a`,
// on split s, unless one with the same fingerprint is there.
Verdict SweepRun::EvaluateOnSplit(size_t job, const Artefact* a, const std::string& path_of_a,
                                  const Fingerprint& fit, const std::string& id, const Split& s, Refits* refits) {
  const fs::path out = dir_ / "metrics" / MetricsName(id, s);
  const Fingerprint wanted = MetricsFingerprint(job, a ? std::optional<MethodId>(a->method) : std::nullopt, fit, s);
  const json stored = StoredFingerprint(out, "calib.evaluation");
  Verdict v = Judge(stored, wanted);
  if (v.keep) return v;
  if (stored.is_object()) v.why = MetricsDifferences(stored, wanted, s.name);
  std::optional<Evaluation> scratch;
  const Evaluation& e = EvaluationOf(job, a, path_of_a, s, &scratch);
  json j = MetricsJson(e, a, path_of_a, id, s);
  AddBootstrap(job, a, id, e, s, &j);
  if (refits && refit_options_.replicates > 0) j["refit_spread"] = RefitSpread(fits_[job - 1], refits, s);
  j["fingerprint"] = wanted;
  io::WriteTextAtomically(out, j.dump() + "\n");  // compact: no indentation
  return v;
}

// The stored artefact of a job when its fingerprint matches and it reads
// back with a fit at every threshold (v says why not, and whether one
// existed).
std::optional<Artefact> SweepRun::KeptArtefact(const FitJob& job, const Fingerprint& wanted, Verdict* v) const {
  std::optional<Artefact> a;
  std::error_code no_throw;
  if (!fs::exists(ArtefactPath(job), no_throw)) return a;
  *v = Judge(StoredFingerprint(FingerprintPath(job), "calib.fingerprint"), wanted);
  v->existed = true;
  if (v->why.empty() && !v->keep) v->why = {"no fingerprint stored"};
  try {
    if (v->keep) a = io::ReadArtefact(ArtefactPath(job));
  } catch (const Error&) {
    v->why = {"artefact unreadable"};
  }
  if (a && !HasFitsAt(*a, grid_)) v->why = {"artefact lacks a fit of the grid"};
  if (!v->why.empty()) a.reset();
  return a;
}

// The artefact of a job: the kept one, else a new fit (v->keep says which;
// Store writes a new one). `global_fits`, when there is one, gives a
// class-wise job's global artefact of the same method and gamma, whose fits
// it takes instead of fitting them again (RegressionFitOptions::global_fits);
// it is asked only for a new fit.
Artefact SweepRun::Obtain(const FitJob& job, const Fingerprint& wanted, Verdict* v,
                          const std::function<const Artefact*()>& global_fits) const {
  std::optional<Artefact> a = KeptArtefact(job, wanted, v);
  v->keep = a.has_value();
  if (a) return std::move(*a);
  if (job.task == Task::kClassification) {
    ClassificationFitOptions o = ClsOptions(job);
    o.global_fits = global_fits ? global_fits() : nullptr;
    return FitClassificationArtefact(*val_, calib_rows_, o, artefact_input_);
  }
  RegressionFitOptions o = RegOptions(job);
  o.global_fits = global_fits ? global_fits() : nullptr;
  return FitRegressionArtefact(*val_, calib_rows_, o, artefact_input_);
}

void SweepRun::Store(const FitJob& job, const Fingerprint& wanted, const Artefact& fresh) const {
  // The old fingerprint goes first: a run killed before the new one is
  // written leaves an artefact that no fingerprint vouches for.
  std::error_code no_throw;
  fs::remove(FingerprintPath(job), no_throw);
  io::WriteArtefact(ArtefactPath(job), fresh);
  io::WriteTextAtomically(
      FingerprintPath(job),
      json{{"schema", "calib.fingerprint"}, {"id", job.id}, {"fingerprint", wanted}}.dump(1) + "\n");
}

// A class-wise job's global fits: its global sibling's artefact.
std::function<const Artefact*()> SweepRun::GlobalFitsOf(const FitJob& job) {
  std::function<const Artefact*()> global_fits;
  const auto sibling = global_sibling_.find(job.id);
  if (sibling != global_sibling_.end())
    global_fits = [this, sibling] { return &*SharedGlobalOf(*sibling->second).artefact; };
  return global_fits;
}

// Obtained in an isolated region, so that a thread waiting inside it for its
// own fits never starts the other job, which would wait on the same flag.
SharedGlobal& SweepRun::SharedGlobalOf(const FitJob& job) {
  SharedGlobal& g = shared_globals_.at(job.id);
  std::call_once(g.once, [&] {
    tbb::this_task_arena::isolate(
        [&] { g.artefact = Obtain(job, FitFingerprintOf(job), &g.verdict, GlobalFitsOf(job)); });
  });
  return g;
}

// Job j > 0: its artefact's verdict, then one per split.
std::vector<Verdict> SweepRun::RunFitJob(size_t j) {
  const FitJob& job = fits_[j - 1];
  const Fingerprint wanted = FitFingerprintOf(job);
  Verdict v;
  std::optional<Artefact> own;
  const Artefact* a = nullptr;
  if (shared_globals_.count(job.id)) {
    SharedGlobal& g = SharedGlobalOf(job);
    v = g.verdict;
    a = &*g.artefact;
  } else {
    own = Obtain(job, wanted, &v, GlobalFitsOf(job));
    a = &*own;
  }
  if (!v.keep) Store(job, wanted, *a);
  std::vector<Verdict> verdicts = {v};
  const std::string path = ArtefactPath(job).string();
  Refits refits;
  for (const Split& s : splits_) verdicts.push_back(EvaluateOnSplit(j, a, path, wanted, job.id, s, &refits));
  return verdicts;
}

// The k-th job of this shard, with its line of progress.
void SweepRun::RunJob(size_t k) {
  const size_t j = mine_[k];
  progress_->Start(k, cost_[k]);
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<Verdict> verdicts;
  if (j == 0) {
    for (const Split& s : splits_) verdicts.push_back(EvaluateOnSplit(0, nullptr, "", nullptr, "uncalibrated", s));
  } else {
    verdicts = RunFitJob(j);
  }
  // The expected cost of what ran: the fit unless its artefact was kept,
  // and each evaluation not kept.
  double spent = j > 0 && !verdicts.front().keep ? fit_cost_[k] : 0.0;
  const size_t first_split = j > 0 ? 1 : 0;
  bool refitted = false;
  for (size_t s = 0; s < splits_.size(); ++s) {
    if (verdicts[first_split + s].keep) continue;
    spent += EvaluateCost(j, s);
    refitted = true;
  }
  if (refitted) spent += refit_cost_[k];
  const JobOutcome outcome = Outcome(verdicts);
  progress_->Done(k, j == 0 ? "uncalibrated" : fits_[j - 1].id, outcome.status,
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), spent,
                  outcome.why);
}

}  // namespace

int RunSweep(const SweepFlags& f) {
  SweepRun run(f);
  return run.Run();
}

}  // namespace calib::app
