// calib sweep: every method x scope (x gamma) fitted on the calibration part
// of a validation file and evaluated on its test part and on shifted files.
// Results are files under DIR, each written atomically; a re-run keeps the
// valid ones and redoes the rest. --shard K/N runs a fixed slice of the jobs.
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <sstream>

#include "calib/error.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/grid.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/atomic_file.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/evaluation_json.hpp"
#include "calib/io/sha256.hpp"
#include "calib/split.hpp"
#include "commands/commands.hpp"

namespace calib::app {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct SweepFlags {
  std::string data, out;
  std::vector<std::string> shifts;
  std::string methods = "all";
  std::string scopes = "global,classwise";
  std::string thresholds = "0.05:0.60:0.05";
  std::string gammas;  // empty: 0.2 for cls, 0.3 for reg
  std::string fitter = "de";
  std::string shard = "1/1";
  int jobs = 1;
  std::uint64_t seed = 0;
  double calib_fraction = 0.4;
  bool full_curves = false;
};

struct FitJob {
  Task task;
  std::string method;
  Scope scope;
  double gamma;
  std::string id;  // file stem
};

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string item;
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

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
    for (const auto& item : SplitList(f.methods)) {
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
  }
  std::vector<Scope> scopes;
  for (const auto& s : SplitList(f.scopes)) {
    if (s == "global") scopes.push_back(Scope::kGlobal);
    else if (s == "classwise") scopes.push_back(Scope::kClasswise);
    else ThrowUsage("--scopes: '" + s + "' must be global or classwise");
  }
  std::vector<double> gammas;
  for (const auto& g : SplitList(f.gammas)) {
    try {
      gammas.push_back(std::stod(g));
    } catch (const std::exception&) {
      ThrowUsage("--gamma: '" + g + "' is not a number");
    }
  }
  std::vector<FitJob> jobs;
  for (const auto& [task, method] : methods) {
    const bool cls = task == Task::kClassification;
    const bool density_aware = cls ? IsDensityAware(*ParseClsMethod(method)) : IsDensityAware(*ParseRegMethod(method));
    std::vector<double> use = density_aware && !gammas.empty() ? gammas : std::vector<double>{cls ? 0.2 : 0.3};
    for (Scope scope : scopes) {
      for (double g : use) {
        std::string id = std::string(cls ? "cls" : "reg") + "-" + method + "-" + std::string(ScopeName(scope));
        if (density_aware) id += "-g" + GammaText(g);
        jobs.push_back({task, method, scope, g, id});
      }
    }
  }
  return jobs;
}

std::pair<int, int> ParseShard(const std::string& text) {
  const auto slash = text.find('/');
  try {
    if (slash != std::string::npos) {
      const int k = std::stoi(text.substr(0, slash)), n = std::stoi(text.substr(slash + 1));
      if (n >= 1 && k >= 1 && k <= n) return {k, n};
    }
  } catch (const std::exception&) {
  }
  ThrowUsage("--shard: '" + text + "' must be K/N with 1 <= K <= N, e.g. 2/4");
}

bool ValidJson(const fs::path& path, const char* schema) {
  std::ifstream in(path);
  if (!in) return false;
  try {
    const json j = json::parse(in);
    return j.value("schema", std::string()) == schema;
  } catch (const std::exception&) {
    return false;
  }
}

std::string Duration(double seconds) {
  std::ostringstream s;
  const auto total = static_cast<long>(seconds);
  if (total >= 3600) s << total / 3600 << "h";
  if (total >= 60) s << (total / 60) % 60 << "m";
  s << std::setw(total >= 60 ? 2 : 1) << std::setfill('0') << total % 60 << "s";
  return s.str();
}

class Progress {
 public:
  Progress(size_t total, fs::path log) : total_(total), log_(std::move(log)), tty_(isatty(STDERR_FILENO)) {
    start_ = std::chrono::steady_clock::now();
  }

