#include <iostream>
#include <sstream>

#include "calib/error.hpp"
#include "calib/io/artefact_json.hpp"
#include "calib/io/detections_file.hpp"
#include "commands/commands.hpp"
#include "options/flag_text.hpp"

namespace calib::app {
namespace {

struct ApplyFlags {
  std::string data, out;
  std::vector<std::string> artefacts;
  double threshold = 0.0;
};

int RunApply(const ApplyFlags& f) {
  // --out may be --data itself: the in-place update keeps every dataset.
  for (const auto& path : f.artefacts) RefuseOutputOverInput(f.out, "--out", path, "--artefact");
  const Detections d = io::ReadDetections(f.data);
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
      score = CalibratedConfidences(a, *fit, d, rows, f.data);
    } else {
      if (var) ThrowUsage("--artefact: give at most one regression artefact");
      var = CalibratedVariances(a, *fit, d, rows, f.data);
    }
  }
  io::WriteCalibratedCopy(f.data, f.out, score, var);
  std::cout << "calib apply: wrote " << f.out << " (" << d.size() << " detections"
            << (score ? ", score_calibrated" : "") << (var ? ", var_calibrated" : "") << ")\n";
  return 0;
}

}  // namespace

Command RegisterApply(CLI::App& app) {
  auto f = std::make_shared<ApplyFlags>();
  app.add_option("--data", f->data, "detections file (HDF5)")->required();
  app.add_option("--artefact", f->artefacts, "artefact(s): one per task")->required();
  app.add_option("--threshold", f->threshold, "the fit of the artefact's grid to apply, in [0, 1]")
      ->check(RealIn(0.0, false, 1.0, false))
      ->required();
  app.add_option("--out", f->out, "output file: a copy of --data with calibrated outputs (--data itself updates it in place)")->required();
  return [f]() { return RunApply(*f); };
}

}  // namespace calib::app
