#include <iostream>
#include <sstream>

#include "calib/artefact.hpp"
#include "calib/evaluate_bootstrap.hpp"
#include "calib/error.hpp"
#include "calib/evaluate_artefact.hpp"
#include "calib/evaluate_detection.hpp"
#include "calib/evaluate_detection_bootstrap.hpp"
#include "calib/io/detection_json.hpp"
#include "calib/io/detections_source.hpp"
#include "calib/grid.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/io/bootstrap_json.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/evaluation_json.hpp"
#include "calib/split.hpp"
#include "commands/bootstrap_flags.hpp"
#include "commands/bootstrap_table.hpp"
#include "commands/commands.hpp"
#include "commands/detection_table.hpp"
#include "commands/heap_policy.hpp"
#include "commands/source_flags.hpp"
#include "commands/table.hpp"
#include "options/fit_options.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

struct EvaluateFlags {
  SourceFlags source;
  std::string part = "all";
  double calib_fraction = 0.4;
  std::optional<std::string> thresholds;  // default: the artefact's grid, else the paper's
  std::vector<std::string> artefacts;
  std::string json;
  std::string mca_variant = "design";
  bool no_curves = false;
  BootstrapFlags bootstrap;  // the frame bootstrap (DESIGN section 14)
  std::optional<double> detection_fit;  // default: the grid's lowest threshold
  // Detection quality alone (mAP, NDS, TP errors), no calibration figures.
  bool detection_only = false;
  // Flags with defaults, whether given (for --detection-only's refusals).
  const CLI::Option* thresholds_option = nullptr;
  const CLI::Option* mca_variant_option = nullptr;
};

std::string GridSummary(const std::vector<double>& grid) {
  std::ostringstream s;
  s << grid.size() << " threshold" << (grid.size() == 1 ? "" : "s");
  if (!grid.empty()) s << " from " << grid.front() << " to " << grid.back();
  return s.str();
}

std::string ArtefactLabel(const Artefact& a) {
  std::ostringstream s;
  s << (a.task() == Task::kClassification ? "cls " : "reg ") << a.MethodName() << " " << ScopeName(a.scope);
  if (a.DensityAware()) s << " g=" << a.gamma;
  return s.str();
}

// One run of calib evaluate, as short steps in the order Run calls them:
// check the flags, read the artefacts, load the detections, draw the
// resamples, evaluate calibration and detection quality, then print and
// write. Every check of a flag keeps its place in that order, so a bad
// input gives the same error as before.
class EvaluateRun {
 public:
  explicit EvaluateRun(const EvaluateFlags& flags) : flags_(flags), data_(flags.source.data) {}
  int Run();

 private:
  void CheckFlags();
  void CheckDetectionOnlyFlags() const;
  void RequireDetectionQuality() const;
  void ReadArtefacts();
  io::DetectionsRequest Request() const;
  void Load();
  void DrawResamples();
  void CheckDetectionFit() const;
  std::optional<GridBootstrap> GridBootstrapFor(size_t k);
  void EvaluateCalibration();
  void EvaluateDetection();
  void FillContext();
  void PrintCalibration() const;
  std::string Heading() const;
  void PrintDetectionOnlyHeader() const;
  void PrintDetection() const;
  nlohmann::json ResultJson(size_t k) const;
  nlohmann::json ArtefactJson(size_t k) const;
  nlohmann::json Json() const;
  void WriteJson() const;

  const EvaluateFlags& flags_;
  const std::string& data_;
  Part part_ = Part::kAll;
  EvaluationOptions options_;
  std::vector<Artefact> artefacts_;
  std::vector<double> thresholds_;
  double fit_threshold_ = 0;

  // The detections (Load): the part's rows, detection quality's inputs.
  io::DetectionsRequest request_;
  io::LoadedDetections loaded_;
  Detections d_;
  std::string sha256_;
  std::vector<Eigen::Index> rows_;
  std::optional<DetectionInput> detection_input_;
  std::string detection_absent_;
  std::optional<EvaluateBootstrap> boot_;

  // The figures (EvaluateCalibration, EvaluateDetection): 0 the detector,
  // k + 1 artefacts_[k].
  std::optional<EvaluationInput> input_;
  Evaluation e_;
  std::vector<Evaluation> calibrated_;
  std::vector<std::string> labels_ = {"uncalibrated"};
  std::vector<const Evaluation*> points_;
  std::vector<const Artefact*> given_;
  std::vector<PairedComparison> comparisons_;
  std::vector<EvaluationIntervals> intervals_;
  io::BootstrapRecord record_;
  std::optional<DetectionResults> detection_;
  std::optional<DetectionBootstrapResults> detection_boot_;
  io::EvaluationContext ctx_;
};

