#include "report/estimator_table.hpp"

#include <algorithm>
#include <fstream>

#include "calib/error.hpp"
#include "commands/sweep_fingerprint.hpp"
#include "report/rank.hpp"

namespace calib::report {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// One estimator's sub-sweep, read as a sweep folder.
struct EstimatorResults {
  std::string name;
  std::vector<Result> sorted;
};

// The estimators the last sweep of `dir` compared, each with its results,
// or none when it ran no ablation. A sub-sweep that cannot be read, or whose
// model another run's training features made, is left out with a note.
std::vector<EstimatorResults> ReadEstimators(const fs::path& dir, std::vector<std::string>* notes) {
  const json manifest = app::ReadRecordOrNull(dir / app::kSweepRunFile);
  const json ablation = manifest.is_object() ? manifest.value("settings", json::object()).value("density_ablation", json())
                                             : json();
  std::vector<EstimatorResults> out;
  if (!ablation.is_object() || !ablation.contains("estimators") || !ablation["estimators"].is_array()) return out;
  const std::string train_sha = ablation.value("train_features_sha256", std::string());
  for (const json& e : ablation["estimators"]) {
    if (!e.is_string()) continue;
    const std::string name = e.get<std::string>();
    const fs::path sub = dir / "estimators" / name;
    const json model = app::ReadRecordOrNull(sub / "model.json");
    if (!model.is_object() || model.value("train_features_sha256", std::string()) != train_sha) {
      notes->push_back("estimators/" + name + ": its density model is not the last sweep's (missing, or fitted on "
                       "other training features); its ablation column is left out; run the sweep again");
      continue;
    }
    try {
      Scan scan = ScanResults(sub);
      SortResults(scan.results);
      for (const auto& n : scan.notes) notes->push_back("estimators/" + name + ": " + n);
      out.push_back({name, std::move(scan.results)});
    } catch (const Error& err) {
      notes->push_back("estimators/" + name + ": " + err.what() + "; its ablation column is left out");
    }
  }
  return out;
}

// The mean of `metric` over the severity-3 shifted splits of `id`.
std::optional<double> SeverityThreeMean(const std::vector<Result>& sorted, const std::string& id,
                                        const std::string& metric) {
  double sum = 0;
  int n = 0;
  for (const Result& r : sorted) {
    const auto s = ParseShiftSplit(r.split);
    if (r.id != id || !s || s->severity != 3) continue;
    if (const auto v = r.Metric(metric)) sum += *v, ++n;
  }
  return n ? std::optional<double>(sum / n) : std::nullopt;
}

// Row `id`'s cells under one estimator: per metric the val test figure (with
// its half-width) and the severity-3 mean.
void AddCells(const std::vector<Result>& sorted, const std::string& id, const std::vector<std::string>& metrics,
              Table::Row* row) {
  const Result* in = Find(sorted, id, kInDistributionSplit);
  for (const auto& m : metrics) {
    row->values.push_back(in ? in->Metric(m) : std::nullopt);
    const auto interval = in ? in->bootstrap.Interval(m) : std::nullopt;
    row->half_widths.push_back(interval ? std::optional<double>(interval->HalfWidth()) : std::nullopt);
    row->values.push_back(SeverityThreeMean(sorted, id, m));
    row->half_widths.push_back(std::nullopt);  // a mean over splits
    row->marks.insert(row->marks.end(), 2, Mark::kNone);
  }
}

std::string TaskLabel(const Result& r) { return std::string(r.task == "classification" ? "cls " : "reg ") + RowLabel(r); }

Table EstimatorTable(const std::vector<EstimatorResults>& estimators, const std::vector<Result>& sorted,
                     const std::string& task, const std::vector<std::string>& metrics) {
  Table t{"density-estimators-" + task,
          std::string("Density estimator ablation, ") + task + " (val test part / mean over severity-3 splits)",
          {}, {}};
  t.note = "Columns: per density estimator of calib sweep --density-estimators, the figure on the val test part "
           "and its mean over the severity-3 shifted splits, each density-aware method fitted and evaluated with "
           "that estimator's density (DIR/estimators/<name>/). The naive methods and the uncalibrated detector "
           "ignore the density: their rows repeat the main sweep's figure under every estimator.";
  for (const auto& e : estimators)
    for (const auto& m : metrics)
      for (const char* where : {" val-test", " sev-3"}) t.columns.push_back(e.name + " " + m + where);
  // Reference rows (the main sweep's density-free results), then the
  // density-aware rows in the first estimator's ranked order.
  std::vector<const Result*> reference;
  for (const Result& r : sorted)
    if (r.split == kInDistributionSplit && !r.DensityAware() && (!r.calibrated || r.task == task))
      reference.push_back(&r);
  for (const Result* r : reference) {
    Table::Row row{r->calibrated ? TaskLabel(*r) : RowLabel(*r), r->calibrated ? FamilyOf(r->method) : "uncalibrated",
                   {}, {}, {}};
    for (size_t k = 0; k < estimators.size(); ++k) AddCells(sorted, r->id, metrics, &row);
    t.rows.push_back(std::move(row));
  }
  std::vector<const Result*> ids;
  for (const auto& e : estimators)
    for (const Result& r : e.sorted)
      if (r.split == kInDistributionSplit && r.DensityAware() && r.task == task &&
          std::none_of(ids.begin(), ids.end(), [&](const Result* x) { return x->id == r.id; }))
        ids.push_back(&r);
  for (const Result* id : ids) {
    Table::Row row{TaskLabel(*id), FamilyOf(id->method), {}, {}, {}};
    for (const auto& e : estimators) AddCells(e.sorted, id->id, metrics, &row);
    t.rows.push_back(std::move(row));
  }
  std::vector<Result> all = sorted;
  for (const auto& e : estimators) all.insert(all.end(), e.sorted.begin(), e.sorted.end());
  FinishIntervals(all, &t);
  return t;
}

}  // namespace

std::vector<Table> DensityEstimatorTables(const fs::path& dir, const std::vector<Result>& sorted,
                                          std::vector<std::string>* notes) {
  const std::vector<EstimatorResults> estimators = ReadEstimators(dir, notes);
  if (estimators.empty()) return {};
  std::vector<Table> out;
  for (const auto& [task, metrics] :
       {std::pair<std::string, std::vector<std::string>>{"classification", {"dece", "laece"}},
        std::pair<std::string, std::vector<std::string>>{"regression", {"mca_xyz"}}}) {
    const bool any = std::any_of(estimators.begin(), estimators.end(), [&](const EstimatorResults& e) {
      return std::any_of(e.sorted.begin(), e.sorted.end(), [&](const Result& r) { return r.calibrated && r.task == task; });
    });
    if (any) out.push_back(EstimatorTable(estimators, sorted, task, metrics));
  }
  return out;
}

}  // namespace calib::report