  void Done(const std::string& job, const std::string& status, double seconds) {
    std::lock_guard<std::mutex> lock(mutex_);
    ++done_;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    std::ofstream(log_, std::ios::app) << Timestamp() << " " << status << " " << job << " "
                                       << std::fixed << std::setprecision(2) << seconds << " s\n";
    const double eta = done_ ? elapsed / done_ * (total_ - done_) : 0.0;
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

  size_t total_, done_ = 0;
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
};

int RunSweep(const SweepFlags& f) {
  const auto [shard, shards] = ParseShard(f.shard);
  if (f.jobs < 1) ThrowUsage("--jobs must be >= 1");
  const std::vector<double> grid = ParseThresholdGrid(f.thresholds, "--thresholds");
  const auto fitter = ParseFitter(f.fitter);
  if (!fitter) ThrowUsage("--fitter: '" + f.fitter + "' must be de, nlopt or ceres");
  const std::vector<FitJob> fits = PlanFits(f);

  const fs::path dir(f.out);
  std::error_code ec;
  fs::create_directories(dir / "artefacts", ec);
  fs::create_directories(dir / "metrics", ec);
  if (ec) throw Error(ErrorCode::kOther, "--out " + f.out + ": cannot create the folder (" + ec.message() + ")");

  // The validation file serves the fits (calibration part) and the test-part
  // evaluation; every shifted file is evaluated whole.
  auto val = std::make_shared<const Detections>(io::ReadDetections(f.data));
  const std::string val_sha = io::Sha256OfFile(f.data);
  std::vector<Split> splits = {{"val-test", f.data, Part::kTest, val,
                                SelectPart(val->sample, Part::kTest, f.calib_fraction), val_sha}};
  for (const auto& s : f.shifts) {
    auto d = std::make_shared<const Detections>(io::ReadDetections(s));
    std::vector<Eigen::Index> all(static_cast<size_t>(d->size()));
    for (Eigen::Index i = 0; i < d->size(); ++i) all[static_cast<size_t>(i)] = i;
    splits.push_back({fs::path(s).stem().string(), s, Part::kAll, d, std::move(all), io::Sha256OfFile(s)});
  }
  const std::vector<Eigen::Index> calib_rows = SelectPart(val->sample, Part::kCalib, f.calib_fraction);

  // A job: the uncalibrated evaluations, or one fit with its evaluations.
  const size_t total_jobs = fits.size() + 1;
  std::vector<size_t> mine;
  for (size_t j = 0; j < total_jobs; ++j)
    if (static_cast<int>(j % static_cast<size_t>(shards)) == shard - 1) mine.push_back(j);
  Progress progress(mine.size(), dir / "sweep.log");

  // Returns whether it wrote the file (false: a valid one was there).
  auto evaluate = [&](const std::optional<Artefact>& a, const std::string& id, const Split& s) {
    const fs::path out = dir / "metrics" / (id + "__" + s.name + ".json");
    if (ValidJson(out, "calib.evaluation")) return false;
    EvaluationOptions options;
    options.keep_curves = true;
    const EvaluationInput base = MakeEvaluationInput(*s.data, s.rows);
    std::vector<ThresholdResult> per_threshold(grid.size());
    for (size_t t = 0; t < grid.size(); ++t) {
      EvaluationInput at = base;
      if (a) {
        const ThresholdFit* fit = a->FitAt(grid[t]);
        if (a->task == Task::kClassification) {
          at.confidence = CalibratedConfidences(*a, *fit, *s.data, s.rows, s.path);
        } else if (at.var) {
          at.var = CalibratedVariances(*a, *fit, *s.data, s.rows, s.path);
        }
      }
      per_threshold[t] = EvaluateThreshold(at, grid[t], options);
    }
    io::EvaluationContext ctx;
    ctx.path = s.path;
    ctx.sha256 = s.sha256;
    ctx.part = std::string(PartName(s.part));
    ctx.calib_fraction = f.calib_fraction;
    ctx.n_detections = static_cast<Eigen::Index>(s.rows.size());
    ctx.label = id;
    ctx.confidence_source = a && a->task == Task::kClassification ? "artefact" : base.confidence_source;
    ctx.variance_source = a && a->task == Task::kRegression ? "artefact" : base.variance_source;
    ctx.regression_absent_reason = base.regression_absent_reason;
    ctx.curves = f.full_curves ? io::CurveDetail::kPerClass : io::CurveDetail::kPooled;
    json j = io::EvaluationToJson(Summarise(std::move(per_threshold), s.data->num_classes()),
                                  s.data->class_names, ctx);
    j["split"] = s.name;
    if (a) {
      j["artefact"] = {{"id", id}, {"task", std::string(TaskName(a->task))},
                       {"method", std::string(a->MethodName())}, {"scope", std::string(ScopeName(a->scope))},
                       {"gamma", a->gamma}};
    }
    io::WriteTextAtomically(out, j.dump() + "\n");  // compact: no indentation
    return true;
  };

  ArtefactInput input{f.data, val_sha, "calib", f.calib_fraction, static_cast<std::int64_t>(calib_rows.size())};
  auto run_job = [&](size_t j) {
    const auto t0 = std::chrono::steady_clock::now();
    std::string id = "uncalibrated";
    bool wrote = false;
    if (j == 0) {
      for (const Split& s : splits) wrote = evaluate(std::nullopt, id, s) || wrote;
    } else {
      const FitJob& job = fits[j - 1];
      id = job.id;
      const fs::path path = dir / "artefacts" / (job.id + ".json");
      std::optional<Artefact> a;
      try {
        if (fs::exists(path)) a = io::ReadArtefact(path);
      } catch (const Error&) {
        a.reset();  // unreadable: refit
      }
      if (!a) {
        if (job.task == Task::kClassification) {
          ClassificationFitOptions o;
          o.method = *ParseClsMethod(job.method);
          o.scope = job.scope;
          o.gamma = job.gamma;
          o.thresholds = grid;
          o.fitter = IsParametric(o.method) || o.method == ClsMethod::kDAIR
                         ? (o.method == ClsMethod::kDAIR && *fitter == Fitter::kCeres ? Fitter::kDe : *fitter)
                         : Fitter::kDe;
          o.seed = f.seed;
          o.nlopt.max_evaluations = o.method == ClsMethod::kDAIR ? 2000 : 20000;
          a = FitClassificationArtefact(*val, calib_rows, o, input);
        } else {
          RegressionFitOptions o;
          o.method = *ParseRegMethod(job.method);
          o.scope = job.scope;
          o.gamma = job.gamma;
          o.thresholds = grid;
          o.fitter = *fitter == Fitter::kCeres ? Fitter::kDe : *fitter;  // MCA is not smooth
          o.seed = f.seed;
          a = FitRegressionArtefact(*val, calib_rows, o, input);
        }
        io::WriteArtefact(path, *a);
        wrote = true;
      }
      for (const Split& s : splits) wrote = evaluate(a, job.id, s) || wrote;
    }
    progress.Done(id, wrote ? "done" : "kept",  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  };
  tbb::task_arena arena(f.jobs);
  arena.execute([&] {
    tbb::parallel_for(size_t{0}, mine.size(), [&](size_t k) { run_job(mine[k]); }, tbb::simple_partitioner());
  });
  progress.Finish();
  std::cout << "calib sweep: shard " << shard << "/" << shards << " ran " << mine.size() << " of " << total_jobs
            << " jobs; results in " << dir.string() << " (log " << (dir / "sweep.log").string() << ")\n";
  return 0;
}

}  // namespace

Command RegisterSweep(CLI::App& app) {
  auto f = std::make_shared<SweepFlags>();
  app.add_option("--data", f->data, "validation file: fits on its calibration part, evaluates its test part")->required();
  app.add_option("--shift", f->shifts, "shifted files, each evaluated whole");
  app.add_option("--out", f->out, "results folder (artefacts/, metrics/, sweep.log)")->required();
  app.add_option("--methods", f->methods, "all, or cls:NAME,reg:NAME,...")->capture_default_str();
  app.add_option("--scopes", f->scopes, "global,classwise")->capture_default_str();
  app.add_option("--thresholds", f->thresholds, "GRID")->capture_default_str();
  app.add_option("--gamma", f->gammas, "gammas for the density-aware methods, e.g. 0.1,0.2,0.3 (default 0.2 cls, 0.3 reg)");
  app.add_option("--fitter", f->fitter, "de, nlopt or ceres (ceres applies to smooth objectives; others use de)")
      ->capture_default_str();
  app.add_option("--jobs", f->jobs, "fits running at once")->capture_default_str();
  app.add_option("--shard", f->shard, "K/N: run the K-th of N fixed slices of the jobs")->capture_default_str();
  app.add_option("--seed", f->seed, "seed of every fit")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--calib-fraction", f->calib_fraction, "share of samples in the calibration part")->capture_default_str();
  app.add_flag("--full-curves", f->full_curves,
               "also write every class's reliability bins and coverage curves at every threshold");
  return [f]() { return RunSweep(*f); };
}

}  // namespace calib::app