int EvaluateRun::Run() {
  // The input's columns (and a raw source's, once matched) are freed as the
  // evaluation's are gathered: kept in the heap, their pages serve those.
  KeepFreedMemoryForReuse();
  CheckFlags();
  ReadArtefacts();
  Load();
  RequireDetectionQuality();
  DrawResamples();
  CheckDetectionFit();
  EvaluateCalibration();
  EvaluateDetection();
  FillContext();
  if (flags_.json != "-") {
    if (flags_.detection_only) {
      PrintDetectionOnlyHeader();
    } else {
      PrintCalibration();
    }
    PrintDetection();
  }
  if (!flags_.json.empty()) WriteJson();
  return 0;
}

void EvaluateRun::CheckFlags() {
  part_ = ParsePart(flags_.part, "--part");
  if (flags_.no_curves && flags_.json.empty())
    ThrowUsage("--no-curves does not apply here: it leaves the curves out of --json, which is not given");
  RefuseOutputOverSource(flags_.json, "--json", flags_.source);
  for (const auto& path : flags_.artefacts) RefuseOutputOverInput(flags_.json, "--json", path, "--artefact");
  options_.mca_variant = ParseMcaVariant(flags_.mca_variant, "--mca-variant");
  options_.keep_curves = !flags_.no_curves;
  if (flags_.detection_only) CheckDetectionOnlyFlags();
}

// The flags that shape only calibration figures do nothing with
// --detection-only: refused, as every flag that does not apply is.
void EvaluateRun::CheckDetectionOnlyFlags() const {
  const auto refuse = [](const std::string& flag, const std::string& why) {
    ThrowUsage(flag + " does not apply with --detection-only: " + why);
  };
  if (flags_.thresholds_option && flags_.thresholds_option->count() > 0)
    refuse("--thresholds", "detection quality uses every detection of the part, whatever the grid (pick an "
                           "artefact's fit with --detection-fit)");
  if (flags_.mca_variant_option && flags_.mca_variant_option->count() > 0)
    refuse("--mca-variant", "it is a calibration figure's variant");
  if (flags_.no_curves) refuse("--no-curves", "the curves are calibration figures");
  if (flags_.bootstrap.bootstrap > 0)
    refuse("--bootstrap", "its intervals are computed with the calibration figures' (leave --detection-only out)");
}

// --detection-only needs ground truth: a raw source, or a detections file
// with /ground_truth.
void EvaluateRun::RequireDetectionQuality() const {
  if (!flags_.detection_only || detection_input_) return;
  ThrowUsage("--detection-only: " + data_ + " gives no detection quality (" +
             (detection_absent_.empty() ? std::string("it has no /ground_truth; give raw predictions with their "
                                                      "ground truth, or a file written by calib match")
                                        : detection_absent_) +
             ")");
}

// The artefacts, and the grid: --thresholds, else the first artefact's,
// else the paper's; every artefact must have a fit at each.
void EvaluateRun::ReadArtefacts() {
  for (const auto& path : flags_.artefacts) artefacts_.push_back(io::ReadArtefact(path));
  if (flags_.thresholds) {
    thresholds_ = ParseThresholdGrid(*flags_.thresholds, "--thresholds");
  } else if (artefacts_.empty()) {
    thresholds_ = DefaultThresholds();
  } else {
    for (const auto& f : artefacts_.front().fits) thresholds_.push_back(f.threshold);
  }
  for (size_t k = 0; k < artefacts_.size(); ++k) RequireFitsAt(artefacts_[k], flags_.artefacts[k], thresholds_);
}

// Only what is measured is read: artefacts also need the inputs of their
// maps (ego distance, density).
io::DetectionsRequest EvaluateRun::Request() const {
  io::ReadOptions read;
  // Float32 boxes stay float32: the metrics and the variance maps widen each
  // value exactly as they read it.
  read.float32_boxes = true;
  // The ego distance and the density only where an artefact's map reads
  // them.
  read.datasets.ego_dist = read.datasets.density = read.datasets.z_dens = false;
  for (const Artefact& a : artefacts_) {
    read.datasets.ego_dist = read.datasets.ego_dist || a.traits().uses_ego_distance;
    read.datasets.density = read.datasets.z_dens = read.datasets.density || a.traits().density_aware;
  }
  // The JSON names its input by hash: computed while the guarded child
  // reads (commands/fit.cpp). The ground truth comes with a matched file
  // (/ground_truth) or a raw source, for detection quality.
  io::DetectionsRequest request;
  request.datasets = read.datasets;
  request.float32_boxes = read.float32_boxes;
  request.truth = true;
  request.hash = !flags_.json.empty();
  if (flags_.detection_only) {
    // Detection quality reads the boxes, the scores and /ground_truth only.
    request.datasets.var = request.datasets.gt = request.datasets.var_calibrated = false;
  }
  return request;
}

