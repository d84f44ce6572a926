// calib report, step 3: the paper's tables (in distribution, shift per
// corruption, gamma ablation) and their Markdown, CSV, LaTeX and HTML forms.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "report/scan.hpp"

namespace calib::report {

enum class Mark { kNone, kBetter, kWorse };  // a density-aware figure against its naive method

struct Table {
  std::string name, title;
  std::vector<std::string> columns;  // metric names (or corruption / gamma columns)
  struct Row {
    std::string label;
    std::string family;  // colour key: the method family, or "uncalibrated"
    std::vector<std::optional<double>> values;
    std::vector<Mark> marks;
    // Each value's half-width of its bootstrap interval (calib sweep
    // --bootstrap), nullopt where it has none; empty without any.
    std::vector<std::optional<double>> half_widths;
    // Each value's half-width of its refits' interval (calib sweep
    // --refit-bootstrap), nullopt where it has none; empty without any.
    std::vector<std::optional<double>> refit_half_widths = {};
  };
  std::vector<Row> rows;
  // With intervals (some half-width), of this confidence: the marks then
  // come from the paired intervals, not from the figures alone.
  bool intervals = false;
  double confidence = 0.95;
  std::string note = "";  // what the table shows, before the legend's marks (empty: the name says it)
  // With refit intervals (some refit half-width): R and their confidence.
  bool refit = false;
  int refit_replicates = 0;
  double refit_confidence = 0.95;
};

// Sets t.intervals (and its confidence) where a row has a half-width, and
// gives every row one half-width a value otherwise.
void FinishIntervals(const std::vector<Result>& sorted, Table* t);

// Whether a column's figure is better high (detection quality: map, nds)
// rather than low (every error).
bool HigherIsBetter(const std::string& column);

// Per column, the rows holding the best figure (the smallest error, the
// largest mAP or NDS); ties all count as best.
std::vector<std::vector<size_t>> BestRows(const Table& t);

// The val-test rows of one task (and the uncalibrated detector), density-aware
// rows marked against their naive method of the same scope (no mark where
// the two are equal).
Table InDistributionTable(const std::vector<Result>& sorted, const std::string& task,
                          const std::vector<std::string>& metrics);
// Per calibrator the mean of each of `metrics` over the shifted splits.
Table ShiftSummaryTable(const std::vector<Result>& sorted, const std::string& task,
                        const std::vector<std::string>& metrics);
// Per corruption the mean of `metric` over its severities, and the mean over corruptions.
Table ShiftTable(const std::vector<Result>& sorted, const std::string& task, const std::string& metric);
// Each density-aware method and scope: `metric` in distribution and mean over
// shifted splits, per gamma; nullopt when no density-aware result exists.
std::optional<Table> GammaTable(const std::vector<Result>& sorted, const std::string& task, const std::string& metric);

// All of the above in the report's order.
std::vector<Table> AllTables(const std::vector<Result>& sorted);

// "D-ECE %" for dece; other names as given.
std::string DisplayName(const std::string& column);

// What the table's marks and half-widths mean, one sentence each.
std::string Legend(const Table& t);
std::string Markdown(const Table& t);
std::string Csv(const Table& t);
std::string Latex(const Table& t);
std::string Html(const Table& t);

}  // namespace calib::report
