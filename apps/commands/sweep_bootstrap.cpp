#include "commands/sweep_bootstrap.hpp"

#include <vector>

#include "calib/bootstrap_intervals.hpp"
#include "calib/io/bootstrap_json.hpp"

namespace calib::app {

using nlohmann::json;

json SweepBootstrapFingerprint(const BootstrapOptions& options, const std::string& naive_id,
                               const json& naive_fit) {
  json out = {{"replicates", options.replicates},
              {"confidence", options.confidence},
              {"interval", std::string(IntervalKindName(options.interval))},
              {"seed", options.seed},
              {"unit", "sample"}};
  if (!naive_id.empty()) out["compared_with"] = {{"id", naive_id}, {"fit", naive_fit}};
  return out;
}

void AddSweepBootstrapToJson(const EvaluateBootstrap& boot, size_t index, const std::string& id,
                             const Artefact* artefact, const Evaluation& e, const Evaluation& detector,
                             const NaiveEvaluation* naive, json* doc) {
  io::AddIntervalsToJson(IntervalsOf(e, boot.Replicates(index), boot.confidence(), boot.interval()), nullptr, doc);
  if (artefact != nullptr) {
    // Evaluation 1 is this file's artefact, 2 the naive one: PairsToCompare
    // then gives (1, 0), (2, 0) and (1, 2); this file holds those of 1.
    std::vector<const Artefact*> artefacts = {artefact};
    std::vector<const Evaluation*> points = {&detector, &e};
    std::vector<const ReplicateFigures*> replicates = {&boot.Replicates(0), &boot.Replicates(index)};
    std::vector<std::string> labels = {"uncalibrated", id};
    if (naive != nullptr) {
      artefacts.push_back(naive->artefact);
      points.push_back(naive->evaluation);
      replicates.push_back(&boot.Replicates(naive->index));
      labels.push_back(naive->id);
    }
    std::vector<PairedComparison> mine;
    for (const PairedComparison& c :
         CompareArtefacts(artefacts, points, replicates, boot.confidence(), boot.interval()))
      if (c.a == 1) mine.push_back(c);
    (*doc)["comparisons"] = io::ComparisonsToJson(mine, labels);
  }
  (*doc)["bootstrap"] = io::BootstrapRecordToJson(io::BootstrapRecordOf(boot));
}

}  // namespace calib::app
