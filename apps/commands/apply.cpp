#include <iostream>
#include <sstream>

#include "calib/error.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/detections_file.hpp"
#include "calib/io/detections_source.hpp"
#include "commands/commands.hpp"
#include "commands/source_flags.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

struct ApplyFlags {
  SourceFlags source;
  std::string out;
  std::vector<std::string> artefacts;
  double threshold = 0.0;
};

int RunApply(const ApplyFlags& f) {
  // --out may be --data itself: the in-place update keeps every dataset.
  for (const auto& path : f.artefacts) RefuseOutputOverInput(f.out, "--out", path, "--artefact");
  const io::DetectionsSource source = SourceOf(f.source);
  const io::SourceForm form = io::FormOf(source);
  // Raw predictions: the output is the matched detections file (what calib
  // match writes) with the calibrated outputs, so it may not replace them.
  const bool raw = form != io::SourceForm::kDetectionsFile;
  if (raw) RefuseOutputOverSource(f.out, "--out", f.source);
  io::DetectionsRequest request;
  request.truth = request.query = raw;
  const io::LoadedDetections loaded = io::LoadDetections(source, form, request);
  const Detections& d = loaded.detections;
  const std::string& data = f.source.data;
  std::optional<Eigen::ArrayXd> score;
  std::optional<BoxArray> var;
  std::vector<Eigen::Index> rows(static_cast<size_t>(d.size()));
  for (Eigen::Index i = 0; i < d.size(); ++i) rows[static_cast<size_t>(i)] = i;
  for (const auto& path : f.artefacts) {
    const Artefact a = io::ReadArtefact(path);
    const ThresholdFit* fit = a.FitAt(f.threshold);
    if (!fit) {
      std::ostringstream grid;
      for (size_t k = 0; k < a.fits.size(); ++k) grid << (k ? "," : "") << a.fits[k].threshold;
      std::ostringstream msg;
      msg << "--threshold " << f.threshold << ": " << path
          << " has no fit at that threshold; its grid is " << grid.str();
      ThrowUsage(msg.str());
    }
    if (a.task() == Task::kClassification) {
      if (score) ThrowUsage("--artefact: give at most one classification artefact");
      score = CalibratedConfidences(a, *fit, d, rows, data);
    } else {
      if (var) ThrowUsage("--artefact: give at most one regression artefact");
      var = CalibratedVariances(a, *fit, d, rows, data);
    }
  }
  std::optional<io::MatchedFile> matched;
  if (raw) matched.emplace(loaded);
  io::WriteCalibratedCopy(matched ? matched->path() : std::filesystem::path(data), f.out, score, var);
  std::cout << "calib apply: wrote " << f.out << " (" << d.size() << " detections"
            << (score ? ", score_calibrated" : "") << (var ? ", var_calibrated" : "") << ")\n";
  return 0;
}

}  // namespace

Command RegisterApply(CLI::App& app) {
  auto f = std::make_shared<ApplyFlags>();
  AddSourceFlags(app, f->source, "the detections to calibrate");
  app.add_option("--artefact", f->artefacts, "artefact(s): one per task")->required();
  app.add_option("--threshold", f->threshold, "the fit of the artefact's grid to apply, in [0, 1]")
      ->check(RealIn(0.0, false, 1.0, false))
      ->required();
  app.add_option("--out", f->out, "output file: a copy of --data with calibrated outputs (--data itself updates it in place; raw --data: "
                 "the matched detections file with them)")->required();
  return [f]() { return RunApply(*f); };
}

}  // namespace calib::app
