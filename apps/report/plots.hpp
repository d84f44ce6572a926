// calib report, step 4: the charts. Summary charts (shift against severity,
// gamma ablation) and the detail small multiples drawn from the metrics
// files' pooled curves; the Mahalanobis CDFs and density histograms need the
// detections themselves and are drawn in plots_data.cpp.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "report/scan.hpp"
#include "report/svg.hpp"

namespace calib::report {

// The calibrators a chart compares, for one task and scope: the naive
// method of each family and, per density-aware method, the gamma with the
// lowest in-distribution `metric` (at most one line per method).
struct Lineup {
  std::string scope;
  std::vector<std::string> families;  // in ranked order
  std::map<std::string, std::string> naive_id, density_aware_id;  // by family; absent: none
};
Lineup ChooseLineup(const std::vector<Result>& sorted, const std::string& task, const std::string& scope,
                    const std::string& metric);
// "classwise" when the task has class-wise results, else "global".
std::string SummaryScope(const std::vector<Result>& sorted, const std::string& task);

// The splits in reading order: val-test, then corruptions by name, severities ascending.
std::vector<std::string> OrderedSplits(const std::vector<Result>& sorted);

// The threshold at which curves are drawn: the lowest of the grid.
double PlotThreshold(const std::vector<Result>& sorted);

// `metric` against severity (0 = the val test part), one chart per corruption
// on a shared scale, with one legend for the row.
std::string ShiftCharts(const std::vector<Result>& sorted, const std::string& task, const std::string& metric);
// `metric` against gamma per density-aware method, naive methods as dashed
// horizontal references; in distribution and mean over shifted splits, per scope.
std::string GammaCharts(const std::vector<Result>& sorted, const std::string& task, const std::string& metric);
// Small multiples per split: reliability diagrams (classification) or the
// centre's coverage curves (regression) of uncalibrated, naive, density-aware.
std::string CurveGrids(const std::vector<Result>& sorted, const std::string& task, std::vector<std::string>& notes);

// One chart per (family, scope) and split, ready to place in the page.
using ChartsBySplit = std::map<std::string, std::vector<std::string>>;
// Wraps per-split charts: val-test open, each corruption in a closed <details>.
std::string SplitBlocks(const std::vector<std::string>& splits, const ChartsBySplit& charts);

struct DataCharts {
  ChartsBySplit mahalanobis;  // CDF of M^2 of true positives against chi-square(3)
  std::string density;        // density histograms, one chart per corruption
};
// Reads each split's detections (named in its metrics files) and the sweep's
// regression artefacts; anything missing becomes a note, not an error.
DataCharts DrawDataCharts(const std::vector<Result>& sorted, const std::filesystem::path& artefact_dir,
                          std::vector<std::string>& notes);

}  // namespace calib::report