void EvaluateRun::Load() {
  request_ = Request();
  loaded_ = io::LoadDetections(SourceOf(flags_.source), request_);
  d_ = std::move(loaded_.detections);
  sha256_ = std::move(loaded_.sha256);
  rows_ = SelectNonEmptyPart(d_.sample, part_, flags_.calib_fraction, "--calib-fraction", data_);
  // Detection quality's inputs are gathered before the evaluation input
  // takes the detections' arrays.
  if (loaded_.truth) {
    detection_input_ =
        MakeDetectionInput(d_, *loaded_.truth, rows_, part_, flags_.calib_fraction, data_, &detection_absent_);
    loaded_.truth.reset();
  }
}

// The resamples, of the part's frames (those of its ground truth too):
// before the input takes `sample`.
void EvaluateRun::DrawResamples() {
  const BootstrapOptions bootstrap_options = BootstrapOptionsOf(flags_.bootstrap);
  if (flags_.bootstrap.bootstrap > 0)
    boot_.emplace(d_.sample, rows_, bootstrap_options, artefacts_.size() + 1, GroundTruthFrames(detection_input_));
}

std::optional<GridBootstrap> EvaluateRun::GridBootstrapFor(size_t k) {
  if (!boot_) return std::nullopt;
  return boot_->For(k);
}

void EvaluateRun::CheckDetectionFit() const {
  if (flags_.detection_fit && artefacts_.empty()) {
    ThrowUsage("--detection-fit does not apply here: it picks the fit of an --artefact, and none is given");
  }
  for (size_t k = 0; k < artefacts_.size() && flags_.detection_fit; ++k) {
    if (artefacts_[k].FitAt(*flags_.detection_fit) == nullptr) {
      ThrowUsage("--detection-fit: " + flags_.artefacts[k] + " has no fit at threshold " +
                 std::to_string(*flags_.detection_fit) + "; give one of its grid's thresholds");
    }
  }
}

void EvaluateRun::EvaluateCalibration() {
  fit_threshold_ = flags_.detection_fit.value_or(thresholds_.front());
  if (flags_.detection_only) {
    for (size_t k = 0; k < artefacts_.size(); ++k) {
      CheckSameClasses(artefacts_[k], d_, data_);
      labels_.push_back(ArtefactLabel(artefacts_[k]));
      given_.push_back(&artefacts_[k]);
    }
    return;
  }
  // The input takes the detections' arrays rather than copying them, but for
  // those the artefacts read again (their maps' inputs).
  ArtefactInputs keep;
  for (const Artefact& a : artefacts_)
    (a.task() == Task::kClassification ? keep.confidence_maps : keep.variance_maps) = true;
  input_.emplace(MakeEvaluationInput(d_, rows_, keep));
  const EvaluationRows evaluated{d_, data_, rows_};
  const std::optional<GridBootstrap> own = GridBootstrapFor(0);
  e_ = EvaluateOnGrid(*input_, evaluated, nullptr, "", thresholds_, options_, nullptr, own ? &*own : nullptr);
  for (size_t k = 0; k < artefacts_.size(); ++k) {
    CheckSameClasses(artefacts_[k], d_, data_);
    // The family an artefact leaves alone is the detector's, from e_.
    const std::optional<GridBootstrap> with = GridBootstrapFor(k + 1);
    calibrated_.push_back(EvaluateOnGrid(*input_, evaluated, &artefacts_[k], flags_.artefacts[k], thresholds_,
                                         options_, &e_, with ? &*with : nullptr));
  }
  points_ = {&e_};
  for (size_t k = 0; k < artefacts_.size(); ++k) {
    labels_.push_back(ArtefactLabel(artefacts_[k]));
    points_.push_back(&calibrated_[k]);
    given_.push_back(&artefacts_[k]);
  }
  if (boot_) {
    intervals_ = boot_->Intervals(points_);
    comparisons_ = boot_->Comparisons(given_, points_);
    record_ = io::BootstrapRecordOf(*boot_);
  }
  // The input's arrays are not needed again: released before detection
  // quality builds its own (the peak of memory otherwise).
  ctx_.confidence_source = input_->confidence_source;
  ctx_.variance_source = input_->variance_source;
  ctx_.regression_absent_reason = input_->regression_absent_reason;
  input_.reset();
}

