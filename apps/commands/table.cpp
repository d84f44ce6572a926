#include "commands/table.hpp"

#include <algorithm>
#include <iomanip>
#include <sstream>

namespace calib::app {

void TextTable::Print(std::ostream& out) const {
  std::vector<size_t> width(header.size(), 0);
  auto widen = [&](const std::vector<std::string>& row) {
    for (size_t c = 0; c < row.size() && c < width.size(); ++c)
      width[c] = std::max(width[c], row[c].size());
  };
  widen(header);
  for (const auto& r : rows) widen(r);
  auto print_row = [&](const std::vector<std::string>& row) {
    for (size_t c = 0; c < row.size(); ++c) {
      if (c == 0) {
        out << std::left << std::setw(static_cast<int>(width[c])) << row[c] << std::right;
      } else {
        out << "  " << std::setw(static_cast<int>(width[c])) << row[c];
      }
    }
    out << "\n";
  };
  size_t total = 0;
  for (size_t w : width) total += w + 2;
  print_row(header);
  out << std::string(total - 2, '-') << "\n";
  for (size_t r = 0; r < rows.size(); ++r) {
    if (rule_before_last && r + 1 == rows.size()) out << std::string(total - 2, '-') << "\n";
    print_row(rows[r]);
  }
}

std::string FormatValue(const std::optional<double>& v, int decimals) {
  if (!v) return "-";
  std::ostringstream s;
  s << std::fixed << std::setprecision(decimals) << *v;
  return s.str();
}

void PrintEvaluationTable(std::ostream& out, const Evaluation& e,
                          const std::vector<std::string>& class_names) {
  TextTable table;
  table.header = {"class", "dets", "TPs"};
  const char* titles[kNumMetrics] = {"D-ECE%", "LaECE%", "LaACE%", "NLL",   "Brier",
                                     "MCAxyz%", "MCAlwh%", "MCAyaw%", "KSxyz%"};
  for (const char* t : titles) table.header.push_back(t);
  // Detection counts at the lowest threshold of the grid.
  size_t lowest = 0;
  for (size_t k = 0; k < e.per_threshold.size(); ++k)
    if (e.per_threshold[k].threshold < e.per_threshold[lowest].threshold) lowest = k;
  for (size_t c = 0; c < class_names.size(); ++c) {
    std::vector<std::string> row = {class_names[c]};
    const auto* first = e.per_threshold.empty() ? nullptr : &e.per_threshold[lowest].classes[c];
    row.push_back(first ? std::to_string(first->n_detections) : "0");
    row.push_back(first ? std::to_string(first->n_true_positives) : "0");
    for (int m = 0; m < kNumMetrics; ++m) row.push_back(FormatValue(e.class_means[c][m], m == 4 ? 4 : 3));
    table.rows.push_back(std::move(row));
  }
  std::vector<std::string> mean = {"class mean"};
  const auto* first = e.per_threshold.empty() ? nullptr : &e.per_threshold[lowest];
  mean.push_back(first ? std::to_string(first->n_detections) : "0");
  mean.push_back(first ? std::to_string(first->n_true_positives) : "0");
  for (int m = 0; m < kNumMetrics; ++m) mean.push_back(FormatValue(e.metrics[m], m == 4 ? 4 : 3));
  table.rows.push_back(std::move(mean));
  table.rule_before_last = true;
  table.Print(out);
}

void PrintComparisonTables(std::ostream& out, const std::vector<std::string>& labels,
                           const std::vector<const Evaluation*>& evaluations,
                           const std::vector<std::string>& class_names) {
  const char* titles[kNumMetrics] = {"D-ECE%", "LaECE%", "LaACE%", "NLL",   "Brier",
                                     "MCAxyz%", "MCAlwh%", "MCAyaw%", "KSxyz%"};
  TextTable headline;
  headline.header = {"calibration"};
  for (const char* t : titles) headline.header.push_back(t);
  for (size_t k = 0; k < labels.size(); ++k) {
    std::vector<std::string> row = {labels[k]};
    for (int m = 0; m < kNumMetrics; ++m)
      row.push_back(FormatValue(evaluations[k]->metrics[m], m == 4 ? 4 : 3));
    headline.rows.push_back(std::move(row));
  }
  headline.Print(out);
  for (int metric : {int(Metric::kDece), int(Metric::kMcaXyz)}) {
    out << "\n" << titles[metric] << " by class\n";
    TextTable per_class;
    per_class.header = {"class"};
    for (const auto& l : labels) per_class.header.push_back(l);
    for (size_t c = 0; c < class_names.size(); ++c) {
      std::vector<std::string> row = {class_names[c]};
      for (const Evaluation* e : evaluations) row.push_back(FormatValue(e->class_means[c][metric]));
      per_class.rows.push_back(std::move(row));
    }
    per_class.Print(out);
  }
}

}  // namespace calib::app
