#include <iomanip>
#include <iostream>
#include <sstream>

#include "calib/error.hpp"
#include "calib/fitters/fit_classification.hpp"
#include "calib/fitters/fit_regression.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/detections_source.hpp"
#include "calib/split.hpp"
#include "commands/commands.hpp"
#include "commands/source_flags.hpp"
#include "options/fit_options.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

struct FitFlags {
  SourceFlags source;
  std::string out;
  // Every fit setting, registered from the table (options/fit_options.hpp).
  FitSettingFlags settings;
  bool quiet = false;
};

std::string ParamsText(const ClassificationCalibrator& c) {
  std::ostringstream s;
  s << std::setprecision(5);
  const auto names = ParameterNames(c.method);
  for (size_t j = 0; j < names.size(); ++j) s << (j ? " " : "") << names[j] << "=" << c.params[j];
  const maps::FitKind kind = maps::TraitsOf(c.method).kind;
  if (kind == maps::FitKind::kIsotonic)
    s << (names.empty() ? "" : " ") << c.isotonic.x.size() << " isotonic points";
  if (kind == maps::FitKind::kHistogram) s << c.histogram.values.size() << " bins";
  return s.str();
}

struct FitInput {
  Detections d;
  std::vector<Eigen::Index> rows;
  ArtefactInput input;
  // A detections file's SHA-256, still running (input.sha256 empty).
  std::shared_ptr<io::BackgroundSha256> pending_sha256;
};

// Reads the datasets the fit uses (`datasets`) and hashes the file from
// the guarded child's read on, beside the fit (the hash's thread starts
// after the fork: a thread running at a fork can hold a lock the child then
// waits on forever, as one did under AddressSanitizer, whose allocator has
// no fork handler). SetInputHash joins it.
FitInput LoadFitInput(const FitFlags& f, const FitRequest& r, const io::OptionalDatasets& datasets) {
  FitInput in;
  io::DetectionsRequest request;
  request.datasets = datasets;
  request.hash = true;
  request.hash_in_background = true;
  io::LoadedDetections loaded = io::LoadDetections(SourceOf(f.source), request);
  in.d = std::move(loaded.detections);
  in.pending_sha256 = std::move(loaded.pending_sha256);
  in.rows = SelectNonEmptyPart(in.d.sample, r.part, r.calib_fraction, "--calib-fraction", f.source.data);
  in.input.path = f.source.data;
  in.input.sha256 = std::move(loaded.sha256);
  const nlohmann::json source = io::SourceRecord(loaded, request.match);
  if (!source.is_null()) in.input.source = source.dump();
  in.input.part = std::string(PartName(r.part));
  in.input.calib_fraction = r.calib_fraction;
  in.input.n_detections = static_cast<std::int64_t>(in.rows.size());
  return in;
}

// The artefact's record of its input's SHA-256, once the hash that ran
// beside the fit has ended (before anything is written).
void SetInputHash(FitInput& in, Artefact* a) {
  if (in.pending_sha256) a->input.sha256 = in.input.sha256 = in.pending_sha256->Get();
}

void PrintHeader(const FitFlags& f, Fitter fitter, const Artefact& a, const FitInput& in,
                 const std::string& objective) {
  std::cout << "calib fit: " << TaskName(a.task()) << " " << a.MethodName() << " " << ScopeName(a.scope)
            << " (gamma " << a.gamma << ", fitter " << FitterName(fitter) << ", objective " << objective
            << ") on " << f.source.data << " part " << in.input.part << " (" << in.rows.size()
            << " detections)\n";
}

void PrintFitLine(const ThresholdFit& fit, const Artefact& a, const std::string& params,
                  const std::string& objective) {
  int fallbacks = 0;
  for (const auto& c : fit.classes) fallbacks += c.fallback;
  std::cout << "  t=" << std::setw(4) << fit.threshold << "  n=" << std::setw(7) << fit.n << "  global "
            << params << "  " << objective << "=" << std::setprecision(6) << fit.fit.objective_value
            << "  " << fit.fit.evaluations << " evals " << std::setprecision(3) << fit.fit.seconds
            << " s" << (fit.fit.converged ? "" : "  NOT CONVERGED");
  if (a.scope == Scope::kClasswise) std::cout << "  (" << fallbacks << " classes fall back)";
  std::cout << "\n";
}

int RunFitRegression(const FitFlags& f, const FitRequest& r) {
  const RegressionFitOptions& o = r.regression;
  const std::string objective(VarianceLossName(o.loss));
  io::OptionalDatasets datasets = io::OptionalDatasets::None();
  datasets.mean = datasets.var = datasets.gt = datasets.ego_dist = true;
  datasets.density = datasets.z_dens = true;
  FitInput in = LoadFitInput(f, r, datasets);
  Artefact a = FitRegressionArtefact(in.d, in.rows, o, in.input);
  SetInputHash(in, &a);
  io::WriteArtefact(f.out, a);
  if (!f.quiet) {
    PrintHeader(f, o.fitter, a, in, objective);
    for (const auto& fit : a.fits) {
      std::ostringstream params;
      params << std::setprecision(4);
      const auto names = ParameterNames(std::get<RegMethod>(a.method));
      for (int k : {0, 3, 6}) {
        params << kOutputNames[k] << "(";
        for (size_t j = 0; j < names.size(); ++j)
          params << (j ? " " : "") << names[j] << "=" << std::get<RegressionCalibrator>(fit.global).params[static_cast<size_t>(k)][j];
        params << ") ";
      }
      PrintFitLine(fit, a, params.str(), objective);
    }
    std::cout << "wrote " << f.out << "\n";
  }
  return 0;
}

int RunFit(const FitFlags& f) {
  RefuseOutputOverSource(f.out, "--out", f.source);
  const FitRequest r = MakeFitRequest(f.settings.Given(), Spelling::kFlag);
  if (r.task == Task::kRegression) return RunFitRegression(f, r);
  const ClassificationFitOptions& o = r.classification;
  const std::string objective(ConfidenceLossName(o.loss));
  // A confidence fit reads logits, labels and matches, and the density
  // only for the density-aware methods.
  io::OptionalDatasets datasets = io::OptionalDatasets::None();
  datasets.density = datasets.z_dens = IsDensityAware(o.method);
  FitInput in = LoadFitInput(f, r, datasets);
  Artefact a = FitClassificationArtefact(in.d, in.rows, o, in.input);
  SetInputHash(in, &a);
  io::WriteArtefact(f.out, a);
  if (!f.quiet) {
    PrintHeader(f, o.fitter, a, in, objective);
    for (const auto& fit : a.fits) PrintFitLine(fit, a, ParamsText(std::get<ClassificationCalibrator>(fit.global)), objective);
    std::cout << "wrote " << f.out << "\n";
  }
  return 0;
}

}  // namespace

Command RegisterFit(CLI::App& app) {
  auto f = std::make_shared<FitFlags>();
  AddSourceFlags(app, f->source, "the detections to fit on");
  app.add_option("--out", f->out, "artefact to write (JSON)")->required();
  f->settings.RegisterAll(app);
  app.add_flag("--quiet", f->quiet, "print nothing on success");
  return [f]() { return RunFit(*f); };
}

}  // namespace calib::app