void EvaluateRun::EvaluateDetection() {
  detection_ = EvaluateDetectionScores(std::move(detection_input_), detection_absent_, given_, flags_.artefacts,
                                       fit_threshold_, d_, rows_);
  if (boot_ && detection_->input)
    detection_boot_ = BootstrapDetectionScores(*detection_, given_, flags_.artefacts, fit_threshold_, d_, rows_, *boot_);
}

void EvaluateRun::FillContext() {
  ctx_.path = data_;
  ctx_.source = io::SourceRecord(loaded_, request_.match);
  ctx_.part = std::string(PartName(part_));
  ctx_.calib_fraction = flags_.calib_fraction;
  ctx_.n_detections = static_cast<Eigen::Index>(rows_.size());
  ctx_.label = "uncalibrated";
  ctx_.sha256 = sha256_;  // empty without --json: it is hashed only for the JSON
  ctx_.mca_variant = flags_.mca_variant;
}

// "calib evaluate: DATA (part P, N detections": the first line's start.
std::string EvaluateRun::Heading() const {
  return "calib evaluate: " + data_ + (loaded_.raw() ? " (matched on the fly)" : "") + " (part " + ctx_.part +
         ", " + std::to_string(rows_.size()) + " detections";
}

void EvaluateRun::PrintDetectionOnlyHeader() const {
  std::cout << Heading() << "): detection quality only\n";
}

void EvaluateRun::PrintCalibration() const {
  std::cout << Heading() << ", " << GridSummary(thresholds_) << ")\n"
            << "confidence: " << (ctx_.confidence_source == "logit" ? "sigmoid(logit)" : "score_calibrated")
            << ", variances: " << ctx_.variance_source << ", MCA: " << flags_.mca_variant << "\n"
            << "figures: mean over thresholds; the last row averages the classes present "
               "with equal weight; dets/TPs at the lowest threshold\n\n";
  if (artefacts_.empty()) {
    PrintEvaluationTable(std::cout, e_, d_.class_names);
  } else {
    PrintComparisonTables(std::cout, labels_, points_, d_.class_names);
  }
  if (boot_) {
    PrintIntervalTable(std::cout, labels_, points_, intervals_, record_);
    PrintPairedComparisons(std::cout, comparisons_, labels_, boot_->confidence());
  }
  if (!ctx_.regression_absent_reason.empty()) {
    std::cout << "\nregression metrics absent: " << ctx_.regression_absent_reason << "\n";
  }
}

void EvaluateRun::PrintDetection() const {
  const DetectionResults& detection = *detection_;
  if (!detection.input) {
    if (!detection.absent_reason.empty()) std::cout << "\ndetection quality absent: " << detection.absent_reason << "\n";
    return;
  }
  PrintDetectionTable(std::cout, detection.detector, detection.input->score_source);
  if (!artefacts_.empty()) {
    std::vector<std::string> labels = {"uncalibrated (" + detection.input->score_source + ")"};
    std::vector<const DetectionQuality*> all = {&detection.detector};
    for (size_t k = 0; k < artefacts_.size(); ++k) {
      labels.push_back(ArtefactLabel(artefacts_[k]));
      all.push_back(&detection.artefacts[k]);
    }
    PrintDetectionComparison(std::cout, labels, all);
  }
  if (detection_boot_) {
    std::vector<const DetectionQuality*> all = {&detection.detector};
    for (const DetectionQuality& q : detection.artefacts) all.push_back(&q);
    PrintDetectionIntervals(std::cout, labels_, all, detection_boot_->intervals, detection_boot_->comparisons,
                            boot_->confidence());
  }
}

// Result k's calibration figures (0 the detector, k + 1 artefact k), or
// with --detection-only what names the result and its input.
nlohmann::json EvaluateRun::ResultJson(size_t k) const {
  io::EvaluationContext c = ctx_;
  if (k > 0) {
    c.label = ArtefactLabel(artefacts_[k - 1]);
    if (artefacts_[k - 1].task() == Task::kClassification) {
      c.confidence_source = "artefact " + flags_.artefacts[k - 1];
    } else {
      c.variance_source = "artefact " + flags_.artefacts[k - 1];
    }
  }
  if (flags_.detection_only) return io::DetectionOnlyEvaluationToJson(d_.class_names, c);
  return io::EvaluationToJson(k == 0 ? e_ : calibrated_[k - 1], d_.class_names, c);
}

