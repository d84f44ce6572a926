#include "commands/bootstrap_table.hpp"

#include <iomanip>
#include <sstream>

#include "commands/table.hpp"

namespace calib::app {
namespace {

constexpr const char* kTitles[kNumMetrics] = {"D-ECE%",  "LaECE%",  "LaACE%",  "NLL",   "Brier",
                                              "MCAxyz%", "MCAlwh%", "MCAyaw%", "KSxyz%"};

int DecimalsOf(int metric) { return metric == int(Metric::kBrier) ? 4 : 3; }

std::string WithInterval(const std::optional<double>& value, const std::optional<Interval>& interval,
                         int decimals) {
  if (!value) return "-";
  std::string text = FormatValue(value, decimals);
  if (!interval) return text + " [-]";
  return text + " [" + FormatValue(interval->lo, decimals) + ", " + FormatValue(interval->hi, decimals) + "]";
}

std::string Percent(double confidence) {
  std::ostringstream s;
  s << std::setprecision(6) << 100.0 * confidence << " %";
  return s.str();
}

}  // namespace

void PrintIntervalTable(std::ostream& out, const std::vector<std::string>& labels,
                        const std::vector<const Evaluation*>& points,
                        const std::vector<EvaluationIntervals>& intervals, const io::BootstrapRecord& record) {
  out << "\nheadline figures with " << Percent(record.confidence) << " "
      << (record.interval == IntervalKind::kPercentile ? "percentile" : "basic (reverse-percentile)")
      << " intervals (frame bootstrap: "
      << record.replicates << " resamples of the " << record.frames << " frames, "
      << (record.seed ? "seed " + std::to_string(*record.seed) : std::string("resamples given"))
      << "; [-]: undefined on some resample)\n";
  TextTable table;
  table.header = {"figure"};
  for (const std::string& label : labels) table.header.push_back(label);
  for (int m = 0; m < kNumMetrics; ++m) {
    std::vector<std::string> row = {kTitles[m]};
    for (size_t k = 0; k < points.size(); ++k)
      row.push_back(WithInterval(points[k]->metrics[m], intervals[k].headline[m], DecimalsOf(m)));
    table.rows.push_back(std::move(row));
  }
  table.Print(out);
}

void PrintPairedComparisons(std::ostream& out, const std::vector<PairedComparison>& comparisons,
                            const std::vector<std::string>& labels, double confidence) {
  if (comparisons.empty()) return;
  out << "\npaired comparisons on the same resamples (lower is better; better or worse only where the "
      << Percent(confidence) << " interval of a - b excludes 0)\n";
  TextTable table;
  table.header = {"a", "b", "figure", "a - b", "interval", "a better in", "verdict"};
  for (const PairedComparison& c : comparisons) {
    const int decimals = DecimalsOf(c.metric);
    std::string interval = "-", share = "-", verdict = "-";
    if (c.interval) {
      interval = "[" + FormatValue(c.interval->lo, decimals) + ", " + FormatValue(c.interval->hi, decimals) + "]";
      verdict = c.interval->hi < 0.0 ? "better" : c.interval->lo > 0.0 ? "worse" : "no clear difference";
    }
    if (c.share_a_better) share = FormatValue(100.0 * *c.share_a_better, 1) + " %";
    table.rows.push_back({labels[c.a], labels[c.b], kTitles[c.metric], FormatValue(c.difference, decimals),
                          interval, share, verdict});
  }
  table.Print(out);
}

}  // namespace calib::app