// Artefact k's result: its figures, intervals and detection quality.
nlohmann::json EvaluateRun::ArtefactJson(size_t k) const {
  nlohmann::json r = ResultJson(k + 1);
  if (boot_) io::AddIntervalsToJson(intervals_[k + 1], nullptr, &r);
  if (detection_->input) {
    const bool reranked = artefacts_[k].task() == Task::kClassification;
    nlohmann::ordered_json q = io::DetectionQualityToJson(
        detection_->artefacts[k], reranked ? "artefact " + flags_.artefacts[k] + " at threshold " +
                                                 std::to_string(fit_threshold_)
                                           : detection_->input->score_source);
    r["detection"] = q;
    if (detection_boot_) io::AddDetectionIntervalsToJson(detection_boot_->intervals[k + 1], nullptr, &r["detection"]);
  }
  r["artefact"] = {{"path", flags_.artefacts[k]},
                   {"task", std::string(TaskName(artefacts_[k].task()))},
                   {"method", std::string(artefacts_[k].MethodName())},
                   {"scope", std::string(ScopeName(artefacts_[k].scope))},
                   {"gamma", artefacts_[k].gamma}};
  return r;
}

// The detector's result; with artefacts, the first artefact's, and with two
// or more every result under `results`.
nlohmann::json EvaluateRun::Json() const {
  nlohmann::json out = ResultJson(0);
  if (boot_) io::AddIntervalsToJson(intervals_[0], nullptr, &out);
  if (detection_->input) {
    out["detection"] = io::DetectionQualityToJson(detection_->detector, detection_->input->score_source);
    if (detection_boot_) io::AddDetectionIntervalsToJson(detection_boot_->intervals[0], nullptr, &out["detection"]);
  }
  if (!artefacts_.empty()) {
    nlohmann::json results = nlohmann::json::array({out});
    for (size_t k = 0; k < artefacts_.size(); ++k) results.push_back(ArtefactJson(k));
    out = results[1];
    if (artefacts_.size() > 1) out["results"] = results;
  }
  if (boot_) {
    out["comparisons"] = io::ComparisonsToJson(
        comparisons_, labels_, detection_boot_ ? detection_boot_->comparisons : std::vector<DetectionComparison>{});
    out["bootstrap"] = io::BootstrapRecordToJson(record_);
  }
  return out;
}

void EvaluateRun::WriteJson() const {
  const std::string text = Json().dump(1) + "\n";
  if (flags_.json == "-") {
    std::cout << text;
  } else {
    io::WriteTextAtomically(flags_.json, text);
    std::cout << "\nwrote " << flags_.json << "\n";
  }
}

int RunEvaluate(const EvaluateFlags& flags) {
  EvaluateRun run(flags);
  return run.Run();
}

}  // namespace

Command RegisterEvaluate(CLI::App& app) {
  auto flags = std::make_shared<EvaluateFlags>();
  AddSourceFlags(app, flags->source, "the detections to measure");
  app.add_option("--part", flags->part, "calib, test or all (the sequential split by sample)")
      ->capture_default_str();
  app.add_option("--calib-fraction", flags->calib_fraction,
                 "share of the samples that form the calibration part, in (0, 1)")
      ->check(SettingValidator("calib-fraction"))
      ->capture_default_str();
  flags->thresholds_option =
      app.add_option("--thresholds", flags->thresholds,
                     "GRID: 0.3, 0.1,0.3 or 0.05:0.60:0.05 (default: the first artefact's grid, "
                     "else 0.05:0.60:0.05)");
  app.add_option("--artefact", flags->artefacts,
                 "artefact(s) to apply at each threshold, compared side by side");
  app.add_option("--json", flags->json, "write machine-readable results to OUT, or - for stdout");
  flags->mca_variant_option =
      app.add_option("--mca-variant", flags->mca_variant, "design or uncertainty-toolbox")->capture_default_str();
  app.add_option("--detection-fit", flags->detection_fit,
                 "the threshold whose fit calibrates the scores that detection quality ranks, for files with "
                 "/ground_truth (default: the lowest of the grid)")
      ->check(RealIn(0.0, false, 1.0, false));
  app.add_flag("--no-curves", flags->no_curves,
               "leave reliability bins and coverage curves out of --json");
  app.add_flag("--detection-only", flags->detection_only,
               "detection quality alone (AP, mAP, TP errors, NDS; needs ground truth): no calibration figures, "
               "and in --json no metrics, only `detection`");
  AddBootstrapFlags(app, &flags->bootstrap);
  return [flags]() { return RunEvaluate(*flags); };
}

}  // namespace calib::app
